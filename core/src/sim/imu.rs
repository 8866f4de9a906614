//! An IMU model (accelerometer and gyroscope) of the MicroStrain 3DM-GX5 class that seed 0's
//! robot dog carries: white noise, a bias that starts random and walks, and an optional
//! orientation estimate.
//!
//! Owns the noise model only; the true motion comes from the caller (the robot's kinematics).
//! The accelerometer measures specific force in the body frame, `f = R^T (a - g)` with
//! `g = (0, 0, -9.81)`, so a level IMU at rest reads `+9.81` on z. Noise follows the usual
//! continuous-time densities (Kalibr's convention): per sample, white noise of
//! `density * sqrt(rate)` and a bias step of `random_walk * sqrt(dt)`. The defaults are the
//! densities LIO-SAM's configuration uses for this IMU. The orientation, like the GX5's own
//! filter output, is the true attitude with a small random error (`orientation_noise_rad`), or
//! `None` when `publish_orientation` is off.

use nalgebra::{UnitQuaternion, Vector3};
use rand_pcg::Pcg32;

use super::beam::{normal_pair, stream_rng};
use crate::types::{Imu, Pose3, Time};

/// Frame of the IMU's output.
pub const IMU_FRAME_ID: &str = "imu_link";

/// Standard gravity, m/s^2.
pub const GRAVITY_MPS2: f64 = 9.81;

/// The IMU's parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ImuConfig {
    pub rate_hz: f64,
    /// m/s^2/sqrt(Hz).
    pub accel_noise_density: f64,
    /// rad/s/sqrt(Hz).
    pub gyro_noise_density: f64,
    /// m/s^3/sqrt(Hz).
    pub accel_bias_random_walk: f64,
    /// rad/s^2/sqrt(Hz).
    pub gyro_bias_random_walk: f64,
    /// Standard deviation of each axis's bias at switch-on.
    pub accel_bias_initial_sigma_mps2: f64,
    pub gyro_bias_initial_sigma_radps: f64,
    pub publish_orientation: bool,
    /// Standard deviation of the orientation estimate's error about each axis.
    pub orientation_noise_rad: f64,
}

impl Default for ImuConfig {
    fn default() -> Self {
        Self {
            rate_hz: 200.0,
            accel_noise_density: 3.994e-3,
            gyro_noise_density: 1.564e-3,
            accel_bias_random_walk: 6.436e-5,
            gyro_bias_random_walk: 3.564e-5,
            accel_bias_initial_sigma_mps2: 0.02,
            gyro_bias_initial_sigma_radps: 0.002,
            publish_orientation: true,
            orientation_noise_rad: 0.003,
        }
    }
}

/// The IMU: its configuration, its noise stream and its current biases.
#[derive(Debug, Clone)]
pub struct ImuModel {
    config: ImuConfig,
    rng: Pcg32,
    accel_bias_mps2: Vector3<f64>,
    gyro_bias_radps: Vector3<f64>,
    last_stamp: Option<Time>,
}

impl ImuModel {
    /// An IMU whose initial biases and noise come from `seed`.
    pub fn new(config: ImuConfig, seed: u64) -> Self {
        let mut rng = stream_rng(seed, 0x1_u64 << 40, 0x1a1);
        let accel_bias_mps2 = normal3(&mut rng) * config.accel_bias_initial_sigma_mps2;
        let gyro_bias_radps = normal3(&mut rng) * config.gyro_bias_initial_sigma_radps;
        Self {
            config,
            rng,
            accel_bias_mps2,
            gyro_bias_radps,
            last_stamp: None,
        }
    }

    pub fn config(&self) -> &ImuConfig {
        &self.config
    }

    pub fn period_s(&self) -> f64 {
        1.0 / self.config.rate_hz
    }

    pub fn accel_bias_mps2(&self) -> Vector3<f64> {
        self.accel_bias_mps2
    }

    pub fn gyro_bias_radps(&self) -> Vector3<f64> {
        self.gyro_bias_radps
    }

