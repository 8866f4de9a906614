//! Casting the beams of one LiDAR column together: a fan of rays from one origin in one plane.
//!
//! Owns [`Fan`] (the beams), [`FanScratch`] (what a caster works out once per fan) and the fan
//! casting of [`World`]. The beams of an OS1 column share their origin and lie in the plane of
//! the column's horizontal direction and the sensor's up axis, so two things are done once per
//! column instead of once per beam, with the same answers as [`RayCaster::cast_ray`]:
//!
//! - Objects: the tree is walked once for the primitives whose bounds meet the plane. Each one
//!   gets the beams that can reach it: in plane coordinates (`a` along the horizontal axis, `b`
//!   along the up axis) a beam is the half-line of slope `b / a = tan(angle)`, and the box meets
//!   the plane inside the projection of its corners, so only beams between the corners' least
//!   and greatest slope can hit it. A beam then tests its own few primitives, nearest first.
//! - Ground: beams are cast in order of rising angle, each from where the one below it met the
//!   ground. That is exact: at the same `a`, a beam of higher angle lies `db` further along the
//!   up axis `u`, which is `db u_z` higher and `db |u_xy|` to the side, where the ground is at
//!   most `max_slope db |u_xy|` higher. While `u_z > max_slope |u_xy|` (a tilt of the sensor far
//!   short of the ground's steepness), the higher beam is above the ground wherever the lower
//!   one was, and one walk outward along the ground serves the whole column.

use nalgebra::{Point3, Vector3};

use super::shapes::Shape;
use super::world::{GROUND_OBJECT_ID, World};
use super::{Material, RayCaster, RayHit};

mod in_plane;

use in_plane::InPlane;

/// The beams of one fan: rays from `origin` in directions `cos * horizontal + sin * up`.
#[derive(Debug, Clone, Copy)]
pub struct Fan<'a> {
    pub origin: Point3<f64>,
    /// First in-plane axis (unit): the beam of angle 0.
    pub horizontal: Vector3<f64>,
    /// Second in-plane axis (unit, orthogonal to `horizontal`).
    pub up: Vector3<f64>,
    /// Per beam, (cos, sin) of its angle from `horizontal` toward `up`; the cos must be
    /// positive (the angles lie within +-90 deg).
    pub beams: &'a [(f64, f64)],
    pub max_range_m: f64,
}

/// The twelve edges of a box by corner index (bit 0: x, bit 1: y, bit 2: z at max).
const BOX_EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

/// The least and greatest slope `b / a` of points in the plane, whether one had `a <= 0`, and
/// the greatest `a`.
#[derive(Debug, Clone, Copy)]
struct SlopeRange {
    lo: f64,
    hi: f64,
    behind: bool,
    /// The greatest `a` of the points added.
    max_a: f64,
}

impl SlopeRange {
    const EMPTY: SlopeRange = SlopeRange {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
        behind: false,
        max_a: f64::NEG_INFINITY,
    };

    #[inline]
    fn add(&mut self, a: f64, b: f64) {
        self.max_a = self.max_a.max(a);
        if a <= 1e-9 {
            self.behind = true;
        } else {
            self.lo = self.lo.min(b / a);
            self.hi = self.hi.max(b / a);
        }
    }
}

/// One primitive that some beams of the fan may hit.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    /// Distance from the origin to the primitive's bounds.
    near_m: f64,
    primitive: u32,
    /// Ranks (beams by rising angle) `first..end` can reach it.
    first: u32,
    end: u32,
}

/// What a caster works out once per fan; reuse one across fans to keep its buffers.
#[derive(Debug, Default, Clone)]
pub struct FanScratch {
    dirs: Vec<Vector3<f64>>,
    /// The beams `order`, `slopes` and `rank` were worked out for.
    beams: Vec<(f64, f64)>,
    /// Beams by rising angle, their slopes in that order, and each beam's rank.
    order: Vec<u32>,
    slopes: Vec<f64>,
    rank: Vec<u32>,
    /// Per beam, its first ground hit from the origin (distance and normal).
    ground: Vec<Option<(f64, Vector3<f64>)>>,
    candidates: Vec<Candidate>,
    /// Per candidate, its primitive in the fan's plane coordinates.
    in_plane: Vec<InPlane>,
    /// `items[offsets[r]..offsets[r + 1]]`: candidates (indices) of the beam of rank `r`, nearest
    /// first.
    offsets: Vec<u32>,
    items: Vec<u32>,
    /// Where the next item of each rank goes while `items` is filled.
    fill: Vec<u32>,
}

