//! `sitescan slam2d` end to end on real lasers: the four Radish CARMEN logs against their
//! corrected poses (another SLAM's output, the reference), the CCNY Hokuyo bag and its MCAP
//! (no reference: both containers must give the same run), and damaged CARMEN logs, which must
//! give an error naming the line, never a panic.

use crate::common;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Output};

use sitescan_core::io::{Message, Recording};

/// The bar on every CARMEN log.
const ATE_BAR_M: f64 = 0.20;
const RPE_BAR_PCT: f64 = 2.0;

fn sitescan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sitescan"))
        .args(args)
        .output()
        .expect("runs the sitescan binary")
}

fn slam2d_json(file: &Path, extra: &[&str]) -> serde_json::Value {
    let path = file.to_str().expect("utf-8 path");
    let mut args = vec!["slam2d", path, "--json"];
    args.extend(extra);
    let out = sitescan(&args);
    assert!(
        out.status.success(),
        "slam2d {path} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON report")
}

fn number(report: &serde_json::Value, key: &str) -> f64 {
    report[key]
        .as_f64()
        .unwrap_or_else(|| panic!("report has no number `{key}`: {report}"))
}

fn check_carmen_log(name: &str, scans: u64) -> serde_json::Value {
    check_carmen_log_with(name, scans, &[])
}

fn check_carmen_log_with(name: &str, scans: u64, extra: &[&str]) -> serde_json::Value {
    let report = slam2d_json(&common::shared_data(&format!("carmen/{name}")), extra);
    assert_eq!(report["scans"].as_u64(), Some(scans), "{name}");
    if extra.contains(&"--hector") {
        assert_eq!(report["method"], "hector");
        assert_eq!(report["loop_closures"].as_u64(), Some(0));
    } else {
        assert_eq!(report["method"], "graph");
        // Every one of these logs revisits places.
        assert!(
            report["loop_closures"].as_u64().is_some_and(|n| n > 0),
            "{report}"
        );
    }
    assert_eq!(
        report["used_odometry"], false,
        "the FLASER odometry is the answer: {name}"
    );
    let note = report["reference"]
        .as_str()
        .expect("the reference is described");
    assert!(note.contains("not ground truth"), "{note}");
    let ate = number(&report, "ate_rmse_m");
    let rpe = number(&report, "rpe_trans_pct");
    assert!(
        ate <= ATE_BAR_M && rpe <= RPE_BAR_PCT,
        "{name}: ATE {ate:.3} m (bar {ATE_BAR_M}), RPE {rpe:.2} % (bar {RPE_BAR_PCT})"
    );
    assert!(number(&report, "rpe_rot_deg_per_m").is_finite());
    assert!(number(&report, "map_cells") > 10_000.0);
    assert!(report["breaks"].is_array(), "{report}");
    report
}

#[test]
fn intel_lab_stays_within_the_bar_against_the_corrected_poses() {
    check_carmen_log("intel-corrected.log.gz", 910);
}

/// csail's scan 53 turns 65 degrees (1.3 m) where the constant-velocity prediction turns the
/// other way; decided at once, the front end took a pose 84 degrees off and nine scans followed
/// it up to 2.4 m off (ATE 0.34 m). The scans after it decide it now.
#[test]
fn csail_stays_within_the_bar_against_the_corrected_poses() {
    let report = check_carmen_log("csail-corrected.log.gz", 406);
    let delayed = report["delayed_decisions"].as_u64().expect("a count");
    let changed = report["changed_decisions"].as_u64().expect("a count");
    assert!(changed >= 1 && changed <= delayed, "{report}");
}

#[test]
fn freiburg_101_stays_within_the_bar_against_the_corrected_poses() {
    check_carmen_log("freiburg-101-corrected.log.gz", 292);
}

#[test]
fn seattle_stays_within_the_bar_against_the_corrected_poses() {
    check_carmen_log("seattle-corrected.log.gz", 241);
}

/// The same log from a later first scan: the map starts elsewhere and meets the log's corridors
/// and turns in another state. Until the front end took several starts from its search (and
/// compared them on the 0.1 m level), seattle met the bar from its first scan only: from the 8th
/// its ATE was 2.2 m, from the 16th 4.5 m.
#[test]
fn seattle_stays_within_the_bar_from_later_first_scans() {
    let dir = common::scratch_dir("slam2d_later_start");
    let log = common::shared_data("carmen/seattle-corrected.log.gz");
    let mut text = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(&log).expect("opens the log"))
        .read_to_string(&mut text)
        .expect("unpacks the log");
    for skipped in [7, 15] {
        let mut scans = 0;
        let kept: String = text
            .lines()
            .filter(|line| {
                let scan = line.starts_with("FLASER ");
                scans += usize::from(scan);
                !scan || scans > skipped
            })
            .flat_map(|line| [line, "\n"])
            .collect();
        let path = dir.join(format!("seattle-from-scan-{skipped}.log"));
        std::fs::write(&path, kept).expect("writes the shortened log");
        let report = slam2d_json(&path, &[]);
        assert_eq!(report["scans"].as_u64(), Some(241 - skipped as u64));
        let ate = number(&report, "ate_rmse_m");
        let rpe = number(&report, "rpe_trans_pct");
        assert!(
            ate <= ATE_BAR_M && rpe <= RPE_BAR_PCT,
            "seattle without its first {skipped} scans: ATE {ate:.3} m, RPE {rpe:.2} %"
        );
        assert!(report["breaks"].is_array(), "{report}");
    }
}