    /// One sample at `stamp` of a body (the IMU frame) at `world_from_body`, turning at
    /// `angular_velocity_body_radps` (body frame) and accelerating at
    /// `linear_acceleration_world_mps2` (world frame, gravity not included). The biases walk by
    /// the time since the previous sample.
    pub fn sample(
        &mut self,
        stamp: Time,
        world_from_body: &Pose3,
        angular_velocity_body_radps: &Vector3<f64>,
        linear_acceleration_world_mps2: &Vector3<f64>,
    ) -> Imu {
        let cfg = &self.config;
        if let Some(last) = self.last_stamp {
            let dt_s = ((stamp - last) as f64 * 1e-9).max(0.0);
            let step = dt_s.sqrt();
            self.accel_bias_mps2 += normal3(&mut self.rng) * (cfg.accel_bias_random_walk * step);
            self.gyro_bias_radps += normal3(&mut self.rng) * (cfg.gyro_bias_random_walk * step);
        }
        self.last_stamp = Some(stamp);

        let root_rate = cfg.rate_hz.sqrt();
        let gravity = Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
        let specific_force_body = world_from_body
            .rotation
            .inverse_transform_vector(&(linear_acceleration_world_mps2 - gravity));
        let accel = specific_force_body
            + self.accel_bias_mps2
            + normal3(&mut self.rng) * (cfg.accel_noise_density * root_rate);
        let gyro = angular_velocity_body_radps
            + self.gyro_bias_radps
            + normal3(&mut self.rng) * (cfg.gyro_noise_density * root_rate);
        let orientation = cfg.publish_orientation.then(|| {
            let error = normal3(&mut self.rng) * cfg.orientation_noise_rad;
            world_from_body.rotation * UnitQuaternion::from_scaled_axis(error)
        });
        Imu {
            stamp,
            frame_id: IMU_FRAME_ID.to_string(),
            orientation,
            angular_velocity_radps: gyro,
            linear_acceleration_mps2: accel,
        }
    }
}

