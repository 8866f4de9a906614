//! The built-in demo site: what the workstation shows on first start, with no file needed.
//!
//! Owns one hand-made layout over the default config: a four-storey building with a netted
//! scaffold wrapped round its south-west corner and a partly erected one on its north face, a
//! free-standing sheeted run being dismantled, a tower, a partly erected L, and clutter chosen
//! to tempt a detector (a tube bundle, a pipe rack, a mesh fence, a hoarding, a truck loaded
//! with tubes, containers, trees, poles, people). The robot starts at (0, 0) facing +x, the
//! building's corner scaffold ahead. The layout keeps the generator's placement rules (a test
//! checks it); the ground and the small details come from the development seed [`DEMO_SEED`].

use std::f64::consts::{FRAC_PI_2, PI};

use super::building::BuildingSpec;
use super::clutter::{ClutterKind, ClutterSpec};
use super::config::SiteConfig;
use super::ground::Ground;
use super::layout::{Grid, Layout, corner_wrap_runs, face_run, l_shape_runs, run, tower_run};
use super::scaffold::ScaffoldSpec;
use super::site::{Site, Stream, stream};
use super::truth::{Cover, ScaffoldKind, ScaffoldState};

/// The seed of the demo's ground and details (a development seed).
pub const DEMO_SEED: u64 = 7;

fn grid(bay_length_m: f64, bays_deep: u32, bay_depth_m: f64, lifts: u32) -> Grid {
    Grid {
        bay_length_m,
        bays_deep,
        bay_depth_m,
        lift_height_m: 2.0,
        lifts,
    }
}

#[allow(clippy::too_many_arguments)]
fn clutter(
    kind: ClutterKind,
    variant: &'static str,
    x: f64,
    y: f64,
    yaw_rad: f64,
    l: f64,
    w: f64,
    h: f64,
    count: u32,
) -> ClutterSpec {
    ClutterSpec {
        kind,
        variant,
        center: (x, y),
        yaw_rad,
        length_m: l,
        width_m: w,
        height_m: h,
        count,
    }
}

/// The demo's layout (also used by tests).
pub fn demo_layout(config: &SiteConfig) -> Layout {
    let gap = config.scaffolds.wall_gap_m;
    let building = BuildingSpec {
        center: (15.0, 8.0),
        yaw_rad: 0.0,
        length_m: 18.0,
        width_m: 10.0,
        height_m: 12.0,
    };
    let scaffold = |kind, state, cover, building, runs: Vec<_>| ScaffoldSpec {
        kind,
        state,
        cover,
        building,
        runs,
    };
    let scaffolds = vec![
        // Round the south-west corner: up the west face, then along the south face.
        scaffold(
            ScaffoldKind::CornerWrap,
            ScaffoldState::Complete,
            Cover::Netting,
            Some(0),
            corner_wrap_runs(&building, 3, 4, 6, &grid(2.5, 1, 1.0, 5), gap).to_vec(),
        ),
        scaffold(
            ScaffoldKind::Straight,
            ScaffoldState::PartlyErected,
            Cover::None,
            Some(0),
            vec![face_run(&building, 2, 2.5, 5, &grid(2.4, 2, 0.73, 4), gap)],
        ),
        scaffold(
            ScaffoldKind::Straight,
            ScaffoldState::PartlyDismantled,
            Cover::Sheeting,
            None,
            vec![run((6.0, -14.0), PI, 8, &grid(2.5, 1, 1.0, 3), true)],
        ),
        scaffold(
            ScaffoldKind::Tower,
            ScaffoldState::Complete,
            Cover::None,
            None,
            vec![tower_run((-14.0, 12.0), 0.3, &grid(2.2, 2, 1.0, 3))],
        ),
        scaffold(
            ScaffoldKind::LShape,
            ScaffoldState::PartlyErected,
            Cover::None,
            None,
            l_shape_runs((-22.0, -8.0), FRAC_PI_2, 4, 2, &grid(2.0, 1, 1.0, 4)).to_vec(),
        ),
    ];
    use ClutterKind as K;
    let clutter = vec![
        clutter(K::Container, "20ft", 8.0, -6.0, 0.0, 6.06, 2.44, 2.59, 1),
        clutter(
            K::Container,
            "stacked_20ft",
            20.0,
            -22.0,
            FRAC_PI_2,
            6.06,
            2.44,
            5.18,
            2,
        ),
        clutter(
            K::MaterialStack,
            "tube_bundle",
            -6.0,
            -7.0,
            0.2,
            5.0,
            0.6,
            0.35,
            5,
        ),
        clutter(
            K::MaterialStack,
            "timber",
            -6.0,
            -10.5,
            0.0,
            4.0,
            1.2,
            0.8,
            1,
        ),
        clutter(K::PipeRack, "double", -2.0, 10.0, 0.0, 5.2, 2.2, 3.0, 3),
        clutter(K::Fence, "mesh", -9.5, -22.0, 0.0, 21.0, 0.7, 2.0, 6),
        clutter(
            K::Hoarding,
            "plywood",
            27.0,
            0.0,
            FRAC_PI_2,
            12.2,
            1.4,
            2.4,
            5,
        ),
        clutter(K::Vehicle, "van", 17.0, -8.0, 0.5, 5.4, 2.0, 2.5, 1),
        clutter(
            K::Vehicle,
            "flatbed_truck",
            -16.0,
            2.0,
            0.0,
            8.0,
            2.5,
            3.2,
            1,
        ),
        clutter(K::Tree, "deciduous", 24.0, 24.0, 0.0, 5.0, 5.0, 7.0, 1),
        clutter(K::Tree, "deciduous", -24.0, 22.0, 0.0, 4.4, 4.4, 6.0, 1),
        clutter(K::Pole, "lamp", 0.0, -5.0, 0.0, 1.2, 0.4, 8.0, 1),
        clutter(K::Pole, "utility", -10.0, 22.0, 0.4, 1.8, 0.4, 9.0, 1),
        clutter(K::Person, "standing", 2.5, 6.0, 0.0, 0.5, 0.5, 1.78, 1),
        clutter(K::Person, "standing", -11.0, -11.0, 1.0, 0.5, 0.5, 1.65, 1),
        clutter(K::Person, "standing", 13.0, -1.0, 2.0, 0.5, 0.5, 1.85, 1),
    ];
    Layout {
        buildings: vec![building],
        scaffolds,
        clutter,
    }
}

/// Builds the demo site.
pub fn demo_site() -> Site {
    let config = SiteConfig::default();
    let ground = Ground::generate(
        &config.ground,
        config.region_size_m,
        &mut stream(DEMO_SEED, Stream::Ground),
    );
    let layout = demo_layout(&config);
    Site::assemble(DEMO_SEED, config, ground, &layout)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::layout::violations;

    #[test]
    fn the_demo_keeps_the_placement_rules_and_has_every_kind_of_scaffold() {
        let config = SiteConfig::default();
        let broken = violations(&config, &demo_layout(&config));
        assert!(broken.is_empty(), "{broken:?}");
        let site = Site::demo();
        let kinds: Vec<ScaffoldKind> = site.truth.scaffolds.iter().map(|s| s.kind).collect();
        for kind in [
            ScaffoldKind::Straight,
            ScaffoldKind::LShape,
            ScaffoldKind::CornerWrap,
            ScaffoldKind::Tower,
        ] {
            assert!(kinds.contains(&kind), "{kind:?}");
        }
        assert_eq!(site.truth.buildings.len(), 1);
        assert!(site.truth.clutter.len() >= 10);
        assert_eq!(site, Site::demo(), "the demo is the same every time");
    }
}
