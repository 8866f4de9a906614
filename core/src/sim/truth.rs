//! Ground truth of a generated site: what is where, in the JSON that `metrics` and tests read.
//!
//! Owns the serializable records: every scaffold structure with its straight runs (footprint,
//! base, height, bays, lifts, parts with their object ids), every building and clutter object.
//! Frames and units (see docs/ground_truth.md): metres and radians, map frame = world frame,
//! z up, yaw counter-clockwise from +x. Only `metrics` and tests read it; the mission never does.

use serde::{Deserialize, Serialize};

use super::ObjectClass;
pub use crate::types::Footprint;
use crate::types::wrap_angle;

/// Bump when the meaning of a key changes.
pub const TRUTH_FORMAT_VERSION: u32 = 1;

/// Everything the simulator knows about a site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    pub format_version: u32,
    /// Version of sitescan-core that generated the site (same seed + config + version, same site).
    pub generator_version: String,
    pub seed: u64,
    pub region: Region,
    pub start: StartTruth,
    pub scaffolds: Vec<ScaffoldTruth>,
    pub buildings: Vec<BuildingTruth>,
    pub clutter: Vec<ClutterTruth>,
}

impl GroundTruth {
    /// Rounds every length to the micrometre and every angle to the microradian, yaws into
    /// (-pi, pi]: the JSON stays readable and parses back to exactly these numbers.
    pub fn round(&mut self) {
        let r = &mut self.region;
        for v in [
            &mut r.min_x_m,
            &mut r.min_y_m,
            &mut r.max_x_m,
            &mut r.max_y_m,
        ] {
            *v = micro(*v);
        }
        let s = &mut self.start;
        for v in [&mut s.x_m, &mut s.y_m, &mut s.clear_radius_m] {
            *v = micro(*v);
        }
        s.yaw_rad = micro(wrap_angle(s.yaw_rad));
        for scaffold in &mut self.scaffolds {
            for run in &mut scaffold.runs {
                run.footprint.round();
                for v in [
                    &mut run.base_height_m,
                    &mut run.height_m,
                    &mut run.bay_length_m,
                    &mut run.bay_depth_m,
                    &mut run.lift_height_m,
                ] {
                    *v = micro(*v);
                }
            }
        }
        for b in &mut self.buildings {
            b.footprint.round();
            b.base_height_m = micro(b.base_height_m);
            b.height_m = micro(b.height_m);
        }
        for c in &mut self.clutter {
            c.footprint.round();
            c.base_height_m = micro(c.base_height_m);
            c.height_m = micro(c.height_m);
        }
    }
}

/// `x` rounded to six decimals (exactly what a JSON parser reads back from its shortest form).
fn micro(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// The square region of interest, map frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Region {
    pub min_x_m: f64,
    pub min_y_m: f64,
    pub max_x_m: f64,
    pub max_y_m: f64,
}

/// Where the robot starts: on the ground at (x, y), facing yaw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StartTruth {
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
    /// Radius of the empty disc around the start.
    pub clear_radius_m: f64,
}

/// How a scaffold structure is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScaffoldKind {
    Straight,
    LShape,
    CornerWrap,
    Tower,
}

/// Whether a scaffold is finished or mid-way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScaffoldState {
    Complete,
    PartlyErected,
    PartlyDismantled,
}

/// What hangs on a scaffold's outer face.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cover {
    None,
    Netting,
    Sheeting,
}

/// The kinds of scaffold parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PartKind {
    /// Vertical tube.
    Standard,
    /// Horizontal tube along the run (also guardrails along the run).
    Ledger,
    /// Horizontal tube across the run (also end guardrails).
    Transom,
    /// One deck board.
    Deck,
    /// Diagonal tube across a bay.
    Brace,
    ToeBoard,
    /// One panel of debris netting (one bay wide).
    Netting,
    /// One panel of sheeting (one bay wide).
    Sheeting,
}

/// One scaffold structure: one or more straight runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScaffoldTruth {
    /// Structure id: `ObjectInfo::scaffold` of all its parts.
    pub id: u32,
    pub kind: ScaffoldKind,
    pub state: ScaffoldState,
    pub cover: Cover,
    /// The building it stands against, by object id, if any.
    pub building: Option<u32>,
    pub runs: Vec<RunTruth>,
}

/// One straight run of a scaffold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunTruth {
    /// Run id, unique in the site: `ObjectInfo::run` of all its parts.
    pub id: u32,
    /// Outer edges of the standards (tube radius included), map frame. `yaw_rad` points along
    /// the run; the outer face (braces, covers) is on the right of it, the building on the left.
    pub footprint: Footprint,
    /// Level the lifts are measured from: the highest ground under the run's standards.
    pub base_height_m: f64,
    /// Top of the highest part above `base_height_m`.
    pub height_m: f64,
    pub bays: u32,
    pub bays_deep: u32,
    /// Decked lifts of the full-height part of the run.
    pub lifts: u32,
    pub bay_length_m: f64,
    pub bay_depth_m: f64,
    pub lift_height_m: f64,
    pub part_counts: PartCounts,
    pub parts: Vec<PartTruth>,
}

/// How many parts of each kind a run has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PartCounts {
    pub standard: u32,
    pub ledger: u32,
    pub transom: u32,
    pub deck: u32,
    pub brace: u32,
    pub toe_board: u32,
    pub netting: u32,
    pub sheeting: u32,
}

impl PartCounts {
    pub fn add(&mut self, kind: PartKind) {
        match kind {
            PartKind::Standard => self.standard += 1,
            PartKind::Ledger => self.ledger += 1,
            PartKind::Transom => self.transom += 1,
            PartKind::Deck => self.deck += 1,
            PartKind::Brace => self.brace += 1,
            PartKind::ToeBoard => self.toe_board += 1,
            PartKind::Netting => self.netting += 1,
            PartKind::Sheeting => self.sheeting += 1,
        }
    }
}

/// One part and its object id (`RayHit::object_id` of beams that hit it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PartTruth {
    pub kind: PartKind,
    pub object_id: u32,
}

/// A building.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BuildingTruth {
    pub object_id: u32,
    /// Outer faces of the walls.
    pub footprint: Footprint,
    /// Floor level.
    pub base_height_m: f64,
    /// Roof top above the floor level.
    pub height_m: f64,
    pub storeys: u32,
}

/// A clutter object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClutterTruth {
    pub object_id: u32,
    pub class: ObjectClass,
    /// The kind as the config names it (`container`, `material_stack`, ...) and its variant.
    pub kind: String,
    pub variant: String,
    pub footprint: Footprint,
    pub base_height_m: f64,
    pub height_m: f64,
}