#[test]
fn hector_alone_stays_within_the_bar_on_freiburg_101() {
    check_carmen_log_with("freiburg-101-corrected.log.gz", 292, &["--hector"]);
}

#[test]
fn laser_bag_and_its_mcap_give_the_same_map_and_poses() {
    let dir = common::scratch_dir("slam2d_laser_bag");
    let run = |rel: &str, out: &str| {
        let out = dir.join(out);
        let report = slam2d_json(
            &common::shared_data(rel),
            &["--out", out.to_str().expect("utf-8")],
        );
        (report, poses_and_map(&out))
    };
    let (bag, bag_out) = run("laser-bag/demo_2022_frameid_fixed.bag", "bag.mcap");
    let (mcap, mcap_out) = run("laser-bag/demo_2022_frameid_fixed.mcap", "mcap.mcap");
    assert_eq!(bag["scans"].as_u64(), Some(360));
    assert_eq!(bag["used_odometry"], false);
    assert!(
        bag["ate_rmse_m"].is_null(),
        "the bag has no reference poses"
    );
    assert_eq!(bag["map_cells"], mcap["map_cells"]);
    assert_eq!(bag_out, mcap_out);
    let (poses, map_cells) = bag_out;
    assert_eq!(poses.len(), 360);
    assert_eq!(Some(map_cells as u64), bag["map_occupied_cells"].as_u64());
    // Hand-held at walking pace, 10 Hz: no jump of the estimate beyond 0.3 m between scans.
    let worst = poses
        .windows(2)
        .map(|w| ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt())
        .fold(0.0, f64::max);
    assert!(worst < 0.3, "a {worst:.2} m jump between scans");
}

/// The `/slam_out_pose` positions and the `/map`'s occupied cell count of an output MCAP.
fn poses_and_map(path: &Path) -> (Vec<(f64, f64)>, usize) {
    let rec = Recording::open(path).expect("the output MCAP opens");
    let mut poses = Vec::new();
    let mut occupied = None;
    for m in rec.messages() {
        match m.expect("decodes").message {
            Message::Pose(p) => poses.push((p.pose.translation.x, p.pose.translation.y)),
            Message::OccupancyGrid(g) => {
                occupied = Some(g.data.iter().filter(|&&v| v == 100).count())
            }
            _ => {}
        }
    }
    (poses, occupied.expect("a /map message"))
}

#[test]
fn damaged_carmen_logs_name_the_line_and_never_panic() {
    let dir = common::scratch_dir("slam2d_bad_input");
    let good = "PARAM robot_frontlaser_offset 0.0 nohost 0\n\
                FLASER 5 1 1 1 1 1 0 0 0 0 0 0 1.0 nohost 1.0\n";
    let cases = [
        (
            "truncated.log",
            format!("{good}FLASER 180 1.0 2.0 3.0\n"),
            "truncated.log:3:",
        ),
        (
            "garbage.log",
            format!("{good}FLASER 5 1 1 zz 1 1 0 0 0 0 0 0 2.0 h 2.0\n"),
            "garbage.log:3:",
        ),
        (
            "nan_pose.log",
            format!("{good}{good}FLASER 5 1 1 1 1 1 nan 0 0 0 0 0 2.0 h 2\n"),
            "nan_pose.log:5:",
        ),
        ("empty.log", String::new(), "no FLASER line"),
    ];
    for (name, text, expected) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("writes the log");
        let out = sitescan(&["slam2d", path.to_str().expect("utf-8")]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name} was accepted");
        assert!(stderr.contains(expected), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    // Binary garbage that is neither a recording nor text.
    let path = dir.join("noise.bin");
    let noise: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    std::fs::write(&path, noise).expect("writes the noise");
    let out = sitescan(&["slam2d", path.to_str().expect("utf-8")]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && !stderr.contains("panicked"),
        "{stderr}"
    );
    assert!(stderr.contains("noise.bin"), "{stderr}");
}
