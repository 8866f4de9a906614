use super::*;
use std::f64::consts::FRAC_PI_2;

/// A height field of 0.5 m cells over x 0..40, y -5..5: `height(x)` everywhere across.
struct TestGrid {
    heights_m: Vec<f64>,
}

impl TestGrid {
    const CELL_M: f64 = 0.5;

    fn new(height: impl Fn(f64) -> f64) -> Self {
        let cols = (40.0 / Self::CELL_M) as usize;
        Self {
            heights_m: (0..cols)
                .map(|c| height((c as f64 + 0.5) * Self::CELL_M))
                .collect(),
        }
    }
}

impl HeightField for TestGrid {
    fn max_height_in(&self, footprint: &Footprint) -> Option<f64> {
        let mut best: Option<f64> = None;
        for (c, h) in self.heights_m.iter().enumerate() {
            for r in 0..20 {
                let x = (c as f64 + 0.5) * Self::CELL_M;
                let y = -5.0 + (r as f64 + 0.5) * Self::CELL_M;
                if footprint.contains(x, y, 0.0) {
                    best = Some(best.map_or(*h, |b: f64| b.max(*h)));
                }
            }
        }
        best
    }
}

fn flat(height_m: f64) -> TestGrid {
    TestGrid::new(|_| height_m)
}

fn det(min_x: f64, max_x: f64, score: f32) -> Detection {
    Detection {
        footprint: Footprint::axis_aligned(min_x, 0.0, max_x, 1.0),
        score,
        class: DetectionClass::Scaffold,
        height_m: None,
    }
}

fn t(s: i64) -> Time {
    Time::from_ns(s * 1_000_000_000)
}

#[test]
fn rejected_scaffold_is_never_recreated() {
    let mut registry = Registry::default();
    let heights = flat(6.0);
    assert_eq!(
        registry.ingest(&[det(0.0, 8.0, 0.8)], &heights, t(1)),
        vec![RegistryChange::Created { id: 1 }]
    );
    registry.reject(1).unwrap();
    // The detector keeps seeing it, from other places, a bit shifted and longer.
    for (k, d) in [det(0.0, 8.0, 0.9), det(0.5, 9.0, 0.7), det(1.0, 10.0, 0.6)]
        .iter()
        .enumerate()
    {
        let changes = registry.ingest(&[*d], &heights, t(2 + k as i64));
        assert_eq!(changes, vec![RegistryChange::Suppressed { id: 1 }]);
    }
    assert_eq!(registry.scaffolds().len(), 1);
    let s = registry.get(1).unwrap();
    assert_eq!(s.status, Status::Rejected);
    assert_eq!(s.observations, 4);
    // ... and it never becomes pending, approved or scanned again.
    for to in [Status::Approved, Status::Scanned] {
        let err = match to {
            Status::Approved => registry.approve(1),
            _ => registry.mark_scanned(1),
        };
        assert_eq!(
            err,
            Err(RegistryError::IllegalTransition {
                id: 1,
                from: Status::Rejected,
                to
            })
        );
    }
}

#[test]
fn two_halves_of_a_long_scaffold_merge_into_one() {
    // A 20 m run: first its west half is seen, then (half a metre of it hidden) its east half.
    let mut registry = Registry::default();
    let heights = flat(8.0);
    registry.ingest(&[det(0.0, 10.0, 0.9)], &heights, t(1));
    let changes = registry.ingest(&[det(10.5, 20.0, 0.8)], &heights, t(2));
    assert_eq!(changes, vec![RegistryChange::Refined { id: 1 }]);
    let s = registry.scaffolds()[0];
    assert_eq!(registry.scaffolds().len(), 1);
    assert!(
        (s.footprint.length_m - 20.0).abs() < 1e-9,
        "{:?}",
        s.footprint
    );
    assert!((s.footprint.depth_m - 1.0).abs() < 1e-9);
    assert!((s.footprint.center_x_m - 10.0).abs() < 1e-9);
    assert_eq!((s.observations, s.first_seen, s.last_seen), (2, t(1), t(2)));
    assert_eq!(s.score, 0.9);
}

