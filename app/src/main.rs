//! The `sitescan` binary: the command line, and (with no command) the workstation.
//!
//! Owns argument parsing and the exit codes; every command's work is in `sitescan-core` or in
//! the app's own modules. Errors are handled here once: printed with their context, exit 1.

use std::path::PathBuf;
use std::process::ExitCode;

mod connect_cmd;
mod dataset_cmd;
mod eval_cmd;
mod explore_cmd;
mod map_png;
mod robot_cmd;
mod run_cmd;
mod serve_cmd;
mod sim_cmd;
mod sim_topics;
mod slam2d_cmd;

// The live link lives in the library (the window uses it too); `crate::link` for the commands.
use sitescan_workstation::link;

use clap::{CommandFactory, Parser, Subcommand, ValueEnum};
use sitescan_core::io::{Recording, RecordingInfo, RoleOverride};
use sitescan_core::mission::TourOrder;

/// sitescan: find and scan scaffolds on construction sites, map buildings for drone flights.
#[derive(Debug, Parser)]
#[command(name = "sitescan", version, about, long_about = None)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// With no command: open the workstation, save a screenshot of the window to this PNG
    /// after --after-secs, and exit.
    #[arg(long, value_name = "FILE.png")]
    screenshot: Option<PathBuf>,
    /// Seconds the window runs before the screenshot.
    #[arg(long, default_value_t = 8.0, requires = "screenshot")]
    after_secs: f64,
    /// What the workstation opens: `demo` (the built-in simulated site, live; the default),
    /// `site:SEED` (a generated site, live), `ws://HOST:PORT` (a robot over the live link:
    /// `sitescan robot`, or any Foxglove WebSocket server such as foxglove_bridge) or a
    /// recording (MCAP or ROS 1 bag) to review on a timeline.
    #[arg(value_name = "SOURCE")]
    source: Option<String>,
    /// With a `ws://` source: the token the robot asks for.
    #[arg(long)]
    token: Option<String>,
}

