//! The world's primitive solids: finite cylinders (tubes, poles, trunks), oriented boxes
//! (boards, walls, containers, thin cover planes) and spheres (tree crowns, heads).
//!
//! Owns each shape's bounding box, its exact ray intersection (first entry point and outward
//! normal) and its overlap test with an oriented query box (for [`super::Collider`]). It does not
//! own the acceleration structure (`bvh`) or the ground (`ground`). All in f64, world frame.
//!
//! A ray that starts inside a solid does not hit that solid: the sensor's "recast from just
//! behind a netting hit" therefore only needs to step past the hit point.

use nalgebra::{Matrix3, Point3, Rotation3, Vector3};

use super::Material;

/// An axis-aligned bounding box in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Point3<f64>,
    pub max: Point3<f64>,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY),
        max: Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY),
    };

    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            min: self.min.inf(&other.min),
            max: self.max.sup(&other.max),
        }
    }

    pub fn grow(&self, p: &Point3<f64>) -> Aabb {
        Aabb {
            min: self.min.inf(p),
            max: self.max.sup(p),
        }
    }

    pub fn center(&self) -> Point3<f64> {
        nalgebra::center(&self.min, &self.max)
    }

    /// Half the surface area (the SAH cost measure).
    pub fn half_area(&self) -> f64 {
        let e = self.max - self.min;
        if e.x < 0.0 {
            0.0
        } else {
            e.x * e.y + e.y * e.z + e.z * e.x
        }
    }

    pub fn overlaps(&self, other: &Aabb) -> bool {
        (0..3).all(|i| self.min[i] <= other.max[i] && other.min[i] <= self.max[i])
    }
}

/// One solid of the world.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A capped cylinder from `base` along the unit `axis` for `length_m`.
    Cylinder {
        base: Point3<f64>,
        axis: Vector3<f64>,
        length_m: f64,
        radius_m: f64,
    },
    /// A box: `world_from_box` rotation (columns are the box axes), centre and half extents.
    Cuboid {
        center: Point3<f64>,
        rotation: Matrix3<f64>,
        half_m: Vector3<f64>,
    },
    Sphere {
        center: Point3<f64>,
        radius_m: f64,
    },
}

/// A shape with what it is made of and the object it belongs to.
#[derive(Debug, Clone, PartialEq)]
pub struct Primitive {
    pub shape: Shape,
    pub material: Material,
    pub object_id: u32,
}

impl Shape {
    /// A tube between two points (the end caps are flat).
    pub fn tube(from: Point3<f64>, to: Point3<f64>, radius_m: f64) -> Shape {
        let v = to - from;
        let length_m = v.norm();
        let axis = if length_m > 1e-12 {
            v / length_m
        } else {
            Vector3::z()
        };
        Shape::Cylinder {
            base: from,
            axis,
            length_m,
            radius_m,
        }
    }

    /// A box turned by `yaw_rad` about z.
    pub fn yaw_box(center: Point3<f64>, yaw_rad: f64, half_m: Vector3<f64>) -> Shape {
        let rotation = *Rotation3::from_axis_angle(&Vector3::z_axis(), yaw_rad).matrix();
        Shape::Cuboid {
            center,
            rotation,
            half_m,
        }
    }

    /// Points through the shape, about `step_m` apart along each axis it extends over: along a
    /// cylinder's axis, over a box's three axes (one layer across a thin board), a sphere's
    /// centre. What it is made of, for metrics that need to know where material is.
    pub fn samples(&self, step_m: f64) -> Vec<Point3<f64>> {
        let step_m = step_m.max(1e-3);
        // Offsets from -half to +half, `step_m` apart, centred; one (0) when shorter than a step.
        let offsets = |half: f64| -> Vec<f64> {
            let n = ((2.0 * half / step_m).floor() as usize).min(100_000);
            let first = -0.5 * n as f64 * step_m;
            (0..=n).map(|k| first + k as f64 * step_m).collect()
        };
        match self {
            Shape::Cylinder {
                base,
                axis,
                length_m,
                ..
            } => offsets(0.5 * length_m)
                .into_iter()
                .map(|t| base + axis * (0.5 * length_m + t))
                .collect(),
            Shape::Cuboid {
                center,
                rotation,
                half_m,
            } => {
                let (us, vs, ws) = (offsets(half_m.x), offsets(half_m.y), offsets(half_m.z));
                let mut out = Vec::with_capacity(us.len() * vs.len() * ws.len());
                for &u in &us {
                    for &v in &vs {
                        for &w in &ws {
                            out.push(center + rotation * Vector3::new(u, v, w));
                        }
                    }
                }
                out
            }
            Shape::Sphere { center, .. } => vec![*center],
        }
    }

