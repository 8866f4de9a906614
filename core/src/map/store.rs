//! The map's append-only point store in fixed-size chunks, its version, and what changed since
//! a version.
//!
//! Owns [`MapChunk`], [`MapChanges`] and the version log. Does not decide which points go in
//! (that is `voxel`).
//!
//! The contract, for a renderer or the BEV that keeps a copy:
//!
//! - Point `i` (voxel `i`) lives in chunk `i / CHUNK_POINTS` at `i % CHUNK_POINTS`. Points are
//!   only ever appended; a point's position never changes once written, and every chunk but the
//!   last is full, so a full chunk uploaded once stays valid for good.
//! - The version starts at 0 (empty map) and goes up by one with every insert that added a
//!   point or raised a voxel's max intensity; an insert that changed neither (the same scan
//!   again) keeps it. Hit counts are not versioned (they change with almost every scan).
//! - `changes_since(v)` hands out exactly what a copy made at version `v` lacks: the points
//!   appended since (`new_points`, a range of point indices) and the older points whose max
//!   intensity rose since ([`MapChanges::raised_intensity`]: each index below
//!   `new_points.start`, sorted within one version, repeated when it rose in several).
//!   Applying them brings the copy to `version`. `changes_since(0)` is everything.

use std::ops::Range;

/// Points per chunk: 64 Ki points = 768 KiB of positions, one GPU buffer per chunk, and a
/// 100k-point scan touches at most three chunks.
pub const CHUNK_POINTS: usize = 65_536;

/// What a voxel has seen: the part of a voxel that changes after it is written. The two sit
/// side by side so that a point falling in a known voxel touches one cache line (`repr(C)`: a
/// renderer may upload it as an 8-byte-stride vertex attribute).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct VoxelStats {
    /// The max intensity of all points that fell in the voxel (rises; see [`MapChanges`]).
    pub max_intensity: f32,
    /// How many points fell in the voxel, over all scans (not versioned).
    pub hits: u32,
}

/// One chunk of the store: up to [`CHUNK_POINTS`] voxels, struct of arrays.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MapChunk {
    /// The representative (first) point of each voxel, map frame. Never changes once written.
    pub positions_m: Vec<[f32; 3]>,
    /// Max intensity and hit count of each voxel.
    pub stats: Vec<VoxelStats>,
}

/// What changed in a map between two versions (see the module doc for the contract).
#[derive(Debug, Clone, PartialEq)]
pub struct MapChanges<'a> {
    /// The version the caller had.
    pub since_version: u64,
    /// The version the map is at; after applying these changes the caller has it.
    pub version: u64,
    /// Point indices appended since `since_version`.
    pub new_points: Range<usize>,
    raised: &'a [u32],
}

impl MapChanges<'_> {
    /// Whether nothing changed.
    pub fn is_empty(&self) -> bool {
        self.new_points.is_empty() && self.raised().next().is_none()
    }

    /// Points older than `new_points` whose max intensity rose since `since_version`: read their
    /// new value from the map. An index repeats when it rose in several versions.
    pub fn raised_intensity(&self) -> impl Iterator<Item = usize> + '_ {
        self.raised()
    }

    fn raised(&self) -> impl Iterator<Item = usize> + '_ {
        let start = self.new_points.start;
        self.raised
            .iter()
            .map(|&i| i as usize)
            .filter(move |&i| i < start)
    }

    /// The new points as (chunk index, index range inside that chunk): what a GPU renderer
    /// uploads (a partly filled chunk comes again, with its new tail, once it grows).
    pub fn new_chunk_ranges(&self) -> impl Iterator<Item = (usize, Range<usize>)> + '_ {
        let (start, end) = (self.new_points.start, self.new_points.end);
        let first = start / CHUNK_POINTS;
        let last = end.div_ceil(CHUNK_POINTS);
        (first..last).filter_map(move |c| {
            let lo = start.max(c * CHUNK_POINTS);
            let hi = end.min((c + 1) * CHUNK_POINTS);
            (lo < hi).then(|| (c, lo - c * CHUNK_POINTS..hi - c * CHUNK_POINTS))
        })
    }
}

