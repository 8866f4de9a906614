//! CARMEN log reader: the `FLASER` laser lines of CARMEN text logs (Radish, the Freiburg/Bonn
//! 2D laser data sets), plain or gzip-compressed.
//!
//! Owns [`CarmenLog::read`] / [`CarmenLog::parse`]: each `FLASER` line becomes a
//! [`crate::types::LaserScan`] (180 degree field of view, counter-clockwise from the robot's
//! right) with the line's two poses; `PARAM robot_frontlaser_offset` gives `robot_from_laser`.
//! Other message types (`ODOM`, `NEFF`, `RLASER`, ...) and `#` comments are skipped. Every
//! problem is a [`CarmenError`] naming the file and the line, never a panic. It does not decide
//! what the poses mean: in the "corrected" logs both are another SLAM's output (a reference, not
//! ground truth), and a caller that gives them to a scan matcher hands it the answer.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use nalgebra::Vector2;

use crate::types::{LaserScan, Pose2, Time};

/// Readings at or beyond this are the SICK's "no return" (81.83-81.91 m in the Radish logs).
const NO_RETURN_M: f32 = 80.0;
/// No CARMEN laser has more beams than this; a larger count is a damaged line.
const MAX_BEAMS: usize = 10_000;
/// Gzip magic bytes.
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Something in a CARMEN log that could not be read: `FILE:LINE: DETAIL`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}:{line}: {detail}", file.display())]
pub struct CarmenError {
    pub file: PathBuf,
    /// 1-based line number; 0 where the problem is the file as a whole.
    pub line: usize,
    pub detail: String,
}

/// One `FLASER` line.
#[derive(Debug, Clone, PartialEq)]
pub struct CarmenScan {
    /// 1-based line number in the log.
    pub line: usize,
    /// The scan, stamped with the line's `ipc_timestamp`.
    pub scan: LaserScan,
    /// The line's `x y theta`: in the "corrected" logs another SLAM's pose of the robot.
    pub world_from_robot: Pose2,
    /// The line's `odom_x odom_y odom_theta` (equal to the pose above in the corrected logs).
    pub odom_from_robot: Pose2,
}

/// The laser scans of a CARMEN log.
#[derive(Debug, Clone, PartialEq)]
pub struct CarmenLog {
    pub scans: Vec<CarmenScan>,
    /// From `PARAM robot_frontlaser_offset` (metres forward); identity when absent.
    pub robot_from_laser: Pose2,
}

impl CarmenLog {
    /// Reads a log file; gzip is recognised by its magic bytes, not the name.
    pub fn read(path: &Path) -> Result<Self, CarmenError> {
        let whole = |detail: String| CarmenError {
            file: path.to_path_buf(),
            line: 0,
            detail,
        };
        let mut file = std::fs::File::open(path).map_err(|e| whole(format!("cannot open: {e}")))?;
        let mut head = [0u8; 2];
        let n = file
            .read(&mut head)
            .map_err(|e| whole(format!("cannot read: {e}")))?;
        let rest = std::io::Cursor::new(head[..n].to_vec()).chain(file);
        if n == 2 && head == GZIP_MAGIC {
            Self::parse(
                path,
                BufReader::new(flate2::read::MultiGzDecoder::new(rest)),
            )
        } else {
            Self::parse(path, BufReader::new(rest))
        }
    }

    /// Parses a log from text; `name` stands for the file in errors.
    pub fn parse(name: &Path, reader: impl BufRead) -> Result<Self, CarmenError> {
        let mut scans = Vec::new();
        let mut laser_offset_m = 0.0;
        let mut laser_max_m = NO_RETURN_M;
        for (i, line) in reader.lines().enumerate() {
            let number = i + 1;
            let err = |detail: String| CarmenError {
                file: name.to_path_buf(),
                line: number,
                detail,
            };
            let line = line.map_err(|e| err(format!("cannot read the line: {e}")))?;
            let mut tokens = line.split_ascii_whitespace();
            match tokens.next() {
                Some("FLASER") => {
                    let fields: Vec<&str> = tokens.collect();
                    scans.push(parse_flaser(&fields, number, laser_max_m).map_err(err)?);
                }
                Some("PARAM") => {
                    let (Some(key), Some(value)) = (tokens.next(), tokens.next()) else {
                        return Err(err("PARAM line without a name and a value".into()));
                    };
                    match key {
                        "robot_frontlaser_offset" => {
                            laser_offset_m = number_of(value, key).map_err(err)?
                        }
                        "robot_front_laser_max" => {
                            laser_max_m =
                                (number_of(value, key).map_err(err)? as f32).min(NO_RETURN_M);
                        }
                        _ => {}
                    }
                }
                _ => {}
            }
        }
        if scans.is_empty() {
            return Err(CarmenError {
                file: name.to_path_buf(),
                line: 0,
                detail: "no FLASER line: not a CARMEN laser log".into(),
            });
        }
        Ok(Self {
            scans,
            robot_from_laser: Pose2::new(Vector2::new(laser_offset_m, 0.0), 0.0),
        })
    }
}

fn number_of(token: &str, what: &str) -> Result<f64, String> {
    token
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("{what} is `{token}`, not a finite number"))
}

