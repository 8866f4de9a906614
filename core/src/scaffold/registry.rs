//! The scaffold registry: per-frame detections in, de-duplicated scaffolds out (seed 0, 2.3).
//!
//! Detections are folded in by descending score (equal scores: input order), so the same input
//! gives the same scaffolds and ids. For each detection (class `Scaffold`, finite footprint with
//! area; others are skipped), footprints made canonical (long side first):
//!
//! - **Same scaffold?** A known scaffold (any status) is the same one when their long axes agree
//!   (both footprints elongated, axes within `max_axis_difference_rad`) and the *gap between the
//!   footprints* (edge to edge, 0 when they overlap) is at most `merge_gap_m`; or, whatever their
//!   axes, when they overlap by at least `min_overlap_of_smaller` of the smaller one. The gap, not
//!   the centre distance: a 20 m run seen as two 10 m halves has centres 10 m apart but a gap of 0,
//!   and must merge, while two scaffolds 5 m apart have a 5 m gap and stay two; the axis test
//!   keeps the two runs of an L (touching, at 90 deg) apart. Of several, the nearest (least gap,
//!   then most overlap, then lowest id) takes it.
//! - **New** when no known scaffold is the same: the next id, status `Detected`.
//! - **Refine** otherwise: the footprint grows to the union of itself and the detection in the
//!   scaffold's own axes (along: the detection's corners; across: its centre line +- half its
//!   depth when the axes agree, so a slightly turned box does not fatten a long run). The axis
//!   stays that of the first elongated observation (a near-square first glimpse hands it over to
//!   the first elongated one). The height is the highest cell of the height field inside the
//!   grown footprint, never lowered; `observations` counts, `score` keeps the best.
//! - A detection that is the same as a **rejected** scaffold refines it like any other (so the
//!   rejected one keeps covering what it covers) and reports [`RegistryChange::Suppressed`]: a
//!   rejected scaffold is never re-created at its place and never pending again.
//! - After a refinement, the refined scaffold and any it has come to be the same as are merged
//!   when one of the two is still `Detected` and neither is rejected; the survivor is the one an
//!   inspector has decided on, else the lower id, and the other id is retired. A scaffold an
//!   inspector has decided on is never merged away, and a rejected one never swallows another.
//!   Two elongated scaffolds whose axes cross (the same only by overlap) merge only when the
//!   merged box, in the axes of one of the two, covers at most [`MAX_CROSSING_MERGE_GROWTH`]
//!   times the ground the two cover; the survivor takes those axes (the survivor's own when
//!   both do). A box the detector drew across the inside of an L's corner stays apart from the
//!   run it lies on, instead of becoming one box over the whole corner, while a short box turned
//!   on a long run merges into the run's axes. (A detection still refines the scaffold it is
//!   the same as, crossing or not.)

use super::geometry::{
    axis_difference_rad, canonical, gap_m, grown, is_elongated, overlap_of_smaller,
};
use super::{HeightField, Scaffold, Status};
use crate::detect::{Detection, DetectionClass};
use crate::metrics::intersection_area_m2;
use crate::types::{Footprint, Time};

/// How much more ground than the two cover the merge of two crossing scaffolds may cover. 1.5: a
/// box the detector drew across the inside of an L's corner, merged with one run, grows to
/// several times (site 3: 4.8), while the boxes of one straight run do not cross at all (their
/// axes agree within `max_axis_difference_rad`) and merge whatever their growth.
pub const MAX_CROSSING_MERGE_GROWTH: f64 = 1.5;

/// How the registry decides that two footprints are one scaffold.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RegistryParams {
    /// Largest gap between aligned footprints of one scaffold, m. 1.5 m: bridges an occluded
    /// stretch of a run seen in two parts (about one bay), under the 3 m the simulator keeps
    /// between structures.
    pub merge_gap_m: f64,
    /// Largest angle between the long axes of one scaffold's observations, rad. 20 deg: boxes of a
    /// straight run scatter by a few degrees; the runs of an L or a corner wrap meet at 90.
    pub max_axis_difference_rad: f64,
    /// Overlap (share of the smaller footprint) that makes two footprints one scaffold whatever
    /// their axes. 0.5: most of one lies on the other.
    pub min_overlap_of_smaller: f64,
    /// Length over depth from which a footprint's long axis is trusted. 1.5: a run of one bay
    /// (1.5-3 m by 0.7-1.3 m) just qualifies; a tower's square box does not.
    pub elongated_ratio: f64,
}