fn normal3(rng: &mut Pcg32) -> Vector3<f64> {
    let (a, b) = normal_pair(rng);
    let (c, _) = normal_pair(rng);
    Vector3::new(a, b, c)
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, UnitQuaternion};

    use super::*;

    fn mean_and_std(values: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
        let n = values.len() as f64;
        let mean = values.iter().sum::<Vector3<f64>>() / n;
        let var = values
            .iter()
            .map(|v| (v - mean).component_mul(&(v - mean)))
            .sum::<Vector3<f64>>()
            / n;
        (mean, var.map(f64::sqrt))
    }

    /// Samples of an IMU at rest at `world_from_body` for `n` periods.
    fn at_rest(imu: &mut ImuModel, world_from_body: &Pose3, n: usize) -> Vec<Imu> {
        let period_ns = (imu.period_s() * 1e9) as i64;
        (0..n)
            .map(|k| {
                let stamp = Time::from_ns(k as i64 * period_ns);
                imu.sample(stamp, world_from_body, &Vector3::zeros(), &Vector3::zeros())
            })
            .collect()
    }

    #[test]
    fn level_imu_at_rest_reads_gravity_up_with_the_configured_noise() {
        let config = ImuConfig {
            accel_bias_random_walk: 0.0,
            gyro_bias_random_walk: 0.0,
            ..ImuConfig::default()
        };
        let mut imu = ImuModel::new(config.clone(), 1);
        let samples = at_rest(&mut imu, &Pose3::identity(), 20_000);
        let accel: Vec<_> = samples.iter().map(|s| s.linear_acceleration_mps2).collect();
        let gyro: Vec<_> = samples.iter().map(|s| s.angular_velocity_radps).collect();
        let (accel_mean, accel_std) = mean_and_std(&accel);
        let (gyro_mean, gyro_std) = mean_and_std(&gyro);
        let expected_mean = Vector3::new(0.0, 0.0, GRAVITY_MPS2) + imu.accel_bias_mps2();
        assert!((accel_mean - expected_mean).norm() < 0.003, "{accel_mean}");
        assert!(
            (gyro_mean - imu.gyro_bias_radps()).norm() < 0.001,
            "{gyro_mean}"
        );
        let accel_sigma = config.accel_noise_density * config.rate_hz.sqrt();
        let gyro_sigma = config.gyro_noise_density * config.rate_hz.sqrt();
        for k in 0..3 {
            assert!(
                (accel_std[k] / accel_sigma - 1.0).abs() < 0.05,
                "accel std {accel_std}"
            );
            assert!(
                (gyro_std[k] / gyro_sigma - 1.0).abs() < 0.05,
                "gyro std {gyro_std}"
            );
        }
        assert!(
            samples
                .iter()
                .all(|s| s.orientation.is_some() && s.frame_id == IMU_FRAME_ID)
        );
    }

    #[test]
    fn a_nose_down_imu_feels_gravity_along_minus_x() {
        // Pitched by +30 deg (nose down) the body x axis points 30 deg below the horizon.
        let config = ImuConfig {
            accel_bias_initial_sigma_mps2: 0.0,
            accel_bias_random_walk: 0.0,
            publish_orientation: false,
            ..ImuConfig::default()
        };
        let pitch = 30f64.to_radians();
        let pose = Pose3::from_parts(
            Translation3::new(1.0, 2.0, 0.5),
            UnitQuaternion::from_euler_angles(0.0, pitch, 0.7),
        );
        let samples = at_rest(&mut ImuModel::new(config, 2), &pose, 5_000);
        let accel: Vec<_> = samples.iter().map(|s| s.linear_acceleration_mps2).collect();
        let (mean, _) = mean_and_std(&accel);
        let expected = Vector3::new(-pitch.sin(), 0.0, pitch.cos()) * GRAVITY_MPS2;
        assert!((mean - expected).norm() < 0.005, "{mean} vs {expected}");
        assert!(samples.iter().all(|s| s.orientation.is_none()));
    }

    #[test]
    fn biases_start_and_walk_as_configured() {
        let config = ImuConfig::default();
        // Initial biases over many IMUs.
        let initial: Vec<_> = (0..2_000)
            .map(|seed| ImuModel::new(config.clone(), seed).accel_bias_mps2())
            .collect();
        let (mean, std) = mean_and_std(&initial);
        assert!(mean.norm() < 0.003);
        for k in 0..3 {
            assert!(
                (std[k] / config.accel_bias_initial_sigma_mps2 - 1.0).abs() < 0.08,
                "{std}"
            );
        }
        // The walk: bias steps over one period have std random_walk * sqrt(period).
        let mut imu = ImuModel::new(config.clone(), 5);
        let pose = Pose3::identity();
        let mut steps = Vec::new();
        let mut previous = imu.gyro_bias_radps();
        for k in 0..20_000i64 {
            imu.sample(
                Time::from_ns(k * 5_000_000),
                &pose,
                &Vector3::zeros(),
                &Vector3::zeros(),
            );
            steps.push(imu.gyro_bias_radps() - previous);
            previous = imu.gyro_bias_radps();
        }
        let (_, step_std) = mean_and_std(&steps[1..]);
        let expected = config.gyro_bias_random_walk * 0.005f64.sqrt();
        for k in 0..3 {
            assert!(
                (step_std[k] / expected - 1.0).abs() < 0.05,
                "{step_std} vs {expected}"
            );
        }
    }

    #[test]
    fn acceleration_and_turn_rate_reach_the_readings() {
        let config = ImuConfig {
            accel_noise_density: 0.0,
            gyro_noise_density: 0.0,
            accel_bias_initial_sigma_mps2: 0.0,
            gyro_bias_initial_sigma_radps: 0.0,
            accel_bias_random_walk: 0.0,
            gyro_bias_random_walk: 0.0,
            orientation_noise_rad: 0.0,
            ..ImuConfig::default()
        };
        // Yawed by 90 deg: a world +x acceleration is a body -y one.
        let pose = Pose3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let mut imu = ImuModel::new(config, 3);
        let s = imu.sample(
            Time::ZERO,
            &pose,
            &Vector3::new(0.0, 0.0, 0.4),
            &Vector3::new(2.0, 0.0, 0.0),
        );
        assert!((s.linear_acceleration_mps2 - Vector3::new(0.0, -2.0, GRAVITY_MPS2)).norm() < 1e-9);
        assert!((s.angular_velocity_radps - Vector3::new(0.0, 0.0, 0.4)).norm() < 1e-12);
        assert!(s.orientation.expect("orientation").angle_to(&pose.rotation) < 1e-12);
    }
}
