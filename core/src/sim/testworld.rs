//! A hand-made world for the sensor and robot tests: a ground plane (flat or sloped), boxes
//! (walls, panels, netting; any orientation) and vertical cylinders (poles, a silo around the
//! sensor), with exact ray casts whose answers a test can work out by hand.
//!
//! Test-only. Not the site world (that is `world`); it has no acceleration structure and treats
//! a cylinder as its bounding box for collisions. A ray that starts inside a box ignores that
//! box (so netting must be thinner than the 1 cm pass-through step).

use nalgebra::{Matrix3, Point3, Vector3};

use super::{Collider, Material, RayCaster, RayHit, Terrain};
use crate::types::Pose3;

/// Object id of the ground in every test world.
pub const GROUND_ID: u32 = 1;

/// An oriented box: `world_from_box * [-half_extents_m, half_extents_m]`.
#[derive(Debug, Clone)]
pub struct TestBox {
    pub id: u32,
    pub material: Material,
    pub world_from_box: Pose3,
    pub half_extents_m: Vector3<f64>,
}

/// A vertical cylinder (open tube: its side only) from `z_min_m` to `z_max_m`.
#[derive(Debug, Clone)]
pub struct TestCylinder {
    pub id: u32,
    pub material: Material,
    pub centre_xy_m: [f64; 2],
    pub radius_m: f64,
    pub z_min_m: f64,
    pub z_max_m: f64,
}

/// Ground `z = z0 + slope_x * x + slope_y * y` (or none), plus boxes and cylinders.
#[derive(Debug, Clone, Default)]
pub struct TestWorld {
    pub ground: Option<[f64; 3]>,
    pub boxes: Vec<TestBox>,
    pub cylinders: Vec<TestCylinder>,
}

impl TestWorld {
    /// An empty world: every ray misses.
    pub fn empty() -> Self {
        Self::default()
    }

    /// A flat ground at z = 0.
    pub fn flat_ground() -> Self {
        Self {
            ground: Some([0.0, 0.0, 0.0]),
            ..Self::default()
        }
    }

    /// Adds an axis-aligned box spanning `min`..`max`.
    pub fn with_aabb(self, id: u32, material: Material, min: [f64; 3], max: [f64; 3]) -> Self {
        let centre = Vector3::new(
            0.5 * (min[0] + max[0]),
            0.5 * (min[1] + max[1]),
            0.5 * (min[2] + max[2]),
        );
        let half = Vector3::new(
            0.5 * (max[0] - min[0]),
            0.5 * (max[1] - min[1]),
            0.5 * (max[2] - min[2]),
        );
        self.with_box(
            id,
            material,
            Pose3::translation(centre.x, centre.y, centre.z),
            half,
        )
    }

    /// Adds an oriented box.
    pub fn with_box(
        mut self,
        id: u32,
        material: Material,
        world_from_box: Pose3,
        half_extents_m: Vector3<f64>,
    ) -> Self {
        self.boxes.push(TestBox {
            id,
            material,
            world_from_box,
            half_extents_m,
        });
        self
    }

    /// Adds a vertical cylinder.
    pub fn with_cylinder(mut self, cylinder: TestCylinder) -> Self {
        self.cylinders.push(cylinder);
        self
    }

    /// Four walls (0.2 m thick, 3 m high) around the square `[-half, half]^2`, ids 10..13.
    pub fn square_room(self, half_side_m: f64) -> Self {
        let (h, t) = (half_side_m, 0.2);
        self.with_aabb(
            10,
            Material::Concrete,
            [h, -h - t, -1.0],
            [h + t, h + t, 3.0],
        )
        .with_aabb(
            11,
            Material::Concrete,
            [-h - t, -h - t, -1.0],
            [-h, h + t, 3.0],
        )
        .with_aabb(12, Material::Concrete, [-h, h, -1.0], [h, h + t, 3.0])
        .with_aabb(13, Material::Concrete, [-h, -h - t, -1.0], [h, -h, 3.0])
    }

