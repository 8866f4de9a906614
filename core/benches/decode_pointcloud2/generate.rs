//! The benchmark's input: MCAP files of synthetic OS1-128 clouds (a robot dog's lidar on a
//! simple site, ray-traced, with noise and missing returns), written once and reused.

use std::collections::BTreeMap;
use std::io::{BufWriter, Write};

use sitescan_core::io::wire::WireWriter;

use super::*;

/// xorshift64*: deterministic, fast, good enough for sensor noise.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Roughly normal (sum of 4 uniforms), unit variance.
    fn normal(&mut self) -> f64 {
        (self.uniform() + self.uniform() + self.uniform() + self.uniform() - 2.0) * 3f64.sqrt()
    }
}

/// Range (m) and surface reflectivity (0..255) of the first hit along `d` from sensor position
/// `(px, py)` at 1.8 m over the ground, in a 60 m x 36 m yard with 8 m walls and a few boxes.
fn trace(px: f64, py: f64, d: [f64; 3]) -> Option<(f64, f64)> {
    const H: f64 = 1.8;
    let mut best: Option<(f64, f64)> = None;
    let mut hit = |t: f64, refl: f64| {
        if t > 0.3 && t < 120.0 && best.is_none_or(|(b, _)| t < b) {
            best = Some((t, refl));
        }
    };
    if d[2] < 0.0 {
        let t = -H / d[2];
        // Gravel with painted lines.
        let gx = px + t * d[0];
        let refl = if (gx.rem_euclid(6.0)) < 0.15 {
            180.0
        } else {
            25.0
        };
        hit(t, refl);
    }
    // Walls: x = -30, 30, y = -18, 18 (height 7 m above the ground).
    for (axis, w, refl) in [
        (0, -30.0, 60.0),
        (0, 30.0, 70.0),
        (1, -18.0, 90.0),
        (1, 18.0, 50.0),
    ] {
        let (p, dd) = if axis == 0 { (px, d[0]) } else { (py, d[1]) };
        if dd.abs() > 1e-9 {
            let t = (w - p) / dd;
            let z = t * d[2];
            if z > -H && z < 8.0 - H {
                hit(t, refl);
            }
        }
    }
    // Boxes (containers, machines): axis-aligned, [x0, x1, y0, y1, height].
    for (b, refl) in [
        ([5.0, 11.0, 4.0, 6.5, 2.6], 110.0),
        ([-12.0, -6.0, -9.0, -6.5, 2.6], 140.0),
        ([14.0, 16.0, -7.0, -3.0, 3.5], 35.0),
        ([-20.0, -17.0, 8.0, 12.0, 1.2], 200.0),
    ] {
        let (mut t0, mut t1) = (0.0f64, 200.0f64);
        for (lo, hi, p, dd) in [
            (b[0], b[1], px, d[0]),
            (b[2], b[3], py, d[1]),
            (-H, b[4] - H, 0.0, d[2]),
        ] {
            if dd.abs() < 1e-12 {
                if p < lo || p > hi {
                    t1 = -1.0;
                }
            } else {
                let (a, c) = ((lo - p) / dd, (hi - p) / dd);
                t0 = t0.max(a.min(c));
                t1 = t1.min(a.max(c));
            }
        }
        if t0 < t1 {
            hit(t0, refl);
        }
    }
    best
}

/// One cloud's point bytes (Ouster layout) and its count of no-return points.
fn cloud_data(frame: usize, rng: &mut Rng) -> (Vec<u8>, usize) {
    let mut data = vec![0u8; ROWS * COLS * POINT_STEP];
    let (px, py) = (-20.0 + 0.12 * frame as f64, 0.02 * frame as f64); // driving along x
    let mut missing = 0;
    for row in 0..ROWS {
        // OS1-128: 45 degree vertical field of view, beam 0 at the top.
        let elevation = (22.5 - 45.0 * row as f64 / (ROWS - 1) as f64).to_radians();
        for col in 0..COLS {
            let azimuth = std::f64::consts::TAU * (1.0 - col as f64 / COLS as f64);
            let d = [
                elevation.cos() * azimuth.cos(),
                elevation.cos() * azimuth.sin(),
                elevation.sin(),
            ];
            let p = &mut data[(row * COLS + col) * POINT_STEP..][..POINT_STEP];
            let t_ns = (col as u64 * 100_000_000 / COLS as u64) as u32;
            p[20..24].copy_from_slice(&t_ns.to_le_bytes());
            p[26..28].copy_from_slice(&(row as u16).to_le_bytes());
            let ambient =
                (40.0 + 25.0 * rng.normal().abs() + if elevation > 0.0 { 300.0 } else { 0.0 })
                    .clamp(0.0, 65535.0) as u16;
            p[28..30].copy_from_slice(&ambient.to_le_bytes());
            let hit = trace(px, py, d).filter(|_| rng.uniform() > 0.03); // dark/absorbing spots
            let Some((range, refl)) = hit else {
                missing += 1;
                for o in [0, 4, 8] {
                    p[o..o + 4].copy_from_slice(&f32::NAN.to_le_bytes());
                }
                continue;
            };
            let r = range + 0.015 * rng.normal(); // ~1.5 cm range noise
            let xyz = [r * d[0], r * d[1], r * d[2]];
            for (i, v) in xyz.iter().enumerate() {
                p[4 * i..4 * i + 4].copy_from_slice(&(*v as f32).to_le_bytes());
            }
            let reflectivity = (refl + 6.0 * rng.normal()).clamp(1.0, 255.0);
            let signal = (reflectivity * 4000.0 / (r * r).max(1.0) + 8.0 * rng.normal().abs())
                .round()
                .clamp(0.0, 65535.0);
            p[16..20].copy_from_slice(&(signal as f32).to_le_bytes());
            p[24..26].copy_from_slice(&(reflectivity as u16).to_le_bytes());
            p[32..36].copy_from_slice(&((r * 1000.0).round() as u32).to_le_bytes());
        }
    }
    (data, missing)
}

