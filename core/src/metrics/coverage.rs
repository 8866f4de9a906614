//! How much of each ground-truth scaffold's surface a mission's LiDAR saw (issue 5, `coverage`).
//!
//! A scaffold run's surface is the four vertical faces of its footprint, from its base up to its
//! top, cut into square patches of `patch_m`. A face with a building wall right behind it (the
//! point `wall_probe_m` out from its middle lies inside a building's footprint) is left out: no
//! robot can stand there, and the inspector does not ask for it. Every labelled return of one of
//! the run's parts counts for the patch of the face nearest to it (points of the inner standards,
//! seen through the frame, count for the inner face). A patch is covered once `min_returns`
//! returns fell in it over the whole mission; a run's coverage is its covered patches over its
//! patches, a scaffold's is the patch-weighted mean over its runs. See docs/metrics.md. Only
//! evaluation reads this; the mission never does.
//!
//! A face's rectangle is not all scaffold: between a bay's standards, rails and brace there is
//! air, and a partly dismantled run has bays lower than its top. With the simulator's parts at
//! hand ([`CoverageCounter::only_where_built`]) a patch is part of the surface only where the
//! run's material lands in it by the same nearest-face rule as the returns; the air a beam goes
//! through cannot be seen and is not asked for.

use std::collections::HashMap;

use crate::sim::truth::GroundTruth;
use crate::types::Footprint;

/// How coverage is counted.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CoverageParams {
    /// Side of a surface patch. 0.5 m: a quarter of a bay's length and of a lift's height, so a
    /// patch means "this part of the face"; small next to one view's footprint on the face.
    pub patch_m: f64,
    /// Returns a patch needs. 10 in 0.25 m^2 (40 per m^2): the tubes, boards and clamps of the
    /// patch are in the cloud, not just one stray return from far away.
    pub min_returns: u32,
    /// How far out from a face a building wall makes it unscannable. 0.4 m: scaffolds stand
    /// 0.15-0.3 m off the wall they are tied to.
    pub wall_probe_m: f64,
    /// Spacing of the material samples of [`CoverageCounter::only_where_built`]. 0.05 m: a
    /// tube's length in steps of its own diameter.
    pub material_step_m: f64,
    /// Material samples that make a patch part of the surface. 4: 0.2 m of tube (a rail
    /// crossing the patch, not the end of a clamp poking into it).
    pub min_material_samples: u32,
}

impl Default for CoverageParams {
    fn default() -> Self {
        Self {
            patch_m: 0.5,
            min_returns: 10,
            wall_probe_m: 0.4,
            material_step_m: 0.05,
            min_material_samples: 4,
        }
    }
}

/// One vertical face of a run: which side, how many patches along and up, and the count per
/// patch (row-major, `along` fastest); `None` when a wall stands behind it. `built`: which
/// patches hold material (all, until [`CoverageCounter::only_where_built`] says).
#[derive(Debug, Clone, PartialEq)]
struct Face {
    along: usize,
    up: usize,
    counts: Option<Vec<u32>>,
    built: Option<Vec<bool>>,
}

#[derive(Debug, Clone, PartialEq)]
struct RunSurface {
    scaffold_id: u32,
    footprint: Footprint,
    base_m: f64,
    /// +v, -v (the long faces), +u, -u (the ends).
    faces: [Face; 4],
}

/// One scaffold structure's coverage.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ScaffoldCoverage {
    pub scaffold_id: u32,
    pub patches: usize,
    pub covered: usize,
    /// `covered / patches`, 0..1 (1 when no face can be scanned at all).
    pub fraction: f64,
}

/// Counts labelled returns onto the scaffolds' surfaces (see the module doc).
#[derive(Debug, Clone)]
pub struct CoverageCounter {
    params: CoverageParams,
    runs: Vec<RunSurface>,
    run_of_object: HashMap<u32, usize>,
}

