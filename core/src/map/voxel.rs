//! The voxel hash: which voxel a point falls in, and whether the map already has it.
//!
//! Owns [`VoxelMap`] (the map's public face: insert a registered scan, read points, ask what
//! changed), [`VoxelKey`] and [`InsertStats`]. The voxel index is `bricks`, the point store
//! `store`, the ground estimate `ground`; this file wires them.

use super::bricks::VoxelIndex;
use super::ground::GroundGrid;
use super::store::{MapChanges, MapChunk, PointStore};
use super::{MapConfig, MapError};
use crate::types::PointCloud;

/// Integer voxel coordinates: `floor(coordinate / voxel_size_m)` on each axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VoxelKey {
    pub x: i32,
    pub y: i32,
    pub z: i32,
}

/// What one insert (or all of them, [`VoxelMap::totals`]) did with the points it got.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct InsertStats {
    /// Points handed in.
    pub points: usize,
    /// Points that opened a new voxel (and were appended to the store).
    pub new_voxels: usize,
    /// Points that fell in a voxel the map already had (hit count and max intensity updated).
    pub merged: usize,
    /// Points outside [`MapConfig::roi`], ignored.
    pub outside_roi: usize,
    /// Points with a non-finite coordinate, or too far out for an `i32` voxel index, ignored.
    pub invalid: usize,
}

impl InsertStats {
    fn add(&mut self, other: &InsertStats) {
        self.points += other.points;
        self.new_voxels += other.new_voxels;
        self.merged += other.merged;
        self.outside_roi += other.outside_roi;
        self.invalid += other.invalid;
    }
}

/// `floor(v)` as an `i32`; None for NaN or a value beyond `i32`.
///
/// Not `f64::floor`: the baseline x86_64 target has no floor instruction (SSE4.1's `roundsd`),
/// so `floor` is a libm call, three per point here; truncation plus a correction is two
/// instructions.
#[inline]
pub(crate) fn floor_i32(v: f64) -> Option<i32> {
    // Also false for NaN.
    if !(-2_147_483_648.0..2_147_483_648.0).contains(&v) {
        return None;
    }
    // Truncates towards zero; exact in this range.
    let t = v as i64;
    Some((t - i64::from(t as f64 > v)) as i32)
}

/// A registered 3D map that grows from registered scans (see the module doc of `map`).
#[derive(Debug, Clone)]
pub struct VoxelMap {
    config: MapConfig,
    voxels_per_m: f64,
    voxels: VoxelIndex,
    store: PointStore,
    ground: GroundGrid,
    frame_id: Option<String>,
    totals: InsertStats,
}

impl VoxelMap {
    /// An empty map (version 0).
    pub fn new(config: MapConfig) -> Result<VoxelMap, MapError> {
        config.validate()?;
        Ok(VoxelMap {
            voxels_per_m: 1.0 / config.voxel_size_m,
            voxels: VoxelIndex::default(),
            store: PointStore::new(),
            ground: GroundGrid::new(config.ground.clone()),
            frame_id: None,
            totals: InsertStats::default(),
            config,
        })
    }

    pub fn config(&self) -> &MapConfig {
        &self.config
    }

    /// The frame of the scans so far (None until a scan with a non-empty frame came).
    pub fn frame_id(&self) -> Option<&str> {
        self.frame_id.as_deref()
    }

    /// The voxel a point falls in; None for a non-finite point or one beyond `i32` voxels.
    #[inline]
    pub fn voxel_of(&self, point_in_map: &[f32; 3]) -> Option<VoxelKey> {
        let s = self.voxels_per_m;
        let index = |v: f32| floor_i32(f64::from(v) * s);
        Some(VoxelKey {
            x: index(point_in_map[0])?,
            y: index(point_in_map[1])?,
            z: index(point_in_map[2])?,
        })
    }

