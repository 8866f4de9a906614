//! A scaffold's own points, cut from a map: the cloud an inspector exports.
//!
//! Owns the region of a scaffold (its footprint grown by a margin, between two heights) and the
//! cut. Reads map points as plain positions and intensities, so it does not depend on how the
//! map stores them (`map`); writing the result to a file is `io` (PLY, LAS).

use crate::types::{Footprint, PointCloud, Time};

/// The box a scaffold's points lie in: the footprint grown by `margin_m` on every side, map
/// frame, z from `min_z_m` to `max_z_m` (inclusive).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExtractRegion {
    pub footprint: Footprint,
    /// 0.3 m is a good default: tube clamps, toe boards and covers stick out of the standards'
    /// outer edges by a few centimetres, and map points scatter by a few more.
    pub margin_m: f64,
    pub min_z_m: f64,
    pub max_z_m: f64,
}

impl ExtractRegion {
    pub fn contains(&self, p: [f32; 3]) -> bool {
        let z = f64::from(p[2]);
        z >= self.min_z_m
            && z <= self.max_z_m
            && self
                .footprint
                .contains(f64::from(p[0]), f64::from(p[1]), self.margin_m)
    }
}

/// The points (map frame position, intensity) inside `region`, in their input order, as a cloud
/// in frame `map` stamped `stamp`.
pub fn extract_points(
    region: &ExtractRegion,
    points: impl IntoIterator<Item = ([f32; 3], f32)>,
    stamp: Time,
) -> PointCloud {
    let mut cloud = PointCloud::new(stamp, "map");
    for (p, intensity) in points {
        if region.contains(p) {
            cloud.positions_m.push(p);
            cloud.intensity.push(intensity);
        }
    }
    cloud
}

/// The points of `cloud` (in the map frame) inside `region`, every per-point array kept.
pub fn extract_from_cloud(region: &ExtractRegion, cloud: &PointCloud) -> PointCloud {
    let mut out = cloud.clone();
    let positions = std::mem::take(&mut out.positions_m);
    let inside: Vec<bool> = positions.iter().map(|p| region.contains(*p)).collect();
    out.positions_m = positions;
    out.retain_indices(|i| inside.get(i).copied().unwrap_or(false));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_of_a_turned_scaffold_are_cut_with_their_margin() {
        // A 10 m x 1 m run along +y, centred at (5, 5), 0..8 m high, margin 0.3 m.
        let region = ExtractRegion {
            footprint: Footprint {
                center_x_m: 5.0,
                center_y_m: 5.0,
                length_m: 10.0,
                depth_m: 1.0,
                yaw_rad: std::f64::consts::FRAC_PI_2,
            },
            margin_m: 0.3,
            min_z_m: 0.0,
            max_z_m: 8.0,
        };
        let points = [
            ([5.0, 5.0, 1.0], 10.0),   // inside
            ([5.75, 9.0, 7.9], 20.0),  // within the margin across
            ([5.0, 10.25, 0.0], 30.0), // within the margin past the end
            ([5.9, 5.0, 1.0], 40.0),   // beyond the margin across
            ([5.0, 5.0, 8.5], 50.0),   // above
            ([9.0, 5.0, 1.0], 60.0),   // the building behind
        ];
        let cloud = extract_points(&region, points, Time::from_ns(7));
        assert_eq!(cloud.intensity, vec![10.0, 20.0, 30.0]);
        assert_eq!(cloud.frame_id, "map");
        assert!(cloud.validate().is_ok());

        let mut map = PointCloud::new(Time::ZERO, "map");
        map.positions_m = points.iter().map(|p| p.0).collect();
        map.intensity = points.iter().map(|p| p.1).collect();
        map.ring = Some(vec![0, 1, 2, 3, 4, 5]);
        let cut = extract_from_cloud(&region, &map);
        assert_eq!(cut.ring, Some(vec![0, 1, 2]));
        assert!(cut.validate().is_ok());
    }
}
