//! Scaffolds built from their real parts: standards, ledgers, transoms, deck boards, diagonal
//! braces, toe boards, guardrails, and netting or sheeting panels on the outer face.
//!
//! Owns turning a laid-out structure ([`ScaffoldSpec`]: runs with bays, lifts, state and cover)
//! into primitives with one object id per part, and its [`ScaffoldTruth`]. It does not choose
//! where scaffolds go (`layout`, `demo`).
//!
//! A run's frame: x along the run from its start, y across from the outer line of standards
//! (y = 0) to the inner line (y = depth), z up. The outer face (braces, toe boards, covers) is on
//! the right of the run's heading; a building, if any, on the left. Lifts are level, measured
//! from the run's base (the highest ground under its standards); standards reach down to the
//! ground (base jacks). Level 0 is a kicker lift of ledgers and transoms 0.15 m above the base;
//! levels 1..=lifts are decked, with guardrails at +0.5 m and +1.0 m and a toe board.

use nalgebra::{Point3, Vector3};
use rand::{Rng, RngExt};

use super::config::ScaffoldConfig;
use super::ground::Ground;
use super::shapes::Shape;
use super::site::Assembly;
use super::truth::{
    Cover, Footprint, PartCounts, PartKind, PartTruth, RunTruth, ScaffoldKind, ScaffoldState,
    ScaffoldTruth,
};
use super::{Material, ObjectClass};

const KICKER_M: f64 = 0.15;
const RAIL_HEIGHTS_M: [f64; 2] = [0.5, 1.0];
/// How far the standards rise above the top lift (for its guardrails).
const STANDARD_TOP_M: f64 = 1.0;
const COVER_OFFSET_M: f64 = 0.12;
const COVER_THICKNESS_M: f64 = 0.004;

/// One straight run, laid out.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Where the outer line of standards starts (x, y), map frame.
    pub origin: (f64, f64),
    /// Heading of the run.
    pub yaw_rad: f64,
    pub bays: u32,
    pub bay_length_m: f64,
    pub bays_deep: u32,
    pub bay_depth_m: f64,
    pub lifts: u32,
    pub lift_height_m: f64,
    /// No building on the inner side: guardrails and toe boards on both long faces.
    pub inner_open: bool,
    /// The run's start and end are free ends (end guardrails), not joined to another run.
    pub start_open: bool,
    pub end_open: bool,
    /// Braced on all four faces (towers), not only the outer one.
    pub brace_all_faces: bool,
}

impl RunSpec {
    pub fn length_m(&self) -> f64 {
        self.bays as f64 * self.bay_length_m
    }

    pub fn depth_m(&self) -> f64 {
        self.bays_deep as f64 * self.bay_depth_m
    }

    /// Map position of a point given in the run's frame.
    pub fn to_map(&self, x: f64, y: f64) -> (f64, f64) {
        let (c, s) = (self.yaw_rad.cos(), self.yaw_rad.sin());
        (self.origin.0 + c * x - s * y, self.origin.1 + s * x + c * y)
    }

    /// The rectangle the run stands on, grown by `margin_m` (centre lines of the standards, so
    /// add the tube and cover offsets to `margin_m` for the true outer edges).
    pub fn rect(&self, margin_m: f64) -> Footprint {
        let (cx, cy) = self.to_map(self.length_m() * 0.5, self.depth_m() * 0.5);
        Footprint {
            center_x_m: cx,
            center_y_m: cy,
            length_m: self.length_m() + 2.0 * margin_m,
            depth_m: self.depth_m() + 2.0 * margin_m,
            yaw_rad: self.yaw_rad,
        }
    }
}

/// One scaffold structure, laid out.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaffoldSpec {
    pub kind: ScaffoldKind,
    pub state: ScaffoldState,
    pub cover: Cover,
    /// The building it stands against, as an index into the site's buildings.
    pub building: Option<usize>,
    pub runs: Vec<RunSpec>,
}

