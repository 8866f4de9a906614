//! Which ground-truth scaffold runs a robot saw well enough to be expected to detect.
//!
//! A run's observed fraction is the share of its footprint's grid cells (`cell_m` squares in the
//! run's own axes, partial cells at the far edges count whole) that hold at least one labelled
//! point of one of the run's parts; a point's cell is its position in the footprint, clamped
//! onto the edge cells (covers and tube ends stick out by centimetres). A run is visible when
//! that fraction reaches `min_observed_fraction`. Runs that are not visible are ignored in the
//! matching (neither missed nor found), which keeps recall about the detector, not about where the
//! robot did not walk; the excluded count is reported beside it. See docs/metrics.md.

use std::collections::{HashMap, HashSet};

use crate::sim::truth::GroundTruth;

use super::{DetectionMatch, IouKind, TruthObject, match_detections_ignoring};
use crate::detect::Detection;

/// Why visibility could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VisibilityError {
    #[error("label cloud has {positions} positions but {ids} object ids")]
    LengthMismatch { positions: usize, ids: usize },
    #[error("visibility cell size {cell_m} m is not a positive finite number")]
    CellSize { cell_m: f64 },
}

/// How visibility is decided.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VisibilityParams {
    /// Grid cell of the footprint, metres. 0.25 m: five BEV pixels at 0.05 m/px, small next to a
    /// bay (1.5-3 m) and a run's depth (0.7-1.3 m), so a cell means "this part of it was seen".
    pub cell_m: f64,
    /// Least observed fraction of a visible run. 0.3: a run seen from one side lights its outer
    /// face and, through the frame, the inner standards and the transoms, well over a third of the
    /// cells; under 0.3 only fragments were seen, too little for a box of IoU 0.5 to exist.
    pub min_observed_fraction: f64,
}

impl Default for VisibilityParams {
    fn default() -> Self {
        Self {
            cell_m: 0.25,
            min_observed_fraction: 0.3,
        }
    }
}

/// One run's visibility.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RunVisibility {
    pub truth: TruthObject,
    /// Cells of the footprint with a labelled point, over all its cells, 0..1.
    pub observed_fraction: f64,
    pub visible: bool,
}

/// Every run of a site, in ground-truth order, and how many were excluded as not visible.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Visibility {
    pub runs: Vec<RunVisibility>,
    pub excluded: usize,
}

impl Visibility {
    /// Matches detections against every run, the runs that are not visible ignored (see
    /// [`match_detections_ignoring`]).
    pub fn match_detections(
        &self,
        detections: &[Detection],
        kind: IouKind,
        iou_threshold: f64,
    ) -> DetectionMatch {
        let truths: Vec<TruthObject> = self.runs.iter().map(|r| r.truth).collect();
        let ignored: Vec<bool> = self.runs.iter().map(|r| !r.visible).collect();
        match_detections_ignoring(detections, &truths, &ignored, kind, iou_threshold)
    }

    /// The runs that count.
    pub fn visible_truths(&self) -> Vec<TruthObject> {
        self.runs
            .iter()
            .filter(|r| r.visible)
            .map(|r| r.truth)
            .collect()
    }
}

/// Every scaffold run of `truth` as a truth object to be found.
pub fn scaffold_runs(truth: &GroundTruth) -> Vec<TruthObject> {
    truth
        .scaffolds
        .iter()
        .flat_map(|s| &s.runs)
        .map(|run| TruthObject {
            id: run.id,
            footprint: run.footprint,
            height_m: run.height_m,
        })
        .collect()
}

