//! Where things go on a generated site: buildings, then scaffolds (against building faces,
//! round building corners, or free-standing), then clutter, each placed by rejection sampling.
//!
//! Owns the placement rules: everything inside the region of interest (with a walkable margin
//! at its edge), outside the clear disc round the start, and at least `walkable_gap_m` from
//! everything else (`scaffolds.min_spacing_m` between scaffolds). A scaffold against a building
//! is exempt from the gap to that building only. Every footprint is convex (an L is two touching
//! rectangles of one structure) and the gaps keep their inflated outlines apart, so the free
//! ground is connected and a robot dog can walk from the start to every scaffold.
//! It does not build anything (`scaffold`, `building`, `clutter` do).

use std::f64::consts::{FRAC_PI_2, PI};

use rand::{Rng, RngExt};

use super::building::BuildingSpec;
use super::clutter::{ClutterKind, ClutterSpec};
use super::config::{ScaffoldConfig, SiteConfig};
use super::scaffold::{RunSpec, ScaffoldSpec, run_margin_m};
use super::truth::{Cover, Footprint, ScaffoldKind, ScaffoldState};

/// Gap between the two runs of an L, metres (couplers, not a walkway).
const RUN_JOINT_M: f64 = 0.05;
const TRIES: usize = 80;

/// What goes where.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Layout {
    pub buildings: Vec<BuildingSpec>,
    pub scaffolds: Vec<ScaffoldSpec>,
    pub clutter: Vec<ClutterSpec>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Owner {
    Building(usize),
    Scaffold,
    Clutter,
}

/// Footprints placed so far and the rules for the next one.
struct Occupancy<'a> {
    config: &'a SiteConfig,
    placed: Vec<(Footprint, Owner)>,
}

impl Occupancy<'_> {
    /// Whether all `rects` (one object) fit; `own_building` is the building it may touch.
    fn fits(&self, rects: &[Footprint], owner: Owner, own_building: Option<usize>) -> bool {
        let half = self.config.region_size_m * 0.5 - self.config.walkable_gap_m;
        let gap = self.config.walkable_gap_m;
        rects.iter().all(|r| {
            let inside = r
                .corners()
                .iter()
                .all(|&(x, y)| x.abs() <= half && y.abs() <= half);
            inside
                && distance_to_point(r, 0.0, 0.0) >= self.config.start_clear_radius_m
                && self.placed.iter().all(|(other, other_owner)| {
                    let needed = match (owner, *other_owner) {
                        (Owner::Scaffold, Owner::Building(b)) if Some(b) == own_building => 0.0,
                        (Owner::Scaffold, Owner::Scaffold) => {
                            gap.max(self.config.scaffolds.min_spacing_m)
                        }
                        _ => gap,
                    };
                    !overlap(r, other, needed)
                })
        })
    }
}

/// Lays out a site: `rng` is used in a fixed order, so the same seed gives the same layout.
pub fn plan<R: Rng>(config: &SiteConfig, rng: &mut R) -> Layout {
    let mut occupancy = Occupancy {
        config,
        placed: Vec::new(),
    };
    let mut layout = Layout::default();
    place_buildings(config, rng, &mut occupancy, &mut layout);
    let [lo, hi] = config.scaffolds.count;
    let wanted = rng.random_range(lo..=hi);
    for _ in 0..wanted {
        for attempt in 0..TRIES {
            let kind = pick_kind(&config.scaffolds, !layout.buildings.is_empty(), rng);
            let Some(spec) = sample_scaffold(config, kind, &layout.buildings, attempt, rng) else {
                continue;
            };
            let rects: Vec<Footprint> = spec
                .runs
                .iter()
                .map(|r| r.rect(run_margin_m(&config.scaffolds)))
                .collect();
            if occupancy.fits(&rects, Owner::Scaffold, spec.building) {
                occupancy
                    .placed
                    .extend(rects.into_iter().map(|r| (r, Owner::Scaffold)));
                layout.scaffolds.push(spec);
                break;
            }
        }
    }
    let [lo, hi] = config.clutter.count;
    let wanted = rng.random_range(lo..=hi);
    let weights = config.clutter.weights.as_array();
    let half = config.region_size_m * 0.5;
    for _ in 0..wanted {
        let kind = ClutterKind::ALL[pick(&weights, rng)];
        let mut spec = ClutterSpec::sample(kind, rng);
        for _ in 0..TRIES {
            spec.center = (rng.random_range(-half..half), rng.random_range(-half..half));
            spec.yaw_rad = rng.random_range(-PI..PI);
            let rect = spec.footprint();
            if occupancy.fits(&[rect], Owner::Clutter, None) {
                occupancy.placed.push((rect, Owner::Clutter));
                layout.clutter.push(spec);
                break;
            }
        }
    }
    layout
}