impl FanScratch {
    /// The unit direction of beam `beam` (valid after `prepare_fan`).
    pub fn dir(&self, beam: usize) -> Vector3<f64> {
        self.dirs[beam]
    }

    /// Directions, and the beams sorted by rising angle: what every caster needs. The order
    /// depends only on the beams' angles, so it is kept while the fans keep the same beams (a
    /// LiDAR's columns).
    pub fn set_directions(&mut self, fan: &Fan<'_>) {
        self.dirs.clear();
        self.dirs.extend(
            fan.beams
                .iter()
                .map(|&(c, s)| fan.horizontal * c + fan.up * s),
        );
        if self.beams.as_slice() != fan.beams {
            self.beams.clear();
            self.beams.extend_from_slice(fan.beams);
            self.set_order();
        }
    }

    /// Slopes, the order by rising slope and each beam's rank, for `self.beams`.
    fn set_order(&mut self) {
        let n = self.beams.len();
        // Slopes in beam order first, then the order by rising slope (an OS1 column comes
        // top ring first: reversed, no sort needed).
        self.slopes.clear();
        self.slopes.extend(self.beams.iter().map(|&(c, s)| s / c));
        self.order.clear();
        self.order.extend(0..n as u32);
        let rising = self.slopes.windows(2).all(|w| w[0] <= w[1]);
        if !rising {
            if self.slopes.windows(2).all(|w| w[0] >= w[1]) {
                self.order.reverse();
            } else {
                let slopes = &self.slopes;
                self.order.sort_by(|&x, &y| {
                    slopes[x as usize]
                        .total_cmp(&slopes[y as usize])
                        .then(x.cmp(&y))
                });
            }
            let by_beam = std::mem::take(&mut self.slopes);
            self.slopes
                .extend(self.order.iter().map(|&b| by_beam[b as usize]));
        }
        self.rank.clear();
        self.rank.resize(n, 0);
        for (r, &b) in self.order.iter().enumerate() {
            self.rank[b as usize] = r as u32;
        }
    }
}

impl World {
    /// Ground hits of every beam, by rising angle, each walk starting where the last one hit.
    pub(super) fn prepare_fan_ground(&self, fan: &Fan<'_>, scratch: &mut FanScratch) {
        let ground = self.ground();
        let u = &fan.up;
        let lateral = (u.x * u.x + u.y * u.y).sqrt();
        let chain = u.z > ground.max_slope() * lateral * (1.0 + 1e-6) + 1e-9;
        scratch.ground.clear();
        scratch.ground.resize(fan.beams.len(), None);
        // Distance along `horizontal` up to which every beam from here on is above the ground.
        let mut clear_m = 0.0f64;
        for &beam in &scratch.order {
            let beam = beam as usize;
            let cos = fan.beams[beam].0;
            let t_min = if chain {
                (clear_m / cos - 1e-9).max(0.0)
            } else {
                0.0
            };
            let dir = scratch.dirs[beam];
            if t_min >= fan.max_range_m {
                // Clear to the end of the beam (above one that met nothing, and steeper).
                clear_m = fan.max_range_m * cos;
                scratch.ground[beam] = None;
                continue;
            }
            let hit = match ground.ray_hit_soon(&fan.origin, &dir, t_min, fan.max_range_m) {
                Ok(hit) => Some(hit),
                Err(t_resume) => {
                    ground.ray_hit_between(&fan.origin, &dir, t_resume, fan.max_range_m)
                }
            };
            clear_m = hit.map_or(fan.max_range_m, |(t, _)| t) * cos;
            scratch.ground[beam] = hit;
        }
    }