/// `FLASER n r_1 .. r_n x y theta odom_x odom_y odom_theta ipc_timestamp [hostname logger_timestamp]`
/// (the fields after the message name).
fn parse_flaser(fields: &[&str], line: usize, range_max_m: f32) -> Result<CarmenScan, String> {
    let count = fields.first().ok_or("FLASER line without a beam count")?;
    let n: usize = count
        .parse()
        .map_err(|_| format!("FLASER beam count is `{count}`, not a whole number"))?;
    if !(2..=MAX_BEAMS).contains(&n) {
        return Err(format!("FLASER beam count {n} is outside 2..={MAX_BEAMS}"));
    }
    let needed = 1 + n + 7;
    if fields.len() < needed {
        return Err(format!(
            "FLASER with {n} beams needs at least {needed} fields after FLASER (ranges, two poses, \
             a timestamp), the line has {}: truncated?",
            fields.len()
        ));
    }
    let ranges_m = fields[1..=n]
        .iter()
        .enumerate()
        .map(|(i, t)| {
            t.parse::<f32>()
                .map_err(|_| format!("FLASER range {} is `{t}`, not a number", i + 1))
        })
        .collect::<Result<Vec<f32>, String>>()?;
    let value = |k: usize, what: &str| number_of(fields[1 + n + k], what);
    let pose = Pose2::new(
        Vector2::new(value(0, "FLASER x")?, value(1, "FLASER y")?),
        value(2, "FLASER theta")?,
    );
    let odom = Pose2::new(
        Vector2::new(value(3, "FLASER odom_x")?, value(4, "FLASER odom_y")?),
        value(5, "FLASER odom_theta")?,
    );
    let stamp = Time::from_secs_f64(value(6, "FLASER ipc_timestamp")?);
    // 181/361 beams span 180 degrees end to end; 180/360 leave the last step out.
    let span = if n % 2 == 1 { (n - 1) as f64 } else { n as f64 };
    let increment = std::f64::consts::PI / span;
    let angle_min = -std::f64::consts::FRAC_PI_2;
    Ok(CarmenScan {
        line,
        scan: LaserScan {
            stamp,
            frame_id: "laser".into(),
            angle_min_rad: angle_min as f32,
            angle_max_rad: (angle_min + (n - 1) as f64 * increment) as f32,
            angle_increment_rad: increment as f32,
            time_increment_s: 0.0,
            scan_time_s: 0.0,
            range_min_m: 0.0,
            // Just below the "no return" reading, which is not a return.
            range_max_m: range_max_m - 1e-3,
            ranges_m,
            intensities: Vec::new(),
        },
        world_from_robot: pose,
        odom_from_robot: odom,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<CarmenLog, CarmenError> {
        CarmenLog::parse(Path::new("test.log"), text.as_bytes())
    }

    const GOOD: &str = "# a comment\n\
        PARAM robot_frontlaser_offset -0.04 nohost 0\n\
        ODOM 0 0 0 0 0 0 1.0 nohost 1.0\n\
        FLASER 3 1.5 81.91 2.5 1.0 2.0 0.5 1.0 2.0 0.5 12.25 nohost 12.3\n\
        NEFF 30\n";

    #[test]
    fn a_flaser_line_becomes_a_scan_with_its_poses() {
        let log = parse(GOOD).unwrap();
        assert_eq!(log.scans.len(), 1);
        let s = &log.scans[0];
        assert_eq!(s.line, 4);
        assert_eq!(s.scan.ranges_m, vec![1.5, 81.91, 2.5]);
        assert!((s.scan.beam_angle_rad(0) + std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!((s.scan.beam_angle_rad(2) - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert!(
            !s.scan.is_valid_range(81.91),
            "the sensor maximum means no return"
        );
        assert_eq!(
            s.world_from_robot.translation.vector,
            Vector2::new(1.0, 2.0)
        );
        assert!((s.scan.stamp.as_secs_f64() - 12.25).abs() < 1e-9);
        assert!((log.robot_from_laser.translation.x + 0.04).abs() < 1e-12);
    }

    #[test]
    fn even_beam_counts_leave_the_last_step_out() {
        let log = parse("FLASER 4 1 1 1 1 0 0 0 0 0 0 5.0\n").unwrap();
        let inc = log.scans[0].scan.angle_increment_rad;
        assert!((inc - std::f32::consts::PI / 4.0).abs() < 1e-6);
    }

    #[test]
    fn a_truncated_line_names_its_line_number() {
        let text = format!("{GOOD}FLASER 180 1.0 2.0 3.0\n");
        let e = parse(&text).unwrap_err();
        assert_eq!(e.line, 6);
        assert!(e.to_string().starts_with("test.log:6: "), "{e}");
        assert!(e.detail.contains("truncated"), "{e}");
    }

    #[test]
    fn garbage_fields_name_the_field() {
        let e = parse("FLASER 3 1.0 x 2.0 0 0 0 0 0 0 1\n").unwrap_err();
        assert_eq!(e.line, 1);
        assert!(e.detail.contains("range 2"), "{e}");
        let e = parse("\nFLASER 3 1 1 1 0 nan 0 0 0 0 1\n").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.detail.contains("FLASER y"), "{e}");
        let e = parse("FLASER -3 1 1 1\n").unwrap_err();
        assert!(e.detail.contains("beam count"), "{e}");
        let e = parse("FLASER 99999999999 1\n").unwrap_err();
        assert!(e.detail.contains("outside"), "{e}");
    }

    #[test]
    fn a_log_without_laser_lines_is_refused() {
        let e = parse("ODOM 0 0 0 0 0 0 1 h 1\n").unwrap_err();
        assert!(e.detail.contains("no FLASER"), "{e}");
    }

    #[test]
    fn gzip_is_read_by_its_magic() {
        use std::io::Write;
        let dir = std::env::temp_dir().join(format!("carmen-gz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("log.dat");
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        enc.write_all(GOOD.as_bytes()).unwrap();
        std::fs::write(&path, enc.finish().unwrap()).unwrap();
        let log = CarmenLog::read(&path).unwrap();
        assert_eq!(log.scans.len(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
