//! Tour order: 2-opt and or-opt against seed 0's nearest-first.

use proptest::prelude::*;

use super::*;
use crate::plan::{
    CostField, DistanceMatrix, PathCostParams, distance_matrix, nearest_first, plan_tour,
    plan_tour_from,
};

/// Euclidean matrix: the robot at `start`, then the points.
fn euclidean(start: (f64, f64), points: &[(f64, f64)]) -> DistanceMatrix {
    let nodes: Vec<(f64, f64)> = std::iter::once(start)
        .chain(points.iter().copied())
        .collect();
    let n = nodes.len();
    let mut d = vec![0.0; n * n];
    for a in 0..n {
        for b in 0..n {
            d[a * n + b] =
                ((nodes[a].0 - nodes[b].0).powi(2) + (nodes[a].1 - nodes[b].1).powi(2)).sqrt();
        }
    }
    DistanceMatrix::from_lengths(n, d).unwrap()
}

#[test]
fn two_opt_beats_nearest_first_where_it_zigzags() {
    // Along a line: nearest-first goes +1, -1.2, +3.6, -6.5 (1 + 2.2 + 4.8 + 10.1 = 18.1 m);
    // better is +1, +3.6, then back to -1.2 and -6.5 (1 + 2.6 + 4.8 + 5.3 = 13.7 m).
    let m = euclidean(
        (0.0, 0.0),
        &[(1.0, 0.0), (-1.2, 0.0), (3.6, 0.0), (-6.5, 0.0)],
    );
    let greedy = nearest_first(&m);
    assert_eq!(greedy.order, vec![0, 1, 2, 3]);
    assert!((greedy.length_m - 18.1).abs() < 1e-9, "{}", greedy.length_m);
    let tour = plan_tour(&m);
    assert!(
        tour.length_m < greedy.length_m - 1.0,
        "{} vs {}",
        tour.length_m,
        greedy.length_m
    );
    assert!(
        (tour.length_m - 13.7).abs() < 1e-9,
        "{:?} {}",
        tour.order,
        tour.length_m
    );
    assert_eq!(plan_tour(&m), tour, "deterministic");
}

#[test]
fn unreachable_points_are_left_out_and_named() {
    let n = 3;
    let inf = f64::INFINITY;
    let d = vec![0.0, 2.0, inf, 2.0, 0.0, inf, inf, inf, 0.0];
    let m = DistanceMatrix::from_lengths(n, d).unwrap();
    let tour = plan_tour(&m);
    assert_eq!(tour.order, vec![0]);
    assert_eq!(tour.unreachable, vec![1]);
    assert!((tour.length_m - 2.0).abs() < 1e-12);
}

#[test]
fn path_lengths_go_around_a_wall_and_the_matrix_is_symmetric() {
    // A wall from y = -3 to y = 3 at x = 5 on ground [0, 10] x [-5, 5]: from one side to the
    // other the path goes round its end.
    let mut pts = ground(0.0, -5.0, 10.0, 5.0);
    pts.extend(wall(5.0, -3.0, 5.0, 5.0, 2.0));
    let grid = grid_of(&map_of(&pts), (2.0, 0.0));
    let field = CostField::new(&grid, &PathCostParams::default());
    let points = [p((8.0, 0.0)), p((2.0, 3.0)), p((5.0, -4.2))];
    let m = distance_matrix(&field, p((2.0, 0.0)), &points).unwrap();
    for a in 0..m.nodes() {
        for b in 0..m.nodes() {
            assert_eq!(m.get(a, b), m.get(b, a));
        }
    }
    // Straight it is 6 m; round the wall's end at y = -3 it is at least 2 * sqrt(9 + 9).
    assert!(m.get(0, 1) > 2.0 * 18f64.sqrt(), "{}", m.get(0, 1));
    assert!(m.get(0, 1) < 12.0, "{}", m.get(0, 1));
    let tour = plan_tour(&m);
    assert!(tour.length_m <= nearest_first(&m).length_m + 1e-9);
    assert_eq!(tour.order.len(), 3);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn the_tour_is_never_longer_than_nearest_first(
        start in (-20.0f64..20.0, -20.0f64..20.0),
        points in prop::collection::vec((-20.0f64..20.0, -20.0f64..20.0), 1..14),
    ) {
        let m = euclidean(start, &points);
        let greedy = nearest_first(&m);
        let tour = plan_tour(&m);
        prop_assert!(tour.length_m <= greedy.length_m + 1e-9, "{} > {}", tour.length_m, greedy.length_m);
        let mut seen = tour.order.clone();
        seen.sort_unstable();
        prop_assert_eq!(seen, (0..points.len()).collect::<Vec<_>>(), "every point once");
    }

    #[test]
    fn a_tour_from_a_given_first_point_starts_there_and_orders_the_rest_well(
        start in (-20.0f64..20.0, -20.0f64..20.0),
        points in prop::collection::vec((-20.0f64..20.0, -20.0f64..20.0), 1..14),
        pick in 0usize..100,
    ) {
        let m = euclidean(start, &points);
        let first = pick % points.len();
        let kept = plan_tour_from(&m, first);
        prop_assert_eq!(kept.order.first(), Some(&first));
        let mut seen = kept.order.clone();
        seen.sort_unstable();
        prop_assert_eq!(seen, (0..points.len()).collect::<Vec<_>>(), "every point once");
        prop_assert!((kept.length_m - m.tour_length_m(&kept.order)).abs() < 1e-9);
        // Never longer than going to `first`, then nearest-first from there.
        let mut greedy = vec![first];
        let mut left: Vec<usize> = (0..points.len()).filter(|&p| p != first).collect();
        while !left.is_empty() {
            let at = *greedy.last().unwrap() + 1;
            let k = (0..left.len())
                .min_by(|&a, &b| m.get(at, left[a] + 1).total_cmp(&m.get(at, left[b] + 1)))
                .unwrap();
            greedy.push(left.remove(k));
        }
        prop_assert!(kept.length_m <= m.tour_length_m(&greedy) + 1e-9);
    }
}
