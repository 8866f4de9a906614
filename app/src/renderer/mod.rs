//! The 3D renderer of the workstation: points, lines and boxes drawn with wgpu inside egui.
//!
//! Owns the GPU side of the 3D view: the point store shared with the GPU ([`PointChunks`]: points
//! appended in fixed chunks, each chunk one GPU buffer, only the new tail of a chunk uploaded),
//! line lists ([`LineVertex`], boxes as their 12 edges: [`push_box`]), the camera
//! ([`OrbitCamera`]), the byte counter of every upload ([`UploadCounter`]), and the egui paint
//! callback ([`SceneCallback`]) that draws into an offscreen target with depth and blits it into
//! egui's pass. Knows nothing of panels, missions or scaffolds: its inputs are buffers of points,
//! lines and a camera.

mod camera;
mod gpu;

pub use camera::OrbitCamera;
pub use gpu::{ColorMode, GpuScene, MAX_OBJECTS, ObjectBox, SceneCallback, SceneFrame};

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, RwLock};

/// Points per chunk: one GPU buffer each (64 Ki points x 16 B = 1 MiB), as the map's own chunks.
pub const CHUNK_POINTS: usize = 65_536;

/// One map point as the GPU reads it: x, y, z (metres, world frame) and intensity.
pub type GpuPoint = [f32; 4];

/// Points appended in chunks, shared between whoever fills it and the GPU side that uploads
/// what it has not uploaded yet. `generation` changes when the store is cleared (another
/// source), so that the GPU side drops what it holds.
#[derive(Debug, Default)]
pub struct PointChunks {
    chunks: Vec<Vec<GpuPoint>>,
    len: usize,
    generation: u64,
}

impl PointChunks {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn shared() -> Arc<RwLock<PointChunks>> {
        Arc::new(RwLock::new(Self::new()))
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn generation(&self) -> u64 {
        self.generation
    }

    pub fn chunks(&self) -> &[Vec<GpuPoint>] {
        &self.chunks
    }

    /// Appends points (filling the last chunk first).
    pub fn extend(&mut self, points: &[GpuPoint]) {
        let mut rest = points;
        while !rest.is_empty() {
            if self.len.is_multiple_of(CHUNK_POINTS) {
                self.chunks.push(Vec::with_capacity(CHUNK_POINTS));
            }
            let Some(last) = self.chunks.last_mut() else {
                return;
            };
            let room = CHUNK_POINTS - last.len();
            let (now, later) = rest.split_at(room.min(rest.len()));
            last.extend_from_slice(now);
            self.len += now.len();
            rest = later;
        }
    }

    /// Forgets every point (a new source).
    pub fn clear(&mut self) {
        self.chunks.clear();
        self.len = 0;
        self.generation += 1;
    }
}

/// A vertex of a line list: position (world frame, metres) and colour (linear RGBA 0..1).
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct LineVertex {
    pub position: [f32; 3],
    pub color: [f32; 4],
}

/// Appends the segment a-b.
pub fn push_segment(lines: &mut Vec<LineVertex>, a: [f32; 3], b: [f32; 3], color: [f32; 4]) {
    lines.push(LineVertex { position: a, color });
    lines.push(LineVertex { position: b, color });
}

/// Appends a polyline's segments.
pub fn push_polyline(lines: &mut Vec<LineVertex>, points: &[[f32; 3]], color: [f32; 4]) {
    for w in points.windows(2) {
        push_segment(lines, w[0], w[1], color);
    }
}

/// Appends the 12 edges of a box standing on `base_z_m`: centre (x, y), size along its own
/// axes (length, depth), height, and yaw of the length axis.
pub fn push_box(
    lines: &mut Vec<LineVertex>,
    center: [f32; 2],
    size: [f32; 2],
    base_z_m: f32,
    height_m: f32,
    yaw_rad: f32,
    color: [f32; 4],
) {
    let (s, c) = yaw_rad.sin_cos();
    let corner = |u: f32, v: f32, z: f32| {
        let (du, dv) = (u * size[0] * 0.5, v * size[1] * 0.5);
        [center[0] + c * du - s * dv, center[1] + s * du + c * dv, z]
    };
    let ring = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    let top = base_z_m + height_m;
    for i in 0..4 {
        let (u0, v0) = ring[i];
        let (u1, v1) = ring[(i + 1) % 4];
        push_segment(
            lines,
            corner(u0, v0, base_z_m),
            corner(u1, v1, base_z_m),
            color,
        );
        push_segment(lines, corner(u0, v0, top), corner(u1, v1, top), color);
        push_segment(lines, corner(u0, v0, base_z_m), corner(u0, v0, top), color);
    }
}

/// Bytes written to the GPU, by kind (for the status bar, tests and benchmarks).
#[derive(Debug, Default)]
pub struct UploadCounter {
    points: AtomicU64,
    lines: AtomicU64,
    uniforms: AtomicU64,
    /// CPU time of the 3D view's `prepare` (uploads and command encoding, not the raster).
    prepare_ns: AtomicU64,
    prepares: AtomicU64,
}

impl UploadCounter {
    pub fn shared() -> Arc<UploadCounter> {
        Arc::new(Self::default())
    }

    /// Map point bytes uploaded so far.
    pub fn point_bytes(&self) -> u64 {
        self.points.load(Ordering::Relaxed)
    }

    /// Line bytes (trajectory, path, boxes) uploaded so far.
    pub fn line_bytes(&self) -> u64 {
        self.lines.load(Ordering::Relaxed)
    }

    /// Camera uniform bytes uploaded so far.
    pub fn uniform_bytes(&self) -> u64 {
        self.uniforms.load(Ordering::Relaxed)
    }

    /// How many times the 3D view was prepared, and the CPU time it took in all (ns).
    pub fn prepare_time(&self) -> (u64, u64) {
        (
            self.prepares.load(Ordering::Relaxed),
            self.prepare_ns.load(Ordering::Relaxed),
        )
    }

    fn add_prepare(&self, ns: u64) {
        self.prepares.fetch_add(1, Ordering::Relaxed);
        self.prepare_ns.fetch_add(ns, Ordering::Relaxed);
    }

    fn add_points(&self, n: u64) {
        self.points.fetch_add(n, Ordering::Relaxed);
    }

    fn add_lines(&self, n: u64) {
        self.lines.fetch_add(n, Ordering::Relaxed);
    }

    fn add_uniforms(&self, n: u64) {
        self.uniforms.fetch_add(n, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_fill_a_chunk_before_the_next_one_starts() {
        let mut store = PointChunks::new();
        store.extend(&vec![[1.0, 2.0, 3.0, 4.0]; CHUNK_POINTS - 10]);
        store.extend(&vec![[0.0; 4]; 25]);
        assert_eq!(store.len(), CHUNK_POINTS + 15);
        assert_eq!(store.chunks().len(), 2);
        assert_eq!(store.chunks()[0].len(), CHUNK_POINTS);
        assert_eq!(store.chunks()[1].len(), 15);
    }

    #[test]
    fn a_box_has_twelve_edges_and_its_top_at_base_plus_height() {
        let mut lines = Vec::new();
        push_box(&mut lines, [1.0, 2.0], [4.0, 2.0], 0.5, 3.0, 0.3, [1.0; 4]);
        assert_eq!(lines.len(), 24);
        let top = lines.iter().map(|v| v.position[2]).fold(f32::MIN, f32::max);
        assert!((top - 3.5).abs() < 1e-6);
    }
}
