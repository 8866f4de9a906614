//! The Ouster OS1-128 model: 128 channels x 1024 columns at 10 Hz, vertical field of view
//! +-22.5 deg, range 0.3-120 m, range noise, intensity from material and incidence, per-point
//! time and ring, and the rolling shutter of a spinning sensor.
//!
//! Owns the sensor and its output, organised like the ouster-ros driver's cloud (128 rows by
//! 1024 columns, row-major by ring, ring 0 = the top beam, no return = 0,0,0 with range 0). Does
//! not own the world (any [`RayCaster`]) nor the sensor's motion (the caller gives the pose at
//! any time within the sweep).
//!
//! Geometry (Ouster's own sensor-frame formula, without the per-beam azimuth offsets, so the
//! cloud comes out destaggered, and without the lidar-to-sensor 180 deg turn and 36 mm lift):
//! column `j` fires at `t_j = j / (columns * rate)` at encoder angle
//! `theta_j = 2 pi (1 - j / columns)` (column 0 looks along +x, the head turns clockwise seen from
//! above); ring `i` has elevation `phi_i = 22.5 deg - i * 45 deg / 127`. The beam leaves from
//! `n (cos theta, sin theta, 0)` with `n` = 15.806 mm (`beam_origin_offset_m`, 0 turns it off), and
//! the reported range is `n` plus the distance from that origin, so
//! `xyz = n (cos theta, sin theta, 0) + (range - n) dir`, as Ouster documents.
//!
//! Rolling shutter: each column is cast from the sensor pose at its own time, and its points are
//! expressed in the sensor frame at that time, so motion distorts the cloud as on the real
//! sensor; the truth keeps every column's pose, which is what deskewing needs. The 128 beams of
//! a column share that pose, origin and plane, so they are cast together as one
//! [`super::fan::Fan`] (the world does the work common to the column once).
//!
//! Return model (per beam, after porous materials have let it through, see
//! [`super::beam::cast_through_fan`]):
//! - detection: a surface of reflectivity `rho` returns up to `max_range_m * sqrt(rho / 0.8)`
//!   (120 m at 80 %, 42 m at 10 %; the datasheet says 45 m), and nothing closer than 0.3 m;
//! - range: Gaussian, `sigma = 12 mm + 0.2 mm per metre`, quantised to 1 mm;
//! - `intensity` (Ouster's *signal*, photon counts): `1000 rho cos(incidence) / (1 + (d / 5 m)^2)`,
//!   in 0..1000, with shot noise `sqrt(signal)` (near-Gaussian, bounded to +-3.5 sigma);
//! - `reflectivity` (Ouster's calibrated 0..255 scale, 100 = white Lambertian at normal
//!   incidence): the range-compensated signal / 10;
//! - `ambient`: a flat 30 counts plus 0..31 of noise (no sun model).
//!
//! Determinism and threads: the noise of column `j` of sweep `k` comes from its own stream
//! seeded by (seed, k, j), so a sweep split into column blocks ([`Os1Lidar::sweep_columns`], run
//! on any threads, then [`Os1Lidar::assemble`]) equals the sequential [`Os1Lidar::sweep`].

use std::ops::Range;

use nalgebra::{Point3, Vector3};
use rand::Rng;

use super::RayCaster;
use super::beam::{Ziggurat, cast_through_fan, irwin_hall_normal, stream_rng};
use super::fan::{Fan, FanScratch};
use crate::types::{PointCloud, Pose3, Time};

/// Frame of the sensor's own output.
pub const OS1_FRAME_ID: &str = "os_sensor";

/// The OS1-128's parameters; the defaults are the real sensor's in 1024x10 mode.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Os1Config {
    pub channels: usize,
    pub columns: usize,
    pub rate_hz: f64,
    /// Elevation of ring 0 (the top beam); the rings are spaced uniformly down to the last.
    pub top_elevation_deg: f64,
    pub bottom_elevation_deg: f64,
    pub min_range_m: f64,
    /// Detection range on an 80 % Lambertian target.
    pub max_range_m: f64,
    /// Range noise at 0 m, growing by `range_noise_per_m` per metre.
    pub range_noise_sigma_m: f64,
    pub range_noise_per_m: f64,
    /// Ouster's `lidar_origin_to_beam_origin_mm` (15.806 mm on the OS1), in metres.
    pub beam_origin_offset_m: f64,
    /// Range at which the signal has fallen to half its near-field value.
    pub signal_half_range_m: f64,
}

