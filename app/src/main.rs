//! The `sitescan` binary: the command line, and (with no command) the workstation.
//!
//! Owns argument parsing and the exit codes; every command's work is in `sitescan-core` or in
//! the app's own modules. Errors are handled here once: printed with their context, exit 1.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};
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
