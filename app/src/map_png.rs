//! `sitescan map-png`: the registered map of a recording as a picture, seen from above and
//! from an oblique angle, coloured by height. For docs and for looking at simulated sites.
//!
//! Owns the accumulation of registered scans into a voxel set and a small point splatter with
//! a depth buffer. The workstation's 3D view is the real renderer; this one needs no GPU.

use std::collections::HashSet;
use std::path::Path;

use anyhow::Context;
use nalgebra::{Point3, Vector3};
use sitescan_core::io::{Message, Recording, Role};

const VOXEL_M: f32 = 0.08;

/// Every registered point of the recording, one per voxel.
fn registered_points(file: &Path) -> anyhow::Result<Vec<[f32; 3]>> {
    let rec = Recording::open(file)?;
    let topic = rec
        .roles()
        .topic_for(Role::RegisteredScan)
        .with_context(|| format!("{} has no registered scan topic", file.display()))?
        .to_string();
    let mut seen = HashSet::new();
    let mut points = Vec::new();
    for raw in rec.raw_messages_on(&[topic.as_str()]) {
        let raw = raw?;
        if let Some(env) = rec.decode(&raw)?
            && let Message::PointCloud(c) = env.message
        {
            for p in c.positions_m {
                let key = (p.map(|v| (v / VOXEL_M).floor() as i32)).to_vec();
                if seen.insert(key) {
                    points.push(p);
                }
            }
        }
    }
    Ok(points)
}

/// Turbo-like colour ramp for t in [0, 1].
fn ramp(t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        [48, 18, 59],
        [40, 120, 230],
        [30, 200, 160],
        [160, 230, 50],
        [250, 180, 40],
        [200, 40, 20],
    ];
    let x = t * (stops.len() - 1) as f32;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f32;
    let mix = |a: u8, b: u8| (f32::from(a) + (f32::from(b) - f32::from(a)) * f) as u8;
    [
        mix(stops[i][0], stops[i + 1][0]),
        mix(stops[i][1], stops[i + 1][1]),
        mix(stops[i][2], stops[i + 1][2]),
    ]
}

struct Canvas {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
    depth: Vec<f32>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            rgb: vec![18; w * h * 3],
            depth: vec![f32::INFINITY; w * h],
        }
    }

    fn splat(&mut self, x: f32, y: f32, depth: f32, r: i32, c: [u8; 3]) {
        let (cx, cy) = (x.round() as i32, y.round() as i32);
        for dy in -r..=r {
            for dx in -r..=r {
                let (px, py) = (cx + dx, cy + dy);
                if px < 0 || py < 0 || px as usize >= self.w || py as usize >= self.h {
                    continue;
                }
                let i = py as usize * self.w + px as usize;
                if depth < self.depth[i] {
                    self.depth[i] = depth;
                    self.rgb[i * 3..i * 3 + 3].copy_from_slice(&c);
                }
            }
        }
    }
}

/// Renders the top and oblique views side by side into `out`.
pub fn run(file: &Path, out: &Path, size_px: usize) -> anyhow::Result<usize> {
    let points = registered_points(file)?;
    anyhow::ensure!(
        !points.is_empty(),
        "{} has no registered points",
        file.display()
    );
    let mut zs: Vec<f32> = points.iter().map(|p| p[2]).collect();
    zs.sort_by(f32::total_cmp);
    let (z_lo, z_hi) = (
        zs[zs.len() / 50],
        zs[zs.len() - 1 - zs.len() / 200].max(zs[zs.len() / 50] + 1.0),
    );
    // The view spans where most of the map is (2nd to 98th percentile), not the farthest
    // stray return: a LiDAR sees ground 100 m away.
    let (mut lo, mut hi) = ([0.0f32; 2], [0.0f32; 2]);
    for k in 0..2 {
        let mut v: Vec<f32> = points.iter().map(|p| p[k]).collect();
        v.sort_by(f32::total_cmp);
        lo[k] = v[v.len() / 50] - 2.0;
        hi[k] = v[v.len() - 1 - v.len() / 50] + 2.0;
    }
    let points: Vec<[f32; 3]> = points
        .into_iter()
        .filter(|p| (0..2).all(|k| p[k] >= lo[k] && p[k] <= hi[k]))
        .collect();
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0);
    let mut canvas = Canvas::new(size_px * 2, size_px);
    let colour = |z: f32| ramp((z - z_lo) / (z_hi - z_lo));

    // Top view: x right, y up; higher points drawn over lower ones.
    let s = (size_px as f32 - 20.0) / span;
    for p in &points {
        let x = 10.0 + (p[0] - lo[0]) * s;
        let y = size_px as f32 - 10.0 - (p[1] - lo[1]) * s;
        canvas.splat(x, y, -p[2], 0, colour(p[2]));
    }

    // Oblique view: a camera above the south-west corner looking at the centre.
    let centre = Point3::new((lo[0] + hi[0]) * 0.5, (lo[1] + hi[1]) * 0.5, z_lo);
    let eye = centre + Vector3::new(-0.55 * span, -0.75 * span, 0.6 * span);
    let forward = (centre - eye).normalize();
    let right = forward.cross(&Vector3::z()).normalize();
    let up = right.cross(&forward);
    let f = size_px as f32 * 1.1;
    for p in &points {
        let d = Point3::new(p[0], p[1], p[2]) - eye;
        let z = d.dot(&forward);
        if z <= 0.1 {
            continue;
        }
        let x = size_px as f32 * 1.5 + f * d.dot(&right) / z;
        let y = size_px as f32 * 0.5 - f * d.dot(&up) / z;
        let r = if z < span * 0.8 { 1 } else { 0 };
        canvas.splat(x, y, z, r, colour(p[2]));
    }

    let file_out =
        std::fs::File::create(out).with_context(|| format!("creating {}", out.display()))?;
    let mut encoder = png::Encoder::new(
        std::io::BufWriter::new(file_out),
        canvas.w as u32,
        canvas.h as u32,
    );
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(&canvas.rgb)?;
    Ok(points.len())
}
