//! Trajectory errors of a 2D pose estimate against a reference: the absolute trajectory error
//! after a rigid alignment (ATE) and the relative error per metre travelled (RPE).
//!
//! Owns the closed-form rigid 2D alignment of two point sets (Umeyama 1991 / Horn 1987 without
//! scale: rotation from the SVD of the cross-covariance, translation from the centroids), the
//! ATE RMSE of aligned positions, and a KITTI-style RPE: over every start pose and each segment
//! length, the error of the estimated motion against the reference motion, divided by the
//! segment's length along the reference path; and the breaks of an estimate (where its motion
//! over a few poses parts from the reference's). Poses are paired by index; callers pair them.

use nalgebra::{Matrix2, Point2, Rotation2, UnitComplex, Vector2};

use crate::types::Pose2;

/// Segment lengths of the RPE, metres: like KITTI's 100-800 m on km-long drives, scaled to
/// indoor logs of 200-500 m; long enough that the reference's own few-cm noise stays below 1 %.
pub const DEFAULT_RPE_SEGMENTS_M: [f64; 5] = [10.0, 20.0, 30.0, 40.0, 50.0];

/// Absolute trajectory error after aligning the estimate onto the reference.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Ate {
    pub rmse_m: f64,
    pub mean_m: f64,
    pub max_m: f64,
    /// The alignment: takes estimate-frame points into the reference frame.
    #[serde(skip)]
    pub reference_from_estimate: Pose2,
}

/// Relative pose error per metre travelled.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Rpe {
    /// Mean translation error over segments, in percent of the segment length.
    pub trans_pct: f64,
    /// Mean rotation error over segments, degrees per metre.
    pub rot_deg_per_m: f64,
    /// How many (start, length) segments were averaged.
    pub segments: usize,
    pub segment_lengths_m: Vec<f64>,
}

/// The rigid transform `reference_from_estimate` minimising the squared distances between the
/// paired points (no scale). `None` for fewer than two pairs or unequal lengths.
pub fn align_rigid_2d(estimate: &[Point2<f64>], reference: &[Point2<f64>]) -> Option<Pose2> {
    if estimate.len() != reference.len() || estimate.len() < 2 {
        return None;
    }
    let n = estimate.len() as f64;
    let mean = |pts: &[Point2<f64>]| pts.iter().fold(Vector2::zeros(), |s, p| s + p.coords) / n;
    let (mu_e, mu_r) = (mean(estimate), mean(reference));
    let mut cov = Matrix2::zeros();
    for (e, r) in estimate.iter().zip(reference) {
        cov += (r.coords - mu_r) * (e.coords - mu_e).transpose();
    }
    let svd = cov.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    // Umeyama's sign correction keeps a rotation (no reflection).
    let d = if (u * v_t).determinant() < 0.0 {
        -1.0
    } else {
        1.0
    };
    let r = u * Matrix2::new(1.0, 0.0, 0.0, d) * v_t;
    let rotation = UnitComplex::from_rotation_matrix(&Rotation2::from_matrix_unchecked(r));
    let t = mu_r - rotation * mu_e;
    Some(Pose2::from_parts(t.into(), rotation))
}

