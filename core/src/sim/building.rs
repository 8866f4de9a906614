//! Buildings: four walls with rows of windows (some glazed) and a door, floor slabs and a roof.
//!
//! Owns turning a [`BuildingSpec`] (a rectangle and a height) into wall pieces around the
//! openings and its [`BuildingTruth`]. All pieces of one building share one object id (class
//! `Building`; glass panes included). It does not choose where buildings go (`layout`, `demo`).
//!
//! A building's frame: x along its length, y across its width, centred; the footprint is the
//! walls' outer faces. The floor level is the highest ground under the footprint; walls reach
//! 0.3 m below the lowest ground so no gap shows on a slope.

use nalgebra::{Point3, Vector3};
use rand::{Rng, RngExt};

use super::config::BuildingConfig;
use super::ground::Ground;
use super::shapes::Shape;
use super::site::Assembly;
use super::truth::{BuildingTruth, Footprint};
use super::{Material, ObjectClass};

const SLAB_M: f64 = 0.25;
const PARAPET_M: f64 = 0.3;
const DOOR_WIDTH_M: f64 = 1.4;
const DOOR_HEIGHT_M: f64 = 2.3;
const WINDOW_WIDTH_M: f64 = 1.2;
const SILL_M: f64 = 0.9;

/// A building, laid out.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildingSpec {
    pub center: (f64, f64),
    pub yaw_rad: f64,
    pub length_m: f64,
    pub width_m: f64,
    pub height_m: f64,
}

impl BuildingSpec {
    pub fn footprint(&self) -> Footprint {
        Footprint {
            center_x_m: self.center.0,
            center_y_m: self.center.1,
            length_m: self.length_m,
            depth_m: self.width_m,
            yaw_rad: self.yaw_rad,
        }
    }

    /// Map position of a point in the building's frame.
    pub fn to_map(&self, x: f64, y: f64) -> (f64, f64) {
        let (c, s) = (self.yaw_rad.cos(), self.yaw_rad.sin());
        (self.center.0 + c * x - s * y, self.center.1 + s * x + c * y)
    }
}

/// An opening in a wall: along-wall span and height span (from the floor level).
#[derive(Debug, Clone, Copy)]
struct Opening {
    u0: f64,
    u1: f64,
    z0: f64,
    z1: f64,
    glazed: bool,
}