/// Which lifts of each bay stand, and what they carry.
struct BayPlan {
    /// Levels 1..=top[i] stand in bay i.
    top: Vec<u32>,
    /// Whether level k of bay i is decked (index [i][k], k = 0 unused).
    decked: Vec<Vec<bool>>,
    /// Whether level k of bay i has its guardrails and toe boards.
    guarded: Vec<Vec<bool>>,
    braced: Vec<bool>,
}

/// Draws which parts a run of this state has. `stepped` marks the run where an erection or
/// dismantling front is (the last run of a structure).
fn plan_bays<R: Rng>(
    run: &RunSpec,
    state: ScaffoldState,
    stepped: bool,
    every: u32,
    rng: &mut R,
) -> BayPlan {
    let nb = run.bays as usize;
    let nl = run.lifts;
    let mut top = vec![nl; nb];
    let mut decked = vec![vec![true; nl as usize + 1]; nb];
    let mut guarded = vec![vec![true; nl as usize + 1]; nb];
    let mut braced: Vec<bool> = (0..nb)
        .map(|i| i == 0 || i + 1 == nb || (i as u32).is_multiple_of(every))
        .collect();
    match state {
        ScaffoldState::Complete => {}
        ScaffoldState::PartlyErected if stepped => {
            // A staircase down towards the erection front at the run's end; the top level of
            // each stepped bay is bare (ledgers and transoms only), its braces not yet fitted.
            // At least one bay keeps the full height.
            let steps = rng.random_range(1..=nb.saturating_sub(1).min(nl as usize).max(1));
            let front = nb - steps;
            for i in front..nb {
                top[i] = nl.saturating_sub((i - front) as u32 + 1).max(1);
                let t = top[i] as usize;
                decked[i][t] = false;
                guarded[i][t] = false;
                braced[i] = false;
            }
        }
        ScaffoldState::PartlyErected => {}
        ScaffoldState::PartlyDismantled => {
            // Bay 0 keeps the full height.
            let from = rng.random_range(1..nb.max(2));
            let drop = rng.random_range(1..=nl.saturating_sub(1).max(1));
            for i in 0..nb {
                if stepped && i >= from {
                    top[i] = nl.saturating_sub(drop).max(1);
                }
                for k in 2..=nl as usize {
                    if rng.random_bool(0.3) {
                        decked[i][k] = false;
                    }
                    if !decked[i][k] || rng.random_bool(0.3) {
                        guarded[i][k] = false;
                    }
                }
                if rng.random_bool(0.5) {
                    braced[i] = false;
                }
            }
        }
    }
    BayPlan {
        top,
        decked,
        guarded,
        braced,
    }
}

/// Puts the parts of one run into the assembly, in the run's frame.
struct RunBuilder<'a> {
    run: &'a RunSpec,
    scaffold_id: u32,
    run_id: u32,
    asm: &'a mut Assembly,
    parts: Vec<PartTruth>,
    counts: PartCounts,
    local_min: Vector3<f64>,
    local_max: Vector3<f64>,
}