/// ATE of the positions after the rigid alignment. `None` as for [`align_rigid_2d`].
pub fn ate(estimate: &[Pose2], reference: &[Pose2]) -> Option<Ate> {
    let pos = |poses: &[Pose2]| -> Vec<Point2<f64>> {
        poses
            .iter()
            .map(|p| Point2::from(p.translation.vector))
            .collect()
    };
    let (e, r) = (pos(estimate), pos(reference));
    let align = align_rigid_2d(&e, &r)?;
    let errors: Vec<f64> = e
        .iter()
        .zip(&r)
        .map(|(e, r)| (align * e - r).norm())
        .collect();
    let n = errors.len() as f64;
    Some(Ate {
        rmse_m: (errors.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        mean_m: errors.iter().sum::<f64>() / n,
        max_m: errors.iter().copied().fold(0.0, f64::max),
        reference_from_estimate: align,
    })
}

/// RPE over segments of the given lengths along the reference path (see the module doc).
/// `None` when no segment fits (the path is shorter than the shortest length).
pub fn rpe(estimate: &[Pose2], reference: &[Pose2], segment_lengths_m: &[f64]) -> Option<Rpe> {
    if estimate.len() != reference.len() {
        return None;
    }
    let mut along = vec![0.0; reference.len()];
    for i in 1..reference.len() {
        along[i] = along[i - 1]
            + (reference[i].translation.vector - reference[i - 1].translation.vector).norm();
    }
    let (mut trans, mut rot, mut count) = (0.0, 0.0, 0usize);
    for i in 0..reference.len() {
        for &length in segment_lengths_m {
            let target = along[i] + length;
            let j = i + along[i..].partition_point(|&d| d < target);
            if j >= reference.len() {
                continue;
            }
            let travelled = along[j] - along[i];
            let ref_motion = reference[i].inverse() * reference[j];
            let est_motion = estimate[i].inverse() * estimate[j];
            let err = ref_motion.inverse() * est_motion;
            trans += err.translation.vector.norm() / travelled;
            rot += err.rotation.angle().abs() / travelled;
            count += 1;
        }
    }
    (count > 0).then(|| Rpe {
        trans_pct: 100.0 * trans / count as f64,
        rot_deg_per_m: (rot / count as f64).to_degrees(),
        segments: count,
        segment_lengths_m: segment_lengths_m.to_vec(),
    })
}

/// A break spans this many steps: the motion from pose `i - 3` to pose `i` is compared, and bad
/// poses closer than this belong to one break (one pose off its neighbours, which errs one way
/// and back, is one break, not two).
pub const BREAK_SPAN: usize = 3;
/// The motion over [`BREAK_SPAN`] steps differs from the reference's by more than this ...
pub const BREAK_M: f64 = 0.3;
/// ... or this: a scan matcher that broke (slid a metre along a corridor, turned the wrong way),
/// not the few centimetres of two good estimates.
pub const BREAK_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// How the estimate's motion from pose `from` to pose `to` differs from the reference's:
/// `reference_motion^-1 * estimate_motion` (identity where they agree).
pub fn motion_error(estimate: &[Pose2], reference: &[Pose2], from: usize, to: usize) -> Pose2 {
    let moved = estimate[from].inverse() * estimate[to];
    let truth = reference[from].inverse() * reference[to];
    truth.inverse() * moved
}

/// The indices where the estimate breaks from the reference: the first pose of each run of
/// poses `i` whose motion since pose `i - BREAK_SPAN` differs from the reference's by more than
/// [`BREAK_M`] or [`BREAK_RAD`]; a run ends after [`BREAK_SPAN`] good poses. Each break bends the
/// rest of an estimate that nothing corrects, so their count says more about a matcher than one
/// ATE does.
pub fn breaks(estimate: &[Pose2], reference: &[Pose2]) -> Vec<usize> {
    let n = estimate.len().min(reference.len());
    let mut found = Vec::new();
    let mut last_bad: Option<usize> = None;
    for i in BREAK_SPAN..n {
        let d = motion_error(estimate, reference, i - BREAK_SPAN, i);
        if d.translation.vector.norm() > BREAK_M || d.rotation.angle().abs() > BREAK_RAD {
            if last_bad.is_none_or(|b| i > b + BREAK_SPAN) {
                found.push(i);
            }
            last_bad = Some(i);
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight drive of 1 m steps, the estimate sliding `slide_m` back at the given steps.
    fn drive_with_slides(slides: &[(usize, f64)]) -> (Vec<Pose2>, Vec<Pose2>) {
        let reference: Vec<Pose2> = (0..40).map(|i| Pose2::translation(i as f64, 0.0)).collect();
        let mut estimate = vec![Pose2::identity()];
        for i in 1..40 {
            let back = slides
                .iter()
                .find(|(at, _)| *at == i)
                .map_or(0.0, |(_, m)| *m);
            let last = estimate[i - 1];
            estimate.push(last * Pose2::translation(1.0 - back, 0.0));
        }
        (estimate, reference)
    }

    #[test]
    fn a_slide_is_one_break_and_small_errors_none() {
        let (estimate, reference) = drive_with_slides(&[(10, 0.9), (11, 0.8), (30, 0.5)]);
        assert_eq!(breaks(&estimate, &reference), vec![10, 30]);
        let (estimate, reference) = drive_with_slides(&[(10, 0.05), (20, 0.1)]);
        assert!(breaks(&estimate, &reference).is_empty());
        // A pose off its neighbours errs one way and back: one break, not two.
        let mut estimate = reference.clone();
        estimate[15] = Pose2::translation(0.0, 0.6) * estimate[15];
        let d = breaks(&estimate, &reference);
        assert_eq!(d, vec![15], "one pose off counts once, where it is");
        assert!(breaks(&[], &reference).is_empty());
    }

    fn spiral(n: usize) -> Vec<Pose2> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 0.1;
                Pose2::new(Vector2::new(t * 3.0 * t.cos(), t * 3.0 * t.sin()), t * 1.3)
            })
            .collect()
    }

    #[test]
    fn alignment_undoes_a_rigid_motion() {
        let reference = spiral(200);
        let moved = Pose2::new(Vector2::new(-4.0, 7.5), 2.4);
        let estimate: Vec<Pose2> = reference.iter().map(|p| moved * p).collect();
        let a = ate(&estimate, &reference).unwrap();
        assert!(a.rmse_m < 1e-9, "{}", a.rmse_m);
        let back = a.reference_from_estimate * moved;
        assert!(back.translation.vector.norm() < 1e-9 && back.rotation.angle().abs() < 1e-9);
        let r = rpe(&estimate, &reference, &DEFAULT_RPE_SEGMENTS_M).unwrap();
        assert!(r.trans_pct < 1e-9 && r.rot_deg_per_m < 1e-9 && r.segments > 0);
    }

    #[test]
    fn a_constant_offset_of_one_pose_shows_in_the_ate() {
        let reference = spiral(100);
        let mut estimate = reference.clone();
        estimate[50] = Pose2::translation(1.0, 0.0) * estimate[50];
        let a = ate(&estimate, &reference).unwrap();
        // One of 100 points off by ~1 m: RMSE about 0.1 m.
        assert!((0.08..0.11).contains(&a.rmse_m), "{}", a.rmse_m);
    }

    #[test]
    fn a_heading_drift_shows_as_rotation_per_metre() {
        // A straight 60 m drive; the estimate turns 0.1 degree per metre.
        let reference: Vec<Pose2> = (0..=120i32)
            .map(|i| Pose2::translation(f64::from(i) * 0.5, 0.0))
            .collect();
        let mut estimate = vec![Pose2::identity()];
        let step = Pose2::new(Vector2::new(0.5, 0.0), 0.05f64.to_radians());
        for _ in 0..120 {
            let last = *estimate.last().unwrap();
            estimate.push(last * step);
        }
        let r = rpe(&estimate, &reference, &[10.0]).unwrap();
        assert!((r.rot_deg_per_m - 0.1).abs() < 1e-6, "{}", r.rot_deg_per_m);
        assert!(r.trans_pct > 0.0);
        assert!(rpe(&estimate, &reference, &[1000.0]).is_none());
    }
}