/// The placement rules a finished layout breaks, one line each (empty when it keeps them all);
/// for hand-made layouts such as the demo. Buildings are checked without room round them.
pub fn violations(config: &SiteConfig, layout: &Layout) -> Vec<String> {
    let mut occupancy = Occupancy {
        config,
        placed: Vec::new(),
    };
    let mut out = Vec::new();
    for (i, b) in layout.buildings.iter().enumerate() {
        if !occupancy.fits(&[b.footprint()], Owner::Building(i), None) {
            out.push(format!("building {i} at {:?}", b.center));
        }
        occupancy.placed.push((b.footprint(), Owner::Building(i)));
    }
    for (i, s) in layout.scaffolds.iter().enumerate() {
        let rects: Vec<Footprint> = s
            .runs
            .iter()
            .map(|r| r.rect(run_margin_m(&config.scaffolds)))
            .collect();
        if !occupancy.fits(&rects, Owner::Scaffold, s.building) {
            out.push(format!("scaffold {i} at {:?}", s.runs[0].origin));
        }
        occupancy
            .placed
            .extend(rects.into_iter().map(|r| (r, Owner::Scaffold)));
    }
    for c in &layout.clutter {
        if !occupancy.fits(&[c.footprint()], Owner::Clutter, None) {
            out.push(format!("{} at {:?}", c.kind.name(), c.center));
        }
        occupancy.placed.push((c.footprint(), Owner::Clutter));
    }
    out
}

fn place_buildings<R: Rng>(
    config: &SiteConfig,
    rng: &mut R,
    occupancy: &mut Occupancy,
    layout: &mut Layout,
) {
    let b = &config.buildings;
    let s = &config.scaffolds;
    // Room round a building for a scaffold against it and a walkway past that.
    let aura = s.wall_gap_m
        + s.bays_deep[1] as f64 * s.bay_depth_m[1]
        + run_margin_m(s)
        + config.walkable_gap_m;
    let wanted = rng.random_range(b.count[0]..=b.count[1]);
    let half = config.region_size_m * 0.5;
    for _ in 0..wanted {
        for _ in 0..TRIES {
            let (l, w) = (
                rng.random_range(b.length_m[0]..=b.length_m[1]),
                rng.random_range(b.width_m[0]..=b.width_m[1]),
            );
            let spec = BuildingSpec {
                center: (rng.random_range(-half..half), rng.random_range(-half..half)),
                yaw_rad: rng.random_range(0.0..PI),
                length_m: l.max(w),
                width_m: l.min(w),
                height_m: rng.random_range(b.height_m[0]..=b.height_m[1]),
            };
            let mut with_aura = spec.footprint();
            with_aura.length_m += 2.0 * aura;
            with_aura.depth_m += 2.0 * aura;
            if occupancy.fits(&[with_aura], Owner::Building(layout.buildings.len()), None) {
                occupancy
                    .placed
                    .push((spec.footprint(), Owner::Building(layout.buildings.len())));
                layout.buildings.push(spec);
                break;
            }
        }
    }
}

