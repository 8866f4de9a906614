//! Where the robot stands to scan a scaffold: viewpoints on both long faces, at the scan
//! distance of seed 0, Eq. 1, enough of them along a long face that consecutive views overlap.
//!
//! Owns [`scan_points`], [`ScanPointParams`], [`Viewpoint`] and what could not be covered
//! ([`Uncovered`]). Reads the scaffold's footprint and height from the registry and the
//! traversability grid; does not own the order of visits ([`super::plan_tour`]) or the scanning
//! motion.
//!
//! Seed 0 stands at one point per scaffold, `d = H / tan(FoV_up + pitch_max)` away (Eq. 1), its
//! authors' third limitation. Here, per long face (the footprint is canonical: length along its
//! yaw, depth across):
//! 1. `d` from [`scan_distance_m`] (Eq. 1): from there the body's pitch brings the top into the
//!    LiDAR's upper field of view, so one view covers the full height of the face.
//! 2. A view covers the stretch of the face seen at incidence under `max_incidence_rad`: half
//!    width `w = d tan(max_incidence)`. The face is cut into `n = ceil(L / (2 w (1 - overlap)))`
//!    equal parts, one view each, so consecutive views overlap by at least `overlap`.
//! 3. Each view stands on the face's normal through its part's centre. Where the robot cannot
//!    stand there (an obstacle, too little clearance, unseen or unreachable space: the building
//!    side of a scaffold against a wall) or where a solid hides the part from it (the building
//!    a scaffold stands against, seen from its far side when `d` reaches past it:
//!    [`super::sight`]), farther along the normal (up to 1.5 d: the top stays in view, the
//!    points thin out) and shifted along the face as far as the overlap allows. A part with no
//!    such place is reported in [`ScanPlan::uncovered`], with the reason.
//!
//! A viewpoint faces the middle of its part (yaw towards the face).

use nalgebra::Point2;

use super::sight::face_in_sight;
use super::{PlanError, TraversabilityGrid};
use crate::scaffold::{Scaffold, ScanDistanceParams, Status, scan_distance_m};

/// Multiples of `d` tried along the normal, nearest first.
const DISTANCE_FACTORS: [f64; 5] = [1.0, 1.1, 1.2, 1.35, 1.5];
/// Shifts along the face tried at each distance, as fractions of the overlap's slack.
const SHIFTS: [f64; 5] = [0.0, 0.5, -0.5, 1.0, -1.0];

/// Settings of the viewpoints.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ScanPointParams {
    /// Eq. 1's angles (seed 0's OS1-128 and dog) and the least distance.
    pub distance: ScanDistanceParams,
    /// A face is covered where it is seen at most this far off its normal. 45 deg: beyond it,
    /// the tubes of a scaffold hide each other and the returns on the planks thin out.
    pub max_incidence_rad: f64,
    /// Least overlap of consecutive views along a face, as a fraction of one view's width.
    /// 0.2: room for the robot to stop a few decimetres off its viewpoint.
    pub overlap: f64,
}

impl Default for ScanPointParams {
    fn default() -> Self {
        Self {
            distance: ScanDistanceParams::default(),
            max_incidence_rad: 45f64.to_radians(),
            overlap: 0.2,
        }
    }
}

/// Which long face of a scaffold a view covers: seen from its footprint's +v side (left of
/// the long axis) or its -v side.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Face {
    Left,
    Right,
}

/// One place to stand and scan.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Viewpoint {
    pub scaffold_id: u32,
    pub face: Face,
    /// Which part of the face, 0 from the footprint's -u end, of `parts`.
    pub part: usize,
    pub parts: usize,
    pub position_in_map: Point2<f64>,
    /// Facing the middle of the part.
    pub yaw_rad: f64,
    /// From the face, along its normal, metres (Eq. 1's `d` or farther).
    pub distance_m: f64,
    /// Eq. 1's `d` for this scaffold.
    pub scan_distance_m: f64,
}

impl Viewpoint {
    /// Whether a scan made standing at `from_in_map` sees this viewpoint's part of the face as
    /// well as standing here would: in front of the part, between 0.9 and 1.5 Eq. 1 distances
    /// off it (nearer, the top leaves the upper field of view; farther, the planner itself does
    /// not stand) and at most `max_incidence_rad` off the face's normal. Occlusion is not
    /// checked, as the planner does not check it for the viewpoint itself.
    pub fn seen_from(&self, from_in_map: Point2<f64>, max_incidence_rad: f64) -> bool {
        let towards = nalgebra::Vector2::new(self.yaw_rad.cos(), self.yaw_rad.sin());
        // The middle of the part: along the view's heading, its distance off the face.
        let part = self.position_in_map + towards * self.distance_m;
        let offset = from_in_map - part;
        let along = -offset.dot(&towards);
        let across = (offset + towards * along).norm();
        let d = self.scan_distance_m;
        let last = DISTANCE_FACTORS[DISTANCE_FACTORS.len() - 1];
        along >= 0.9 * d
            && along <= last * d
            && across <= along * max_incidence_rad.clamp(0.0, 1.5).tan()
    }
}

