//! Tests of scaffold building: part counts, rays at parts, covers, states.

use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::*;
use crate::sim::RayCaster;
use crate::sim::world::World;

fn straight(bays: u32, deep: u32, lifts: u32) -> RunSpec {
    RunSpec {
        origin: (0.0, 0.0),
        yaw_rad: 0.0,
        bays,
        bay_length_m: 2.5,
        bays_deep: deep,
        bay_depth_m: 1.0,
        lifts,
        lift_height_m: 2.0,
        inner_open: false,
        start_open: true,
        end_open: true,
        brace_all_faces: false,
    }
}

fn build(run: RunSpec, cover: Cover) -> (ScaffoldTruth, Assembly) {
    let spec = ScaffoldSpec {
        kind: ScaffoldKind::Straight,
        state: ScaffoldState::Complete,
        cover,
        building: None,
        runs: vec![run],
    };
    let mut asm = Assembly::new();
    let config = ScaffoldConfig {
        covered_bays_fraction: [1.0, 1.0],
        ..ScaffoldConfig::default()
    };
    let truth = build_scaffold(
        &spec,
        1,
        None,
        &config,
        &Ground::flat(0.0),
        &mut Pcg64::seed_from_u64(1),
        &mut asm,
    );
    (truth, asm)
}

#[test]
fn a_complete_run_has_the_parts_its_bays_and_lifts_call_for() {
    for (nb, nd, nl) in [(4u32, 1u32, 3u32), (7, 2, 5), (1, 1, 2)] {
        let (truth, asm) = build(straight(nb, nd, nl), Cover::Netting);
        let c = truth.runs[0].part_counts;
        let boards = 2; // 1.0 m deep bays in boards of at most 0.6 m
        assert_eq!(c.standard, (nb + 1) * (nd + 1));
        // Lines of ledgers at the kicker and every lift, plus two rails per lift on the outer face.
        assert_eq!(c.ledger, (nl + 1) * (nd + 1) * nb + 2 * nl * nb);
        // Transoms at every boundary and level, plus two end rails per lift at both free ends.
        assert_eq!(c.transom, (nl + 1) * (nb + 1) * nd + 2 * 2 * nl);
        assert_eq!(c.deck, nl * nb * nd * boards);
        assert_eq!(c.toe_board, nl * nb);
        let braced_bays = (0..nb)
            .filter(|&i| i == 0 || i + 1 == nb || i % 4 == 0)
            .count() as u32;
        assert_eq!(c.brace, braced_bays * nl);
        assert_eq!((c.netting, c.sheeting), (nb, 0));
        assert_eq!(
            truth.runs[0].parts.len() as u32,
            c.standard + c.ledger + c.transom + c.deck + c.brace + c.toe_board + c.netting
        );
        assert_eq!(asm.primitives.len(), truth.runs[0].parts.len());
        let top = nl as f64 * 2.0 + STANDARD_TOP_M;
        // The top guardrail, level with the standards' tops, is the highest part.
        assert!((truth.runs[0].height_m - (top + 0.02415)).abs() < 1e-9);
    }
}

#[test]
fn a_ray_at_a_standard_hits_that_standard() {
    let (truth, asm) = build(straight(3, 1, 2), Cover::None);
    let world = World::new(asm.primitives.clone(), Ground::flat(0.0));
    // The standard at x = 2.5 on the outer line, seen from the outer side at 1 m.
    let hit = world
        .cast_ray(&Point3::new(2.5, -5.0, 1.0), &Vector3::y(), 50.0)
        .unwrap();
    let id = hit.object_id;
    let part = truth.runs[0]
        .parts
        .iter()
        .find(|p| p.object_id == id)
        .unwrap();
    assert_eq!(part.kind, PartKind::Standard);
    assert!((hit.distance_m - (5.0 - 0.02415)).abs() < 1e-6);
    assert_eq!(asm.objects[id as usize].scaffold, Some(1));
    // Straight down an inner standard (no rails on the inner face): its top cap, 1 m above
    // the top lift.
    let hit = world
        .cast_ray(&Point3::new(2.5, 1.0, 20.0), &-Vector3::z(), 50.0)
        .unwrap();
    let part = truth.runs[0]
        .parts
        .iter()
        .find(|p| p.object_id == hit.object_id)
        .unwrap();
    assert_eq!(part.kind, PartKind::Standard);
    assert!((hit.distance_m - (20.0 - 5.0)).abs() < 1e-6);
}

#[test]
fn netting_hangs_in_front_of_the_steel_as_its_own_primitive() {
    let (truth, asm) = build(straight(3, 1, 2), Cover::Netting);
    let world = World::new(asm.primitives, Ground::flat(0.0));
    let hit = world
        .cast_ray(&Point3::new(1.2, -5.0, 1.0), &Vector3::y(), 50.0)
        .unwrap();
    assert_eq!(hit.material, Material::Netting);
    assert_eq!(
        asm.objects[hit.object_id as usize].class,
        ObjectClass::ScaffoldCover
    );
    // Recast from just behind the netting: the deck or a ledger or the ground beyond, never the net.
    let from = Point3::new(1.2, -5.0 + hit.distance_m + 1e-4, 1.0);
    let behind = world.cast_ray(&from, &Vector3::y(), 50.0);
    assert!(behind.is_none_or(|h| h.material != Material::Netting));
    assert!(truth.runs[0].footprint.depth_m > 1.0 + COVER_OFFSET_M);
}

#[test]
fn a_partly_erected_run_steps_down_and_loses_its_top_decks() {
    let spec = ScaffoldSpec {
        kind: ScaffoldKind::Straight,
        state: ScaffoldState::PartlyErected,
        cover: Cover::None,
        building: None,
        runs: vec![straight(8, 1, 5)],
    };
    let mut asm = Assembly::new();
    let truth = build_scaffold(
        &spec,
        1,
        None,
        &ScaffoldConfig::default(),
        &Ground::flat(0.0),
        &mut Pcg64::seed_from_u64(4),
        &mut asm,
    );
    let c = truth.runs[0].part_counts;
    assert!(c.deck < 5 * 8 * 2);
    assert_eq!(c.standard, 9 * 2);
    assert_eq!(truth.runs[0].lifts, 5);
}