#[test]
fn halves_seen_apart_merge_when_a_detection_joins_them() {
    // The middle 4 m hidden behind a container: two scaffolds, until the whole run is seen.
    let mut registry = Registry::default();
    let heights = flat(8.0);
    let changes = registry.ingest(&[det(0.0, 8.0, 0.9), det(12.0, 20.0, 0.8)], &heights, t(1));
    assert_eq!(
        changes,
        vec![
            RegistryChange::Created { id: 1 },
            RegistryChange::Created { id: 2 }
        ]
    );
    let changes = registry.ingest(&[det(0.0, 20.0, 0.7)], &heights, t(2));
    assert_eq!(
        changes,
        vec![
            RegistryChange::Refined { id: 1 },
            RegistryChange::Merged {
                kept: 1,
                absorbed: 2
            }
        ]
    );
    let s = registry.scaffolds();
    assert_eq!(s.len(), 1);
    assert!((s[0].footprint.length_m - 20.0).abs() < 1e-9);
    assert_eq!(s[0].observations, 3);
    assert!(registry.get(2).is_none(), "id 2 is retired");
    // A new scaffold elsewhere gets id 3, not 2.
    let far = Detection {
        footprint: Footprint::axis_aligned(30.0, 0.0, 38.0, 1.0),
        ..det(0.0, 1.0, 0.5)
    };
    assert_eq!(
        registry.ingest(&[far], &heights, t(3)),
        vec![RegistryChange::Created { id: 3 }]
    );
}

#[test]
fn an_approved_scaffold_absorbs_a_pending_duplicate_and_keeps_its_id() {
    let mut registry = Registry::default();
    let heights = flat(8.0);
    registry.ingest(&[det(12.0, 20.0, 0.9), det(0.0, 8.0, 0.8)], &heights, t(1));
    registry.approve(2).unwrap();
    let changes = registry.ingest(&[det(0.0, 20.0, 0.7)], &heights, t(2));
    // The joining box overlaps both wholly; the tie goes to the lower id, 1, which it refines. 1 is
    // pending and 2 approved: 1 goes into 2.
    assert_eq!(
        changes,
        vec![
            RegistryChange::Refined { id: 1 },
            RegistryChange::Merged {
                kept: 2,
                absorbed: 1
            }
        ]
    );
    let s = registry.scaffolds();
    assert_eq!(s.len(), 1);
    assert_eq!((s[0].id, s[0].status), (2, Status::Approved));
    assert!((s[0].footprint.length_m - 20.0).abs() < 1e-9);
}

#[test]
fn two_scaffolds_5_m_apart_stay_two() {
    let mut registry = Registry::default();
    let heights = flat(6.0);
    registry.ingest(&[det(0.0, 10.0, 0.9), det(15.0, 25.0, 0.9)], &heights, t(1));
    registry.ingest(&[det(15.0, 25.0, 0.9), det(0.0, 10.0, 0.9)], &heights, t(2));
    let s = registry.scaffolds();
    assert_eq!(s.len(), 2);
    assert!((s[0].footprint.center_x_m - 5.0).abs() < 1e-9);
    assert!((s[1].footprint.center_x_m - 20.0).abs() < 1e-9);
    assert_eq!((s[0].observations, s[1].observations), (2, 2));
}