    pub fn aabb(&self) -> Aabb {
        match self {
            Shape::Cylinder {
                base,
                axis,
                length_m,
                radius_m,
            } => {
                let top = base + axis * *length_m;
                let r =
                    Vector3::from_fn(|i, _| radius_m * (1.0 - axis[i] * axis[i]).max(0.0).sqrt());
                Aabb {
                    min: base.inf(&top) - r,
                    max: base.sup(&top) + r,
                }
            }
            Shape::Cuboid {
                center,
                rotation,
                half_m,
            } => {
                let e = rotation.abs() * half_m;
                Aabb {
                    min: center - e,
                    max: center + e,
                }
            }
            Shape::Sphere { center, radius_m } => {
                let r = Vector3::repeat(*radius_m);
                Aabb {
                    min: center - r,
                    max: center + r,
                }
            }
        }
    }

    /// The first entry of the ray `origin + t dir` (t in [0, t_max)) into the solid: `t` and the
    /// outward unit normal there.
    pub fn ray_hit(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        t_max: f64,
    ) -> Option<(f64, Vector3<f64>)> {
        match self {
            Shape::Cylinder {
                base,
                axis,
                length_m,
                radius_m,
            } => ray_cylinder(origin, dir, base, axis, *length_m, *radius_m, t_max),
            Shape::Cuboid {
                center,
                rotation,
                half_m,
            } => ray_cuboid(origin, dir, center, rotation, half_m, t_max),
            Shape::Sphere { center, radius_m } => ray_sphere(origin, dir, center, *radius_m, t_max),
        }
    }

    /// Whether the solid overlaps the oriented box `center + rotation * [-half, half]`.
    /// A cylinder is tested as its tight bounding box (up to r(sqrt 2 - 1), 10 mm for a tube, too
    /// large at the edges), which errs on the side of a collision.
    pub fn overlaps_box(
        &self,
        center: &Point3<f64>,
        rotation: &Matrix3<f64>,
        half_m: &Vector3<f64>,
    ) -> bool {
        match self {
            Shape::Cylinder {
                base,
                axis,
                length_m,
                radius_m,
            } => {
                let (u, v) = perpendiculars(axis);
                let cyl_rotation = Matrix3::from_columns(&[u, v, *axis]);
                let cyl_center = base + axis * (length_m * 0.5);
                let cyl_half = Vector3::new(*radius_m, *radius_m, length_m * 0.5);
                boxes_overlap(
                    center,
                    rotation,
                    half_m,
                    &cyl_center,
                    &cyl_rotation,
                    &cyl_half,
                )
            }
            Shape::Cuboid {
                center: c,
                rotation: r,
                half_m: h,
            } => boxes_overlap(center, rotation, half_m, c, r, h),
            Shape::Sphere {
                center: c,
                radius_m,
            } => {
                let local = rotation.transpose() * (c - center);
                let closest = Vector3::from_fn(|i, _| local[i].clamp(-half_m[i], half_m[i]));
                (local - closest).norm_squared() <= radius_m * radius_m
            }
        }
    }
}

/// Two unit vectors perpendicular to `axis` and to each other.
fn perpendiculars(axis: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = axis.cross(&helper).normalize();
    let v = axis.cross(&u);
    (u, v)
}