impl RunBuilder<'_> {
    fn point(&mut self, x: f64, y: f64, z: f64, grow_m: f64) -> Point3<f64> {
        let g = Vector3::repeat(grow_m);
        self.local_min = self.local_min.inf(&(Vector3::new(x, y, z) - g));
        self.local_max = self.local_max.sup(&(Vector3::new(x, y, z) + g));
        let (mx, my) = self.run.to_map(x, y);
        Point3::new(mx, my, z)
    }

    fn new_part(&mut self, kind: PartKind) -> u32 {
        let class = match kind {
            PartKind::Netting | PartKind::Sheeting => ObjectClass::ScaffoldCover,
            _ => ObjectClass::Scaffold,
        };
        let id = self
            .asm
            .object(class, Some(self.scaffold_id), Some(self.run_id));
        self.parts.push(PartTruth {
            kind,
            object_id: id,
        });
        self.counts.add(kind);
        id
    }

    fn tube(&mut self, kind: PartKind, a: [f64; 3], b: [f64; 3], radius_m: f64) {
        let pa = self.point(a[0], a[1], a[2], radius_m);
        let pb = self.point(b[0], b[1], b[2], radius_m);
        let id = self.new_part(kind);
        self.asm
            .add(Shape::tube(pa, pb, radius_m), Material::Steel, id);
    }

    /// A box with edges along the run's axes, given by its local min and max corners.
    fn board(&mut self, kind: PartKind, min: [f64; 3], max: [f64; 3], material: Material) {
        self.point(min[0], min[1], min[2], 0.0);
        self.point(max[0], max[1], max[2], 0.0);
        let c = [0, 1, 2].map(|i| 0.5 * (min[i] + max[i]));
        let center = self.run.to_map(c[0], c[1]);
        let half = Vector3::new(
            0.5 * (max[0] - min[0]),
            0.5 * (max[1] - min[1]),
            0.5 * (max[2] - min[2]),
        );
        let id = self.new_part(kind);
        self.asm.add(
            Shape::yaw_box(
                Point3::new(center.0, center.1, c[2]),
                self.run.yaw_rad,
                half,
            ),
            material,
            id,
        );
    }
}

/// Builds a structure's runs; the run ids are taken from the assembly. `building_object` is
/// the object id of `spec.building`.
#[allow(clippy::too_many_arguments)]
pub fn build_scaffold<R: Rng>(
    spec: &ScaffoldSpec,
    scaffold_id: u32,
    building_object: Option<u32>,
    config: &ScaffoldConfig,
    ground: &Ground,
    rng: &mut R,
    asm: &mut Assembly,
) -> ScaffoldTruth {
    let covered = match spec.cover {
        Cover::None => None,
        Cover::Netting => Some((PartKind::Netting, Material::Netting)),
        Cover::Sheeting => Some((PartKind::Sheeting, Material::Sheeting)),
    };
    let [f_lo, f_hi] = config.covered_bays_fraction;
    let cover_fraction = if f_hi > f_lo {
        rng.random_range(f_lo..=f_hi)
    } else {
        f_lo
    };
    let n_runs = spec.runs.len();
    let runs = spec
        .runs
        .iter()
        .enumerate()
        .map(|(index, run)| {
            let run_id = asm.next_run_id();
            let plan = plan_bays(
                run,
                spec.state,
                index + 1 == n_runs,
                config.brace_every_bays.max(1),
                rng,
            );
            let covered_bays = covered.map(|c| (c, cover_range(run.bays, cover_fraction, rng)));
            build_run(
                run,
                &plan,
                scaffold_id,
                run_id,
                config,
                ground,
                covered_bays,
                asm,
            )
        })
        .collect();
    ScaffoldTruth {
        id: scaffold_id,
        kind: spec.kind,
        state: spec.state,
        cover: spec.cover,
        building: building_object,
        runs,
    }
}

/// A contiguous range of bays holding about `fraction` of them.
fn cover_range<R: Rng>(bays: u32, fraction: f64, rng: &mut R) -> std::ops::Range<u32> {
    let n = ((bays as f64 * fraction).round() as u32).clamp(1, bays.max(1));
    let start = rng.random_range(0..=bays.saturating_sub(n));
    start..start + n
}

