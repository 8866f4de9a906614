//! The fan casting of `World` gives the answers of one `cast_ray` per beam.

use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::RngExt;

use super::*;
use crate::sim::beam::{cast_through, cast_through_fan, stream_rng};
use crate::sim::config::SiteConfig;
use crate::sim::site::Site;
use crate::sim::{RayCaster, Terrain};

/// (cos, sin) of the 128 OS1 elevations, top ring first (as the sensor orders them).
fn os1_beams() -> Vec<(f64, f64)> {
    (0..128)
        .map(|ring| {
            let el = (22.5 - 45.0 * ring as f64 / 127.0_f64).to_radians();
            (el.cos(), el.sin())
        })
        .collect()
}

/// Fans from random places on the site, sensor tilted by up to `tilt_deg` in roll and pitch.
fn random_fans(
    site: &Site,
    count: usize,
    tilt_deg: f64,
    seed: u64,
) -> Vec<(Point3<f64>, Vector3<f64>, Vector3<f64>)> {
    let mut rng = stream_rng(seed, 1, 2);
    (0..count)
        .map(|_| {
            let (x, y) = (rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0));
            let z = site.world.ground_height_m(x, y) + rng.random_range(0.3..1.5);
            let tilt = tilt_deg.to_radians();
            let rotation = UnitQuaternion::from_euler_angles(
                rng.random_range(-tilt..=tilt),
                rng.random_range(-tilt..=tilt),
                rng.random_range(0.0..std::f64::consts::TAU),
            );
            let azimuth: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let horizontal = rotation * Vector3::new(azimuth.cos(), azimuth.sin(), 0.0);
            let up = rotation * Vector3::z();
            (Point3::new(x, y, z), horizontal, up)
        })
        .collect()
}

fn same_hit(a: Option<RayHit>, b: Option<RayHit>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            a.object_id == b.object_id
                && a.material == b.material
                && (a.distance_m - b.distance_m).abs() < 1e-7
                && (a.normal - b.normal).norm() < 1e-6
        }
        _ => false,
    }
}

#[test]
fn every_beam_of_a_fan_hits_what_a_single_ray_hits() {
    let beams = os1_beams();
    for (name, site, tilt_deg) in [
        ("demo level", Site::demo(), 0.0),
        ("demo tilted", Site::demo(), 15.0),
        (
            "seed 0 tilted",
            Site::generate(0, &SiteConfig::default()),
            12.0,
        ),
        (
            "seed 3 steep tilt",
            Site::generate(3, &SiteConfig::default()),
            60.0,
        ),
    ] {
        let mut scratch = FanScratch::default();
        let (mut rays, mut objects) = (0usize, 0usize);
        for (origin, horizontal, up) in random_fans(&site, 120, tilt_deg, 5) {
            let fan = Fan {
                origin,
                horizontal,
                up,
                beams: &beams,
                max_range_m: 119.97,
            };
            site.world.prepare_fan(&fan, &mut scratch);
            for beam in 0..beams.len() {
                let dir = scratch.dir(beam);
                let single = site.world.cast_ray(&origin, &dir, fan.max_range_m);
                let together = site
                    .world
                    .cast_fan_beam(&fan, &scratch, beam, 0.0, fan.max_range_m);
                assert!(
                    same_hit(single, together),
                    "{name}: beam {beam} from {origin:?}: {single:?} vs {together:?}"
                );
                rays += 1;
                objects += single.is_some_and(|h| h.object_id != GROUND_OBJECT_ID) as usize;
            }
        }
        assert!(
            objects > rays / 20,
            "{name}: the fans saw objects ({objects} of {rays})"
        );
    }
}

#[test]
fn recasts_through_porous_covers_agree_too() {
    // The same random stream per beam either way: same porous decisions, same returns.
    let beams = os1_beams();
    let site = Site::demo();
    let mut scratch = FanScratch::default();
    let mut porous = 0usize;
    for (k, (origin, horizontal, up)) in random_fans(&site, 200, 8.0, 9).into_iter().enumerate() {
        let fan = Fan {
            origin,
            horizontal,
            up,
            beams: &beams,
            max_range_m: 100.0,
        };
        site.world.prepare_fan(&fan, &mut scratch);
        for beam in 0..beams.len() {
            let dir = scratch.dir(beam);
            let (mut r1, mut r2) = (
                stream_rng(1, k as u64, beam as u64),
                stream_rng(1, k as u64, beam as u64),
            );
            let single = cast_through(&site.world, &origin, &dir, 100.0, &mut r1);
            let together = cast_through_fan(&site.world, &fan, &scratch, beam, &mut r2);
            assert!(
                same_hit(single, together),
                "fan {k} beam {beam}: {single:?} vs {together:?}"
            );
            porous += single.is_some_and(|h| h.material.pass_through() > 0.0) as usize;
        }
    }
    assert!(porous > 0, "some beams end on a porous cover");
}