impl Default for Os1Config {
    fn default() -> Self {
        Self {
            channels: 128,
            columns: 1024,
            rate_hz: 10.0,
            top_elevation_deg: 22.5,
            bottom_elevation_deg: -22.5,
            min_range_m: 0.3,
            max_range_m: 120.0,
            range_noise_sigma_m: 0.012,
            range_noise_per_m: 0.0002,
            beam_origin_offset_m: 0.015_806,
            signal_half_range_m: 5.0,
        }
    }
}

/// Reflectivity at which the sensor reaches `max_range_m`.
const REFERENCE_REFLECTIVITY: f64 = 0.8;
/// Signal of a white Lambertian target, head-on, close by.
const FULL_SIGNAL: f64 = 1000.0;
const AMBIENT_BASE: u16 = 30;

/// What the simulator knows about a sweep and the sensor does not: drop it to get the sensor's
/// output.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SweepTruth {
    /// Object hit by each point (same layout as the points), 0 for no return.
    pub object_id: Vec<u32>,
    /// The sensor's pose at each column's firing time.
    pub world_from_sensor_at_column: Vec<Pose3>,
}

/// One sweep, organised `channels` rows x `columns` columns, row-major by ring (index
/// `ring * columns + column`), like the ouster-ros cloud. A point without a return has
/// `xyz_m = 0,0,0`, `range_mm = 0`, intensity and reflectivity 0.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LidarSweep {
    /// Time of column 0 (the sweep start, as the driver stamps the cloud).
    pub stamp: Time,
    pub sweep_index: u64,
    pub channels: usize,
    pub columns: usize,
    /// Positions in the sensor frame at the point's own column time.
    pub xyz_m: Vec<[f32; 3]>,
    pub range_mm: Vec<u32>,
    /// Ouster signal, 0..1000.
    pub intensity: Vec<f32>,
    /// Ouster calibrated reflectivity, 0..255 (100 = white at normal incidence).
    pub reflectivity: Vec<u16>,
    pub ambient: Vec<u16>,
    /// Firing time since `stamp`.
    pub t_ns: Vec<u32>,
    pub ring: Vec<u16>,
    pub truth: SweepTruth,
}

impl LidarSweep {
    pub fn len(&self) -> usize {
        self.xyz_m.len()
    }

    pub fn is_empty(&self) -> bool {
        self.xyz_m.is_empty()
    }

    pub fn index(&self, ring: usize, column: usize) -> usize {
        ring * self.columns + column
    }

    /// The column a point index belongs to.
    pub fn column_of(&self, index: usize) -> usize {
        index % self.columns
    }

    pub fn is_return(&self, index: usize) -> bool {
        self.range_mm[index] > 0
    }

    pub fn returns(&self) -> usize {
        self.range_mm.iter().filter(|&&r| r > 0).count()
    }

    /// The sensor's pose at the sweep start (column 0).
    pub fn world_from_sensor_start(&self) -> Option<&Pose3> {
        self.truth.world_from_sensor_at_column.first()
    }

    /// The valid returns in the sensor frame (each at its own column time, so distorted by
    /// motion, as the driver publishes them), with `point_time_s` and `ring`.
    pub fn to_point_cloud(&self) -> PointCloud {
        let mut cloud = PointCloud::new(self.stamp, OS1_FRAME_ID);
        let (mut times, mut rings) = (Vec::new(), Vec::new());
        for i in (0..self.len()).filter(|&i| self.is_return(i)) {
            cloud.positions_m.push(self.xyz_m[i]);
            cloud.intensity.push(self.intensity[i]);
            times.push(self.t_ns[i] as f32 * 1e-9);
            rings.push(self.ring[i]);
        }
        cloud.point_time_s = Some(times);
        cloud.ring = Some(rings);
        cloud
    }