    /// The primitives whose bounds meet the fan's plane, handed to the beams that can reach them.
    pub(super) fn prepare_fan_objects(&self, fan: &Fan<'_>, scratch: &mut FanScratch) {
        let (o, h, u) = (fan.origin, fan.horizontal, fan.up);
        let normal = h.cross(&u);
        let max_range_m = fan.max_range_m;
        let slopes = &scratch.slopes;
        let candidates = &mut scratch.candidates;
        candidates.clear();
        let bounds = self.primitive_bounds();
        let primitives = self.primitives();
        self.bvh().visit_plane(&o, &normal, &h, max_range_m, |p| {
            let b = &bounds[p as usize];
            let (c, e) = (b.center() - o, (b.max - b.min) * 0.5);
            // Off the plane, or wholly behind the origin (`a < 0`: no beam goes there).
            if normal.dot(&c).abs() > normal.abs().dot(&e) + 1e-9
                || h.dot(&c) + h.abs().dot(&e) < -1e-9
            {
                return;
            }
            let gap = (c.abs() - e).map(|g| g.max(0.0));
            let near_m = gap.norm();
            if near_m > max_range_m {
                return;
            }
            let Some(SlopeRange { lo, hi, behind, .. }) =
                slope_range(&primitives[p as usize].shape, &o, &h, &u, &normal)
            else {
                return;
            };
            let (first, end) = if behind {
                // The projection reaches the plane's a = 0 line: any beam may reach it.
                (0, slopes.len())
            } else {
                let tol = 1e-7 * (1.0 + lo.abs().max(hi.abs()));
                (
                    slopes.partition_point(|&s| s < lo - tol),
                    slopes.partition_point(|&s| s <= hi + tol),
                )
            };
            if first < end {
                candidates.push(Candidate {
                    near_m,
                    primitive: p,
                    first: first as u32,
                    end: end as u32,
                });
            }
        });
        // (distance, primitive) is a total order: an unstable sort gives the one answer.
        candidates.sort_unstable_by(|x, y| {
            x.near_m
                .total_cmp(&y.near_m)
                .then(x.primitive.cmp(&y.primitive))
        });
        scratch.in_plane.clear();
        scratch.in_plane.extend(
            candidates
                .iter()
                .map(|c| InPlane::new(&primitives[c.primitive as usize].shape, &o, &h, &u)),
        );
        // Counting sort into per-rank lists; each list keeps the nearest-first order.
        let ranks = slopes.len();
        scratch.offsets.clear();
        scratch.offsets.resize(ranks + 1, 0);
        for c in candidates.iter() {
            for r in c.first..c.end {
                scratch.offsets[r as usize + 1] += 1;
            }
        }
        for r in 0..ranks {
            scratch.offsets[r + 1] += scratch.offsets[r];
        }
        scratch.items.clear();
        scratch.items.resize(scratch.offsets[ranks] as usize, 0);
        scratch.fill.clear();
        scratch.fill.extend_from_slice(&scratch.offsets[..ranks]);
        for (i, c) in candidates.iter().enumerate() {
            for r in c.first..c.end {
                let slot = &mut scratch.fill[r as usize];
                scratch.items[*slot as usize] = i as u32;
                *slot += 1;
            }
        }
    }