/// A part of a face with no place to stand.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Uncovered {
    pub scaffold_id: u32,
    pub face: Face,
    pub part: usize,
    pub parts: usize,
    pub reason: UncoveredReason,
}

/// Why a part of a face has no viewpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum UncoveredReason {
    /// No place the robot may stand and reach in front of it (an obstacle, too little
    /// clearance, unseen or unreachable ground).
    NoPlace,
    /// Places to stand, but from each a solid hides the part ([`super::sight`]): the building
    /// the scaffold stands against, seen from its far side.
    Hidden,
}

/// The viewpoints of some scaffolds and what they leave uncovered.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct ScanPlan {
    pub viewpoints: Vec<Viewpoint>,
    pub uncovered: Vec<Uncovered>,
}

impl ScanPlan {
    /// Ids of the scaffolds with at least one uncovered part, ascending, once each.
    pub fn not_fully_covered(&self) -> Vec<u32> {
        let mut ids: Vec<u32> = self.uncovered.iter().map(|u| u.scaffold_id).collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    }
}

/// The viewpoints of every scaffold that is neither rejected nor scanned (see the module doc).
/// `reachable` is [`TraversabilityGrid::reachable_from`] the robot. Error: a scaffold whose
/// height or whose Eq. 1 angles are invalid.
pub fn scan_points(
    scaffolds: &[Scaffold],
    grid: &TraversabilityGrid,
    reachable: &[bool],
    params: &ScanPointParams,
) -> Result<ScanPlan, PlanError> {
    let mut plan = ScanPlan::default();
    for s in scaffolds
        .iter()
        .filter(|s| !matches!(s.status, Status::Rejected | Status::Scanned))
    {
        let d = scan_distance_m(s.height_m, &params.distance)
            .map_err(|source| PlanError::ScanDistance { id: s.id, source })?;
        let f = &s.footprint;
        let w = d * params.max_incidence_rad.clamp(0.0, 1.5).tan();
        let per_view_m = (2.0 * w * (1.0 - params.overlap.clamp(0.0, 0.9))).max(1e-3);
        let parts = ((f.length_m / per_view_m).ceil() as usize).max(1);
        let part_m = f.length_m / parts as f64;
        // How far a view may slide along the face and still cover its part.
        let slack_m = (w - 0.5 * part_m).max(0.0);
        let (cos, sin) = (f.yaw_rad.cos(), f.yaw_rad.sin());
        let to_map = |u: f64, v: f64| {
            Point2::new(
                f.center_x_m + cos * u - sin * v,
                f.center_y_m + sin * u + cos * v,
            )
        };
        for (face, side) in [(Face::Left, 1.0), (Face::Right, -1.0)] {
            for part in 0..parts {
                let u_mid = -0.5 * f.length_m + (part as f64 + 0.5) * part_m;
                // The part's two ends and its middle, on the face.
                let face_points =
                    [-0.5, 0.0, 0.5].map(|k| to_map(u_mid + k * part_m, side * 0.5 * f.depth_m));
                let target = face_points[1];
                let mut hidden = false;
                let found = DISTANCE_FACTORS.iter().find_map(|&k| {
                    SHIFTS.iter().find_map(|&shift| {
                        let u = u_mid + shift * slack_m;
                        let p = to_map(u, side * (0.5 * f.depth_m + k * d));
                        let cell = grid.cell_of(p)?;
                        if !(grid.is_traversable(cell) && reachable.get(cell) == Some(&true)) {
                            return None;
                        }
                        let seen = face_in_sight(grid, p, &face_points, f, s.height_m);
                        hidden |= !seen;
                        seen.then_some((p, k * d))
                    })
                });
                match found {
                    Some((p, distance_m)) => plan.viewpoints.push(Viewpoint {
                        scaffold_id: s.id,
                        face,
                        part,
                        parts,
                        position_in_map: p,
                        yaw_rad: (target.y - p.y).atan2(target.x - p.x),
                        distance_m,
                        scan_distance_m: d,
                    }),
                    None => plan.uncovered.push(Uncovered {
                        scaffold_id: s.id,
                        face,
                        part,
                        parts,
                        reason: if hidden {
                            UncoveredReason::Hidden
                        } else {
                            UncoveredReason::NoPlace
                        },
                    }),
                }
            }
        }
    }
    Ok(plan)
}