    /// The valid returns deskewed into the world frame with each column's true pose (what
    /// LIO-SAM's `cloud_registered_raw` holds), frame `world`, and the object id of each point.
    pub fn deskewed_in_world(&self) -> (PointCloud, Vec<u32>) {
        self.deskewed(&Pose3::identity(), "world")
    }

    /// The valid returns deskewed into the sensor frame at the sweep start (what a deskewing
    /// odometry such as KISS-ICP works on), and the object id of each point.
    pub fn deskewed_in_start_frame(&self) -> (PointCloud, Vec<u32>) {
        let start_from_world = self
            .world_from_sensor_start()
            .map_or_else(Pose3::identity, Pose3::inverse);
        self.deskewed(&start_from_world, OS1_FRAME_ID)
    }

    fn deskewed(&self, target_from_world: &Pose3, frame_id: &str) -> (PointCloud, Vec<u32>) {
        let mut cloud = self.to_point_cloud();
        cloud.frame_id = frame_id.to_string();
        let mut ids = Vec::with_capacity(cloud.len());
        let target_from_column: Vec<Pose3> = self
            .truth
            .world_from_sensor_at_column
            .iter()
            .map(|world_from_sensor| target_from_world * world_from_sensor)
            .collect();
        let mut k = 0;
        for i in (0..self.len()).filter(|&i| self.is_return(i)) {
            let Some(target_from_sensor) = target_from_column.get(self.column_of(i)) else {
                continue;
            };
            let [x, y, z] = self.xyz_m[i];
            let p = target_from_sensor * Point3::new(f64::from(x), f64::from(y), f64::from(z));
            cloud.positions_m[k] = [p.x as f32, p.y as f32, p.z as f32];
            ids.push(self.truth.object_id.get(i).copied().unwrap_or(0));
            k += 1;
        }
        (cloud, ids)
    }
}

/// The columns `columns` of one sweep, row-major like the sweep (index
/// `ring * columns.len() + column - start`), made by [`Os1Lidar::sweep_columns`] and put
/// together by [`Os1Lidar::assemble`].
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnBlock {
    sweep_index: u64,
    columns: Range<usize>,
    xyz_m: Vec<[f32; 3]>,
    range_mm: Vec<u32>,
    intensity: Vec<f32>,
    reflectivity: Vec<u16>,
    ambient: Vec<u16>,
    object_id: Vec<u32>,
    world_from_sensor_at_column: Vec<Pose3>,
}

impl ColumnBlock {
    pub fn sweep_index(&self) -> u64 {
        self.sweep_index
    }

    /// The columns this block holds.
    pub fn columns(&self) -> Range<usize> {
        self.columns.clone()
    }
}

/// Column blocks that do not make one whole sweep.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AssembleError {
    #[error("column block of sweep {block} given to sweep {sweep}")]
    WrongSweep { sweep: u64, block: u64 },
    #[error("column {column} is covered {times} times (must be once)")]
    Coverage { column: usize, times: usize },
}

/// Columns fired into a column-major tile before they are copied into rows.
const SWEEP_BLOCK_COLUMNS: usize = 16;

/// Row-major arrays for columns from `first_column` on: element
/// `ring * row_stride + column - first_column`.
struct RowsOut<'a> {
    row_stride: usize,
    first_column: usize,
    xyz_m: &'a mut [[f32; 3]],
    range_mm: &'a mut [u32],
    intensity: &'a mut [f32],
    reflectivity: &'a mut [u16],
    ambient: &'a mut [u16],
    object_id: &'a mut [u32],
}

/// Where one column's outputs go: element `base + ring` of each array.
struct ColumnOut<'a> {
    base: usize,
    xyz_m: &'a mut [[f32; 3]],
    range_mm: &'a mut [u32],
    intensity: &'a mut [f32],
    reflectivity: &'a mut [u16],
    ambient: &'a mut [u16],
    object_id: &'a mut [u32],
}