/// Builds one building as one object.
pub fn build_building<R: Rng>(
    spec: &BuildingSpec,
    config: &BuildingConfig,
    ground: &Ground,
    rng: &mut R,
    asm: &mut Assembly,
) -> BuildingTruth {
    let id = asm.object(ObjectClass::Building, None, None);
    let (hl, hw) = (spec.length_m * 0.5, spec.width_m * 0.5);
    let (ground_lo, base) = ground.range_under_rect(spec.center, (hl, hw), spec.yaw_rad);
    let t = config.wall_thickness_m.min(hw * 0.5).min(hl * 0.5);
    let storey_h = config.storey_height_m;
    let storeys = ((spec.height_m / storey_h).floor() as u32).max(1);
    let bottom = ground_lo - 0.3 - base;
    let top = spec.height_m;

    // Walls in the building frame: (start, direction, length, inward normal), counter-clockwise,
    // the long walls full length and the short ones between them.
    let walls = [
        ((-hl, -hw), (1.0, 0.0), spec.length_m),
        ((hl, -hw + t), (0.0, 1.0), spec.width_m - 2.0 * t),
        ((hl, hw), (-1.0, 0.0), spec.length_m),
        ((-hl, hw - t), (0.0, -1.0), spec.width_m - 2.0 * t),
    ];
    let door_wall = rng.random_range(0..walls.len());
    for (w, &((sx, sy), (dx, dy), len)) in walls.iter().enumerate() {
        let mut openings = Vec::new();
        let per_row = ((len - 1.6) / config.window_spacing_m).floor().max(0.0) as usize;
        let width = WINDOW_WIDTH_M.min(config.window_spacing_m * 0.6);
        let window_h = (storey_h - SILL_M - 0.7).max(0.3);
        let first = 0.5 * (len - (per_row.saturating_sub(1)) as f64 * config.window_spacing_m);
        let door_at = (per_row > 0).then(|| rng.random_range(0..per_row));
        for s in 0..storeys {
            for m in 0..per_row {
                let u = first + m as f64 * config.window_spacing_m;
                let floor = s as f64 * storey_h;
                let (half, z0, z1) = if s == 0 && w == door_wall && door_at == Some(m) {
                    (
                        0.5 * DOOR_WIDTH_M.min(config.window_spacing_m * 0.8),
                        0.0,
                        DOOR_HEIGHT_M.min(storey_h - 0.3),
                    )
                } else {
                    (0.5 * width, floor + SILL_M, floor + SILL_M + window_h)
                };
                if z1 > top - PARAPET_M - SLAB_M {
                    continue;
                }
                let glazed = z0 > 0.0 && rng.random_bool(config.glazed_fraction);
                openings.push(Opening {
                    u0: u - half,
                    u1: u + half,
                    z0,
                    z1,
                    glazed,
                });
            }
        }
        // The wall's own frame: u along it, v into the building, z up from the floor level.
        let piece = |asm: &mut Assembly,
                     u0: f64,
                     u1: f64,
                     v0: f64,
                     v1: f64,
                     z0: f64,
                     z1: f64,
                     material: Material| {
            let (uc, vc) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
            // Inward normal is the direction turned left.
            let (x, y) = (sx + dx * uc - dy * vc, sy + dy * uc + dx * vc);
            let (mx, my) = spec.to_map(x, y);
            let yaw = spec.yaw_rad + dy.atan2(dx);
            let half = Vector3::new(0.5 * (u1 - u0), 0.5 * (v1 - v0), 0.5 * (z1 - z0));
            asm.add(
                Shape::yaw_box(Point3::new(mx, my, base + 0.5 * (z0 + z1)), yaw, half),
                material,
                id,
            );
        };
        // Vertical strips between opening edges; in each, the wall minus the openings it crosses.
        let mut edges: Vec<f64> = vec![0.0, len];
        for o in &openings {
            edges.push(o.u0);
            edges.push(o.u1);
        }
        edges.sort_by(f64::total_cmp);
        edges.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        for pair in edges.windows(2) {
            let (ua, ub) = (pair[0], pair[1]);
            if ub - ua < 1e-6 {
                continue;
            }
            let mid = 0.5 * (ua + ub);
            let mut holes: Vec<&Opening> = openings
                .iter()
                .filter(|o| o.u0 < mid && mid < o.u1)
                .collect();
            holes.sort_by(|a, b| a.z0.total_cmp(&b.z0));
            let mut z = bottom;
            for hole in holes {
                if hole.z0 > z {
                    piece(asm, ua, ub, 0.0, t, z, hole.z0, Material::Concrete);
                }
                if hole.glazed {
                    piece(
                        asm,
                        ua,
                        ub,
                        0.5 * t - 0.005,
                        0.5 * t + 0.005,
                        hole.z0,
                        hole.z1,
                        Material::Glass,
                    );
                }
                z = hole.z1;
            }
            piece(asm, ua, ub, 0.0, t, z, top, Material::Concrete);
        }
    }
    // Floor slabs and the roof, inside the walls.
    let inner = Vector3::new(hl - t, hw - t, SLAB_M * 0.5);
    for s in 0..=storeys {
        let z_top = if s == storeys {
            top - PARAPET_M
        } else {
            s as f64 * storey_h
        };
        if s > 0 && s < storeys && z_top > top - PARAPET_M - SLAB_M {
            continue;
        }
        let center = Point3::new(spec.center.0, spec.center.1, base + z_top - SLAB_M * 0.5);
        asm.add(
            Shape::yaw_box(center, spec.yaw_rad, inner),
            Material::Concrete,
            id,
        );
    }
    BuildingTruth {
        object_id: id,
        footprint: spec.footprint(),
        base_height_m: base,
        height_m: top,
        storeys,
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    use super::*;
    use crate::sim::RayCaster;
    use crate::sim::world::World;

    fn building() -> (BuildingTruth, World) {
        let spec = BuildingSpec {
            center: (20.0, 0.0),
            yaw_rad: 0.0,
            length_m: 10.0,
            width_m: 8.0,
            height_m: 9.0,
        };
        let mut asm = Assembly::new();
        let truth = build_building(
            &spec,
            &BuildingConfig::default(),
            &Ground::flat(0.0),
            &mut Pcg64::seed_from_u64(2),
            &mut asm,
        );
        (truth, World::new(asm.primitives, Ground::flat(0.0)))
    }

    #[test]
    fn a_ray_at_a_wall_between_windows_hits_its_outer_face() {
        let (truth, world) = building();
        assert_eq!(truth.storeys, 3);
        // Windows start 0.9 m above each floor and the door is mid-wall: here the west wall is solid.
        let hit = world
            .cast_ray(&Point3::new(0.0, 2.5, 0.5), &Vector3::x(), 100.0)
            .unwrap();
        assert_eq!(hit.object_id, truth.object_id);
        assert!((hit.distance_m - 15.0).abs() < 1e-9);
        assert!((hit.normal + Vector3::x()).norm() < 1e-9);
        // From above: the roof, inside the parapet.
        let hit = world
            .cast_ray(&Point3::new(20.0, 0.0, 30.0), &-Vector3::z(), 100.0)
            .unwrap();
        assert!((hit.distance_m - (30.0 - 9.0 + PARAPET_M)).abs() < 1e-9);
    }

    #[test]
    fn some_rays_pass_through_window_openings_into_the_building() {
        let (_, world) = building();
        // Across the long south wall at window height on the first floor.
        let inside = (0..100)
            .filter(|k| {
                let x = 15.2 + 0.096 * *k as f64;
                let hit = world.cast_ray(&Point3::new(x, -10.0, 4.5), &Vector3::y(), 100.0);
                hit.is_some_and(|h| h.distance_m > 6.5 || h.material == Material::Glass)
            })
            .count();
        assert!(
            inside > 10 && inside < 90,
            "{inside} of 100 rays went through openings"
        );
    }
}