/// Index drawn with probability proportional to its weight.
pub fn pick<R: Rng>(weights: &[f64], rng: &mut R) -> usize {
    let total: f64 = weights.iter().sum();
    let mut x = rng.random_range(0.0..total.max(f64::MIN_POSITIVE));
    for (i, w) in weights.iter().enumerate() {
        if x < *w {
            return i;
        }
        x -= w;
    }
    weights.iter().rposition(|w| *w > 0.0).unwrap_or(0)
}

fn pick_kind<R: Rng>(config: &ScaffoldConfig, have_building: bool, rng: &mut R) -> ScaffoldKind {
    let k = &config.kind_weights;
    let corner = if have_building { k.corner_wrap } else { 0.0 };
    let weights = [k.straight, k.l_shape, corner, k.tower];
    if weights.iter().sum::<f64>() <= 0.0 {
        return ScaffoldKind::Straight;
    }
    [
        ScaffoldKind::Straight,
        ScaffoldKind::LShape,
        ScaffoldKind::CornerWrap,
        ScaffoldKind::Tower,
    ][pick(&weights, rng)]
}

/// Bay and lift sizes shared by a structure's runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub bay_length_m: f64,
    pub bays_deep: u32,
    pub bay_depth_m: f64,
    pub lift_height_m: f64,
    pub lifts: u32,
}

fn uniform<R: Rng>(r: [f64; 2], rng: &mut R) -> f64 {
    if r[1] > r[0] {
        rng.random_range(r[0]..=r[1])
    } else {
        r[0]
    }
}

/// Draws bay sizes and a number of lifts whose top (lifts x lift + 1 m of guardrail) lies in
/// the height range and at most `max_top_m`.
fn sample_grid<R: Rng>(
    s: &ScaffoldConfig,
    bay_range: [f64; 2],
    max_top_m: f64,
    rng: &mut R,
) -> Grid {
    let bay_length_m = uniform(bay_range, rng);
    let bays_deep = rng.random_range(s.bays_deep[0]..=s.bays_deep[1]);
    let bay_depth_m = uniform(s.bay_depth_m, rng);
    let lift = uniform(s.lift_height_m, rng);
    let top_max = s.height_m[1].min(max_top_m.max(s.height_m[0]));
    let lo = ((s.height_m[0] - 1.0) / lift).ceil().max(1.0) as u32;
    let hi = (((top_max - 1.0) / lift).floor() as u32).max(lo);
    let lifts = rng.random_range(lo..=hi);
    Grid {
        bay_length_m,
        bays_deep,
        bay_depth_m,
        lift_height_m: lift,
        lifts,
    }
}

/// Number of bays for a run of length in the config's range, at most `max_length_m`.
fn sample_bays<R: Rng>(
    s: &ScaffoldConfig,
    bay_m: f64,
    max_length_m: f64,
    rng: &mut R,
) -> Option<u32> {
    let lo = ((s.length_m[0] / bay_m) - 1e-9).ceil().max(1.0) as u32;
    let hi = ((s.length_m[1].min(max_length_m) / bay_m) + 1e-9).floor() as u32;
    (hi >= lo).then(|| rng.random_range(lo..=hi))
}

/// A run with free ends; `inner_open` when no building stands on its inner side.
pub fn run(origin: (f64, f64), yaw_rad: f64, bays: u32, g: &Grid, inner_open: bool) -> RunSpec {
    RunSpec {
        origin,
        yaw_rad,
        bays,
        bay_length_m: g.bay_length_m,
        bays_deep: g.bays_deep,
        bay_depth_m: g.bay_depth_m,
        lifts: g.lifts,
        lift_height_m: g.lift_height_m,
        inner_open,
        start_open: true,
        end_open: true,
        brace_all_faces: false,
    }
}

/// The second run of an L: from the first run's end, turning left, its inner face towards
/// the corner.
pub fn return_run(first: &mut RunSpec, bays: u32, g: &Grid, inner_open: bool) -> RunSpec {
    first.end_open = false;
    let origin = first.to_map(first.length_m(), first.depth_m() + RUN_JOINT_M);
    let mut second = run(origin, first.yaw_rad + FRAC_PI_2, bays, g, inner_open);
    second.start_open = false;
    second
}