fn ray_cylinder(
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    base: &Point3<f64>,
    axis: &Vector3<f64>,
    length_m: f64,
    radius_m: f64,
    t_max: f64,
) -> Option<(f64, Vector3<f64>)> {
    let m = origin - base;
    let m_axial = m.dot(axis);
    let d_axial = dir.dot(axis);
    let m_perp = m - axis * m_axial;
    let d_perp = dir - axis * d_axial;
    let r2 = radius_m * radius_m;
    let c = m_perp.norm_squared() - r2;
    // Inside the tube's radius and between its caps: inside the solid.
    if c <= 0.0 && (0.0..=length_m).contains(&m_axial) {
        return None;
    }
    let mut best: Option<(f64, Vector3<f64>)> = None;
    let a = d_perp.norm_squared();
    if c > 0.0 && a > 1e-18 {
        let b = m_perp.dot(&d_perp);
        let disc = b * b - a * c;
        if b < 0.0 && disc >= 0.0 {
            let t = (-b - disc.sqrt()) / a;
            if t >= 0.0 && t < t_max {
                let z = m_axial + t * d_axial;
                if (0.0..=length_m).contains(&z) {
                    best = Some((t, (m_perp + d_perp * t) / radius_m));
                }
            }
        }
    }
    // End caps, entered from outside.
    if d_axial.abs() > 1e-12 {
        let (cap_z, normal) = if d_axial > 0.0 {
            (0.0, -axis)
        } else {
            (length_m, *axis)
        };
        let t = (cap_z - m_axial) / d_axial;
        if t >= 0.0 && t < best.map_or(t_max, |b| b.0) && (m_perp + d_perp * t).norm_squared() <= r2
        {
            best = Some((t, normal));
        }
    }
    best
}