#[allow(clippy::too_many_arguments)]
fn build_run(
    run: &RunSpec,
    plan: &BayPlan,
    scaffold_id: u32,
    run_id: u32,
    config: &ScaffoldConfig,
    ground: &Ground,
    cover: Option<((PartKind, Material), std::ops::Range<u32>)>,
    asm: &mut Assembly,
) -> RunTruth {
    let r = config.tube_diameter_m * 0.5;
    let (nb, nd) = (run.bays as usize, run.bays_deep as usize);
    let (bl, bd, lh) = (run.bay_length_m, run.bay_depth_m, run.lift_height_m);
    let xs: Vec<f64> = (0..=nb).map(|i| i as f64 * bl).collect();
    let ys: Vec<f64> = (0..=nd).map(|j| j as f64 * bd).collect();
    let feet: Vec<Vec<f64>> = xs
        .iter()
        .map(|&x| {
            ys.iter()
                .map(|&y| {
                    let (mx, my) = run.to_map(x, y);
                    ground.height_at(mx, my)
                })
                .collect()
        })
        .collect();
    let base = feet
        .iter()
        .flatten()
        .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    let level = |k: u32| {
        if k == 0 {
            base + KICKER_M
        } else {
            base + k as f64 * lh
        }
    };
    // Standards at bay boundary i carry the higher of the bays beside it.
    let column_top: Vec<u32> = (0..=nb)
        .map(|i| plan.top[i.saturating_sub(1).min(nb - 1)].max(plan.top[i.min(nb - 1)]))
        .collect();

    let mut b = RunBuilder {
        run,
        scaffold_id,
        run_id,
        asm,
        parts: Vec::new(),
        counts: PartCounts::default(),
        local_min: Vector3::repeat(f64::INFINITY),
        local_max: Vector3::repeat(f64::NEG_INFINITY),
    };
    for (i, &x) in xs.iter().enumerate() {
        let top = base + column_top[i] as f64 * lh + STANDARD_TOP_M;
        for (j, &y) in ys.iter().enumerate() {
            b.tube(PartKind::Standard, [x, y, feet[i][j]], [x, y, top], r);
        }
    }
    for i in 0..nb {
        for k in 0..=plan.top[i] {
            for &y in &ys {
                b.tube(
                    PartKind::Ledger,
                    [xs[i], y, level(k)],
                    [xs[i + 1], y, level(k)],
                    r,
                );
            }
        }
    }
    // Transoms sit on the ledgers; deck boards sit on the transoms.
    let transom_z = |k: u32| level(k) + 2.0 * r;
    for (i, &x) in xs.iter().enumerate() {
        for k in 0..=column_top[i] {
            for j in 0..nd {
                b.tube(
                    PartKind::Transom,
                    [x, ys[j], transom_z(k)],
                    [x, ys[j + 1], transom_z(k)],
                    r,
                );
            }
        }
    }
    let boards = ((bd / config.deck_board_width_m) - 1e-9).ceil().max(1.0) as usize;
    let board_w = bd / boards as f64;
    let deck_bottom = |k: u32| transom_z(k) + r;
    let deck_top = |k: u32| deck_bottom(k) + config.deck_thickness_m;
    let toe_t = 0.03;
    let mut long_faces = vec![(0.0, -(r + toe_t))];
    if run.inner_open {
        long_faces.push((ys[nd], ys[nd] + r));
    }
    for i in 0..nb {
        for k in 1..=plan.top[i] {
            let ku = k as usize;
            if plan.decked[i][ku] {
                for &y in ys.iter().take(nd) {
                    for n in 0..boards {
                        let y0 = y + n as f64 * board_w + 0.005;
                        let min = [xs[i] + 0.02, y0, deck_bottom(k)];
                        let max = [xs[i + 1] - 0.02, y0 + board_w - 0.01, deck_top(k)];
                        b.board(PartKind::Deck, min, max, Material::Timber);
                    }
                }
            }
            if plan.decked[i][ku] && plan.guarded[i][ku] {
                for &(y_line, y_toe) in &long_faces {
                    let (x0, x1) = (xs[i] + r, xs[i + 1] - r);
                    b.board(
                        PartKind::ToeBoard,
                        [x0, y_toe, deck_top(k)],
                        [x1, y_toe + toe_t, deck_top(k) + config.toe_board_height_m],
                        Material::Timber,
                    );
                    for rail in RAIL_HEIGHTS_M {
                        b.tube(
                            PartKind::Ledger,
                            [xs[i], y_line, level(k) + rail],
                            [xs[i + 1], y_line, level(k) + rail],
                            r,
                        );
                    }
                }
            }
        }
    }
    // End guardrails across the free ends.
    for (open, i, x) in [(run.start_open, 0, xs[0]), (run.end_open, nb - 1, xs[nb])] {
        if !open {
            continue;
        }
        for k in 1..=plan.top[i] {
            if plan.decked[i][k as usize] && plan.guarded[i][k as usize] {
                for rail in RAIL_HEIGHTS_M {
                    b.tube(
                        PartKind::Transom,
                        [x, ys[0], level(k) + rail],
                        [x, ys[nd], level(k) + rail],
                        r,
                    );
                }
            }
        }
    }
    // Diagonal braces, zig-zag up the braced bays, just outside the face they brace.
    let brace = |b: &mut RunBuilder,
                 u0: [f64; 2],
                 u1: [f64; 2],
                 top: u32,
                 flip: bool,
                 along_x: bool,
                 offset: f64| {
        for k in 0..top {
            let (za, zb) = (level(k), level(k + 1));
            let (p, q) = if (k % 2 == 0) ^ flip {
                (u0, u1)
            } else {
                (u1, u0)
            };
            let (a, c) = if along_x {
                ([p[0], offset, za], [q[0], offset, zb])
            } else {
                ([offset, p[1], za], [offset, q[1], zb])
            };
            b.tube(PartKind::Brace, a, c, r);
        }
    };
    for i in 0..nb {
        if plan.braced[i] {
            let top = plan.top[i];
            brace(
                &mut b,
                [xs[i], 0.0],
                [xs[i + 1], 0.0],
                top,
                i % 2 == 1,
                true,
                -2.0 * r,
            );
            if run.brace_all_faces {
                brace(
                    &mut b,
                    [xs[i], 0.0],
                    [xs[i + 1], 0.0],
                    top,
                    i % 2 == 0,
                    true,
                    ys[nd] + 2.0 * r,
                );
            }
        }
    }
    if run.brace_all_faces {
        for j in 0..nd {
            brace(
                &mut b,
                [0.0, ys[j]],
                [0.0, ys[j + 1]],
                plan.top[0],
                j % 2 == 1,
                false,
                -2.0 * r,
            );
            brace(
                &mut b,
                [0.0, ys[j]],
                [0.0, ys[j + 1]],
                plan.top[nb - 1],
                j % 2 == 0,
                false,
                xs[nb] + 2.0 * r,
            );
        }
    }
    // Netting or sheeting: one panel per covered bay, from the base to the bay's top rail.
    if let Some(((kind, material), bays)) = cover {
        for i in bays {
            let i = i as usize;
            let top = base + plan.top[i] as f64 * lh + STANDARD_TOP_M;
            let y1 = -COVER_OFFSET_M;
            b.board(
                kind,
                [xs[i], y1 - COVER_THICKNESS_M, base],
                [xs[i + 1], y1, top],
                material,
            );
        }
    }

    let (lo, hi) = (b.local_min, b.local_max);
    let (cx, cy) = run.to_map(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y));
    let footprint = Footprint {
        center_x_m: cx,
        center_y_m: cy,
        length_m: hi.x - lo.x,
        depth_m: hi.y - lo.y,
        yaw_rad: run.yaw_rad,
    };
    RunTruth {
        id: run_id,
        footprint,
        base_height_m: base,
        height_m: hi.z - base,
        bays: run.bays,
        bays_deep: run.bays_deep,
        lifts: plan.top.iter().copied().max().unwrap_or(0),
        bay_length_m: bl,
        bay_depth_m: bd,
        lift_height_m: lh,
        part_counts: b.counts,
        parts: b.parts,
    }
}

/// Outward margin of a run's parts beyond its standards' centre-line rectangle.
pub fn run_margin_m(config: &ScaffoldConfig) -> f64 {
    COVER_OFFSET_M + COVER_THICKNESS_M + config.tube_diameter_m
}

#[cfg(test)]
mod tests;