/// Decides which scaffold runs of `truth` are visible in a label cloud: `positions_m` (map
/// frame) with the simulator's `object_ids` (`RayHit::object_id`) of each point. Object ids map
/// to runs through `RunTruth::parts[].object_id`; points of anything else are ignored.
pub fn run_visibility(
    truth: &GroundTruth,
    positions_m: &[[f32; 3]],
    object_ids: &[u32],
    params: &VisibilityParams,
) -> Result<Visibility, VisibilityError> {
    if positions_m.len() != object_ids.len() {
        return Err(VisibilityError::LengthMismatch {
            positions: positions_m.len(),
            ids: object_ids.len(),
        });
    }
    let cell_m = params.cell_m;
    if !(cell_m.is_finite() && cell_m > 0.0) {
        return Err(VisibilityError::CellSize { cell_m });
    }
    let runs = scaffold_runs(truth);
    let run_of_object: HashMap<u32, usize> = truth
        .scaffolds
        .iter()
        .flat_map(|s| &s.runs)
        .enumerate()
        .flat_map(|(r, run)| run.parts.iter().map(move |p| (p.object_id, r)))
        .collect();
    let cells = |len_m: f64| ((len_m.abs() / cell_m).ceil() as i64).max(1);
    let mut seen: Vec<HashSet<(i64, i64)>> = vec![HashSet::new(); runs.len()];
    for (p, id) in positions_m.iter().zip(object_ids) {
        let Some(&r) = run_of_object.get(id) else {
            continue;
        };
        let f = &runs[r].footprint;
        let (u, v) = f.local(f64::from(p[0]), f64::from(p[1]));
        let (nu, nv) = (cells(f.length_m), cells(f.depth_m));
        let iu = ((u + 0.5 * f.length_m.abs()) / cell_m).floor() as i64;
        let iv = ((v + 0.5 * f.depth_m.abs()) / cell_m).floor() as i64;
        seen[r].insert((iu.clamp(0, nu - 1), iv.clamp(0, nv - 1)));
    }
    let runs: Vec<RunVisibility> = runs
        .into_iter()
        .zip(&seen)
        .map(|(truth, seen)| {
            let total = cells(truth.footprint.length_m) * cells(truth.footprint.depth_m);
            let observed_fraction = seen.len() as f64 / total as f64;
            RunVisibility {
                truth,
                observed_fraction,
                visible: observed_fraction >= params.min_observed_fraction,
            }
        })
        .collect();
    let excluded = runs.iter().filter(|r| !r.visible).count();
    Ok(Visibility { runs, excluded })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::truth::{
        Cover, PartCounts, PartKind, PartTruth, Region, RunTruth, ScaffoldKind, ScaffoldState,
        ScaffoldTruth, StartTruth,
    };
    use crate::types::Footprint;

    fn run(id: u32, min_x: f64, object_ids: &[u32]) -> RunTruth {
        RunTruth {
            id,
            // 4 m x 1 m: 16 x 4 = 64 cells of 0.25 m.
            footprint: Footprint::axis_aligned(min_x, 0.0, min_x + 4.0, 1.0),
            base_height_m: 0.0,
            height_m: 6.0,
            bays: 2,
            bays_deep: 1,
            lifts: 3,
            bay_length_m: 2.0,
            bay_depth_m: 1.0,
            lift_height_m: 2.0,
            part_counts: PartCounts::default(),
            parts: object_ids
                .iter()
                .map(|&object_id| PartTruth {
                    kind: PartKind::Standard,
                    object_id,
                })
                .collect(),
        }
    }

    fn site() -> GroundTruth {
        GroundTruth {
            format_version: 1,
            generator_version: "test".into(),
            seed: 0,
            region: Region {
                min_x_m: -50.0,
                min_y_m: -50.0,
                max_x_m: 50.0,
                max_y_m: 50.0,
            },
            start: StartTruth {
                x_m: 0.0,
                y_m: 0.0,
                yaw_rad: 0.0,
                clear_radius_m: 3.0,
            },
            scaffolds: vec![ScaffoldTruth {
                id: 1,
                kind: ScaffoldKind::Straight,
                state: ScaffoldState::Complete,
                cover: Cover::None,
                building: None,
                runs: vec![run(10, 0.0, &[100, 101]), run(11, 20.0, &[110])],
            }],
            buildings: vec![],
            clutter: vec![],
        }
    }

    #[test]
    fn a_run_seen_over_half_its_cells_is_visible_and_a_glimpsed_one_is_excluded() {
        let mut positions = Vec::new();
        let mut ids = Vec::new();
        // Run 10: every cell of the outer two rows (y 0..0.5) across the whole length: 32 of 64,
        // split between its two parts, two points per cell.
        for i in 0..16 {
            for j in 0..2 {
                let (x, y) = (0.125 + 0.25 * i as f32, 0.125 + 0.25 * j as f32);
                positions.push([x, y, 1.0]);
                positions.push([x + 0.01, y, 2.0]);
                ids.extend([100 + (i % 2), 100]);
            }
        }
        // Run 11: three cells, one of them from a point just outside (clamped to the edge).
        positions.extend([[20.1, 0.1, 1.0], [20.4, 0.1, 1.0], [24.05, 0.9, 1.0]]);
        ids.extend([110, 110, 110]);
        // A building point inside run 11's footprint does not count.
        positions.push([21.0, 0.5, 0.0]);
        ids.push(7);
        let v = run_visibility(&site(), &positions, &ids, &VisibilityParams::default()).unwrap();
        assert_eq!(v.runs.len(), 2);
        assert_eq!(v.runs[0].observed_fraction, 0.5);
        assert!(v.runs[0].visible);
        assert_eq!(v.runs[1].observed_fraction, 3.0 / 64.0);
        assert!(!v.runs[1].visible);
        assert_eq!(v.excluded, 1);
        let visible = v.visible_truths();
        assert_eq!(visible.len(), 1);
        assert_eq!(visible[0].id, 10);
        // A detection of the excluded run is neither a hit nor a false alarm.
        let on_excluded = Detection {
            footprint: v.runs[1].truth.footprint,
            score: 0.9,
            class: crate::detect::DetectionClass::Scaffold,
            height_m: None,
        };
        let m = v.match_detections(&[on_excluded], IouKind::Oriented, 0.5);
        assert_eq!(
            m.counts,
            crate::metrics::DetectionCounts {
                false_negatives: 1,
                ..Default::default()
            }
        );
        assert_eq!(m.ignored_detections, vec![0]);
    }

    #[test]
    fn mismatched_label_cloud_is_an_error() {
        let err = run_visibility(&site(), &[[0.0; 3]], &[], &VisibilityParams::default());
        assert_eq!(
            err,
            Err(VisibilityError::LengthMismatch {
                positions: 1,
                ids: 0
            })
        );
    }
}