/// Whether a window can be opened (Linux: an X11 or Wayland display is named).
fn has_display() -> bool {
    !cfg!(target_os = "linux")
        || ["DISPLAY", "WAYLAND_DISPLAY"]
            .iter()
            .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// The workstation's source from the command line.
fn parse_source(
    source: Option<&str>,
    token: Option<String>,
) -> anyhow::Result<sitescan_workstation::ui::live::SourceChoice> {
    use sitescan_workstation::ui::live::{SiteChoice, SourceChoice};
    match source {
        None | Some("demo") => Ok(SourceChoice::Site(SiteChoice::Demo)),
        Some(url) if url.starts_with("ws://") => Ok(SourceChoice::Link {
            url: url.to_string(),
            token,
        }),
        Some(s) => match s.strip_prefix("site:") {
            Some(seed) => seed
                .parse()
                .map(|seed| SourceChoice::Site(SiteChoice::Seed(seed)))
                .map_err(|e| anyhow::anyhow!("source {s:?}: the seed is not a number ({e})")),
            None if std::path::Path::new(s).is_file() => Ok(SourceChoice::Recording(s.into())),
            None => anyhow::bail!(
                "source {s:?}: the workstation opens `demo`, `site:SEED`, `ws://HOST:PORT` or a recording (MCAP or ROS 1 bag), and there is no file {s:?}"
            ),
        },
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Describe a recording (MCAP or ROS 1 .bag): format, time span, and per topic the type,
    /// role, count and rate. Damage is reported with its byte offset.
    Info {
        /// The recording.
        file: PathBuf,
        /// Print JSON (keys documented in the README).
        #[arg(long)]
        json: bool,
        /// Also decode every message and count the ones that do not decode.
        #[arg(long)]
        check: bool,
        /// Override a topic's role: TOPIC=ROLE (roles: registered_scan, raw_scan, odometry,
        /// imu, scan_2d, map_2d, transforms, ground_truth) or TOPIC=none. Repeatable.
        #[arg(long = "role", value_name = "TOPIC=ROLE")]
        roles: Vec<RoleOverride>,
    },
    /// Simulate a robot walking a survey route through a generated construction site and write
    /// the run as a ROS 2 MCAP laid out like a real robot's, with the ground truth beside it.
    #[command(subcommand_negates_reqs = true, args_conflicts_with_subcommands = true)]
    Sim {
        #[command(subcommand)]
        what: Option<SimCommand>,
        /// Site seed (seeds from 10000 up are kept for evaluation). Without it: the built-in demo site.
        #[arg(long = "site")]
        seed: Option<u64>,
        /// Site config (TOML; `--print-config` shows every parameter and its default).
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long, value_enum, default_value_t = RobotArg::Dog)]
        robot: RobotArg,
        /// Simulated seconds (default: until the survey route is walked).
        #[arg(long)]
        duration: Option<f64>,
        /// The MCAP to write.
        #[arg(long, required_unless_present = "print_config")]
        out: Option<PathBuf>,
        /// Add a small SLAM drift to the registered cloud and odometry.
        #[arg(long)]
        drift: bool,
        /// Threads for ray casting (default: all cores). The output does not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Print the run's summary as JSON.
        #[arg(long)]
        json: bool,
        /// Print the default site config (every parameter with its default) and exit.
        #[arg(long)]
        print_config: bool,
    },
    /// Run a whole mission on a simulated site, headless: the robot dog explores, finds the
    /// scaffolds, walks to each scan point and scans; scored against the ground truth and seed
    /// 0's nearest-first order.
    Run {
        /// Site seed (seeds from 10000 up are kept for evaluation). Without it: the demo site.
        #[arg(long = "site")]
        seed: Option<u64>,
        /// Site config (TOML, as for `sitescan sim`).
        #[arg(long)]
        config: Option<PathBuf>,
        /// `geometric` (default, no model) or `onnx:PATH` (a YOLOv5/YOLOv8 ONNX model).
        #[arg(long, default_value = "geometric")]
        detector: eval_cmd::DetectorChoice,
        /// Write the recording here: the simulator's topics and the mission's own.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The journal of decisions (append-only, synced per decision). Default: OUT.journal.jsonl.
        #[arg(long)]
        journal: Option<PathBuf>,
        /// Give up after this many simulated seconds.
        #[arg(long, default_value_t = 3600.0)]
        max_duration: f64,
        /// Visit only approved scaffolds (none get approved headless: the robot only explores).
        #[arg(long)]
        wait_for_approval: bool,
        /// Registered clouds written to OUT per second (each sweep is 3 MB; 10 = all).
        #[arg(long, default_value_t = 1.0)]
        cloud_hz: f64,
        /// Also write Ouster's raw clouds (6 MB a sweep) at the same rate.
        #[arg(long)]
        raw_clouds: bool,
        /// The OS1-128's mode: 512x10, 1024x10 (default) or 2048x10.
        #[arg(long, default_value = "1024x10", value_parser = parse_lidar_mode)]
        lidar_mode: usize,
        /// Skip the baseline: the same mission again with seed 0's nearest-first order, which
        /// `baseline_path_m` reports (it doubles the run's time).
        #[arg(long)]
        no_baseline: bool,
        /// The mission's tour order: `planned` (default) or `nearest-first` (seed 0's, the
        /// baseline's order run as the mission itself, with its own journal and recording).
        #[arg(long, default_value = "planned", value_parser = parse_tour_order)]
        order: TourOrder,
        /// Explore only once the tour is empty (seed 0's way), not frontiers near the robot
        /// that make the whole plan shorter on the way.
        #[arg(long)]
        frontiers_after_tour: bool,
        /// Print the summary as JSON (keys in the README).
        #[arg(long)]
        json: bool,
    },
    /// Evaluate against the simulator's ground truth.
    Eval {
        #[command(subcommand)]
        what: EvalCommand,
    },
    /// 2D SLAM (Hector-style scan matching) on the LaserScan topic of an MCAP or .bag recording
    /// or on a CARMEN log (FLASER lines, .gz too); with reference poses, ATE and RPE against them.
    Slam2d {
        file: PathBuf,
        /// Print JSON (keys documented in the README).
        #[arg(long)]
        json: bool,
        /// Write the map as a PNG (unknown grey, free white, occupied black, path red; with
        /// reference poses, a blue ring where the run broke from them).
        #[arg(long, value_name = "OUT.png")]
        map: Option<PathBuf>,
        /// Write the poses (/slam_out_pose) and the map (/map) as a ROS 2 MCAP.
        #[arg(long, value_name = "OUT.mcap")]
        out: Option<PathBuf>,
        /// Hector SLAM alone (seed 1's method: one map, no loop closure) instead of the default
        /// submaps + pose graph with loop closures.
        #[arg(long)]
        hector: bool,
    },
    /// Seed 1 in the simulator: the UGV explores a generated indoor building on its own (RRT
    /// frontiers, 2D laser mapping), then the drone's path of greatest clearance is planned on
    /// the map (Voronoi roadmap). Reports coverage, map accuracy, collisions and the path.
    Explore {
        /// Building seed A..B (B excluded) or one seed. Seeds from 10000 up are held out.
        #[arg(long = "site", value_parser = eval_cmd::parse_sites)]
        sites: std::ops::Range<u64>,
        /// A small building (one or two rooms a side), for quick runs and tests.
        #[arg(long)]
        small: bool,
        /// Stop exploring after this many simulated seconds.
        #[arg(long, default_value_t = 1500.0)]
        max_duration: f64,
        /// Draw each site's map with the robot's path, the drone's path and where the map's walls
        /// miss the true ones (for a range of sites the seed goes into the name: OUT-SEED.png).
        #[arg(long, value_name = "OUT.png")]
        map: Option<PathBuf>,
        /// Map with Hector SLAM on the scans (wheel odometry as its prior and to correct each
        /// scan for the motion during it) instead of the simulator's true poses; the planner
        /// and the robot's goals then live in its frame.
        #[arg(long)]
        slam: bool,
        /// Print JSON (keys documented in the README).
        #[arg(long)]
        json: bool,
    },
    /// Run the simulated robot and its mission core behind the live link: a Foxglove WebSocket
    /// server (ROS 2 CDR topics, operator commands on /sitescan/operator, teleop on /cmd_vel).
    Robot {
        /// Site seed (without it: the built-in demo site).
        #[arg(long = "site")]
        seed: Option<u64>,
        /// Address to listen on; beyond loopback a --token is required. Port 0 picks a free one.
        #[arg(long, default_value = "127.0.0.1:8765")]
        listen: std::net::SocketAddr,
        /// Clients must send it (`Authorization: Bearer T` or `?token=T`).
        #[arg(long)]
        token: Option<String>,
        /// Stop after this many simulated seconds (default: when the mission is done).
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Connect to a robot (or any Foxglove WebSocket server) without a window and report what
    /// arrived: per topic type, count, rate; latency, dropped and malformed counts.
    Connect {
        /// ws://HOST:PORT
        url: String,
        /// Seconds to stay connected.
        #[arg(long, default_value_t = 10.0)]
        duration: f64,
        /// Print JSON (keys documented in the README).
        #[arg(long)]
        json: bool,
        /// Record every message that arrives, as it came, into this MCAP.
        #[arg(long, value_name = "OUT.mcap")]
        record: Option<PathBuf>,
        /// Sent as `Authorization: Bearer T`.
        #[arg(long)]
        token: Option<String>,
        /// Subscribe to every channel, not only those with a topic role and sitescan's own.
        #[arg(long)]
        all: bool,
        /// Stop when the first connection ends instead of reconnecting.
        #[arg(long)]
        once: bool,
        /// An operator command to send (wire JSON, docs/operator-protocol.md); repeatable.
        #[arg(long = "command", value_name = "JSON")]
        commands: Vec<String>,
        /// Send this many teleop twists at 10 Hz and report their round trip.
        #[arg(long, default_value_t = 0)]
        teleop_probe: usize,
    },
    /// Serve a recording (MCAP or ROS 1 bag) over the live link at its recorded pace, every
    /// channel as recorded, stamped with the time of sending; twists on /cmd_vel are answered
    /// on the robot-command topic.
    Serve {
        file: PathBuf,
        /// Address to listen on; beyond loopback a --token is required. Port 0 picks a free one.
        #[arg(long, default_value = "127.0.0.1:8765")]
        listen: std::net::SocketAddr,
        /// Clients must send it (`Authorization: Bearer T` or `?token=T`).
        #[arg(long)]
        token: Option<String>,
        /// Start again from the beginning at the end of the file.
        #[arg(long = "loop")]
        repeat: bool,
        /// Recorded seconds per second.
        #[arg(long, default_value_t = 1.0)]
        rate: f64,
        /// Stop after this many seconds (default: at the end of the file).
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Render a recording's registered map to a PNG: top and oblique views, coloured by height.
    MapPng {
        file: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Height of the picture in pixels (it is twice as wide).
        #[arg(long, default_value_t = 900)]
        size: usize,
    },
}

#[derive(Debug, Subcommand)]
enum SimCommand {
    /// BEV training images (PNG, R = height, G = density, B = intensity; the whole region of
    /// interest max-pooled to SIZE x SIZE) and YOLO labels of the visible scaffold runs, in the
    /// ultralytics layout (images/{train,val}, labels/{train,val}, data.yaml).
    Dataset {
        /// Site seeds A..B (B excluded) or one seed; every fifth (seed % 5 == 0) goes to val.
        #[arg(long, value_parser = eval_cmd::parse_sites)]
        sites: std::ops::Range<u64>,
        /// The dataset folder (created).
        #[arg(long)]
        out: PathBuf,
        /// Image side in pixels.
        #[arg(long, default_value_t = 640)]
        size: u32,
    },
}

#[derive(Debug, Subcommand)]
enum EvalCommand {
    /// Scaffold detection on simulated sites: survey, map, BEV over the site's region, detect,
    /// and match against the visible truth runs. Prints seed 0's Table 1 (P/R/F1 at IoU 0.5 on
    /// axis-aligned boxes), F1 on oriented footprints, height and position errors.
    Detect {
        /// Site seeds A..B (B excluded) or one seed. Seeds from 10000 up are held out.
        #[arg(long, value_parser = eval_cmd::parse_sites)]
        sites: std::ops::Range<u64>,
        /// `geometric` (the default, no model) or `onnx:PATH` (a YOLO model).
        #[arg(long, default_value = "geometric")]
        detector: eval_cmd::DetectorChoice,
        /// Print JSON (keys documented in the README).
        #[arg(long)]
        json: bool,
        /// Write each site's BEV with truth and detections drawn (and the geometric detector's
        /// candidates as JSON) into this folder.
        #[arg(long, value_name = "DIR")]
        bev_dir: Option<PathBuf>,
        /// For an `onnx:` detector: keep boxes scored above this (default 0.25).
        #[arg(long, value_name = "SCORE")]
        min_score: Option<f32>,
    },
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum RobotArg {
    Dog,
    Ugv,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None if !has_display() => {
            let _ = Cli::command().print_help();
            println!();
            Err(anyhow::anyhow!(
                "no display to open the workstation on (DISPLAY and WAYLAND_DISPLAY are unset): use a command above, or run it under Xvfb (tests/screenshot_xvfb.sh)"
            ))
        }
        None => parse_source(cli.source.as_deref(), cli.token).and_then(|source| {
            sitescan_workstation::ui::run(sitescan_workstation::ui::RunOptions {
                source,
                screenshot: cli.screenshot.map(|p| (p, cli.after_secs)),
            })
        }),
        Some(Command::Info {
            file,
            json,
            check,
            roles,
        }) => info(&file, json, check, &roles),
        Some(Command::Eval {
            what:
                EvalCommand::Detect {
                    sites,
                    detector,
                    json,
                    bev_dir,
                    min_score,
                },
        }) => eval_cmd::evaluate(
            sites,
            &detector.with_min_score(min_score),
            bev_dir.as_deref(),
        )
        .and_then(|report| eval_cmd::print_report(&report, json)),
        Some(Command::Run {
            seed,
            config,
            detector,
            out,
            journal,
            max_duration,
            wait_for_approval,
            cloud_hz,
            raw_clouds,
            lidar_mode,
            no_baseline,
            order,
            frontiers_after_tour,
            json,
        }) => {
            let args = run_cmd::RunArgs {
                seed,
                config: config.as_deref(),
                detector: &detector,
                out: out.as_deref(),
                journal: journal.as_deref(),
                max_duration_s: max_duration,
                wait_for_approval,
                cloud_hz,
                raw_clouds,
                lidar_columns: lidar_mode,
                baseline: !no_baseline,
                tour_order: order,
                frontiers_during_tour: !frontiers_after_tour,
            };
            run_cmd::run(&args).and_then(|summary| run_cmd::print_summary(&summary, json))
        }
        Some(Command::Slam2d {
            file,
            json,
            map,
            out,
            hector,
        }) => slam2d_cmd::run(&file, map.as_deref(), out.as_deref(), hector)
            .and_then(|report| slam2d_cmd::print_report(&report, json)),
        Some(Command::Explore {
            sites,
            small,
            max_duration,
            map,
            slam,
            json,
        }) => sitescan_workstation::explore::run(&sitescan_workstation::explore::ExploreArgs {
            sites,
            small,
            max_duration_s: max_duration,
            map_png: map,
            mapping: if slam {
                sitescan_workstation::explore::Mapping::Hector
            } else {
                sitescan_workstation::explore::Mapping::TruePose
            },
        })
        .and_then(|reports| explore_cmd::print(&reports, json)),
        Some(Command::Robot {
            seed,
            listen,
            token,
            duration,
        }) => robot_cmd::run(&robot_cmd::RobotArgs {
            seed,
            listen,
            token,
            duration_s: duration,
        }),
        Some(Command::Connect {
            url,
            duration,
            json,
            record,
            token,
            all,
            once,
            commands,
            teleop_probe,
        }) => connect_cmd::run(&connect_cmd::ConnectArgs {
            url: url.clone(),
            duration_s: duration,
            token,
            all,
            once,
            record,
            commands,
            teleop_probe,
            json,
        })
        .and_then(|connected| {
            if connected {
                Ok(())
            } else {
                Err(anyhow::anyhow!("never connected to {url}"))
            }
        }),
        Some(Command::Serve {
            file,
            listen,
            token,
            repeat,
            rate,
            duration,
        }) => serve_cmd::run(&serve_cmd::ServeArgs {
            path: file,
            listen,
            token,
            repeat,
            rate,
            duration_s: duration,
        }),
        Some(Command::MapPng { file, out, size }) => {
            map_png::run(&file, &out, size).map(|n| println!("{}: {n} map voxels", out.display()))
        }
        Some(Command::Sim {
            what: Some(SimCommand::Dataset { sites, out, size }),
            ..
        }) => dataset_cmd::run(sites, &out, size).and_then(|summary| {
            println!("{}", serde_json::to_string_pretty(&summary)?);
            Ok(())
        }),
        Some(Command::Sim {
            what: None,
            seed,
            config,
            robot,
            duration,
            out,
            drift,
            threads,
            json,
            print_config,
        }) => {
            if print_config {
                print!("{}", sitescan_core::sim::SiteConfig::default_toml());
                Ok(())
            } else {
                let robot = match robot {
                    RobotArg::Dog => sitescan_core::sim::RobotKind::Dog,
                    RobotArg::Ugv => sitescan_core::sim::RobotKind::Ugv,
                };
                let out = out.unwrap_or_default();
                let args = sim_cmd::SimArgs {
                    seed,
                    config: config.as_deref(),
                    robot,
                    duration_s: duration,
                    out: &out,
                    drift,
                    threads,
                };
                sim_cmd::run(&args).and_then(|summary| sim_cmd::print_summary(&summary, json))
            }
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sitescan: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// An OS1 mode at 10 Hz as Ouster names it, to its columns per sweep.
fn parse_lidar_mode(s: &str) -> Result<usize, String> {
    match s {
        "512x10" => Ok(512),
        "1024x10" => Ok(1024),
        "2048x10" => Ok(2048),
        _ => Err(format!(
            "unknown OS1 mode {s:?}: one of 512x10, 1024x10, 2048x10"
        )),
    }
}

fn parse_tour_order(s: &str) -> Result<TourOrder, String> {
    match s {
        "planned" => Ok(TourOrder::Planned),
        "nearest-first" => Ok(TourOrder::NearestFirst),
        _ => Err(format!(
            "unknown tour order {s:?}: planned or nearest-first"
        )),
    }
}

fn info(
    file: &std::path::Path,
    json: bool,
    check: bool,
    roles: &[RoleOverride],
) -> anyhow::Result<()> {
    let recording = Recording::open_with_roles(file, roles)?;
    let info = RecordingInfo::gather(&recording, check);
    if json {
        println!("{}", serde_json::to_string_pretty(&info)?);
    } else {
        print!("{}", info.to_text());
    }
    // Damage is reported in the output; the exit code says whether the file was whole.
    if info.complete {
        Ok(())
    } else {
        anyhow::bail!(
            "{} is damaged or incomplete: read {} messages ({} problems listed above)",
            file.display(),
            info.message_count,
            info.errors.len()
        )
    }
}
