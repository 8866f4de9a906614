//! YOLO inference speed of the tract detector (one thread) on one model and one BEV-like input.
//! The driver `benches/yolo.sh` runs it next to onnxruntime (`tests/peers/run_onnx.py bench`)
//! on the very same input, which this bench writes, and prints the table of BENCHMARKS.md.
//!
//! ```text
//! cargo bench -p sitescan-core --bench yolo -- MODEL.onnx INPUT_OUT.f32 [--runs 20]
//! ```
//!
//! Paths must be absolute (cargo runs the binary in `core/`). Prints one JSON line: the model
//! load + optimise time, and the median / min of `infer` (tract alone) and of `detect_rgb8`
//! (letterbox + tract + decoding + NMS) over `--runs` runs after 3 warm-up runs.

use std::path::PathBuf;
use std::time::Instant;

use sitescan_core::detect::yolo::{YoloConfig, YoloDetector, letterbox_rgb8};

/// A 600 x 400 BEV composite: speckled ground and bright long rectangles.
fn bev_like_rgb() -> (Vec<u8>, usize, usize) {
    let (w, h) = (600, 400);
    let mut rgb = vec![0u8; w * h * 3];
    let mut state = 0x9e37_79b9u32;
    for px in rgb.chunks_exact_mut(3) {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        if state % 10 < 6 {
            px.copy_from_slice(&[(state >> 28) as u8, 60 + (state >> 26) as u8, 30]);
        }
    }
    for &(c0, r0, c1, r1, colour) in &[
        (40, 60, 300, 80, [204u8, 230, 128]),
        (420, 40, 440, 330, [153, 204, 102]),
        (150, 150, 350, 260, [242, 178, 51]),
    ] {
        for row in r0..r1 {
            for col in c0..c1 {
                let k = (row * w + col) * 3;
                rgb[k..k + 3].copy_from_slice(&colour);
            }
        }
    }
    (rgb, w, h)
}

fn median_min_ms(mut f: impl FnMut(), runs: usize) -> (f64, f64) {
    for _ in 0..3 {
        f();
    }
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[t.len() / 2], t[0])
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let (Some(model), Some(input_out)) = (args.first(), args.get(1)) else {
        eprintln!("usage: yolo MODEL.onnx INPUT_OUT.f32 [--runs N]");
        std::process::exit(2);
    };
    let runs = args
        .iter()
        .position(|a| a == "--runs")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(20usize)
        .max(1);
    let t0 = Instant::now();
    let det =
        YoloDetector::load(PathBuf::from(model), YoloConfig::default()).expect("load the model");
    let load_ms = t0.elapsed().as_secs_f64() * 1e3;
    let (w, h) = det.input_size_px();
    let (rgb, iw, ih) = bev_like_rgb();
    let (input, _) = letterbox_rgb8(&rgb, iw, ih, w, h);
    let bytes: Vec<u8> = input.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(input_out, bytes).expect("write the input");
    let (infer_median, infer_min) = median_min_ms(
        || {
            det.infer(&input).expect("infer");
        },
        runs,
    );
    let mut boxes = 0;
    let (detect_median, detect_min) = median_min_ms(
        || {
            boxes = det.detect_rgb8(&rgb, iw, ih).expect("detect").len();
        },
        runs,
    );
    println!(
        "{{\"model\": \"{model}\", \"input\": [{w}, {h}], \"load_ms\": {load_ms:.1}, \
         \"infer_median_ms\": {infer_median:.2}, \"infer_min_ms\": {infer_min:.2}, \
         \"detect_median_ms\": {detect_median:.2}, \"detect_min_ms\": {detect_min:.2}, \
         \"boxes\": {boxes}, \"runs\": {runs}}}"
    );
}