/// The sensor: its configuration, precomputed beam tables and the noise seed.
#[derive(Debug, Clone)]
pub struct Os1Lidar {
    config: Os1Config,
    seed: u64,
    next_sweep_index: u64,
    /// Per ring: (cos, sin) of the elevation.
    ring_cos_sin: Vec<(f64, f64)>,
    /// Per column: (cos, sin) of the encoder angle.
    column_cos_sin: Vec<(f64, f64)>,
    column_t_ns: Vec<u32>,
}

impl Os1Lidar {
    pub fn new(config: Os1Config, seed: u64) -> Self {
        let ring_cos_sin = (0..config.channels)
            .map(|i| {
                let (s, c) = elevation_rad(&config, i).sin_cos();
                (c, s)
            })
            .collect();
        let column_cos_sin = (0..config.columns)
            .map(|j| {
                let (s, c) = azimuth_rad(&config, j).sin_cos();
                (c, s)
            })
            .collect();
        let column_t_ns = (0..config.columns)
            .map(|j| (j as f64 * 1e9 / (config.columns as f64 * config.rate_hz)).round() as u32)
            .collect();
        Self {
            config,
            seed,
            next_sweep_index: 0,
            ring_cos_sin,
            column_cos_sin,
            column_t_ns,
        }
    }

    pub fn config(&self) -> &Os1Config {
        &self.config
    }

    /// Elevation of ring `ring` (0 = top), radians.
    pub fn elevation_rad(&self, ring: usize) -> f64 {
        elevation_rad(&self.config, ring)
    }

    /// Encoder angle of column `column` in the sensor frame, radians in [0, 2 pi).
    pub fn azimuth_rad(&self, column: usize) -> f64 {
        azimuth_rad(&self.config, column)
    }

    /// Firing time of a column since the sweep start, seconds.
    pub fn column_time_s(&self, column: usize) -> f64 {
        f64::from(self.column_t_ns[column]) * 1e-9
    }

    /// Unit beam direction in the sensor frame.
    pub fn beam_dir_in_sensor(&self, ring: usize, column: usize) -> Vector3<f64> {
        let (cp, sp) = self.ring_cos_sin[ring];
        let (ct, st) = self.column_cos_sin[column];
        Vector3::new(cp * ct, cp * st, sp)
    }

    /// The index the next [`Os1Lidar::sweep`] will have.
    pub fn next_sweep_index(&self) -> u64 {
        self.next_sweep_index
    }

    /// Claims the next sweep index, for a sweep made of [`Os1Lidar::sweep_columns`] blocks.
    pub fn begin_sweep(&mut self) -> u64 {
        let index = self.next_sweep_index;
        self.next_sweep_index += 1;
        index
    }

    /// One whole sweep starting at `start`; `world_from_sensor_at(s)` is the sensor pose `s`
    /// seconds after the start.
    pub fn sweep<W, F>(&mut self, world: &W, start: Time, world_from_sensor_at: &F) -> LidarSweep
    where
        W: RayCaster + ?Sized,
        F: Fn(f64) -> Pose3 + ?Sized,
    {
        let mut sweep = LidarSweep::default();
        self.sweep_into(world, start, world_from_sensor_at, &mut sweep);
        sweep
    }

    /// [`Os1Lidar::sweep`] into an existing sweep, reusing its buffers (a fresh 4.5 MB sweep
    /// costs page faults that are a good part of the sensor's own time per ray).
    pub fn sweep_into<W, F>(
        &mut self,
        world: &W,
        start: Time,
        world_from_sensor_at: &F,
        sweep: &mut LidarSweep,
    ) where
        W: RayCaster + ?Sized,
        F: Fn(f64) -> Pose3 + ?Sized,
    {
        let sweep_index = self.begin_sweep();
        self.prepare(sweep, start, sweep_index);
        let cols = self.config.columns;
        let out = RowsOut {
            row_stride: cols,
            first_column: 0,
            xyz_m: &mut sweep.xyz_m,
            range_mm: &mut sweep.range_mm,
            intensity: &mut sweep.intensity,
            reflectivity: &mut sweep.reflectivity,
            ambient: &mut sweep.ambient,
            object_id: &mut sweep.truth.object_id,
        };
        self.fire_columns(
            world,
            sweep_index,
            0..cols,
            world_from_sensor_at,
            out,
            &mut sweep.truth.world_from_sensor_at_column,
        );
    }