#[test]
fn the_two_runs_of_an_l_stay_two() {
    // One run along x, the other along y, touching at the corner.
    let mut registry = Registry::default();
    let heights = flat(6.0);
    let along_y = Detection {
        footprint: Footprint {
            center_x_m: 9.5,
            center_y_m: 6.0,
            length_m: 10.0,
            depth_m: 1.0,
            yaw_rad: FRAC_PI_2,
        },
        ..det(0.0, 1.0, 0.8)
    };
    registry.ingest(&[det(0.0, 10.0, 0.9), along_y], &heights, t(1));
    assert_eq!(registry.scaffolds().len(), 2);
    let second = registry.scaffolds()[1].footprint;
    assert!((second.length_m - 10.0).abs() < 1e-9 && (second.yaw_rad - FRAC_PI_2).abs() < 1e-9);
}

#[test]
fn a_box_across_an_l_corner_does_not_merge_with_the_run_it_lies_on() {
    // A run along x (y -1.6..1.6), and a box turned 35 deg that reaches onto it: first 41 % of
    // it lies on the run (two scaffolds), then it is seen 2.5 m longer towards the run, and 57 %
    // of it lies on the run. Their union would cover 1.7 times (in the run's axes) or 2.3 times
    // (in the box's) the ground the two cover: they stay two, and the run keeps its footprint.
    let mut registry = Registry::default();
    let heights = flat(6.0);
    let run = Footprint {
        center_x_m: 20.45,
        center_y_m: 0.0,
        length_m: 11.0,
        depth_m: 3.2,
        yaw_rad: 0.0,
    };
    let turned = |along_m: f64, length_m: f64| {
        let yaw_rad = 0.62_f64;
        Detection {
            footprint: Footprint {
                center_x_m: 20.0 + along_m * yaw_rad.cos(),
                center_y_m: 1.9 + along_m * yaw_rad.sin(),
                length_m,
                depth_m: 2.0,
                yaw_rad,
            },
            ..det(0.0, 1.0, 0.8)
        }
    };
    let run_detection = Detection {
        footprint: run,
        ..det(0.0, 1.0, 0.9)
    };
    registry.ingest(&[run_detection, turned(0.0, 6.0)], &heights, t(1));
    assert_eq!(registry.scaffolds().len(), 2);
    let corner_id = registry.scaffolds()[1].id;
    let changes = registry.ingest(&[turned(-1.25, 8.5)], &heights, t(2));
    assert_eq!(changes, vec![RegistryChange::Refined { id: corner_id }]);
    assert_eq!(registry.scaffolds().len(), 2);
    let corner = registry.scaffolds()[1].footprint;
    assert!(
        overlap_of_smaller(&corner, &run) >= 0.5,
        "the same by overlap"
    );
    assert!((corner.length_m - 8.5).abs() < 1e-6);
    assert_eq!(registry.scaffolds()[0].footprint, run);
}

#[test]
fn a_short_box_turned_on_a_long_run_merges_into_the_runs_axes() {
    // A short box (7.3 x 2.3 m) and, 2 m from it, the near end of a long run turned 31 deg to
    // it; then the whole run is seen, 82 % of the short box lies on it, and the two merge. In
    // the short box's axes their union would cover 2.3 times their ground, in the run's 1.3:
    // the survivor (the short box's id, the lower) takes the run's axes.
    let mut registry = Registry::default();
    let heights = flat(6.0);
    let at = |x: f64, y: f64, length_m: f64, depth_m: f64, yaw_rad: f64| Detection {
        footprint: Footprint {
            center_x_m: x,
            center_y_m: y,
            length_m,
            depth_m,
            yaw_rad,
        },
        ..det(0.0, 1.0, 0.8)
    };
    let yaw_rad = 0.39_f64;
    let near_end_m = (15.3 - 6.0) / 2.0;
    let short = at(29.7, 0.2, 7.3, 2.3, -0.16);
    let near_end = at(
        25.4 - near_end_m * yaw_rad.cos(),
        -near_end_m * yaw_rad.sin(),
        6.0,
        5.4,
        yaw_rad,
    );
    registry.ingest(&[short], &heights, t(1));
    registry.ingest(&[near_end], &heights, t(2));
    assert_eq!(registry.scaffolds().len(), 2);
    let short_id = registry.scaffolds()[0].id;
    let changes = registry.ingest(&[at(25.4, 0.0, 15.3, 5.4, yaw_rad)], &heights, t(3));
    assert!(
        changes.contains(&RegistryChange::Merged {
            kept: short_id,
            absorbed: registry.next_id - 1,
        }),
        "{changes:?}"
    );
    assert_eq!(registry.scaffolds().len(), 1);
    let merged = registry.scaffolds()[0].footprint;
    assert!((merged.yaw_rad - yaw_rad).abs() < 1e-9, "{merged:?}");
    assert!(merged.area_m2() < 1.5 * 15.3 * 5.4, "{merged:?}");
}

