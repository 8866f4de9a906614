//! `sitescan explore`: prints the reports of [`sitescan_workstation::explore`] (a table and a
//! summary, or JSON).

use sitescan_workstation::explore::{ExploreReport, WALL_TOLERANCE_M};

/// Prints one report per site (JSON: one object for one site, else an array and a summary).
pub fn print(reports: &[ExploreReport], json: bool) -> anyhow::Result<()> {
    if json {
        let value = if reports.len() == 1 {
            serde_json::to_value(&reports[0])?
        } else {
            serde_json::json!({ "sites": reports, "summary": summary(reports) })
        };
        println!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    println!(
        "site  mapping    explored  hausdorff      ate  collisions  duration  uav_path  uav_clearance  stop"
    );
    for r in reports {
        println!(
            "{:>4}  {:9}  {:>7.1}%  {:>7.3} m  {:>5} m  {:>10}  {:>6.0} s  {:>6} m  {:>11} m  {}",
            r.site,
            r.mapping,
            100.0 * r.explored_fraction,
            r.hausdorff_m,
            r.ate_rmse_m.map_or("-".into(), |v| format!("{v:.3}")),
            r.collisions,
            r.duration_s,
            r.uav_path_m.map_or("-".into(), |v| format!("{v:.1}")),
            r.uav_min_clearance_m
                .map_or("-".into(), |v| format!("{v:.2}")),
            r.stop_reason,
        );
    }
    if reports.len() > 1 {
        println!("{}", serde_json::to_string_pretty(&summary(reports))?);
    }
    Ok(())
}

fn summary(reports: &[ExploreReport]) -> serde_json::Value {
    let n = reports.len().max(1) as f64;
    let min =
        |f: &dyn Fn(&ExploreReport) -> f64| reports.iter().map(f).fold(f64::INFINITY, f64::min);
    let max = |f: &dyn Fn(&ExploreReport) -> f64| reports.iter().map(f).fold(0.0, f64::max);
    serde_json::json!({
        "sites": reports.len(),
        "mean_explored_fraction": reports.iter().map(|r| r.explored_fraction).sum::<f64>() / n,
        "min_explored_fraction": min(&|r| r.explored_fraction),
        "max_hausdorff_m": max(&|r| r.hausdorff_m),
        "mean_hausdorff_m": reports.iter().map(|r| r.hausdorff_m).sum::<f64>() / n,
        "max_ate_rmse_m": reports.iter().filter_map(|r| r.ate_rmse_m).reduce(f64::max),
        "total_collisions": reports.iter().map(|r| r.collisions).sum::<u64>(),
        "min_uav_clearance_m": min(&|r| r.uav_min_clearance_m.unwrap_or(0.0)),
        "uav_failures": reports.iter().filter(|r| r.uav_error.is_some()).count(),
        "sites_meeting_bar": reports.iter().filter(|r| r.explored_fraction >= 0.95 && r.hausdorff_m <= WALL_TOLERANCE_M + 1e-6 && r.collisions == 0 && r.uav_min_clearance_m.is_some_and(|c| c >= r.uav_safety_radius_m)).count(),
    })
}