impl Default for RegistryParams {
    fn default() -> Self {
        Self {
            merge_gap_m: 1.5,
            max_axis_difference_rad: 20f64.to_radians(),
            min_overlap_of_smaller: 0.5,
            elongated_ratio: 1.5,
        }
    }
}

/// What one ingest did, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "change", rename_all = "snake_case")]
pub enum RegistryChange {
    Created {
        id: u32,
    },
    Refined {
        id: u32,
    },
    /// `absorbed` was the same scaffold as `kept` and is gone; its id is retired.
    Merged {
        kept: u32,
        absorbed: u32,
    },
    /// A detection fell on a rejected scaffold; it refined that one and created nothing.
    Suppressed {
        id: u32,
    },
}

/// A status change an operator (or the planner) asked for. `from == to` is a no-op.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct StatusChange {
    pub id: u32,
    pub from: Status,
    pub to: Status,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum RegistryError {
    #[error("no scaffold with id {id}")]
    UnknownId { id: u32 },
    #[error("scaffold {id} is {from:?} and cannot become {to:?}")]
    IllegalTransition { id: u32, from: Status, to: Status },
}

/// Every scaffold found so far, by id.
#[derive(Debug, Clone)]
pub struct Registry {
    params: RegistryParams,
    /// Sorted by id.
    scaffolds: Vec<Scaffold>,
    next_id: u32,
}

impl Default for Registry {
    fn default() -> Self {
        Self::new(RegistryParams::default())
    }
}

impl Registry {
    pub fn new(params: RegistryParams) -> Self {
        Self {
            params,
            scaffolds: Vec::new(),
            next_id: 1,
        }
    }

    pub fn params(&self) -> &RegistryParams {
        &self.params
    }

    /// Every scaffold, by ascending id.
    pub fn scaffolds(&self) -> &[Scaffold] {
        &self.scaffolds
    }

    pub fn get(&self, id: u32) -> Option<&Scaffold> {
        self.index_of(id).map(|i| &self.scaffolds[i])
    }

    fn index_of(&self, id: u32) -> Option<usize> {
        self.scaffolds.binary_search_by_key(&id, |s| s.id).ok()
    }

    /// Folds one frame's detections in (see the module doc for the rules); `heights` gives the
    /// height above ground inside a footprint (the BEV's height plane), `time` the frame's stamp.
    pub fn ingest(
        &mut self,
        detections: &[Detection],
        heights: &dyn HeightField,
        time: Time,
    ) -> Vec<RegistryChange> {
        let mut order: Vec<usize> = (0..detections.len())
            .filter(|&i| usable(&detections[i]))
            .collect();
        let score = |i: usize| {
            let s = detections[i].score;
            if s.is_nan() { f32::NEG_INFINITY } else { s }
        };
        order.sort_by(|&a, &b| score(b).total_cmp(&score(a)));
        let mut changes = Vec::new();
        for i in order {
            let detection = &detections[i];
            let seen = canonical(&detection.footprint);
            let Some(k) = self.nearest_same(&seen, None, |_| true) else {
                changes.push(RegistryChange::Created {
                    id: self.create(&seen, detection, heights, time),
                });
                continue;
            };
            let s = &mut self.scaffolds[k];
            s.observations = s.observations.saturating_add(1);
            s.last_seen = s.last_seen.max(time);
            s.score = s.score.max(detection.score);
            let id = s.id;
            self.grow(k, &seen, detection.height_m, heights);
            if self.scaffolds[k].status == Status::Rejected {
                changes.push(RegistryChange::Suppressed { id });
            } else {
                changes.push(RegistryChange::Refined { id });
                self.merge_neighbours(k, heights, &mut changes);
            }
        }
        changes
    }