/// The chunks, the version and the log of what each version changed.
#[derive(Debug, Clone, Default)]
pub(crate) struct PointStore {
    chunks: Vec<MapChunk>,
    len: usize,
    /// `marks[v]` = (points, raised-log length) once version `v` was reached; `marks[0]` = (0, 0).
    marks: Vec<(usize, usize)>,
    /// Indices of points whose max intensity rose, version after version.
    raised_log: Vec<u32>,
}

impl PointStore {
    pub(crate) fn new() -> Self {
        Self {
            marks: vec![(0, 0)],
            ..Self::default()
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    pub(crate) fn version(&self) -> u64 {
        (self.marks.len() - 1) as u64
    }

    pub(crate) fn chunks(&self) -> &[MapChunk] {
        &self.chunks
    }

    /// Appends a voxel's first point and returns its index.
    #[inline]
    pub(crate) fn push(&mut self, point_in_map: [f32; 3], intensity: f32) -> u32 {
        if self.len.is_multiple_of(CHUNK_POINTS) {
            self.chunks.push(MapChunk {
                positions_m: Vec::with_capacity(CHUNK_POINTS),
                stats: Vec::with_capacity(CHUNK_POINTS),
            });
        }
        let index = self.len as u32;
        if let Some(chunk) = self.chunks.last_mut() {
            chunk.positions_m.push(point_in_map);
            chunk.stats.push(VoxelStats {
                max_intensity: intensity,
                hits: 1,
            });
        }
        self.len += 1;
        index
    }

    /// Counts another point in voxel `index`; returns whether its max intensity rose (and logs
    /// it when it did).
    #[inline]
    pub(crate) fn hit(&mut self, index: u32, intensity: f32) -> bool {
        let (c, k) = (index as usize / CHUNK_POINTS, index as usize % CHUNK_POINTS);
        let Some(chunk) = self.chunks.get_mut(c) else {
            return false;
        };
        let Some(stats) = chunk.stats.get_mut(k) else {
            return false;
        };
        stats.hits = stats.hits.saturating_add(1);
        if intensity > stats.max_intensity {
            stats.max_intensity = intensity;
            self.raised_log.push(index);
            true
        } else {
            false
        }
    }

    /// Closes an insert: a new version if it changed anything. Returns whether it did.
    pub(crate) fn commit(&mut self) -> bool {
        let (points, logged) = self.marks.last().copied().unwrap_or((0, 0));
        if self.len == points && self.raised_log.len() == logged {
            return false;
        }
        // Within a version, each raised point once, in index order.
        let tail = &mut self.raised_log[logged..];
        tail.sort_unstable();
        let mut keep = logged;
        for i in logged..self.raised_log.len() {
            let v = self.raised_log[i];
            // A point new in this version is in its `new_points`, not raised.
            if (v as usize) < points && (keep == logged || self.raised_log[keep - 1] != v) {
                self.raised_log[keep] = v;
                keep += 1;
            }
        }
        self.raised_log.truncate(keep);
        self.marks.push((self.len, self.raised_log.len()));
        true
    }

    /// What changed since `since` (None when `since` is above the current version).
    pub(crate) fn changes_since(&self, since: u64) -> Option<MapChanges<'_>> {
        let (points, logged) = *self.marks.get(usize::try_from(since).ok()?)?;
        Some(MapChanges {
            since_version: since,
            version: self.version(),
            new_points: points..self.len,
            raised: &self.raised_log[logged..],
        })
    }

    /// Position, max intensity and hits of point `index`.
    #[inline]
    pub(crate) fn get(&self, index: usize) -> Option<([f32; 3], f32, u32)> {
        let chunk = self.chunks.get(index / CHUNK_POINTS)?;
        let k = index % CHUNK_POINTS;
        let stats = chunk.stats.get(k)?;
        Some((*chunk.positions_m.get(k)?, stats.max_intensity, stats.hits))
    }
}
