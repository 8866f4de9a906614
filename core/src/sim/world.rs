//! The world a sensor sees and a robot bumps into: primitives in a BVH plus the ground.
//!
//! Owns [`World`], which implements [`RayCaster`], [`Terrain`] and [`Collider`] over the
//! primitives of `shapes` (through the flattened BVH of `bvh`) and the heightfield of `ground`.
//! It knows nothing of scaffolds or sites: a test can build a world from a handful of boxes.
//! The ground is object [`GROUND_OBJECT_ID`] with `Material::Ground`.
//! A ray meets the ground first: it is cheap, and its hit bounds the tree walk.

use nalgebra::{Point3, Vector3};

use super::bvh::Bvh;
use super::fan::{Fan, FanScratch};
use super::ground::Ground;
use super::shapes::{Aabb, Primitive};
use super::{Collider, Material, RayCaster, RayHit, Terrain};
use crate::types::Pose3;

/// The object id every ground hit carries.
pub const GROUND_OBJECT_ID: u32 = 0;

/// Primitives (in BVH leaf order) and the ground. `Send + Sync`; queries take `&self`.
#[derive(Clone, PartialEq)]
pub struct World {
    primitives: Vec<Primitive>,
    /// Bounds of each primitive, in the same order.
    primitive_bounds: Vec<Aabb>,
    bvh: Bvh,
    ground: Ground,
    bounds: Aabb,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("primitives", &self.primitives.len())
            .field("bvh_depth", &self.bvh.depth())
            .field("bounds", &self.bounds)
            .finish()
    }
}

impl World {
    /// A world of these primitives over this ground (the primitives are reordered for the tree).
    pub fn new(primitives: Vec<Primitive>, ground: Ground) -> World {
        let bounds: Vec<Aabb> = primitives.iter().map(|p| p.shape.aabb()).collect();
        let bvh = Bvh::build(&bounds);
        let mut slots: Vec<Option<Primitive>> = primitives.into_iter().map(Some).collect();
        let primitives: Vec<Primitive> = bvh
            .order()
            .iter()
            .filter_map(|&i| slots[i as usize].take())
            .collect();
        let primitive_bounds: Vec<Aabb> = primitives.iter().map(|p| p.shape.aabb()).collect();
        let bounds = bounds.iter().fold(Aabb::EMPTY, |acc, b| acc.union(b));
        World {
            primitives,
            primitive_bounds,
            bvh,
            ground,
            bounds,
        }
    }

    /// The primitives, in the tree's order (not the order given to `new`).
    pub fn primitives(&self) -> &[Primitive] {
        &self.primitives
    }

    /// Bounds of each primitive, in the tree's order.
    pub fn primitive_bounds(&self) -> &[Aabb] {
        &self.primitive_bounds
    }

    pub(super) fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    pub fn ground(&self) -> &Ground {
        &self.ground
    }

    /// Bounds of all primitives (not the ground); empty bounds for a world of ground only.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }
}

impl RayCaster for World {
    /// The nearest primitive or ground hit. A ray that starts inside a primitive does not hit
    /// that primitive, so a recast from just past a hit point continues behind the surface.
    fn cast_ray(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_range_m: f64,
    ) -> Option<RayHit> {
        // The ground first: it is cheap, and its hit bounds the tree walk.
        let ground = self.ground.ray_hit(origin, dir, max_range_m);
        let limit = ground.map_or(max_range_m, |(t, _)| t);
        let mut normal = Vector3::z();
        let object = self.bvh.cast(origin, dir, limit, |p, best_t| {
            let (t, n) = self.primitives[p as usize]
                .shape
                .ray_hit(origin, dir, best_t)?;
            normal = n;
            Some(t)
        });
        if let Some((t, p)) = object {
            let prim = &self.primitives[p as usize];
            return Some(RayHit {
                distance_m: t,
                normal,
                object_id: prim.object_id,
                material: prim.material,
            });
        }
        ground.map(|(t, n)| RayHit {
            distance_m: t,
            normal: n,
            object_id: GROUND_OBJECT_ID,
            material: Material::Ground,
        })
    }