    /// Columns `columns` of sweep `sweep_index` (from [`Os1Lidar::begin_sweep`]). Takes `&self`,
    /// so blocks of one sweep can be made on several threads; the result does not depend on how
    /// the sweep is split.
    pub fn sweep_columns<W, F>(
        &self,
        world: &W,
        sweep_index: u64,
        columns: Range<usize>,
        world_from_sensor_at: &F,
    ) -> ColumnBlock
    where
        W: RayCaster + ?Sized,
        F: Fn(f64) -> Pose3 + ?Sized,
    {
        let columns = columns.start.min(self.config.columns)..columns.end.min(self.config.columns);
        let n = columns.len() * self.config.channels;
        let mut block = ColumnBlock {
            sweep_index,
            columns: columns.clone(),
            xyz_m: vec![[0.0; 3]; n],
            range_mm: vec![0; n],
            intensity: vec![0.0; n],
            reflectivity: vec![0; n],
            ambient: vec![0; n],
            object_id: vec![0; n],
            world_from_sensor_at_column: Vec::with_capacity(columns.len()),
        };
        let out = RowsOut {
            row_stride: columns.len(),
            first_column: columns.start,
            xyz_m: &mut block.xyz_m,
            range_mm: &mut block.range_mm,
            intensity: &mut block.intensity,
            reflectivity: &mut block.reflectivity,
            ambient: &mut block.ambient,
            object_id: &mut block.object_id,
        };
        self.fire_columns(
            world,
            sweep_index,
            columns,
            world_from_sensor_at,
            out,
            &mut block.world_from_sensor_at_column,
        );
        block
    }

    /// Puts column blocks of sweep `sweep_index` together; they must cover every column once.
    pub fn assemble(
        &self,
        start: Time,
        sweep_index: u64,
        blocks: impl IntoIterator<Item = ColumnBlock>,
    ) -> Result<LidarSweep, AssembleError> {
        let (rows, cols) = (self.config.channels, self.config.columns);
        let mut sweep = LidarSweep::default();
        self.prepare(&mut sweep, start, sweep_index);
        let mut covered = vec![0usize; cols];
        let mut poses = vec![Pose3::identity(); cols];
        for block in blocks {
            if block.sweep_index != sweep_index {
                return Err(AssembleError::WrongSweep {
                    sweep: sweep_index,
                    block: block.sweep_index,
                });
            }
            for (local, column) in block.columns.clone().enumerate() {
                covered[column] += 1;
                poses[column] = block.world_from_sensor_at_column[local];
            }
            let (start, width) = (block.columns.start, block.columns.len());
            for ring in 0..rows {
                let (src, dst) = (ring * width..(ring + 1) * width, ring * cols + start);
                let dst = dst..dst + width;
                sweep.xyz_m[dst.clone()].copy_from_slice(&block.xyz_m[src.clone()]);
                sweep.range_mm[dst.clone()].copy_from_slice(&block.range_mm[src.clone()]);
                sweep.intensity[dst.clone()].copy_from_slice(&block.intensity[src.clone()]);
                sweep.reflectivity[dst.clone()].copy_from_slice(&block.reflectivity[src.clone()]);
                sweep.ambient[dst.clone()].copy_from_slice(&block.ambient[src.clone()]);
                sweep.truth.object_id[dst].copy_from_slice(&block.object_id[src]);
            }
        }
        if let Some((column, &times)) = covered.iter().enumerate().find(|&(_, &t)| t != 1) {
            return Err(AssembleError::Coverage { column, times });
        }
        sweep.truth.world_from_sensor_at_column = poses;
        Ok(sweep)
    }

