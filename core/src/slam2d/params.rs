//! The few parameters of the 2D SLAM, each with its default and the reason for it.
//!
//! Owns [`SlamParams`]. The defaults are what the tests, the CLI and the benchmarks use; one set
//! for every log (nothing is tuned per file).

/// Parameters of [`super::HectorSlam`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SlamParams {
    /// Cell size of the finest map level. 0.05 m: hector_mapping's default, about a SICK's
    /// range noise.
    pub resolution_m: f64,
    /// Number of map levels; level i has cells `resolution_m * 2^i`. 4 levels (0.4 m cells at the
    /// top) widen the Gauss-Newton basin to the ~1 m steps between scans of sub-sampled logs.
    pub levels: usize,
    /// Gauss-Newton iterations on the finest level (hector: 5).
    pub iterations_fine: usize,
    /// Gauss-Newton iterations on each coarser level (hector: 3).
    pub iterations_coarse: usize,
    /// Returns farther than this are not used. 30 m: hector's `laser_max_dist`; far returns are
    /// sparse and their angular error grows with range.
    pub max_range_m: f32,
    /// Returns nearer than this are not used (the robot's own body). 0.4 m: hector's default.
    pub min_range_m: f32,
    /// The map is updated only after the robot moved this far since the last update (hector:
    /// 0.4 m), so that it is not smeared by many scans taken from one place.
    pub map_update_distance_m: f64,
    /// ... or turned this much (hector: 0.9 rad in code; rotations smear less than translations).
    pub map_update_angle_rad: f64,
    /// Log-odds added to a cell a beam ends in: logit(0.9) (hector's hit probability).
    pub log_odds_hit: f32,
    /// Log-odds added to a cell a beam passes: logit(0.4) (hector's free probability).
    pub log_odds_free: f32,
    /// Without odometry: half-width in x and y of the search for the start around the last pose.
    /// 2 m: sub-sampled logs (one scan per metre) move up to 1.8 m between scans.
    pub search_window_m: f64,
    /// ... and its half-width in yaw. pi, every heading: without odometry a turn has no bound
    /// (the Radish logs turn up to 81 degrees in place between two scans).
    pub search_window_rad: f64,
    /// Weight of the motion prior (the odometry or constant-velocity prediction) per endpoint,
    /// per m^2 and rad^2: 1 m off the prediction costs as much as 2 % of the endpoints missing
    /// the map, so it only decides what the map leaves open (along a featureless corridor).
    pub prior_weight_per_point: f64,
    /// Without odometry, in a log that keeps a scan only after a set distance or turn
    /// ([`super::step_sizes`]): the cost per endpoint of a match whose step falls short of both
    /// (times the shortfall squared, 1 for no motion). 0.1: staying put costs as much as 10 %
    /// of the endpoints missing the map, so it decides between poses the map fits about
    /// equally (along a corridor). 0 turns it off. intel and csail, each from ten first scans
    /// (`sitescan slam2d`): median ATE 0.22, 0.27, 0.19, 0.53 and 0.95 m on intel at 0.05,
    /// 0.1, 0.2, 0.3 and 0.5 (4.1 m with 0); 2.0, 0.44, 0.50, 0.61 and 5.4 m on csail (3.6 m).
    pub step_shortfall_weight_per_point: f64,
    /// Loop closing ([`super::GraphSlam`] only): scans per submap half. A submap takes
    /// `2 * submap_scans` map updates; a new one starts halfway, so the matcher always sees one
    /// with at least `submap_scans` scans. 12: about 12 m of a sub-sampled log, short enough to
    /// stay rigid, long enough to be recognised from elsewhere.
    pub submap_scans: usize,
    /// A loop is looked for only among scans at least this many scans back: the nearer ones
    /// are tied to the scan by the chain of matches already (48: four submap halves).
    pub loop_min_scans_back: usize,
    /// A loop is looked for among the old scans whose estimated position lies within this of the
    /// scan's.
    pub loop_search_distance_m: f64,
    /// Half-widths of the loop search window around the estimate: the drift it can repair.
    pub loop_window_m: f64,
    pub loop_window_rad: f64,
    /// The smallest mean probability at the scan's endpoints for a loop match (Cartographer
    /// uses 0.55 for its global search): below it a match is too weak to bend the graph.
    pub loop_min_score: f64,
    /// Information of a scan match per unit of its Gauss-Newton Hessian (seed 1 Eq. 5). The
    /// Hessian is large across walls and small along a corridor, so the graph bends where the
    /// scans left it free.
    pub match_information_scale: f64,
    /// [`super::GraphSlam`] only: scans after an ambiguous one that decide it (the delayed
    /// decision, `graph_slam::delayed`); 0 decides at once. 15: csail's wrong turn at scan 53
    /// comes back onto the old map nine scans later. intel and csail, each from ten first
    /// scans (measured with candidates 0.3 m or 0.15 rad apart as hypotheses): 9/10 and 7/10 runs within the bar at 10 scans, 9/10 and 8/10 at 15, 9/10
    /// and 7/10 at 20 (9/10 and 3/10 without).
    pub decision_scans: usize,
}

impl Default for SlamParams {
    fn default() -> Self {
        Self {
            resolution_m: 0.05,
            levels: 4,
            iterations_fine: 5,
            iterations_coarse: 3,
            max_range_m: 30.0,
            min_range_m: 0.4,
            map_update_distance_m: 0.4,
            map_update_angle_rad: 0.9,
            log_odds_hit: logit(0.9),
            log_odds_free: logit(0.4),
            search_window_m: 2.0,
            search_window_rad: std::f64::consts::PI,
            prior_weight_per_point: 0.02,
            step_shortfall_weight_per_point: 0.1,
            submap_scans: 12,
            loop_min_scans_back: 48,
            loop_search_distance_m: 10.0,
            loop_window_m: 3.0,
            loop_window_rad: 0.35,
            loop_min_score: 0.55,
            match_information_scale: 1.0,
            decision_scans: 15,
        }
    }
}

/// `ln(p / (1 - p))`.
pub fn logit(p: f32) -> f32 {
    (p / (1.0 - p)).ln()
}