    fn ground_hit(&self, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
        let [z0, sx, sy] = self.ground?;
        let gradient = Vector3::new(-sx, -sy, 1.0);
        let height_above = origin.z - z0 - sx * origin.x - sy * origin.y;
        let rate = gradient.dot(dir);
        if rate == 0.0 {
            return None;
        }
        let t = -height_above / rate;
        let normal = gradient.normalize();
        (t > 1e-9).then(|| (t, if rate > 0.0 { -normal } else { normal }))
    }
}

fn box_hit(b: &TestBox, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
    let o = b.world_from_box.inverse_transform_point(origin);
    let d = b.world_from_box.inverse_transform_vector(dir);
    let (mut t_enter, mut t_exit, mut axis) = (f64::NEG_INFINITY, f64::INFINITY, 0);
    for k in 0..3 {
        let h = b.half_extents_m[k];
        if d[k].abs() < 1e-15 {
            if o[k].abs() > h {
                return None;
            }
            continue;
        }
        let (t0, t1) = ((-h - o[k]) / d[k], (h - o[k]) / d[k]);
        let (near, far) = if t0 < t1 { (t0, t1) } else { (t1, t0) };
        if near > t_enter {
            t_enter = near;
            axis = k;
        }
        t_exit = t_exit.min(far);
    }
    if t_enter > t_exit || t_enter <= 1e-9 {
        return None;
    }
    let mut normal_in_box = Vector3::zeros();
    normal_in_box[axis] = -d[axis].signum();
    Some((t_enter, b.world_from_box.transform_vector(&normal_in_box)))
}

fn cylinder_hit(
    c: &TestCylinder,
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
) -> Option<(f64, Vector3<f64>)> {
    let (fx, fy) = (origin.x - c.centre_xy_m[0], origin.y - c.centre_xy_m[1]);
    let a = dir.x * dir.x + dir.y * dir.y;
    if a < 1e-15 {
        return None;
    }
    let b = 2.0 * (fx * dir.x + fy * dir.y);
    let cc = fx * fx + fy * fy - c.radius_m * c.radius_m;
    let disc = b * b - 4.0 * a * cc;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    // The near side from outside, the far side from inside (a silo around the sensor).
    for t in [(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)] {
        let z = origin.z + t * dir.z;
        if t > 1e-9 && z >= c.z_min_m && z <= c.z_max_m {
            let radial = Vector3::new(fx + t * dir.x, fy + t * dir.y, 0.0) / c.radius_m;
            let normal = if radial.dot(dir) > 0.0 {
                -radial
            } else {
                radial
            };
            return Some((t, normal));
        }
    }
    None
}

impl RayCaster for TestWorld {
    fn cast_ray(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_range_m: f64,
    ) -> Option<RayHit> {
        let mut best: Option<RayHit> = None;
        let mut consider = |hit: Option<(f64, Vector3<f64>)>, object_id, material| {
            if let Some((t, normal)) = hit
                && t <= max_range_m
                && best.is_none_or(|b| t < b.distance_m)
            {
                best = Some(RayHit {
                    distance_m: t,
                    normal,
                    object_id,
                    material,
                });
            }
        };
        consider(self.ground_hit(origin, dir), GROUND_ID, Material::Ground);
        for b in &self.boxes {
            consider(box_hit(b, origin, dir), b.id, b.material);
        }
        for c in &self.cylinders {
            consider(cylinder_hit(c, origin, dir), c.id, c.material);
        }
        best
    }
}

impl Terrain for TestWorld {
    fn ground_height_m(&self, x: f64, y: f64) -> f64 {
        self.ground.map_or(0.0, |[z0, sx, sy]| z0 + sx * x + sy * y)
    }
}