    fn create(
        &mut self,
        seen: &Footprint,
        detection: &Detection,
        heights: &dyn HeightField,
        time: Time,
    ) -> u32 {
        let id = self.next_id;
        self.next_id = self.next_id.saturating_add(1);
        let height_m = heights
            .max_height_in(seen)
            .or(detection.height_m)
            .filter(|h| h.is_finite())
            .unwrap_or(0.0);
        // Ids only grow, so pushing keeps the order.
        self.scaffolds.push(Scaffold {
            id,
            footprint: *seen,
            height_m,
            status: Status::Detected,
            observations: 1,
            first_seen: time,
            last_seen: time,
            score: detection.score,
        });
        id
    }

    /// Whether `a` (a scaffold) and `b` are one scaffold; if so, their gap and overlap.
    fn same(&self, a: &Footprint, b: &Footprint) -> Option<(f64, f64)> {
        let p = &self.params;
        let gap = gap_m(a, b);
        if gap.is_nan() || gap > p.merge_gap_m {
            return None;
        }
        let aligned = is_elongated(a, p.elongated_ratio)
            && is_elongated(b, p.elongated_ratio)
            && axis_difference_rad(a.yaw_rad, b.yaw_rad) <= p.max_axis_difference_rad;
        let overlap = overlap_of_smaller(a, b);
        (aligned || overlap >= p.min_overlap_of_smaller).then_some((gap, overlap))
    }

    /// The index of the nearest scaffold (not `except`, passing `filter`) that is the same as
    /// `seen`.
    fn nearest_same(
        &self,
        seen: &Footprint,
        except: Option<usize>,
        filter: impl Fn(&Scaffold) -> bool,
    ) -> Option<usize> {
        let mut best: Option<(usize, f64, f64)> = None;
        for (k, s) in self.scaffolds.iter().enumerate() {
            if Some(k) == except || !filter(s) {
                continue;
            }
            let Some((gap, overlap)) = self.same(&s.footprint, seen) else {
                continue;
            };
            // Scaffolds are visited by ascending id: only strictly better replaces.
            let better = match best {
                None => true,
                Some((_, g, o)) => gap < g || (gap == g && overlap > o),
            };
            if better {
                best = Some((k, gap, overlap));
            }
        }
        best.map(|(k, _, _)| k)
    }

    /// Grows scaffold `k` over `seen` and re-reads its height over the grown footprint.
    fn grow(
        &mut self,
        k: usize,
        seen: &Footprint,
        seen_height_m: Option<f64>,
        heights: &dyn HeightField,
    ) {
        let footprint = self.grown_over(&self.scaffolds[k].footprint, seen);
        let s = &mut self.scaffolds[k];
        s.footprint = footprint;
        if let Some(h) = heights
            .max_height_in(&s.footprint)
            .or(seen_height_m)
            .filter(|h| h.is_finite())
        {
            s.height_m = s.height_m.max(h);
        }
    }

    /// `base` grown over `seen` in `base`'s axes (or `seen`'s, when only `seen` is elongated).
    fn grown_over(&self, base: &Footprint, seen: &Footprint) -> Footprint {
        let p = &self.params;
        let yaw_rad =
            if !is_elongated(base, p.elongated_ratio) && is_elongated(seen, p.elongated_ratio) {
                seen.yaw_rad
            } else {
                base.yaw_rad
            };
        canonical(&grown(base, seen, yaw_rad, p.max_axis_difference_rad))
    }

    /// Whether `base` grown over `other` stays compact: always, unless both are elongated and
    /// their axes cross (they are the same only by overlap); then the grown box may cover at most
    /// [`MAX_CROSSING_MERGE_GROWTH`] times the ground the two cover together.
    fn grows_compactly(&self, base: &Footprint, other: &Footprint) -> bool {
        let p = &self.params;
        let crossing = is_elongated(base, p.elongated_ratio)
            && is_elongated(other, p.elongated_ratio)
            && axis_difference_rad(base.yaw_rad, other.yaw_rad) > p.max_axis_difference_rad;
        if !crossing {
            return true;
        }
        let covered_m2 =
            base.area_m2().abs() + other.area_m2().abs() - intersection_area_m2(base, other);
        self.grown_over(base, other).area_m2().abs() <= MAX_CROSSING_MERGE_GROWTH * covered_m2
    }