fn cdr_message(stamp: Time, data: &[u8]) -> Vec<u8> {
    const FIELDS: [(&str, u32, u8); 9] = [
        ("x", 0, 7),
        ("y", 4, 7),
        ("z", 8, 7),
        ("intensity", 16, 7),
        ("t", 20, 6),
        ("reflectivity", 24, 4),
        ("ring", 26, 4),
        ("ambient", 28, 4),
        ("range", 32, 6),
    ];
    let mut w = WireWriter::cdr();
    w.header(stamp, "os_sensor");
    w.u32(ROWS as u32);
    w.u32(COLS as u32);
    w.u32(FIELDS.len() as u32);
    for (name, offset, datatype) in FIELDS {
        w.string(name);
        w.u32(offset);
        w.u8(datatype);
        w.u32(1);
    }
    w.bool(false);
    w.u32(POINT_STEP as u32);
    w.u32((COLS * POINT_STEP) as u32);
    w.byte_seq(data);
    w.bool(false);
    w.finish()
}

pub(super) fn generate(dir: &Path, clouds: usize, force: bool) {
    let paths: Vec<PathBuf> = FILES.iter().map(|(name, _)| dir.join(name)).collect();
    if !force && paths.iter().all(|p| p.exists()) {
        eprintln!(
            "generate: {} already has the files (--force to rewrite)",
            dir.display()
        );
        return;
    }
    std::fs::create_dir_all(dir).expect("create the data directory");
    let started = Instant::now();
    let mut writers: Vec<_> = FILES
        .iter()
        .zip(&paths)
        .map(|((_, compression), path)| {
            let file = std::fs::File::create(path).expect("create the MCAP");
            let mut w = mcap::WriteOptions::new()
                .profile("ros2")
                .library("sitescan decode_pointcloud2 bench")
                .compression(*compression)
                .create(BufWriter::with_capacity(1 << 20, file))
                .expect("MCAP writer");
            let schema = w
                .add_schema("sensor_msgs/msg/PointCloud2", "ros2msg", SCHEMA.as_bytes())
                .expect("schema");
            let channel = w
                .add_channel(schema, TOPIC, "cdr", &BTreeMap::new())
                .expect("channel");
            (w, channel)
        })
        .collect();
    let (mut points, mut missing) = (0usize, 0usize);
    let t0 = 1_700_000_000_000_000_000u64;
    // Clouds are generated in parallel, written in order.
    for batch in (0..clouds).collect::<Vec<_>>().chunks(8) {
        let made: Vec<_> = batch
            .par_iter()
            .map(|&i| {
                let mut rng =
                    Rng(0x9E37_79B9_7F4A_7C15 ^ (i as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03));
                (i, cloud_data(i, &mut rng))
            })
            .collect();
        for (i, (data, miss)) in made {
            let log_time = t0 + i as u64 * 100_000_000;
            let bytes = cdr_message(Time::from_log_time(log_time), &data);
            points += ROWS * COLS;
            missing += miss;
            for (w, channel) in &mut writers {
                let header = mcap::records::MessageHeader {
                    channel_id: *channel,
                    sequence: i as u32,
                    log_time,
                    publish_time: log_time,
                };
                w.write_to_known_channel(&header, &bytes).expect("write");
            }
        }
    }
    for (mut w, _) in writers {
        w.finish().expect("finish");
        w.into_inner().flush().expect("flush");
    }
    for p in &paths {
        let len = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        eprintln!("generate: {} ({:.3} GB)", p.display(), len as f64 / 1e9);
    }
    eprintln!(
        "generate: {clouds} clouds, {points} points, {:.1}% no-return, {:.1} s",
        100.0 * missing as f64 / points as f64,
        started.elapsed().as_secs_f64()
    );
}
