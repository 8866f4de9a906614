//! How far from a scaffold the robot stands to scan it whole (seed 0, Eq. 1).
//!
//! Owns the scan distance `d = H / tan(FoV_up + pitch_max)`: the distance at which the top of a
//! scaffold of height `H` enters the LiDAR's upper field of view when the body pitches up by its
//! largest angle. Does not own where the robot stands (the planner) or the scanning motion.

/// The sensor and body angles of Eq. 1, and a floor.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScanDistanceParams {
    /// Upper half of the LiDAR's vertical field of view, rad. 22.5 deg: the Ouster OS1-128 of
    /// seed 0 (+-22.5 deg).
    pub fov_up_rad: f64,
    /// The largest pitch the body reaches in its scanning motion, rad. 20 deg: seed 0's dog, as
    /// the simulator's scanning motion does it.
    pub pitch_max_rad: f64,
    /// Least scan distance, m. 2.0 m: a low scaffold still leaves the dog a body length and a
    /// half clear of the standards to do its scanning motion.
    pub min_distance_m: f64,
}

impl Default for ScanDistanceParams {
    fn default() -> Self {
        Self {
            fov_up_rad: 22.5f64.to_radians(),
            pitch_max_rad: 20f64.to_radians(),
            min_distance_m: 2.0,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ScanDistanceError {
    #[error("scan distance: scaffold height {height_m} m is not a finite number >= 0")]
    Height { height_m: f64 },
    #[error(
        "scan distance: FoV_up + pitch_max = {angle_rad} rad must lie strictly between 0 and pi/2"
    )]
    Angle { angle_rad: f64 },
}

/// Seed 0, Eq. 1: `d = H / tan(FoV_up + pitch_max)`, at least `min_distance_m`; metres.
pub fn scan_distance_m(
    height_m: f64,
    params: &ScanDistanceParams,
) -> Result<f64, ScanDistanceError> {
    if !(height_m.is_finite() && height_m >= 0.0) {
        return Err(ScanDistanceError::Height { height_m });
    }
    let angle_rad = params.fov_up_rad + params.pitch_max_rad;
    if !(angle_rad > 0.0 && angle_rad < std::f64::consts::FRAC_PI_2) {
        return Err(ScanDistanceError::Angle { angle_rad });
    }
    Ok((height_m / angle_rad.tan()).max(params.min_distance_m))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_pitch(pitch_deg: f64) -> ScanDistanceParams {
        ScanDistanceParams {
            pitch_max_rad: pitch_deg.to_radians(),
            ..ScanDistanceParams::default()
        }
    }

    #[test]
    fn scan_distance_of_a_10_m_scaffold_by_hand() {
        // Level body: tan 22.5 deg = sqrt 2 - 1, so d = 10 (sqrt 2 + 1) = 24.142 m.
        let d = scan_distance_m(10.0, &with_pitch(0.0)).unwrap();
        assert!((d - 10.0 * (2f64.sqrt() + 1.0)).abs() < 1e-9, "{d}");
        // Pitching 10 deg: tan 32.5 deg = 0.637070, d = 15.697 m.
        let d = scan_distance_m(10.0, &with_pitch(10.0)).unwrap();
        assert!((d - 15.696_855_771).abs() < 1e-6, "{d}");
        // The defaults (20 deg): tan 42.5 deg = 0.916331, d = 10.913 m.
        let d = scan_distance_m(10.0, &ScanDistanceParams::default()).unwrap();
        assert!((d - 10.913_085_011).abs() < 1e-6, "{d}");
    }

    #[test]
    fn a_low_scaffold_gets_the_minimum_distance() {
        assert_eq!(
            scan_distance_m(0.5, &ScanDistanceParams::default()),
            Ok(2.0)
        );
    }

    #[test]
    fn impossible_inputs_are_errors() {
        assert!(matches!(
            scan_distance_m(f64::NAN, &ScanDistanceParams::default()),
            Err(ScanDistanceError::Height { .. })
        ));
        assert!(matches!(
            scan_distance_m(5.0, &with_pitch(70.0)),
            Err(ScanDistanceError::Angle { .. })
        ));
    }
}