impl CoverageCounter {
    /// The surfaces of every scaffold of `truth` for which `include(scaffold_id)` holds.
    pub fn new(
        truth: &GroundTruth,
        params: CoverageParams,
        include: impl Fn(u32) -> bool,
    ) -> CoverageCounter {
        let patch_m = params.patch_m.max(1e-3);
        let cells = |len_m: f64| ((len_m.abs() / patch_m).ceil() as usize).max(1);
        let walls: Vec<Footprint> = truth.buildings.iter().map(|b| b.footprint).collect();
        let mut runs = Vec::new();
        let mut run_of_object = HashMap::new();
        for s in truth.scaffolds.iter().filter(|s| include(s.id)) {
            for run in &s.runs {
                let f = run.footprint;
                let up = cells(run.height_m);
                let (hl, hd) = (0.5 * f.length_m.abs(), 0.5 * f.depth_m.abs());
                let probe = params.wall_probe_m;
                // Face middles pushed out, in the run's axes: +v, -v, +u, -u.
                let outside = [
                    (0.0, hd + probe),
                    (0.0, -hd - probe),
                    (hl + probe, 0.0),
                    (-hl - probe, 0.0),
                ];
                let along = [
                    cells(f.length_m),
                    cells(f.length_m),
                    cells(f.depth_m),
                    cells(f.depth_m),
                ];
                let faces = std::array::from_fn(|k| {
                    let (x, y) = to_map(&f, outside[k].0, outside[k].1);
                    let walled = walls.iter().any(|w| w.contains(x, y, 0.0));
                    Face {
                        along: along[k],
                        up,
                        counts: (!walled).then(|| vec![0; along[k] * up]),
                        built: None,
                    }
                });
                for p in &run.parts {
                    run_of_object.insert(p.object_id, runs.len());
                }
                runs.push(RunSurface {
                    scaffold_id: s.id,
                    footprint: f,
                    base_m: run.base_height_m,
                    faces,
                });
            }
        }
        CoverageCounter {
            params,
            runs,
            run_of_object,
        }
    }