/// Separating-axis test of two oriented boxes (centre, rotation columns = box axes, half extents).
pub fn boxes_overlap(
    a: (&Vector3<f64>, &Matrix3<f64>, &Vector3<f64>),
    b: (&Vector3<f64>, &Matrix3<f64>, &Vector3<f64>),
) -> bool {
    let (ca, ra, ha) = a;
    let (cb, rb, hb) = b;
    let t = cb - ca;
    let mut axes: Vec<Vector3<f64>> = Vec::with_capacity(15);
    for i in 0..3 {
        axes.push(ra.column(i).into_owned());
        axes.push(rb.column(i).into_owned());
        for j in 0..3 {
            let cross = ra.column(i).cross(&rb.column(j));
            if cross.norm() > 1e-9 {
                axes.push(cross.normalize());
            }
        }
    }
    axes.iter().all(|axis| {
        let radius = |r: &Matrix3<f64>, h: &Vector3<f64>| {
            (0..3)
                .map(|k| h[k] * r.column(k).dot(axis).abs())
                .sum::<f64>()
        };
        t.dot(axis).abs() <= radius(ra, ha) + radius(rb, hb)
    })
}

impl Collider for TestWorld {
    fn box_collision(&self, world_from_body: &Pose3, half_extents_m: &Vector3<f64>) -> Option<u32> {
        let body_rot = *world_from_body.rotation.to_rotation_matrix().matrix();
        let body = (
            &world_from_body.translation.vector,
            &body_rot,
            half_extents_m,
        );
        for b in &self.boxes {
            let rot = *b.world_from_box.rotation.to_rotation_matrix().matrix();
            if boxes_overlap(
                body,
                (
                    &b.world_from_box.translation.vector,
                    &rot,
                    &b.half_extents_m,
                ),
            ) {
                return Some(b.id);
            }
        }
        for c in &self.cylinders {
            let centre = Vector3::new(
                c.centre_xy_m[0],
                c.centre_xy_m[1],
                0.5 * (c.z_min_m + c.z_max_m),
            );
            let half = Vector3::new(c.radius_m, c.radius_m, 0.5 * (c.z_max_m - c.z_min_m));
            if boxes_overlap(body, (&centre, &Matrix3::identity(), &half)) {
                return Some(c.id);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    #[test]
    fn rays_hit_the_nearest_surface_with_a_facing_normal() {
        let world = TestWorld::flat_ground().with_aabb(
            5,
            Material::Concrete,
            [4.0, -1.0, 0.0],
            [4.2, 1.0, 2.0],
        );
        let origin = Point3::new(0.0, 0.0, 1.0);
        let hit = world.cast_ray(&origin, &Vector3::x(), 100.0).expect("wall");
        assert_eq!(hit.object_id, 5);
        assert!((hit.distance_m - 4.0).abs() < 1e-12);
        assert!((hit.normal - -Vector3::x()).norm() < 1e-12);
        let down = world
            .cast_ray(&origin, &-Vector3::z(), 100.0)
            .expect("ground");
        assert_eq!(down.object_id, GROUND_ID);
        assert!((down.distance_m - 1.0).abs() < 1e-12);
        assert!(world.cast_ray(&origin, &Vector3::x(), 3.9).is_none());
    }

    #[test]
    fn tilted_box_overlap_matches_geometry() {
        let world =
            TestWorld::empty().with_aabb(3, Material::Concrete, [1.0, -1.0, 0.0], [1.2, 1.0, 1.0]);
        let half = Vector3::new(0.5, 0.1, 0.1);
        let at = |x: f64, yaw: f64| {
            Pose3::from_parts(
                nalgebra::Translation3::new(x, 0.0, 0.5),
                UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            )
        };
        assert_eq!(world.box_collision(&at(0.45, 0.0), &half), None);
        assert_eq!(world.box_collision(&at(0.55, 0.0), &half), Some(3));
        // Turned by 90 degrees the box reaches only 0.1 m along x.
        assert_eq!(
            world.box_collision(&at(0.85, std::f64::consts::FRAC_PI_2), &half),
            None
        );
    }
}