    fn prepare_fan(&self, fan: &Fan<'_>, scratch: &mut FanScratch) {
        scratch.set_directions(fan);
        self.prepare_fan_ground(fan, scratch);
        self.prepare_fan_objects(fan, scratch);
    }

    fn cast_fan_beam(
        &self,
        fan: &Fan<'_>,
        scratch: &FanScratch,
        beam: usize,
        start_m: f64,
        range_m: f64,
    ) -> Option<RayHit> {
        self.fan_beam(fan, scratch, beam, start_m, range_m)
    }
}

impl Terrain for World {
    fn ground_height_m(&self, x: f64, y: f64) -> f64 {
        self.ground.height_at(x, y)
    }
}

impl Collider for World {
    fn box_collision(&self, world_from_body: &Pose3, half_extents_m: &Vector3<f64>) -> Option<u32> {
        let rotation = *world_from_body.rotation.to_rotation_matrix().matrix();
        let center = Point3::from(world_from_body.translation.vector);
        let e = rotation.abs() * half_extents_m;
        let query = Aabb {
            min: center - e,
            max: center + e,
        };
        self.bvh.find_overlapping(&query, |p| {
            let prim = &self.primitives[p as usize];
            prim.shape
                .overlaps_box(&center, &rotation, half_extents_m)
                .then_some(prim.object_id)
        })
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, UnitQuaternion};

    use super::*;
    use crate::sim::shapes::Shape;

    fn little_world() -> World {
        let wall = Primitive {
            shape: Shape::yaw_box(
                Point3::new(10.0, 0.0, 1.5),
                0.0,
                Vector3::new(0.15, 5.0, 1.5),
            ),
            material: Material::Concrete,
            object_id: 1,
        };
        let standard = Primitive {
            shape: Shape::tube(
                Point3::new(4.0, 2.0, 0.0),
                Point3::new(4.0, 2.0, 6.0),
                0.02415,
            ),
            material: Material::Steel,
            object_id: 2,
        };
        World::new(vec![wall, standard], Ground::flat(0.0))
    }

    #[test]
    fn a_ray_at_a_known_wall_hits_it_at_the_known_distance() {
        let world = little_world();
        let hit = world
            .cast_ray(&Point3::new(0.0, 0.0, 1.0), &Vector3::x(), 100.0)
            .unwrap();
        assert!((hit.distance_m - 9.85).abs() < 1e-9);
        assert_eq!((hit.object_id, hit.material), (1, Material::Concrete));
        assert!((hit.normal + Vector3::x()).norm() < 1e-9);
        assert!(
            world
                .cast_ray(&Point3::new(0.0, 0.0, 1.0), &Vector3::x(), 9.0)
                .is_none(),
            "out of range"
        );
    }

    #[test]
    fn a_ray_straight_down_lands_on_the_ground_or_the_top_of_a_tube() {
        let world = little_world();
        let hit = world
            .cast_ray(&Point3::new(2.0, 2.0, 3.0), &-Vector3::z(), 100.0)
            .unwrap();
        assert_eq!(hit.object_id, GROUND_OBJECT_ID);
        assert!((hit.distance_m - 3.0).abs() < 1e-9);
        let hit = world
            .cast_ray(&Point3::new(4.0, 2.0, 10.0), &-Vector3::z(), 100.0)
            .unwrap();
        assert_eq!(hit.object_id, 2);
        assert!((hit.distance_m - 4.0).abs() < 1e-9);
    }

    #[test]
    fn a_body_box_collides_with_a_tube_it_touches_and_not_the_ground() {
        let world = little_world();
        let half = Vector3::new(0.35, 0.15, 0.2);
        let at = |x: f64, yaw: f64| {
            Pose3::from_parts(
                Translation3::new(x, 2.0, 0.3),
                UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            )
        };
        assert_eq!(world.box_collision(&at(3.7, 0.0), &half), Some(2));
        assert_eq!(world.box_collision(&at(3.5, 0.0), &half), None);
        assert_eq!(
            world.box_collision(&at(3.5, std::f64::consts::FRAC_PI_2), &half),
            None
        );
        assert_eq!(
            world.box_collision(&at(1.0, 0.0), &half),
            None,
            "standing on the ground is no collision"
        );
    }
}