/// One building face seen from outside: heading along it with the building on the left.
struct Face {
    /// Map point where the face starts and its heading.
    start: (f64, f64),
    yaw_rad: f64,
    length_m: f64,
    /// Length of the next face (round the corner at this face's end).
    next_length_m: f64,
}

fn face(b: &BuildingSpec, k: usize) -> Face {
    let (along, across, next) = if k.is_multiple_of(2) {
        (b.length_m, b.width_m, b.width_m)
    } else {
        (b.width_m, b.length_m, b.length_m)
    };
    let yaw = b.yaw_rad + k as f64 * FRAC_PI_2;
    let (c, s) = (yaw.cos(), yaw.sin());
    // Face start: back half the length along the heading, out half the depth to the right.
    let (u, v) = (-0.5 * along, -0.5 * across);
    Face {
        start: (b.center.0 + c * u - s * v, b.center.1 + s * u + c * v),
        yaw_rad: yaw,
        length_m: along,
        next_length_m: next,
    }
}

fn offset(p: (f64, f64), yaw: f64, along: f64, left: f64) -> (f64, f64) {
    let (c, s) = (yaw.cos(), yaw.sin());
    (p.0 + c * along - s * left, p.1 + s * along + c * left)
}

/// A run against face `k` of a building (0: the face along +x of the building frame at -y,
/// then counter-clockwise), starting `along_m` from the face's start, `gap_m` off the wall.
pub fn face_run(
    b: &BuildingSpec,
    k: usize,
    along_m: f64,
    bays: u32,
    g: &Grid,
    gap_m: f64,
) -> RunSpec {
    let f = face(b, k);
    let depth = g.bays_deep as f64 * g.bay_depth_m;
    run(
        offset(f.start, f.yaw_rad, along_m, -gap_m - depth),
        f.yaw_rad,
        bays,
        g,
        false,
    )
}

/// Two runs wrapped round the corner at the end of face `k`: the first ends past the corner,
/// level with the second run's outer line; the second runs along the next face.
pub fn corner_wrap_runs(
    b: &BuildingSpec,
    k: usize,
    bays_a: u32,
    bays_b: u32,
    g: &Grid,
    gap_m: f64,
) -> [RunSpec; 2] {
    let f = face(b, k);
    let depth = g.bays_deep as f64 * g.bay_depth_m;
    let end = f.length_m + gap_m + depth;
    let mut a = face_run(b, k, end - bays_a as f64 * g.bay_length_m, bays_a, g, gap_m);
    let second = return_run(&mut a, bays_b, g, false);
    [a, second]
}

/// A free-standing L: the second run turns left at the first one's end.
pub fn l_shape_runs(
    origin: (f64, f64),
    yaw_rad: f64,
    bays_a: u32,
    bays_b: u32,
    g: &Grid,
) -> [RunSpec; 2] {
    let mut a = run(origin, yaw_rad, bays_a, g, true);
    let second = return_run(&mut a, bays_b, g, true);
    [a, second]
}

/// A free-standing tower of two bays, open and braced on all faces.
pub fn tower_run(origin: (f64, f64), yaw_rad: f64, g: &Grid) -> RunSpec {
    let mut tower = run(origin, yaw_rad, 2, g, true);
    tower.brace_all_faces = true;
    tower
}