    /// [`RayCaster::cast_fan_beam`] after [`World::prepare_fan_ground`] and
    /// [`World::prepare_fan_objects`].
    pub(super) fn fan_beam(
        &self,
        fan: &Fan<'_>,
        scratch: &FanScratch,
        beam: usize,
        start_m: f64,
        range_m: f64,
    ) -> Option<RayHit> {
        let dir = scratch.dirs[beam];
        let ground = scratch.ground[beam];
        let start = if start_m == 0.0 {
            fan.origin
        } else {
            fan.origin + dir * start_m
        };
        if ground.is_some_and(|(t, _)| t < start_m) {
            // A recast from beyond the ground hit (a porous hit right at the ground): rare, and
            // the plain cast answers it the way it always has.
            return self.cast_ray(&start, &dir, range_m);
        }
        let ground = ground
            .map(|(t, n)| (t - start_m, n))
            .filter(|&(t, _)| t < range_m);
        let mut best_t = ground.map_or(range_m, |(t, _)| t);
        let rank = scratch.rank[beam] as usize;
        let (from, to) = (
            scratch.offsets[rank] as usize,
            scratch.offsets[rank + 1] as usize,
        );
        let primitives = self.primitives();
        if start_m == 0.0 {
            // From the fan's origin: the tests worked out for this fan.
            let (cos, sin) = fan.beams[beam];
            let mut best: Option<(usize, in_plane::Surface)> = None;
            for &i in &scratch.items[from..to] {
                let i = i as usize;
                if scratch.candidates[i].near_m >= best_t {
                    break;
                }
                if let Some((t, surface)) = scratch.in_plane[i].hit(cos, sin, best_t)
                    && t < best_t
                {
                    best_t = t;
                    best = Some((i, surface));
                }
            }
            if let Some((i, surface)) = best {
                let prim = &primitives[scratch.candidates[i].primitive as usize];
                return Some(RayHit {
                    distance_m: best_t,
                    normal: InPlane::normal(&prim.shape, &fan.origin, &dir, best_t, surface),
                    object_id: prim.object_id,
                    material: prim.material,
                });
            }
        } else {
            let mut best: Option<(u32, Vector3<f64>)> = None;
            for &i in &scratch.items[from..to] {
                let c = &scratch.candidates[i as usize];
                if c.near_m - start_m >= best_t {
                    break;
                }
                if let Some((t, n)) = primitives[c.primitive as usize]
                    .shape
                    .ray_hit(&start, &dir, best_t)
                    && t < best_t
                {
                    best_t = t;
                    best = Some((c.primitive, n));
                }
            }
            if let Some((p, normal)) = best {
                let prim = &primitives[p as usize];
                return Some(RayHit {
                    distance_m: best_t,
                    normal,
                    object_id: prim.object_id,
                    material: prim.material,
                });
            }
        }
        ground.map(|(t, n)| RayHit {
            distance_m: t,
            normal: n,
            object_id: GROUND_OBJECT_ID,
            material: Material::Ground,
        })
    }
}

/// The slopes `b / a` (in the fan's plane) of the beams that can reach `shape`, or `None` when
/// the shape does not meet the plane. Conservative: a beam outside the range cannot hit it.
fn slope_range(
    shape: &Shape,
    o: &Point3<f64>,
    h: &Vector3<f64>,
    u: &Vector3<f64>,
    normal: &Vector3<f64>,
) -> Option<SlopeRange> {
    match shape {
        Shape::Cylinder {
            base,
            axis,
            length_m,
            radius_m,
        } => {
            // Inside the capsule of the axis: the axis points within a radius of the plane,
            // each widened by a disc of the radius in the plane.
            let r = *radius_m;
            let (d0, dd) = (normal.dot(&(base - o)), normal.dot(axis));
            let (mut l0, mut l1) = (0.0f64, *length_m);
            if dd.abs() > 1e-12 {
                let (x, y) = ((-r - d0) / dd, (r - d0) / dd);
                l0 = l0.max(x.min(y));
                l1 = l1.min(x.max(y));
            } else if d0.abs() > r {
                return None;
            }
            if l0 > l1 {
                return None;
            }
            let ends = [base + axis * l0 - o, base + axis * l1 - o];
            let (pa, pb) = (
                (h.dot(&ends[0]), u.dot(&ends[0])),
                (h.dot(&ends[1]), u.dot(&ends[1])),
            );
            discs_slope_range(&[pa, pb], r * (1.0 + 1e-9) + 1e-9)
        }
        Shape::Sphere { center, radius_m } => {
            let v = center - o;
            if normal.dot(&v).abs() > *radius_m + 1e-9 {
                return None;
            }
            let pa = (h.dot(&v), u.dot(&v));
            discs_slope_range(&[pa, pa], radius_m * (1.0 + 1e-9) + 1e-9)
        }
        Shape::Cuboid {
            center,
            rotation,
            half_m,
        } => {
            // Each corner is c0 +- e0 +- e1 +- e2 (the half axes): its distance from the plane
            // and its plane coordinates are the same sums of four dot products each.
            let c0 = center - o;
            let axes: [Vector3<f64>; 3] =
                std::array::from_fn(|k| rotation.column(k).into_owned() * half_m[k]);
            let dots = |v: &Vector3<f64>| [normal.dot(v), h.dot(v), u.dot(v)];
            let (base, along) = (dots(&c0), axes.map(|e| dots(&e)));
            let corners: [[f64; 3]; 8] = std::array::from_fn(|k| {
                std::array::from_fn(|q| {
                    (0..3).fold(base[q], |sum, axis| {
                        let e = along[axis][q];
                        if k >> axis & 1 == 0 { sum - e } else { sum + e }
                    })
                })
            });
            let reach_m = c0.norm() + axes.iter().map(|e| e.norm()).sum::<f64>();
            polygon_slope_range(&corners, reach_m)
        }
    }
}