    /// Counts the returns of one labelled cloud (map frame, the simulator's object id of each
    /// point). Points of anything but the included scaffolds are ignored; extra ids or points
    /// beyond the shorter of the two slices are ignored too.
    pub fn add(&mut self, positions_m: &[[f32; 3]], object_ids: &[u32]) {
        for (p, id) in positions_m.iter().zip(object_ids) {
            let p = [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
            let Some((r, k, i)) = self.patch_of(*id, p) else {
                continue;
            };
            if let Some(counts) = self.runs[r].faces[k].counts.as_mut() {
                counts[i] = counts[i].saturating_add(1);
            }
        }
    }

    /// Keeps as surface only the patches where the runs' own parts are (see the module doc):
    /// every part of an included run is sampled every `material_step_m`, each sample goes to
    /// its patch as a return would, and a patch with fewer than `min_material_samples` is air.
    pub fn only_where_built(&mut self, primitives: &[crate::sim::Primitive]) {
        let mut samples: Vec<Vec<Vec<u32>>> = self
            .runs
            .iter()
            .map(|run| run.faces.iter().map(|f| vec![0; f.along * f.up]).collect())
            .collect();
        for prim in primitives {
            if !self.run_of_object.contains_key(&prim.object_id) {
                continue;
            }
            for q in prim.shape.samples(self.params.material_step_m) {
                if let Some((r, k, i)) = self.patch_of(prim.object_id, [q.x, q.y, q.z]) {
                    samples[r][k][i] = samples[r][k][i].saturating_add(1);
                }
            }
        }
        let min = self.params.min_material_samples;
        for (run, per_face) in self.runs.iter_mut().zip(samples) {
            for (face, n) in run.faces.iter_mut().zip(per_face) {
                face.built = Some(n.iter().map(|&c| c >= min).collect());
            }
        }
    }

    /// The run, face and patch a point of object `id` counts for, if `id` is a part of an
    /// included run.
    fn patch_of(&self, id: u32, p: [f64; 3]) -> Option<(usize, usize, usize)> {
        let patch_m = self.params.patch_m.max(1e-3);
        let r = *self.run_of_object.get(&id)?;
        let run = &self.runs[r];
        let f = &run.footprint;
        let (u, v) = f.local(p[0], p[1]);
        let (hl, hd) = (0.5 * f.length_m.abs(), 0.5 * f.depth_m.abs());
        let gaps = [hd - v, v + hd, hl - u, u + hl];
        let k = (0..4)
            .min_by(|&a, &b| gaps[a].total_cmp(&gaps[b]))
            .unwrap_or(0);
        let face = &run.faces[k];
        let s = if k < 2 { u + hl } else { v + hd };
        let h = p[2] - run.base_m;
        let i = ((s / patch_m).floor().max(0.0) as usize).min(face.along - 1);
        let j = ((h / patch_m).floor().max(0.0) as usize).min(face.up - 1);
        Some((r, k, j * face.along + i))
    }

    /// Every included scaffold's coverage, in ground-truth order.
    pub fn report(&self) -> Vec<ScaffoldCoverage> {
        let mut out: Vec<ScaffoldCoverage> = Vec::new();
        for run in &self.runs {
            let (mut patches, mut covered) = (0, 0);
            for face in &run.faces {
                let Some(counts) = face.counts.as_ref() else {
                    continue;
                };
                for (i, &n) in counts.iter().enumerate() {
                    if face.built.as_ref().is_some_and(|b| !b[i]) {
                        continue;
                    }
                    patches += 1;
                    covered += usize::from(n >= self.params.min_returns);
                }
            }
            match out.iter_mut().find(|c| c.scaffold_id == run.scaffold_id) {
                Some(c) => {
                    c.patches += patches;
                    c.covered += covered;
                }
                None => out.push(ScaffoldCoverage {
                    scaffold_id: run.scaffold_id,
                    patches,
                    covered,
                    fraction: 0.0,
                }),
            }
        }
        for c in &mut out {
            c.fraction = if c.patches == 0 {
                1.0
            } else {
                c.covered as f64 / c.patches as f64
            };
        }
        out
    }

    /// Mean of the scaffolds' fractions (1 when there is no scaffold).
    pub fn mean(&self) -> f64 {
        let r = self.report();
        if r.is_empty() {
            return 1.0;
        }
        r.iter().map(|c| c.fraction).sum::<f64>() / r.len() as f64
    }
}

/// A point of `f`'s own axes in the map frame.
fn to_map(f: &Footprint, u: f64, v: f64) -> (f64, f64) {
    let (c, s) = (f.yaw_rad.cos(), f.yaw_rad.sin());
    (f.center_x_m + c * u - s * v, f.center_y_m + s * u + c * v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::truth::{
        BuildingTruth, Cover, PartCounts, PartKind, PartTruth, Region, RunTruth, ScaffoldKind,
        ScaffoldState, ScaffoldTruth, StartTruth,
    };

    /// One 4 m x 1 m run along x at the origin, 2 m tall, parts 7 and 8; a wall behind +v when
    /// `walled`.
    fn truth(walled: bool) -> GroundTruth {
        let run = RunTruth {
            id: 1,
            footprint: Footprint::axis_aligned(-2.0, -0.5, 2.0, 0.5),
            base_height_m: 0.0,
            height_m: 2.0,
            bays: 2,
            bays_deep: 1,
            lifts: 1,
            bay_length_m: 2.0,
            bay_depth_m: 1.0,
            lift_height_m: 2.0,
            part_counts: PartCounts::default(),
            parts: vec![
                PartTruth {
                    kind: PartKind::Standard,
                    object_id: 7,
                },
                PartTruth {
                    kind: PartKind::Ledger,
                    object_id: 8,
                },
            ],
        };
        let buildings = if walled {
            vec![BuildingTruth {
                object_id: 1,
                footprint: Footprint::axis_aligned(-5.0, 0.7, 5.0, 10.0),
                base_height_m: 0.0,
                height_m: 6.0,
                storeys: 2,
            }]
        } else {
            Vec::new()
        };
        GroundTruth {
            format_version: 1,
            generator_version: "test".into(),
            seed: 0,
            region: Region {
                min_x_m: -10.0,
                min_y_m: -10.0,
                max_x_m: 10.0,
                max_y_m: 10.0,
            },
            start: StartTruth {
                x_m: 0.0,
                y_m: -5.0,
                yaw_rad: 0.0,
                clear_radius_m: 1.0,
            },
            scaffolds: vec![ScaffoldTruth {
                id: 3,
                kind: ScaffoldKind::Straight,
                state: ScaffoldState::Complete,
                cover: Cover::None,
                building: walled.then_some(1),
                runs: vec![run],
            }],
            buildings,
            clutter: Vec::new(),
        }
    }

    /// `n` returns on every patch centre of the -v face (y = -0.5), labelled `id`.
    fn front_face(n: usize, id: u32) -> (Vec<[f32; 3]>, Vec<u32>) {
        let mut pts = Vec::new();
        for i in 0..8 {
            for j in 0..4 {
                for _ in 0..n {
                    pts.push([-2.0 + 0.25 + 0.5 * i as f32, -0.5, 0.25 + 0.5 * j as f32]);
                }
            }
        }
        let ids = vec![id; pts.len()];
        (pts, ids)
    }

    #[test]
    fn a_face_seen_densely_is_covered_and_the_others_are_not() {
        let mut c = CoverageCounter::new(&truth(false), CoverageParams::default(), |_| true);
        let (pts, ids) = front_face(10, 7);
        c.add(&pts, &ids);
        let r = c.report();
        assert_eq!(r.len(), 1);
        // Faces: 2 x (8 x 4) long + 2 x (2 x 4) ends = 80 patches; the front's 32 are covered.
        assert_eq!(r[0].patches, 80);
        assert_eq!(r[0].covered, 32);
        assert!((c.mean() - 0.4).abs() < 1e-12);
    }

    #[test]
    fn sparse_returns_and_other_objects_do_not_count() {
        let mut c = CoverageCounter::new(&truth(false), CoverageParams::default(), |_| true);
        let (pts, ids) = front_face(9, 8);
        c.add(&pts, &ids);
        let (pts, ids) = front_face(50, 99);
        c.add(&pts, &ids);
        assert_eq!(c.report()[0].covered, 0);
    }

    #[test]
    fn a_face_against_a_wall_is_not_part_of_the_surface() {
        let mut c = CoverageCounter::new(&truth(true), CoverageParams::default(), |_| true);
        let (pts, ids) = front_face(10, 7);
        c.add(&pts, &ids);
        let r = c.report();
        assert_eq!(r[0].patches, 48);
        assert_eq!(r[0].covered, 32);
    }

    #[test]
    fn with_the_parts_known_only_patches_holding_material_are_surface() {
        use crate::sim::{Material, Primitive, Shape};
        use nalgebra::Point3;
        // A standard at the front-left corner (part 7) and a rail along the front at 1 m
        // (part 8); a tube of someone else's (id 99) across the back is not this run's.
        let tube = |a: [f64; 3], b: [f64; 3], id| Primitive {
            shape: Shape::tube(Point3::from(a), Point3::from(b), 0.024),
            material: Material::Steel,
            object_id: id,
        };
        let parts = [
            tube([-2.0, -0.5, 0.0], [-2.0, -0.5, 2.0], 7),
            tube([-2.0, -0.5, 1.0], [2.0, -0.5, 1.0], 8),
            tube([-2.0, 0.5, 1.7], [2.0, 0.5, 1.7], 99),
        ];
        let mut c = CoverageCounter::new(&truth(false), CoverageParams::default(), |_| true);
        c.only_where_built(&parts);
        let (pts, ids) = front_face(10, 7);
        c.add(&pts, &ids);
        let r = c.report();
        // The rail's row (8 patches) and the standard's column (4, one shared): 11 patches,
        // all seen; the air of the front and the three bare faces are not asked for.
        assert_eq!(r[0].patches, 11);
        assert_eq!(r[0].covered, 11);
        assert_eq!(c.mean(), 1.0);
    }

    #[test]
    fn excluded_scaffolds_are_not_reported() {
        let c = CoverageCounter::new(&truth(false), CoverageParams::default(), |id| id != 3);
        assert!(c.report().is_empty());
        assert_eq!(c.mean(), 1.0);
    }
}