    /// Sizes every array of `sweep` for this sensor (contents of the per-beam arrays are left
    /// to be overwritten), fills `t_ns` and `ring`, and clears the poses.
    fn prepare(&self, sweep: &mut LidarSweep, start: Time, sweep_index: u64) {
        let (rows, cols) = (self.config.channels, self.config.columns);
        let n = rows * cols;
        sweep.stamp = start;
        sweep.sweep_index = sweep_index;
        sweep.channels = rows;
        sweep.columns = cols;
        sweep.xyz_m.resize(n, [0.0; 3]);
        sweep.range_mm.resize(n, 0);
        sweep.intensity.resize(n, 0.0);
        sweep.reflectivity.resize(n, 0);
        sweep.ambient.resize(n, 0);
        sweep.truth.object_id.resize(n, 0);
        sweep.t_ns.clear();
        sweep.ring.clear();
        for ring in 0..rows {
            sweep.t_ns.extend_from_slice(&self.column_t_ns);
            sweep.ring.extend(std::iter::repeat_n(ring as u16, cols));
        }
        sweep.truth.world_from_sensor_at_column.clear();
        sweep.truth.world_from_sensor_at_column.reserve(cols);
    }

    /// Fires `columns` into row-major arrays, [`SWEEP_BLOCK_COLUMNS`] at a time into a small
    /// column-major tile first: written straight into rows, each beam of a column would land a
    /// row (up to 4 KB) from the last, all in one cache set. Pushes each column's pose.
    fn fire_columns<W, F>(
        &self,
        world: &W,
        sweep_index: u64,
        columns: Range<usize>,
        world_from_sensor_at: &F,
        out: RowsOut<'_>,
        poses: &mut Vec<Pose3>,
    ) where
        W: RayCaster + ?Sized,
        F: Fn(f64) -> Pose3 + ?Sized,
    {
        let rows = self.config.channels;
        let n = SWEEP_BLOCK_COLUMNS * rows;
        let (mut xyz_m, mut range_mm, mut intensity) =
            (vec![[0.0; 3]; n], vec![0; n], vec![0.0; n]);
        let (mut reflectivity, mut ambient, mut object_id) = (vec![0; n], vec![0; n], vec![0; n]);
        let mut scratch = FanScratch::default();
        for first in columns.clone().step_by(SWEEP_BLOCK_COLUMNS) {
            let tile = first..(first + SWEEP_BLOCK_COLUMNS).min(columns.end);
            for (local, column) in tile.clone().enumerate() {
                let world_from_sensor = world_from_sensor_at(self.column_time_s(column));
                let column_out = ColumnOut {
                    base: local * rows,
                    xyz_m: &mut xyz_m,
                    range_mm: &mut range_mm,
                    intensity: &mut intensity,
                    reflectivity: &mut reflectivity,
                    ambient: &mut ambient,
                    object_id: &mut object_id,
                };
                self.fire_column(
                    world,
                    sweep_index,
                    column,
                    &world_from_sensor,
                    column_out,
                    &mut scratch,
                );
                poses.push(world_from_sensor);
            }
            for ring in 0..rows {
                let row = ring * out.row_stride + tile.start - out.first_column;
                for local in 0..tile.len() {
                    let (src, dst) = (local * rows + ring, row + local);
                    out.xyz_m[dst] = xyz_m[src];
                    out.range_mm[dst] = range_mm[src];
                    out.intensity[dst] = intensity[src];
                    out.reflectivity[dst] = reflectivity[src];
                    out.ambient[dst] = ambient[src];
                    out.object_id[dst] = object_id[src];
                }
            }
        }
    }