    /// Adds a registered scan (map frame). Each point opens a new voxel (appended to the store,
    /// and to the ground estimate) or counts in the voxel it falls in. Points outside the ROI,
    /// non-finite ones and those beyond the voxel index range are ignored and counted.
    ///
    /// Errors, before anything is added: the cloud's arrays disagree, its `frame_id` is not the
    /// map's (an empty `frame_id` is taken as the map's), or the store could overflow.
    pub fn insert(&mut self, cloud_in_map: &PointCloud) -> Result<InsertStats, MapError> {
        cloud_in_map
            .validate()
            .map_err(|source| MapError::BadCloud {
                stamp: cloud_in_map.stamp,
                source,
            })?;
        if !cloud_in_map.frame_id.is_empty() {
            match &self.frame_id {
                Some(f) if *f != cloud_in_map.frame_id => {
                    return Err(MapError::FrameMismatch {
                        stamp: cloud_in_map.stamp,
                        expected: f.clone(),
                        got: cloud_in_map.frame_id.clone(),
                    });
                }
                Some(_) => {}
                None => self.frame_id = Some(cloud_in_map.frame_id.clone()),
            }
        }
        // Slots hold index + 1, so the last index is u32::MAX - 1.
        if self.store.len() + cloud_in_map.len() >= u32::MAX as usize {
            return Err(MapError::Full {
                points: self.store.len(),
                scan_points: cloud_in_map.len(),
            });
        }
        let mut stats = InsertStats {
            points: cloud_in_map.len(),
            ..InsertStats::default()
        };
        let roi = self.config.roi;
        for (p, &intensity) in cloud_in_map.positions_m.iter().zip(&cloud_in_map.intensity) {
            if let Some(roi) = &roi
                && !roi.contains(p)
            {
                // NaN coordinates fail the comparison too: count them as invalid.
                if p.iter().all(|v| v.is_finite()) {
                    stats.outside_roi += 1;
                } else {
                    stats.invalid += 1;
                }
                continue;
            }
            let Some(key) = self.voxel_of(p) else {
                stats.invalid += 1;
                continue;
            };
            let intensity = if intensity.is_finite() {
                intensity
            } else {
                0.0
            };
            let store = &mut self.store;
            let (index, new) = self
                .voxels
                .get_or_insert_with(&key, || store.push(*p, intensity));
            if new {
                self.ground.add(p);
                stats.new_voxels += 1;
            } else {
                self.store.hit(index, intensity);
                stats.merged += 1;
            }
        }
        if self.store.commit() {
            self.ground.commit();
        }
        self.totals.add(&stats);
        Ok(stats)
    }

    /// Number of points (= voxels) in the map.
    pub fn len(&self) -> usize {
        self.store.len()
    }

    pub fn is_empty(&self) -> bool {
        self.store.len() == 0
    }

    /// The current version (see [`MapChanges`] for the contract).
    pub fn version(&self) -> u64 {
        self.store.version()
    }

    /// What changed since `since_version` (see the contract in [`MapChanges`]); an error when
    /// the map has not reached `since_version` (the caller holds another map's version).
    pub fn changes_since(&self, since_version: u64) -> Result<MapChanges<'_>, MapError> {
        self.store
            .changes_since(since_version)
            .ok_or(MapError::FutureVersion {
                asked: since_version,
                current: self.version(),
            })
    }

    /// The store's chunks, point `i` at `chunks[i / CHUNK_POINTS]`, index `i % CHUNK_POINTS`.
    pub fn chunks(&self) -> &[MapChunk] {
        self.store.chunks()
    }

    /// Point `index` (the voxel's first point), map frame.
    pub fn point_in_map(&self, index: usize) -> Option<[f32; 3]> {
        self.store.get(index).map(|(p, _, _)| p)
    }

    /// Max intensity of the points in voxel `index`.
    pub fn max_intensity(&self, index: usize) -> Option<f32> {
        self.store.get(index).map(|(_, i, _)| i)
    }

    /// Number of points that fell in voxel `index`.
    pub fn hits(&self, index: usize) -> Option<u32> {
        self.store.get(index).map(|(_, _, h)| h)
    }

    /// The index of the voxel a point falls in, if the map has that voxel.
    pub fn voxel_index(&self, point_in_map: &[f32; 3]) -> Option<usize> {
        let key = self.voxel_of(point_in_map)?;
        self.voxels.get(&key).map(|i| i as usize)
    }

    /// Number of 4 x 4 x 4-voxel bricks the voxel index holds (its memory: 256 B each).
    pub fn bricks(&self) -> usize {
        self.voxels.bricks()
    }

    /// The ground height estimate.
    pub fn ground(&self) -> &GroundGrid {
        &self.ground
    }

    /// What all inserts so far did.
    pub fn totals(&self) -> &InsertStats {
        &self.totals
    }
}