fn sample_scaffold<R: Rng>(
    config: &SiteConfig,
    kind: ScaffoldKind,
    buildings: &[BuildingSpec],
    attempt: usize,
    rng: &mut R,
) -> Option<ScaffoldSpec> {
    let s = &config.scaffolds;
    let st = &s.state_weights;
    let state = [
        ScaffoldState::Complete,
        ScaffoldState::PartlyErected,
        ScaffoldState::PartlyDismantled,
    ][pick(&[st.complete, st.partly_erected, st.partly_dismantled], rng)];
    let cw = &s.cover_weights;
    let cover = [Cover::None, Cover::Netting, Cover::Sheeting]
        [pick(&[cw.none, cw.netting, cw.sheeting], rng)];
    let half = config.region_size_m * 0.5;
    let random_origin =
        |rng: &mut R| (rng.random_range(-half..half), rng.random_range(-half..half));
    // Later attempts ask for shorter runs, which fit more easily.
    let shrink = 1.0 - 0.6 * attempt as f64 / TRIES as f64;
    let long = s.length_m[0].max(s.length_m[1] * shrink);
    let attach = !buildings.is_empty()
        && (kind == ScaffoldKind::CornerWrap
            || (kind == ScaffoldKind::Straight && rng.random_bool(0.5)));
    let (building, runs) = match kind {
        ScaffoldKind::Tower => {
            let bay_range = [
                s.bay_length_m[0]
                    .max(s.length_m[0] * 0.5)
                    .min(s.bay_length_m[1]),
                s.bay_length_m[1],
            ];
            let mut g = sample_grid(s, bay_range, 9.5, rng);
            g.bays_deep = g.bays_deep.max(2).min(s.bays_deep[1]);
            (
                None,
                vec![tower_run(random_origin(rng), rng.random_range(-PI..PI), &g)],
            )
        }
        _ if attach => {
            let bi = rng.random_range(0..buildings.len());
            let b = &buildings[bi];
            let k = rng.random_range(0..4);
            let f = face(b, k);
            let g = sample_grid(s, s.bay_length_m, b.height_m + 1.5, rng);
            let (gap, depth) = (s.wall_gap_m, g.bays_deep as f64 * g.bay_depth_m);
            if kind == ScaffoldKind::CornerWrap {
                let bays_a =
                    sample_bays(s, g.bay_length_m, (f.length_m + gap + depth).min(long), rng)?;
                let bays_b =
                    sample_bays(s, g.bay_length_m, (f.next_length_m + gap).min(long), rng)?;
                (
                    Some(bi),
                    corner_wrap_runs(b, k, bays_a, bays_b, &g, gap).to_vec(),
                )
            } else {
                let bays = sample_bays(s, g.bay_length_m, f.length_m.min(long), rng)?;
                let slack = f.length_m - bays as f64 * g.bay_length_m;
                let along = if slack > 0.0 {
                    rng.random_range(0.0..=slack)
                } else {
                    0.0
                };
                (Some(bi), vec![face_run(b, k, along, bays, &g, gap)])
            }
        }
        ScaffoldKind::LShape | ScaffoldKind::CornerWrap => {
            let g = sample_grid(s, s.bay_length_m, f64::INFINITY, rng);
            let bays_a = sample_bays(s, g.bay_length_m, long * 0.7, rng)?;
            let bays_b = sample_bays(s, g.bay_length_m, long * 0.7, rng)?;
            (
                None,
                l_shape_runs(
                    random_origin(rng),
                    rng.random_range(-PI..PI),
                    bays_a,
                    bays_b,
                    &g,
                )
                .to_vec(),
            )
        }
        ScaffoldKind::Straight => {
            let g = sample_grid(s, s.bay_length_m, f64::INFINITY, rng);
            let bays = sample_bays(s, g.bay_length_m, long, rng)?;
            (
                None,
                vec![run(
                    random_origin(rng),
                    rng.random_range(-PI..PI),
                    bays,
                    &g,
                    true,
                )],
            )
        }
    };
    let kind = if kind == ScaffoldKind::CornerWrap && building.is_none() {
        ScaffoldKind::LShape
    } else {
        kind
    };
    Some(ScaffoldSpec {
        kind,
        state,
        cover,
        building,
        runs,
    })
}