/// Slopes of the convex polygon where a box crosses the plane; `None` when it does not. Each
/// corner (bit k of the index = max along box axis k) is (distance from the plane, a, b), all
/// within `reach_m` of the origin.
fn polygon_slope_range(corners: &[[f64; 3]; 8], reach_m: f64) -> Option<SlopeRange> {
    let eps = 1e-9 * (1.0 + reach_m);
    if corners.iter().all(|c| c[0] > eps) || corners.iter().all(|c| c[0] < -eps) {
        return None;
    }
    let mut slope = SlopeRange::EMPTY;
    for (k0, k1) in BOX_EDGES {
        let ([d0, a0, b0], [d1, a1, b1]) = (corners[k0], corners[k1]);
        if d0 == 0.0 {
            slope.add(a0, b0);
        }
        if (d0 < 0.0 && d1 > 0.0) || (d0 > 0.0 && d1 < 0.0) {
            let t = d0 / (d0 - d1);
            slope.add(a0 + (a1 - a0) * t, b0 + (b1 - b0) * t);
        }
    }
    if slope.lo > slope.hi && !slope.behind {
        // Within rounding of the plane without a clean crossing: every corner.
        for c in corners {
            slope.add(c[1], c[2]);
        }
    }
    // Wholly behind the origin: no beam goes there.
    (slope.max_a >= -eps).then_some(slope)
}

/// Slopes of the hull of discs of radius `r` at these plane points `(a, b)`: the union of the
/// discs' slope ranges seen from the origin (the hull adds none, as the slope along a segment
/// is monotonic), everything when a disc reaches `a <= r` or the hull comes within `r` of the
/// origin, and `None` when the hull lies wholly behind the origin (`a < 0`), where no beam goes.
fn discs_slope_range(points: &[(f64, f64); 2], r: f64) -> Option<SlopeRange> {
    let everything = SlopeRange {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
        behind: true,
        max_a: f64::INFINITY,
    };
    let [(a0, b0), (a1, b1)] = *points;
    if a0.max(a1) + r < 0.0 {
        return None;
    }
    if a0 <= r || a1 <= r {
        return Some(everything);
    }
    // Distance from the origin to the segment between the two points.
    let (sa, sb) = (a1 - a0, b1 - b0);
    let len_sq = sa * sa + sb * sb;
    let t = if len_sq > 0.0 {
        (-(a0 * sa + b0 * sb) / len_sq).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ca, cb) = (a0 + sa * t, b0 + sb * t);
    if ca * ca + cb * cb <= r * r * (1.0 + 1e-6) {
        return Some(everything);
    }
    // The lines b = m a tangent to the disc at (a, b): (m a - b)^2 = r^2 (1 + m^2), so
    // m = (a b +- r sqrt(a^2 + b^2 - r^2)) / (a^2 - r^2), with a > r here.
    let mut slope = SlopeRange::EMPTY;
    for (a, b) in [(a0, b0), (a1, b1)] {
        let root = r * (a * a + b * b - r * r).max(0.0).sqrt();
        let den = a * a - r * r;
        slope.lo = slope.lo.min((a * b - root) / den);
        slope.hi = slope.hi.max((a * b + root) / den);
    }
    Some(slope)
}

#[cfg(test)]
mod tests;
