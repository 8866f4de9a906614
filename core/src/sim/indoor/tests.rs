use super::*;
use crate::sim::{Laser2d, Laser2dConfig, RayCaster};
use crate::types::{Pose3, Time};

#[test]
fn the_same_seed_builds_the_same_building_and_another_seed_another() {
    let a = IndoorSite::generate(3, &IndoorConfig::default()).expect("valid");
    let b = IndoorSite::generate(3, &IndoorConfig::default()).expect("valid");
    let c = IndoorSite::generate(4, &IndoorConfig::default()).expect("valid");
    assert_eq!(a.truth, b.truth);
    assert_ne!(a.truth, c.truth);
    assert!(a.truth.rooms.len() >= 3);
    assert!(a.truth.doors.len() >= a.truth.rooms.len());
    assert!(
        a.truth
            .obstacles
            .iter()
            .any(|o| o.kind != ObstacleKind::Wall)
    );
}

#[test]
fn the_laser_at_the_start_sees_the_corridor_walls_all_round() {
    let indoor = IndoorSite::generate(1, &IndoorConfig::default()).expect("valid");
    let mut laser = Laser2d::new(Laser2dConfig::default(), 5);
    let scan = laser.scan(&indoor.site.world, Time::ZERO, &|_| {
        Pose3::translation(0.1, 0.0, 0.51)
    });
    // To the left and right the corridor walls (or a door's jambs) are about half the
    // corridor away.
    let half = 0.5 * (indoor.truth.corridor.max_y_m - indoor.truth.corridor.min_y_m);
    for sector in [45usize..135, 225..315] {
        let nearest = sector
            .map(|b| f64::from(scan.ranges_m[b]))
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest > half - 0.1 && nearest < half + 0.5,
            "{nearest} vs {half}"
        );
    }
    // Backwards the west wall is 1.2 m (+0.1 m laser offset) away.
    let back = f64::from(scan.ranges_m[0]);
    assert!((back - 1.3).abs() < 0.1, "{back}");
    let hit = indoor.site.world.cast_ray(
        &Point3::new(0.0, 0.0, 0.51),
        &Vector3::new(-1.0, 0.0, 0.0),
        20.0,
    );
    assert!(hit.is_some());
}

#[test]
fn doors_are_open_and_clutter_keeps_their_approach_free() {
    for seed in 0..10 {
        let indoor = IndoorSite::generate(seed, &IndoorConfig::default()).expect("valid");
        for d in &indoor.truth.doors {
            assert!(d.width_m >= 1.1);
            for o in &indoor.truth.obstacles {
                let r = o.outline.bounds();
                assert!(!r.overlaps(&d.gap), "seed {seed}: {o:?} blocks door {d:?}");
                if o.kind != ObstacleKind::Wall {
                    assert!(
                        !r.overlaps(&d.gap.grown(1.0)),
                        "seed {seed}: {o:?} in a door's approach"
                    );
                }
            }
        }
    }
}

#[test]
fn a_bad_config_is_named() {
    let config = IndoorConfig {
        door_width_m: [1.4, 1.0],
        ..IndoorConfig::default()
    };
    let err = IndoorSite::generate(0, &config).expect_err("invalid");
    assert!(err.contains("door_width_m"), "{err}");
}
