//! Point clouds as struct of arrays: positions, intensity, and optional per-point time and ring.
//!
//! Struct of arrays so that a renderer uploads `positions_m` as one buffer and an algorithm that
//! needs only positions never touches the rest. Every array has one entry per point; the
//! invariants are checked by [`PointCloud::validate`] and kept by every method here.

use nalgebra::Point3;

use super::{Pose3, Time};

/// A point cloud in one frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud {
    /// Time of the scan (for a sweep: its start, as drivers stamp it).
    pub stamp: Time,
    /// The frame the positions are in (`os_sensor`, `map`, ...).
    pub frame_id: String,
    /// Point positions in `frame_id`, metres.
    pub positions_m: Vec<[f32; 3]>,
    /// Intensity (or reflectivity) per point, in the sensor's own units; 0 when the source had none.
    pub intensity: Vec<f32>,
    /// Per-point time relative to `stamp`, seconds (for deskewing).
    pub point_time_s: Option<Vec<f32>>,
    /// Laser ring (channel) index per point; ring 0 is the sensor's first beam.
    pub ring: Option<Vec<u16>>,
}

/// A cloud whose arrays disagree in length.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("point cloud has {points} positions but {field} has {len} entries")]
pub struct PointCloudError {
    pub points: usize,
    pub field: &'static str,
    pub len: usize,
}

impl PointCloud {
    pub fn new(stamp: Time, frame_id: impl Into<String>) -> Self {
        Self {
            stamp,
            frame_id: frame_id.into(),
            ..Self::default()
        }
    }

    pub fn len(&self) -> usize {
        self.positions_m.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions_m.is_empty()
    }

    /// Checks that every per-point array has one entry per point.
    pub fn validate(&self) -> Result<(), PointCloudError> {
        let points = self.positions_m.len();
        let check = |field: &'static str, len: usize| {
            if len == points {
                Ok(())
            } else {
                Err(PointCloudError { points, field, len })
            }
        };
        check("intensity", self.intensity.len())?;
        if let Some(t) = &self.point_time_s {
            check("point_time_s", t.len())?;
        }
        if let Some(r) = &self.ring {
            check("ring", r.len())?;
        }
        Ok(())
    }

    /// Positions as nalgebra points (f64), for algorithms.
    pub fn points(&self) -> impl ExactSizeIterator<Item = Point3<f64>> + '_ {
        self.positions_m
            .iter()
            .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
    }

    /// The same cloud in another frame: `target_from_source` maps `frame_id` to `target_frame`.
    pub fn transformed(&self, target_from_source: &Pose3, target_frame: impl Into<String>) -> Self {
        let positions_m = self
            .points()
            .map(|p| {
                let q = target_from_source * p;
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect();
        Self {
            frame_id: target_frame.into(),
            positions_m,
            ..self.clone()
        }
    }

    /// Keeps the points for which `keep(i)` is true, in every array.
    pub fn retain_indices(&mut self, mut keep: impl FnMut(usize) -> bool) {
        let mask: Vec<bool> = (0..self.len()).map(&mut keep).collect();
        fn filter<T: Copy>(v: &mut Vec<T>, mask: &[bool]) {
            let mut i = 0;
            v.retain(|_| {
                let k = mask.get(i).copied().unwrap_or(false);
                i += 1;
                k
            });
        }
        filter(&mut self.positions_m, &mask);
        filter(&mut self.intensity, &mask);
        if let Some(t) = &mut self.point_time_s {
            filter(t, &mask);
        }
        if let Some(r) = &mut self.ring {
            filter(r, &mask);
        }
    }

    /// Appends `other` (same frame assumed). An optional array present on only one side is
    /// dropped, since the result could not say which points it belongs to.
    pub fn extend(&mut self, other: &PointCloud) {
        let had_points = !self.is_empty();
        self.positions_m.extend_from_slice(&other.positions_m);
        self.intensity.extend_from_slice(&other.intensity);
        self.point_time_s = match (self.point_time_s.take(), &other.point_time_s) {
            (Some(mut a), Some(b)) => {
                a.extend_from_slice(b);
                Some(a)
            }
            (None, Some(b)) if !had_points => Some(b.clone()),
            _ => None,
        };
        self.ring = match (self.ring.take(), &other.ring) {
            (Some(mut a), Some(b)) => {
                a.extend_from_slice(b);
                Some(a)
            }
            (None, Some(b)) if !had_points => Some(b.clone()),
            _ => None,
        };
    }

    /// Axis-aligned bounds (min, max), or None for an empty cloud.
    pub fn bounds(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.positions_m.first()?;
        Some(
            self.positions_m
                .iter()
                .fold((first, first), |(mut lo, mut hi), p| {
                    for k in 0..3 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                    (lo, hi)
                }),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};
    use proptest::prelude::*;

    fn cloud(n: usize) -> PointCloud {
        PointCloud {
            stamp: Time::from_ns(5),
            frame_id: "os_sensor".into(),
            positions_m: (0..n).map(|i| [i as f32, -(i as f32), 0.5]).collect(),
            intensity: (0..n).map(|i| i as f32 * 2.0).collect(),
            point_time_s: Some((0..n).map(|i| i as f32 * 1e-3).collect()),
            ring: Some((0..n).map(|i| (i % 128) as u16).collect()),
        }
    }

    #[test]
    fn validate_names_the_short_array() {
        let mut c = cloud(3);
        c.intensity.pop();
        assert_eq!(
            c.validate(),
            Err(PointCloudError {
                points: 3,
                field: "intensity",
                len: 2
            })
        );
    }

    #[test]
    fn retain_keeps_arrays_aligned() {
        let mut c = cloud(10);
        c.retain_indices(|i| i % 3 == 0);
        assert_eq!(c.len(), 4);
        assert!(c.validate().is_ok());
        assert_eq!(c.intensity, vec![0.0, 6.0, 12.0, 18.0]);
        assert_eq!(c.ring, Some(vec![0, 3, 6, 9]));
    }

    #[test]
    fn extend_drops_a_field_only_one_side_has() {
        let mut a = cloud(2);
        let mut b = cloud(3);
        b.ring = None;
        a.extend(&b);
        assert_eq!(a.len(), 5);
        assert!(a.ring.is_none());
        assert!(a.validate().is_ok());
    }

    proptest! {
        #[test]
        fn transform_and_inverse_round_trip(
            x in -50.0..50.0f64, y in -50.0..50.0f64, yaw in -3.1..3.1f64, pitch in -0.5..0.5f64,
            n in 0usize..50,
        ) {
            let c = cloud(n);
            let map_from_sensor = Pose3::from_parts(
                Translation3::new(x, y, 1.0),
                UnitQuaternion::from_euler_angles(0.1, pitch, yaw),
            );
            let in_map = c.transformed(&map_from_sensor, "map");
            prop_assert_eq!(&in_map.frame_id, "map");
            prop_assert!(in_map.validate().is_ok());
            let back = in_map.transformed(&map_from_sensor.inverse(), "os_sensor");
            for (p, q) in c.positions_m.iter().zip(&back.positions_m) {
                for k in 0..3 {
                    prop_assert!((p[k] - q[k]).abs() < 1e-3);
                }
            }
            prop_assert_eq!(&back.intensity, &c.intensity);
        }
    }

    #[test]
    fn bounds_of_points() {
        let c = cloud(4);
        assert_eq!(c.bounds(), Some(([0.0, -3.0, 0.5], [3.0, 0.0, 0.5])));
        assert_eq!(PointCloud::default().bounds(), None);
    }
}