/// Whether two rectangles come closer than `gap_m` (the first one grown by the gap, square
/// corners: conservative).
pub fn overlap(a: &Footprint, b: &Footprint, gap_m: f64) -> bool {
    let grown = Footprint {
        length_m: a.length_m + 2.0 * gap_m,
        depth_m: a.depth_m + 2.0 * gap_m,
        ..*a
    };
    let (ca, cb) = (grown.corners(), b.corners());
    let axes = [
        grown.yaw_rad,
        grown.yaw_rad + FRAC_PI_2,
        b.yaw_rad,
        b.yaw_rad + FRAC_PI_2,
    ];
    for yaw in axes {
        let (c, s) = (yaw.cos(), yaw.sin());
        let project = |pts: &[(f64, f64); 4]| {
            pts.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(x, y)| {
                    let p = c * x + s * y;
                    (lo.min(p), hi.max(p))
                })
        };
        let (a0, a1) = project(&ca);
        let (b0, b1) = project(&cb);
        if a1 < b0 || b1 < a0 {
            return false;
        }
    }
    true
}

/// Distance from a point to a rectangle (0 inside).
pub fn distance_to_point(r: &Footprint, x: f64, y: f64) -> f64 {
    let (c, s) = (r.yaw_rad.cos(), r.yaw_rad.sin());
    let (dx, dy) = (x - r.center_x_m, y - r.center_y_m);
    let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
    let du = (u.abs() - r.length_m * 0.5).max(0.0);
    let dv = (v.abs() - r.depth_m * 0.5).max(0.0);
    du.hypot(dv)
}

/// Distance between two rectangles (0 when they overlap).
pub fn distance_between(a: &Footprint, b: &Footprint) -> f64 {
    if overlap(a, b, 0.0) {
        return 0.0;
    }
    let to_b = a
        .corners()
        .iter()
        .map(|&(x, y)| distance_to_point(b, x, y))
        .fold(f64::INFINITY, f64::min);
    let to_a = b
        .corners()
        .iter()
        .map(|&(x, y)| distance_to_point(a, x, y))
        .fold(f64::INFINITY, f64::min);
    to_a.min(to_b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x: f64, y: f64, l: f64, d: f64, yaw: f64) -> Footprint {
        Footprint {
            center_x_m: x,
            center_y_m: y,
            length_m: l,
            depth_m: d,
            yaw_rad: yaw,
        }
    }

    #[test]
    fn rectangles_closer_than_the_gap_overlap() {
        let a = rect(0.0, 0.0, 4.0, 2.0, 0.0);
        assert!(!overlap(&a, &rect(5.0, 0.0, 4.0, 2.0, 0.0), 0.9));
        assert!(overlap(&a, &rect(5.0, 0.0, 4.0, 2.0, 0.0), 1.1));
        assert!(!overlap(&a, &rect(0.0, 3.5, 4.0, 2.0, 0.3), 0.0));
        assert!(overlap(&a, &rect(0.0, 0.0, 0.5, 0.5, 1.0), 0.0), "inside");
        assert!((distance_to_point(&a, 5.0, 0.0) - 3.0).abs() < 1e-12);
        assert!((distance_to_point(&a, 0.0, 0.0)).abs() < 1e-12);
        assert!((distance_between(&a, &rect(0.0, 4.0, 4.0, 2.0, 0.0)) - 2.0).abs() < 1e-12);
        let turned = rect(4.0, 4.0, 2.0, 2.0, std::f64::consts::FRAC_PI_4);
        assert!((distance_between(&a, &turned) - (5.0 - 2f64.sqrt()) / 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn the_second_run_of_an_l_turns_left_and_clears_the_first() {
        let g = Grid {
            bay_length_m: 2.0,
            bays_deep: 1,
            bay_depth_m: 1.0,
            lift_height_m: 2.0,
            lifts: 2,
        };
        let mut a = run((0.0, 0.0), 0.0, 3, &g, true);
        let b = return_run(&mut a, 2, &g, true);
        assert!((b.origin.0 - 6.0).abs() < 1e-12 && (b.origin.1 - 1.05).abs() < 1e-12);
        assert!((b.yaw_rad - FRAC_PI_2).abs() < 1e-12);
        assert!(!overlap(&a.rect(0.0), &b.rect(0.0), 0.0));
        assert!(!a.end_open && !b.start_open);
    }
}