    /// Merges scaffold `k` (unless rejected) with every scaffold it has come to be the same as,
    /// where one of the two is pending and neither rejected. The survivor is the one an
    /// inspector has decided on, else the lower id.
    fn merge_neighbours(
        &mut self,
        mut k: usize,
        heights: &dyn HeightField,
        changes: &mut Vec<RegistryChange>,
    ) {
        while self.scaffolds[k].status != Status::Rejected {
            let footprint = self.scaffolds[k].footprint;
            let k_pending = self.scaffolds[k].status == Status::Detected;
            // One of the two must be pending; a rejected one takes no part.
            // Two crossing boxes merge only into a box compact in the axes of one of them.
            let Some(j) = self.nearest_same(&footprint, Some(k), |s| {
                (s.status == Status::Detected || (k_pending && s.status != Status::Rejected))
                    && (self.grows_compactly(&footprint, &s.footprint)
                        || self.grows_compactly(&s.footprint, &footprint))
            }) else {
                return;
            };
            let j_pending = self.scaffolds[j].status == Status::Detected;
            let (keep, gone) = if k_pending && (!j_pending || j < k) {
                (j, k)
            } else {
                (k, j)
            };
            let absorbed = self.scaffolds.remove(gone);
            let keep = if gone < keep { keep - 1 } else { keep };
            let absorbed_footprint = absorbed.footprint;
            {
                let s = &mut self.scaffolds[keep];
                s.observations = s.observations.saturating_add(absorbed.observations);
                s.first_seen = s.first_seen.min(absorbed.first_seen);
                s.last_seen = s.last_seen.max(absorbed.last_seen);
                s.score = s.score.max(absorbed.score);
                s.height_m = s.height_m.max(absorbed.height_m);
            }
            let kept_footprint = self.scaffolds[keep].footprint;
            if self.grows_compactly(&kept_footprint, &absorbed_footprint) {
                self.grow(keep, &absorbed_footprint, None, heights);
            } else {
                // Compact only in the absorbed one's axes: the survivor takes them.
                self.scaffolds[keep].footprint = absorbed_footprint;
                self.grow(keep, &kept_footprint, None, heights);
            }
            changes.push(RegistryChange::Merged {
                kept: self.scaffolds[keep].id,
                absorbed: absorbed.id,
            });
            k = keep;
        }
    }

    /// The inspector confirms scaffold `id`. Legal from `Detected` (and a no-op when approved).
    pub fn approve(&mut self, id: u32) -> Result<StatusChange, RegistryError> {
        self.set_status(id, Status::Approved)
    }

    /// The inspector says `id` is no scaffold. Legal from every status; final.
    pub fn reject(&mut self, id: u32) -> Result<StatusChange, RegistryError> {
        self.set_status(id, Status::Rejected)
    }

    /// The robot has scanned `id`. Legal from `Detected` (a mission without an inspector scans
    /// what it finds) and `Approved`.
    pub fn mark_scanned(&mut self, id: u32) -> Result<StatusChange, RegistryError> {
        self.set_status(id, Status::Scanned)
    }

    /// The legal transitions: Detected -> Approved, Rejected, Scanned; Approved -> Rejected,
    /// Scanned; Scanned -> Rejected; Rejected -> none. A status to itself is a no-op; nothing
    /// ever goes back to Detected.
    fn set_status(&mut self, id: u32, to: Status) -> Result<StatusChange, RegistryError> {
        let k = self.index_of(id).ok_or(RegistryError::UnknownId { id })?;
        let from = self.scaffolds[k].status;
        use Status::*;
        let legal = from == to
            || matches!(
                (from, to),
                (Detected, Approved | Rejected | Scanned)
                    | (Approved, Rejected | Scanned)
                    | (Scanned, Rejected)
            );
        if !legal {
            return Err(RegistryError::IllegalTransition { id, from, to });
        }
        self.scaffolds[k].status = to;
        Ok(StatusChange { id, from, to })
    }
}

/// A detection the registry can use: a scaffold with a finite footprint that has area.
fn usable(d: &Detection) -> bool {
    let f = &d.footprint;
    d.class == DetectionClass::Scaffold
        && [f.center_x_m, f.center_y_m, f.length_m, f.depth_m, f.yaw_rad]
            .iter()
            .all(|v| v.is_finite())
        && f.area_m2().abs() > 0.0
}

#[cfg(test)]
#[path = "registry_tests.rs"]
mod tests;