fn ray_cuboid(
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    center: &Point3<f64>,
    rotation: &Matrix3<f64>,
    half_m: &Vector3<f64>,
    t_max: f64,
) -> Option<(f64, Vector3<f64>)> {
    let o = rotation.tr_mul(&(origin - center));
    let d = rotation.tr_mul(dir);
    let mut t_near = f64::NEG_INFINITY;
    let mut t_far = f64::INFINITY;
    let mut near_axis = 0;
    let mut near_sign = 1.0;
    for i in 0..3 {
        if d[i].abs() < 1e-15 {
            if o[i].abs() > half_m[i] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[i];
        let mut t0 = (-half_m[i] - o[i]) * inv;
        let mut t1 = (half_m[i] - o[i]) * inv;
        // The face entered on this axis: -half for a ray going +, +half for a ray going -.
        let sign = if inv < 0.0 {
            std::mem::swap(&mut t0, &mut t1);
            1.0
        } else {
            -1.0
        };
        if t0 > t_near {
            t_near = t0;
            near_axis = i;
            near_sign = sign;
        }
        t_far = t_far.min(t1);
        if t_near > t_far {
            return None;
        }
    }
    if t_near < 0.0 || t_near >= t_max {
        return None;
    }
    let normal = rotation.column(near_axis) * near_sign;
    Some((t_near, normal))
}

fn ray_sphere(
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    center: &Point3<f64>,
    radius_m: f64,
    t_max: f64,
) -> Option<(f64, Vector3<f64>)> {
    let m = origin - center;
    let b = m.dot(dir);
    let c = m.norm_squared() - radius_m * radius_m;
    if c <= 0.0 || b >= 0.0 {
        return None;
    }
    let disc = b * b - c * dir.norm_squared();
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / dir.norm_squared();
    if t < 0.0 || t >= t_max {
        return None;
    }
    Some((t, (m + dir * t) / radius_m))
}

/// Separating-axis test of two oriented boxes (15 axes).
fn boxes_overlap(
    ca: &Point3<f64>,
    ra: &Matrix3<f64>,
    ha: &Vector3<f64>,
    cb: &Point3<f64>,
    rb: &Matrix3<f64>,
    hb: &Vector3<f64>,
) -> bool {
    // b's axes and the centre offset in a's frame.
    let r = ra.tr_mul(rb);
    let t = ra.tr_mul(&(cb - ca));
    let abs_r = r.abs().add_scalar(1e-12);
    for i in 0..3 {
        let rb_i = hb[0] * abs_r[(i, 0)] + hb[1] * abs_r[(i, 1)] + hb[2] * abs_r[(i, 2)];
        if t[i].abs() > ha[i] + rb_i {
            return false;
        }
    }
    for j in 0..3 {
        let ra_j = ha[0] * abs_r[(0, j)] + ha[1] * abs_r[(1, j)] + ha[2] * abs_r[(2, j)];
        let t_j = t[0] * r[(0, j)] + t[1] * r[(1, j)] + t[2] * r[(2, j)];
        if t_j.abs() > ra_j + hb[j] {
            return false;
        }
    }
    for i in 0..3 {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        for j in 0..3 {
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            let ra_ = ha[i1] * abs_r[(i2, j)] + ha[i2] * abs_r[(i1, j)];
            let rb_ = hb[j1] * abs_r[(i, j2)] + hb[j2] * abs_r[(i, j1)];
            let dist = t[i2] * r[(i1, j)] - t[i1] * r[(i2, j)];
            if dist.abs() > ra_ + rb_ {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    #[test]
    fn a_ray_at_a_vertical_tube_hits_its_surface_facing_the_ray() {
        let tube = Shape::tube(p(5.0, 0.0, 0.0), p(5.0, 0.0, 4.0), 0.024);
        let (t, n) = tube
            .ray_hit(&p(0.0, 0.0, 1.0), &Vector3::x(), 100.0)
            .unwrap();
        assert!((t - (5.0 - 0.024)).abs() < 1e-9);
        assert!((n - (-Vector3::x())).norm() < 1e-9);
        // Above the tube's top: a miss; straight down onto it: its cap.
        assert!(
            tube.ray_hit(&p(0.0, 0.0, 4.1), &Vector3::x(), 100.0)
                .is_none()
        );
        let (t, n) = tube
            .ray_hit(&p(5.0, 0.0, 10.0), &-Vector3::z(), 100.0)
            .unwrap();
        assert!((t - 6.0).abs() < 1e-9 && (n - Vector3::z()).norm() < 1e-9);
    }

    #[test]
    fn a_ray_at_a_turned_box_hits_the_near_face() {
        let b = Shape::yaw_box(
            p(10.0, 0.0, 1.0),
            std::f64::consts::FRAC_PI_4,
            Vector3::new(1.0, 1.0, 1.0),
        );
        let (t, n) = b.ray_hit(&p(0.0, 0.0, 1.0), &Vector3::x(), 100.0).unwrap();
        assert!((t - (10.0 - 2f64.sqrt())).abs() < 1e-9, "{t}");
        assert!(n.x < 0.0 && (n.norm() - 1.0).abs() < 1e-9);
        assert!(
            b.ray_hit(&p(10.0, 0.0, 1.0), &Vector3::x(), 100.0)
                .is_none(),
            "from inside: no hit"
        );
    }

    #[test]
    fn a_ray_at_a_sphere_hits_at_the_radius() {
        let s = Shape::Sphere {
            center: p(0.0, 0.0, 5.0),
            radius_m: 2.0,
        };
        let (t, n) = s.ray_hit(&p(0.0, 0.0, 0.0), &Vector3::z(), 100.0).unwrap();
        assert!((t - 3.0).abs() < 1e-9 && (n + Vector3::z()).norm() < 1e-9);
        assert!(
            s.ray_hit(&p(0.0, 0.0, 0.0), &Vector3::z(), 2.9).is_none(),
            "beyond t_max"
        );
    }

    #[test]
    fn boxes_touch_a_tube_only_when_they_reach_it() {
        let tube = Shape::tube(p(0.0, 0.0, 0.0), p(0.0, 0.0, 2.0), 0.025);
        let half = Vector3::new(0.3, 0.2, 0.2);
        let i = Matrix3::identity();
        assert!(tube.overlaps_box(&p(0.3, 0.0, 1.0), &i, &half));
        assert!(!tube.overlaps_box(&p(0.4, 0.0, 1.0), &i, &half));
        let turned = *Rotation3::from_axis_angle(&Vector3::z_axis(), 0.5).matrix();
        assert!(
            !tube.overlaps_box(&p(0.0, 0.0, 2.3), &turned, &half),
            "above the top"
        );
    }

    #[test]
    fn the_bounding_box_of_a_slanted_tube_holds_its_ends_and_radius() {
        let tube = Shape::tube(p(0.0, 0.0, 0.0), p(2.0, 0.0, 2.0), 0.1);
        let bb = tube.aabb();
        assert!((bb.max.x - (2.0 + 0.1 / 2f64.sqrt())).abs() < 1e-9);
        assert!((bb.max.y - 0.1).abs() < 1e-9);
    }
}
