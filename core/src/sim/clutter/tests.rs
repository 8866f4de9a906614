//! Tests of clutter building: every kind inside its footprint, rays at a person.

use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::*;
use crate::sim::RayCaster;
use crate::sim::world::World;

#[test]
fn every_kind_builds_inside_its_footprint_and_height() {
    let mut rng = Pcg64::seed_from_u64(5);
    for _ in 0..20 {
        for kind in ClutterKind::ALL {
            let mut spec = ClutterSpec::sample(kind, &mut rng);
            // Unturned, so the parts' bounding boxes are the parts.
            spec.center = (3.0, -2.0);
            let mut asm = Assembly::new();
            let truth = build_clutter(&spec, &Ground::flat(0.0), &mut rng, &mut asm);
            assert!(!asm.primitives.is_empty(), "{kind:?}");
            assert_eq!(asm.objects[truth.object_id as usize].class, kind.class());
            for p in &asm.primitives {
                let bb = p.shape.aabb();
                assert!(
                    bb.max.z <= truth.base_height_m + truth.height_m + 0.05,
                    "{kind:?} {} too tall",
                    spec.variant
                );
                for (x, y) in [(bb.min.x, bb.min.y), (bb.max.x, bb.max.y)] {
                    assert!(
                        truth.footprint.contains(x, y, 0.01),
                        "{kind:?} {} reaches ({x}, {y})",
                        spec.variant
                    );
                }
            }
        }
    }
}

#[test]
fn a_person_is_hit_at_chest_height() {
    let spec = ClutterSpec {
        center: (5.0, 0.0),
        ..ClutterSpec::sample(ClutterKind::Person, &mut Pcg64::seed_from_u64(1))
    };
    let mut asm = Assembly::new();
    let truth = build_clutter(
        &spec,
        &Ground::flat(0.0),
        &mut Pcg64::seed_from_u64(1),
        &mut asm,
    );
    let world = World::new(asm.primitives, Ground::flat(0.0));
    let hit = world
        .cast_ray(&Point3::new(0.0, 0.0, 1.2), &Vector3::x(), 50.0)
        .unwrap();
    assert_eq!(hit.object_id, truth.object_id);
    assert!((hit.distance_m - (5.0 - 0.19)).abs() < 1e-9);
    assert_eq!(hit.material, Material::Fabric);
}