#[test]
fn a_fan_pointing_straight_down_a_slope_still_agrees() {
    // A fan whose plane is nearly horizontal (the sensor on its side): the ground walk may not
    // be chained, and the answers must not change.
    let beams = os1_beams();
    let site = Site::generate(1, &SiteConfig::default());
    let mut scratch = FanScratch::default();
    let origin = Point3::new(3.0, -2.0, site.world.ground_height_m(3.0, -2.0) + 0.8);
    let fan = Fan {
        origin,
        horizontal: Vector3::new(0.0, 0.0, -1.0),
        up: Vector3::x(),
        beams: &beams,
        max_range_m: 120.0,
    };
    site.world.prepare_fan(&fan, &mut scratch);
    for beam in 0..beams.len() {
        let dir = scratch.dir(beam);
        assert!(same_hit(
            site.world.cast_ray(&origin, &dir, 120.0),
            site.world.cast_fan_beam(&fan, &scratch, beam, 0.0, 120.0)
        ));
    }
}

#[test]
fn a_shape_in_plane_coordinates_hits_where_its_ray_test_does() {
    // Tubes, boxes and balls in every orientation around a fan's origin (some enclosing it, some
    // behind it), each beam tested both ways: same surface, same distance, same normal.
    let mut rng = stream_rng(11, 3, 5);
    let origin = Point3::new(0.3, -0.2, 0.6);
    let beams = os1_beams();
    let mut hits = 0usize;
    for k in 0..600 {
        let v = |rng: &mut rand_pcg::Pcg32, s: f64| {
            Vector3::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(-s..s),
            )
        };
        let at = origin + v(&mut rng, 6.0);
        let shape = match k % 3 {
            0 => Shape::tube(at, at + v(&mut rng, 4.0), rng.random_range(0.02..0.6)),
            1 => Shape::Cuboid {
                center: at,
                rotation: *UnitQuaternion::from_scaled_axis(v(&mut rng, 3.0))
                    .to_rotation_matrix()
                    .matrix(),
                half_m: v(&mut rng, 2.0).abs() + Vector3::repeat(0.01),
            },
            _ => Shape::Sphere {
                center: at,
                radius_m: rng.random_range(0.05..3.0),
            },
        };
        let yaw: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let tilt = UnitQuaternion::from_euler_angles(0.05, -0.04, 0.0);
        let (h, u) = (
            tilt * Vector3::new(yaw.cos(), yaw.sin(), 0.0),
            tilt * Vector3::z(),
        );
        let seen = InPlane::new(&shape, &origin, &h, &u);
        for &(cos, sin) in &beams {
            let dir = h * cos + u * sin;
            let expected = shape.ray_hit(&origin, &dir, 30.0);
            let got = seen
                .hit(cos, sin, 30.0)
                .map(|(t, s)| (t, InPlane::normal(&shape, &origin, &dir, t, s)));
            match (expected, got) {
                (None, None) => {}
                (Some((te, ne)), Some((tg, ng))) => {
                    hits += 1;
                    assert!((te - tg).abs() < 1e-9, "{shape:?}: {te} vs {tg}");
                    assert!((ne - ng).norm() < 1e-6, "{shape:?}: {ne} vs {ng}");
                }
                (e, g) => panic!("{shape:?} beam ({cos}, {sin}): ray test {e:?}, fan {g:?}"),
            }
        }
    }
    assert!(
        hits > 1_000,
        "the shapes are hit often enough to mean something: {hits}"
    );
}

#[test]
fn a_primitive_wholly_behind_the_origin_is_no_beams_candidate() {
    // A tube and a box 3 m behind a fan looking along +x, lying across its plane.
    let (o, h, u) = (Point3::origin(), Vector3::x(), Vector3::z());
    let normal = h.cross(&u);
    let tube = Shape::tube(
        Point3::new(-3.0, -1.0, 0.0),
        Point3::new(-3.0, 1.0, 0.5),
        0.05,
    );
    assert!(slope_range(&tube, &o, &h, &u, &normal).is_none());
    let boxed = Shape::Cuboid {
        center: Point3::new(-3.0, 0.0, 0.0),
        rotation: nalgebra::Matrix3::identity(),
        half_m: Vector3::new(0.5, 2.0, 1.0),
    };
    assert!(slope_range(&boxed, &o, &h, &u, &normal).is_none());
    // The same box straddling the origin's a = 0 line is still every beam's candidate.
    let across = Shape::Cuboid {
        center: Point3::new(0.0, 0.0, -2.0),
        rotation: nalgebra::Matrix3::identity(),
        half_m: Vector3::new(0.5, 2.0, 1.0),
    };
    let range = slope_range(&across, &o, &h, &u, &normal).expect("it meets the plane");
    assert!(range.behind);
}