#[test]
fn height_refines_upward() {
    // The run is 6 m tall at its west end and 10 m tall from x = 12 on.
    let heights = TestGrid::new(|x| if x < 12.0 { 6.0 } else { 10.0 });
    let mut registry = Registry::default();
    registry.ingest(&[det(0.0, 10.0, 0.9)], &heights, t(1));
    assert_eq!(registry.get(1).unwrap().height_m, 6.0);
    registry.ingest(&[det(8.0, 16.0, 0.9)], &heights, t(2));
    assert_eq!(registry.get(1).unwrap().height_m, 10.0);
    // A later frame whose height field is lower (points not yet re-accumulated) keeps the max.
    registry.ingest(&[det(0.0, 10.0, 0.9)], &flat(3.0), t(3));
    assert_eq!(registry.get(1).unwrap().height_m, 10.0);
}

#[test]
fn a_detection_without_height_field_cells_uses_its_own_height() {
    let mut registry = Registry::default();
    let mut d = det(0.0, 10.0, 0.9);
    d.height_m = Some(7.5);
    registry.ingest(&[d], &|_: &Footprint| None, t(1));
    assert_eq!(registry.get(1).unwrap().height_m, 7.5);
}

#[test]
fn ids_follow_the_score_and_unusable_detections_are_skipped() {
    let mut registry = Registry::default();
    let mut nan = det(30.0, 35.0, 0.99);
    nan.footprint.center_x_m = f64::NAN;
    let mut other = det(40.0, 45.0, 0.99);
    other.class = DetectionClass::Label(2);
    let changes = registry.ingest(
        &[det(0.0, 5.0, 0.3), nan, det(10.0, 15.0, 0.8), other],
        &flat(4.0),
        t(1),
    );
    assert_eq!(
        changes,
        vec![
            RegistryChange::Created { id: 1 },
            RegistryChange::Created { id: 2 }
        ]
    );
    assert!((registry.get(1).unwrap().footprint.center_x_m - 12.5).abs() < 1e-9);
}

#[test]
fn status_changes_follow_the_legal_table() {
    let mut registry = Registry::default();
    registry.ingest(
        &[det(0.0, 5.0, 0.9), det(10.0, 15.0, 0.8)],
        &flat(4.0),
        t(1),
    );
    assert_eq!(
        registry.approve(1),
        Ok(StatusChange {
            id: 1,
            from: Status::Detected,
            to: Status::Approved
        })
    );
    assert!(registry.approve(1).is_ok(), "approving twice is a no-op");
    assert!(registry.mark_scanned(1).is_ok());
    assert_eq!(
        registry.approve(1),
        Err(RegistryError::IllegalTransition {
            id: 1,
            from: Status::Scanned,
            to: Status::Approved
        })
    );
    assert!(
        registry.reject(1).is_ok(),
        "a scanned scaffold can still be rejected"
    );
    assert!(
        registry.mark_scanned(2).is_ok(),
        "no inspector: scanned straight away"
    );
    assert_eq!(registry.reject(9), Err(RegistryError::UnknownId { id: 9 }));
    assert_eq!(
        registry.reject(9).unwrap_err().to_string(),
        "no scaffold with id 9"
    );
}
