//! The `sitescan` binary: the command line, and (with no command) the workstation.
//!
//! Owns argument parsing and the exit codes; every command's work is in `sitescan-core` or in
//! the app's own modules. Errors are handled here once: printed with their context, exit 1.

use std::path::PathBuf;
use std::process::ExitCode;

mod connect_cmd;
mod dataset_cmd;
mod eval_cmd;
mod link;
mod map_png;
mod robot_cmd;
mod sim_cmd;

use clap::{CommandFactory, Parser, Subcommand, ValueEnum};
use sitescan_core::io::{Recording, RecordingInfo, RoleOverride};

/// sitescan: find and scan scaffolds on construction sites, map buildings for drone flights.
#[derive(Debug, Parser)]
#[command(name = "sitescan", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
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
    /// Evaluate against the simulator's ground truth.
    Eval {
        #[command(subcommand)]
        what: EvalCommand,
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
        None => {
            // The workstation is not built yet: show what the command line can do.
            let _ = Cli::command().print_help();
            println!();
            Ok(())
        }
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
                },
        }) => eval_cmd::evaluate(sites, &detector, bev_dir.as_deref())
            .and_then(|report| eval_cmd::print_report(&report, json)),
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