    /// Casts the beams of one column from `world_from_sensor` and writes their returns.
    fn fire_column<W: RayCaster + ?Sized>(
        &self,
        world: &W,
        sweep_index: u64,
        column: usize,
        world_from_sensor: &Pose3,
        out: ColumnOut<'_>,
        scratch: &mut FanScratch,
    ) {
        let cfg = &self.config;
        let mut rng = stream_rng(self.seed, sweep_index, column as u64);
        let (ct, st) = self.column_cos_sin[column];
        let rotation = world_from_sensor.rotation.to_rotation_matrix();
        let m = rotation.matrix();
        // dir_world = cos(phi) * horizontal + sin(phi) * up, both fixed for the column.
        let horizontal_in_world = m * Vector3::new(ct, st, 0.0);
        let up_in_world: Vector3<f64> = m.column(2).into_owned();
        let n = cfg.beam_origin_offset_m;
        let origin_in_world =
            Point3::from(world_from_sensor.translation.vector + horizontal_in_world * n);
        let max_beam_m = cfg.max_range_m - n;
        let inv_half_sq = 1.0 / (cfg.signal_half_range_m * cfg.signal_half_range_m);
        let max_range_sq_per_rho = cfg.max_range_m * cfg.max_range_m / REFERENCE_REFLECTIVITY;
        let zig = Ziggurat::standard();
        let fan = Fan {
            origin: origin_in_world,
            horizontal: horizontal_in_world,
            up: up_in_world,
            beams: &self.ring_cos_sin,
            max_range_m: max_beam_m,
        };
        world.prepare_fan(&fan, scratch);
        for (ring, &(cp, sp)) in self.ring_cos_sin.iter().enumerate() {
            let i = out.base + ring;
            let dir_in_world = scratch.dir(ring);
            out.ambient[i] = AMBIENT_BASE + (rng.next_u32() >> 27) as u16;
            let hit = cast_through_fan(world, &fan, scratch, ring, &mut rng).filter(|hit| {
                let rho = f64::from(hit.material.reflectivity());
                hit.distance_m * hit.distance_m <= max_range_sq_per_rho * rho
            });
            let measured = hit.and_then(|hit| {
                let d = hit.distance_m;
                let sigma_m = cfg.range_noise_sigma_m + cfg.range_noise_per_m * d;
                let range_m = n + d + sigma_m * zig.sample(&mut rng);
                (range_m >= cfg.min_range_m && range_m <= cfg.max_range_m).then_some((hit, range_m))
            });
            let Some((hit, range_m)) = measured else {
                out.xyz_m[i] = [0.0; 3];
                out.range_mm[i] = 0;
                out.intensity[i] = 0.0;
                out.reflectivity[i] = 0;
                out.object_id[i] = 0;
                continue;
            };
            let d = hit.distance_m;
            let range_mm = (range_m * 1000.0 + 0.5) as u32;
            let along_m = f64::from(range_mm) * 1e-3 - n;
            out.xyz_m[i] = [
                ((n + along_m * cp) * ct) as f32,
                ((n + along_m * cp) * st) as f32,
                (along_m * sp) as f32,
            ];
            out.range_mm[i] = range_mm;
            let rho = f64::from(hit.material.reflectivity());
            let cos_incidence = (-dir_in_world.dot(&hit.normal)).clamp(0.0, 1.0);
            let falloff = 1.0 + d * d * inv_half_sq;
            let signal = FULL_SIGNAL * rho * cos_incidence / falloff;
            let measured = (signal + signal.sqrt() * irwin_hall_normal(&mut rng)).max(0.0);
            out.intensity[i] = measured as f32;
            out.reflectivity[i] = (measured * falloff * 0.1 + 0.5).min(255.0) as u16;
            out.object_id[i] = hit.object_id;
        }
    }
}

fn elevation_rad(config: &Os1Config, ring: usize) -> f64 {
    let span = config.bottom_elevation_deg - config.top_elevation_deg;
    let step = if config.channels > 1 {
        span / (config.channels - 1) as f64
    } else {
        0.0
    };
    (config.top_elevation_deg + step * ring as f64).to_radians()
}

fn azimuth_rad(config: &Os1Config, column: usize) -> f64 {
    let turns = 1.0 - column as f64 / config.columns as f64;
    (std::f64::consts::TAU * turns) % std::f64::consts::TAU
}

#[cfg(test)]
mod tests;
