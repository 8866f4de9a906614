//! Blobs of tall pixels and the straight runs inside them: connected components, the
//! minimum-area rectangle (yaw by rotating the points through 0-90 deg), and the peeling of an
//! L or a corner wrap into its straight arms.
//!
//! Owns only pixel geometry in map metres; knows nothing of what a scaffold looks like (the
//! thresholds that decide that are the detector's, in `geometric`).

use crate::types::Footprint;

/// Connected components (8-neighbours) of `mask` (row-major, `width` wide): each a list of
/// pixel indices, in order of their first pixel.
pub fn components(mask: &[bool], width: usize) -> Vec<Vec<usize>> {
    let height = mask.len() / width.max(1);
    let mut label = vec![false; mask.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || label[start] {
            continue;
        }
        label[start] = true;
        stack.push(start);
        let mut pixels = Vec::new();
        while let Some(i) = stack.pop() {
            pixels.push(i);
            let (r, c) = ((i / width) as i64, (i % width) as i64);
            for dr in -1..=1 {
                for dc in -1..=1 {
                    let (rr, cc) = (r + dr, c + dc);
                    if rr < 0 || cc < 0 || rr >= height as i64 || cc >= width as i64 {
                        continue;
                    }
                    let j = rr as usize * width + cc as usize;
                    if mask[j] && !label[j] {
                        label[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        out.push(pixels);
    }
    out
}

/// The smallest rectangle (1 deg steps, then 0.1 deg round the best) holding the points,
/// grown by `pad_m` on each side; `yaw_rad` along its longer side, in [0, pi). The extents are
/// taken over the points' convex hull (the same extremes, from a few dozen points instead of
/// thousands of pixels).
pub fn min_area_rect(points_m: &[(f64, f64)], pad_m: f64) -> Option<Footprint> {
    if points_m.is_empty() {
        return None;
    }
    let n = points_m.len() as f64;
    let (mx, my) = points_m
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let hull = convex_hull(points_m);
    let extent = |yaw: f64| {
        let (c, s) = (yaw.cos(), yaw.sin());
        let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in &hull {
            let (dx, dy) = (x - mx, y - my);
            let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
            u0 = u0.min(u);
            u1 = u1.max(u);
            v0 = v0.min(v);
            v1 = v1.max(v);
        }
        (u0, u1, v0, v1)
    };
    let area = |yaw: f64| {
        let (u0, u1, v0, v1) = extent(yaw);
        (u1 - u0 + 2.0 * pad_m) * (v1 - v0 + 2.0 * pad_m)
    };
    let mut best = (0.0, f64::MAX);
    for k in 0..90 {
        let yaw = (k as f64).to_radians();
        let a = area(yaw);
        if a < best.1 {
            best = (yaw, a);
        }
    }
    let coarse = best.0;
    for k in -10..=10 {
        let yaw = coarse + (k as f64 * 0.1).to_radians();
        let a = area(yaw);
        if a < best.1 {
            best = (yaw, a);
        }
    }
    let mut yaw = best.0;
    let (mut u0, mut u1, mut v0, mut v1) = extent(yaw);
    if v1 - v0 > u1 - u0 {
        // Turn a quarter so that u runs along the longer side.
        yaw += std::f64::consts::FRAC_PI_2;
        (u0, u1, v0, v1) = extent(yaw);
    }
    let yaw = yaw.rem_euclid(std::f64::consts::PI);
    let (c, s) = (yaw.cos(), yaw.sin());
    let (uc, vc) = (0.5 * (u0 + u1), 0.5 * (v0 + v1));
    Some(Footprint {
        center_x_m: mx + c * uc - s * vc,
        center_y_m: my + s * uc + c * vc,
        length_m: u1 - u0 + 2.0 * pad_m,
        depth_m: v1 - v0 + 2.0 * pad_m,
        yaw_rad: yaw,
    })
}

/// The convex hull of `points` (Andrew's monotone chain), keeping the points that lie on its
/// edges: every extreme of a linear function over the points is one of these.
fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    sorted.dedup();
    if sorted.len() < 3 {
        return sorted;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    // Lower chain left to right, then upper chain right to left; a point that turns clockwise
    // is dropped (collinear ones stay).
    let chain = |points: &mut dyn Iterator<Item = (f64, f64)>| {
        let mut out: Vec<(f64, f64)> = Vec::new();
        for p in points {
            while out.len() >= 2 && cross(out[out.len() - 2], out[out.len() - 1], p) < 0.0 {
                out.pop();
            }
            out.push(p);
        }
        out.pop();
        out
    };
    let mut hull = chain(&mut sorted.iter().copied());
    hull.extend(chain(&mut sorted.iter().rev().copied()));
    hull
}

/// The points of a blob split into straight arms no deeper than `max_depth_m`: while the blob's
/// rectangle is deeper, the densest band along either of its axes (the rows of `bin_m` holding at
/// least half as many points as the fullest row, contiguous round it) is taken off as an arm.
/// Returns the arms (point indices) and the leftovers that fit no arm (a building, a crown).
pub fn peel_arms(
    points_m: &[(f64, f64)],
    max_depth_m: f64,
    bin_m: f64,
    max_arms: usize,
) -> Vec<Vec<usize>> {
    let mut arms = Vec::new();
    let mut todo: Vec<Vec<usize>> = vec![(0..points_m.len()).collect()];
    while let Some(set) = todo.pop() {
        if set.is_empty() || arms.len() >= max_arms {
            continue;
        }
        let pts: Vec<(f64, f64)> = set.iter().map(|&i| points_m[i]).collect();
        let Some(rect) = min_area_rect(&pts, 0.0) else {
            continue;
        };
        if rect.depth_m <= max_depth_m {
            arms.push(set);
            continue;
        }
        let Some(band) = densest_band(&pts, bin_m, max_depth_m) else {
            continue;
        };
        let (taken, rest): (Vec<usize>, Vec<usize>) =
            (0..set.len()).partition(|k| band.binary_search(k).is_ok());
        let taken: Vec<usize> = taken.iter().map(|&k| set[k]).collect();
        let rest: Vec<usize> = rest.iter().map(|&k| set[k]).collect();
        if taken.is_empty() || rest.len() == set.len() {
            continue;
        }
        let band_pts: Vec<(f64, f64)> = taken.iter().map(|&i| points_m[i]).collect();
        if min_area_rect(&band_pts, 0.0).is_some_and(|r| r.depth_m <= max_depth_m) {
            arms.push(taken);
        }
        // What is left may fall apart into pieces: split it into its own blobs again.
        todo.extend(split_touching(points_m, rest, bin_m));
    }
    arms
}

/// Indices (into `pts`, sorted) of the densest straight band: the direction (1 deg steps)
/// whose fullest row of `bin_m` across it holds the most points (the peak of a Hough transform
/// of the points), and the rows round that row holding at least half as many.
fn densest_band(pts: &[(f64, f64)], bin_m: f64, max_depth_m: f64) -> Option<Vec<usize>> {
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let across = |yaw: f64, p: &(f64, f64)| -yaw.sin() * (p.0 - mx) + yaw.cos() * (p.1 - my);
    let rows_at = |yaw: f64| {
        let v: Vec<f64> = pts.iter().map(|p| across(yaw, p)).collect();
        let v0 = v.iter().copied().fold(f64::MAX, f64::min);
        let rows: Vec<usize> = v.iter().map(|&x| ((x - v0) / bin_m) as usize).collect();
        let mut counts = vec![0usize; rows.iter().max().map_or(1, |m| m + 1)];
        for &r in &rows {
            counts[r] += 1;
        }
        // Summed over three rows: points on the pixel lattice fall unevenly into rows.
        let smooth: Vec<usize> = (0..counts.len())
            .map(|i| {
                counts[i.saturating_sub(1)..(i + 2).min(counts.len())]
                    .iter()
                    .sum()
            })
            .collect();
        (rows, smooth)
    };
    let mut best: Option<(usize, f64)> = None;
    for k in 0..180 {
        let yaw = (k as f64).to_radians();
        let (_, counts) = rows_at(yaw);
        let peak = counts.iter().copied().max().unwrap_or(0);
        if best.is_none_or(|(p, _)| peak > p) {
            best = Some((peak, yaw));
        }
    }
    let (_, yaw) = best?;
    let (rows, counts) = rows_at(yaw);
    let (peak, &max) = counts.iter().enumerate().max_by_key(|(_, c)| **c)?;
    let (mut lo, mut hi) = (peak, peak);
    while lo > 0 && counts[lo - 1] * 2 >= max {
        lo -= 1;
    }
    while hi + 1 < counts.len() && counts[hi + 1] * 2 >= max {
        hi += 1;
    }
    // A two-bay-deep run has its densest rows at its standards: take the rest of its depth
    // too (rows of a fifth of the peak), as far as one arm can be deep.
    let max_rows = (max_depth_m / bin_m).floor() as usize;
    loop {
        let grow_lo = lo > 0 && counts[lo - 1] * 5 >= max;
        let grow_hi = hi + 1 < counts.len() && counts[hi + 1] * 5 >= max;
        if hi - lo + 1 >= max_rows || !(grow_lo || grow_hi) {
            break;
        }
        if grow_lo && (!grow_hi || counts[lo - 1] >= counts[hi + 1]) {
            lo -= 1;
        } else {
            hi += 1;
        }
    }
    Some(
        (0..pts.len())
            .filter(|&k| (lo..=hi).contains(&rows[k]))
            .collect(),
    )
}

/// `set` (indices into `points_m`) split into groups of points that touch (within `gap_m`).
fn split_touching(points_m: &[(f64, f64)], set: Vec<usize>, gap_m: f64) -> Vec<Vec<usize>> {
    if set.is_empty() {
        return Vec::new();
    }
    let (x0, y0) = set.iter().fold((f64::MAX, f64::MAX), |(a, b), &i| {
        (a.min(points_m[i].0), b.min(points_m[i].1))
    });
    let cell = |i: usize| {
        (
            ((points_m[i].0 - x0) / gap_m) as usize,
            ((points_m[i].1 - y0) / gap_m) as usize,
        )
    };
    let (w, h) = set.iter().fold((1, 1), |(w, h), &i| {
        let (c, r) = cell(i);
        (w.max(c + 1), h.max(r + 1))
    });
    let mut mask = vec![false; w * h];
    for &i in &set {
        let (c, r) = cell(i);
        mask[r * w + c] = true;
    }
    let mut group_of_cell = vec![usize::MAX; w * h];
    let groups = components(&mask, w);
    for (g, cells) in groups.iter().enumerate() {
        for &c in cells {
            group_of_cell[c] = g;
        }
    }
    let mut out = vec![Vec::new(); groups.len()];
    for &i in &set {
        let (c, r) = cell(i);
        if let Some(group) = out.get_mut(group_of_cell[r * w + c]) {
            group.push(i);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<(f64, f64)> {
        let mut p = Vec::new();
        let mut x = x0;
        while x <= x1 {
            let mut y = y0;
            while y <= y1 {
                p.push((x, y));
                y += 0.05;
            }
            x += 0.05;
        }
        p
    }

    #[test]
    fn an_l_is_peeled_into_its_two_arms() {
        let mut pts = filled(0.0, 0.0, 10.0, 1.2);
        pts.extend(filled(0.0, 1.3, 1.2, 8.0));
        let arms = peel_arms(&pts, 3.0, 0.1, 8);
        let sizes: Vec<usize> = arms.iter().map(Vec::len).collect();
        assert_eq!(arms.len(), 2, "two arms: {sizes:?}");
        let mut rects: Vec<Footprint> = arms
            .iter()
            .map(|a| {
                let p: Vec<(f64, f64)> = a.iter().map(|&i| pts[i]).collect();
                min_area_rect(&p, 0.0).expect("rect")
            })
            .collect();
        rects.sort_by(|a, b| b.length_m.total_cmp(&a.length_m));
        assert!((rects[0].length_m - 10.0).abs() < 0.2, "{:?}", rects[0]);
        assert!((rects[1].length_m - 6.7).abs() < 0.3, "{:?}", rects[1]);
    }

    #[test]
    fn the_hull_keeps_every_extreme_of_the_points() {
        let (c, s) = (20f64.to_radians().cos(), 20f64.to_radians().sin());
        let mut pts: Vec<(f64, f64)> = filled(-3.0, -1.0, 3.0, 1.0)
            .into_iter()
            .map(|(u, v)| (c * u - s * v, s * u + c * v))
            .collect();
        pts.extend(filled(2.0, 1.0, 3.0, 4.0));
        let hull = convex_hull(&pts);
        assert!(
            hull.len() < pts.len() / 10,
            "{} of {}",
            hull.len(),
            pts.len()
        );
        for k in 0..360 {
            let (c, s) = ((k as f64).to_radians().cos(), (k as f64).to_radians().sin());
            let top = |set: &[(f64, f64)]| {
                set.iter()
                    .map(|p| c * p.0 + s * p.1)
                    .fold(f64::MIN, f64::max)
            };
            assert_eq!(top(&hull), top(&pts), "direction {k} deg");
        }
    }

    #[test]
    fn a_tilted_bar_gets_its_yaw() {
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let pts: Vec<(f64, f64)> = filled(-5.0, -0.5, 5.0, 0.5)
            .into_iter()
            .map(|(u, v)| (c * u - s * v, s * u + c * v))
            .collect();
        let r = min_area_rect(&pts, 0.0).expect("rect");
        assert!(
            (r.yaw_rad - 30f64.to_radians()).abs() < 0.3f64.to_radians(),
            "{r:?}"
        );
        assert!((r.length_m - 10.0).abs() < 0.05 && (r.depth_m - 1.0).abs() < 0.05);
    }
}
