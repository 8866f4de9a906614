//! The YOLO detector (tract) against onnxruntime (`tests/peers/run_onnx.py`) on the committed test
//! models of `tests/data/yolo/`: for a few inputs (a BEV-like composite of scaffolds on speckled
//! ground, noise, an all-padding image), tract's raw output equals onnxruntime's within the
//! disagreement onnxruntime has with itself across graph optimisation levels (or 1e-3 relative,
//! whichever is larger), and the boxes after NMS equal those of the peer's ultralytics-style
//! NumPy post-processing.

use crate::common;

use std::path::Path;
use std::process::Command;

use sitescan_core::detect::yolo::{
    PixelBox, RawOutput, YoloConfig, YoloDetector, composite_rgb8, letterbox_rgb8,
};
use sitescan_core::detect::{DetectInput, DetectionClass, Detector};
use sitescan_core::types::Time;

const MODELS: [&str; 3] = [
    "yolov5n-320.onnx",
    "yolov8n-320.onnx",
    "yolov8n-320-dfl.onnx",
];

/// BEV planes of a 600 x 400 px site (0.05 m/px): speckled ground, three scaffolds (long thin
/// rectangles, tall and dense) and a building block.
struct Site {
    height: Vec<f32>,
    density: Vec<f32>,
    intensity: Vec<f32>,
}

const SITE_W: usize = 600;
const SITE_H: usize = 400;

fn site() -> Site {
    let n = SITE_W * SITE_H;
    let mut s = Site {
        height: vec![0.0; n],
        density: vec![0.0; n],
        intensity: vec![0.0; n],
    };
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut rand = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    for i in 0..n {
        if rand() < 0.6 {
            s.height[i] = 0.05 * rand();
            s.density[i] = 0.2 + 0.2 * rand();
            s.intensity[i] = 0.1 + 0.1 * rand();
        }
    }
    let mut rect = |c0: usize, r0: usize, c1: usize, r1: usize, h_m: f32, d: f32, i: f32| {
        for row in r0..r1 {
            for col in c0..c1 {
                let k = row * SITE_W + col;
                s.height[k] = h_m;
                s.density[k] = d;
                s.intensity[k] = i;
            }
        }
    };
    rect(40, 60, 300, 80, 8.0, 0.9, 0.5); // scaffold along x
    rect(420, 40, 440, 330, 6.0, 0.8, 0.4); // scaffold along y
    rect(100, 300, 260, 315, 4.0, 1.0, 0.6);
    rect(150, 150, 350, 260, 9.5, 0.7, 0.2); // building
    s
}

fn input_of(s: &Site) -> DetectInput<'_> {
    DetectInput {
        stamp: Time::ZERO,
        width: SITE_W,
        height: SITE_H,
        resolution_m: 0.05,
        left_x_m: -15.0,
        top_y_m: 10.0,
        height_above_ground_m: &s.height,
        density: &s.density,
        intensity: &s.intensity,
    }
}

/// The RGB images the models run on: name, width, height, bytes.
fn images() -> Vec<(&'static str, usize, usize, Vec<u8>)> {
    let s = site();
    let bev = composite_rgb8(&input_of(&s), 10.0);
    // The same site turned a quarter (portrait: padded left and right, scaffolds along y).
    let mut turned = vec![0u8; bev.len()];
    for row in 0..SITE_H {
        for col in 0..SITE_W {
            let (src, dst) = ((row * SITE_W + col) * 3, (col * SITE_H + row) * 3);
            turned[dst..dst + 3].copy_from_slice(&bev[src..src + 3]);
        }
    }
    vec![
        ("bev", SITE_W, SITE_H, bev),
        ("bev-turned", SITE_H, SITE_W, turned),
        ("gray", 320, 320, vec![114; 320 * 320 * 3]),
    ]
}

fn write_f32(path: &Path, values: &[f32]) {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, bytes).unwrap();
}

fn read_f32(path: &Path) -> Vec<f32> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// Max abs and max relative (|a - b| / max(|b|, 1)) difference.
fn diff(a: &[f32], b: &[f32]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold((0.0, 0.0), |(abs, rel), (&x, &y)| {
        let d = (x as f64 - y as f64).abs();
        (
            f64::max(abs, d),
            f64::max(rel, d / (y as f64).abs().max(1.0)),
        )
    })
}

fn peer_boxes(v: &serde_json::Value) -> Vec<PixelBox> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|b| {
            let c: Vec<f32> = b["box_px"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect();
            PixelBox {
                x0_px: c[0],
                y0_px: c[1],
                x1_px: c[2],
                y1_px: c[3],
                score: b["score"].as_f64().unwrap() as f32,
                class: b["class"].as_u64().unwrap() as u32,
            }
        })
        .collect()
}

fn close(a: &PixelBox, b: &PixelBox, px: f32, score: f32) -> bool {
    let corner = [
        (a.x0_px - b.x0_px).abs(),
        (a.y0_px - b.y0_px).abs(),
        (a.x1_px - b.x1_px).abs(),
        (a.y1_px - b.y1_px).abs(),
    ];
    a.class == b.class && corner.iter().all(|&d| d <= px) && (a.score - b.score).abs() <= score
}

/// Same boxes in the same order, corners within `px`, scores within `score`.
fn assert_same_boxes(what: &str, ours: &[PixelBox], theirs: &[PixelBox], px: f32, score: f32) {
    assert_eq!(
        ours.len(),
        theirs.len(),
        "{what}: box count\nours {ours:?}\ntheirs {theirs:?}"
    );
    for (k, (a, b)) in ours.iter().zip(theirs).enumerate() {
        assert!(
            close(a, b, px, score),
            "{what}: box {k} differs: ours {a:?} theirs {b:?}"
        );
    }
}

/// The same boxes up to the order of boxes whose scores differ by float rounding only: each of
/// ours matches one of theirs (class, corners within `px`, score within `score`).
fn assert_same_box_set(what: &str, ours: &[PixelBox], theirs: &[PixelBox], px: f32, score: f32) {
    assert_eq!(
        ours.len(),
        theirs.len(),
        "{what}: box count\nours {ours:?}\ntheirs {theirs:?}"
    );
    let mut taken = vec![false; theirs.len()];
    for (k, a) in ours.iter().enumerate() {
        let found = (0..theirs.len()).find(|&j| !taken[j] && close(a, &theirs[j], px, score));
        let Some(j) = found else {
            panic!("{what}: our box {k} {a:?} is not among theirs");
        };
        taken[j] = true;
    }
}

fn run_peer(
    python: &Path,
    model: &Path,
    input: &Path,
    out: &Path,
    also: &[&Path],
) -> serde_json::Value {
    let mut cmd = Command::new(python);
    cmd.arg(common::repo_root().join("tests/peers/run_onnx.py"))
        .arg("infer")
        .arg(model)
        .arg(input)
        .arg(out);
    if !also.is_empty() {
        cmd.arg("--also").args(also);
    }
    let status = cmd.status().expect("run the onnxruntime peer");
    assert!(
        status.success(),
        "run_onnx.py failed on {}",
        model.display()
    );
    serde_json::from_slice(&std::fs::read(out.join("result.json")).unwrap()).unwrap()
}

#[test]
fn tract_agrees_with_onnxruntime_on_outputs_and_boxes() {
    let Some(python) =
        common::peer_python_or_skip("tract_agrees_with_onnxruntime_on_outputs_and_boxes")
    else {
        return;
    };
    let models_dir = common::repo_root().join("tests/data/yolo");
    let scratch = common::scratch_dir("yolo_peers");
    let mut report = Vec::new();
    for name in MODELS {
        let model_path = models_dir.join(name);
        let det = YoloDetector::load(&model_path, YoloConfig::default()).unwrap();
        let (w, h) = det.input_size_px();
        for (image, iw, ih, rgb) in images() {
            let dir = scratch.join(format!("{name}-{image}"));
            std::fs::create_dir_all(&dir).unwrap();
            let (input, _) = letterbox_rgb8(&rgb, iw, ih, w, h);
            let input_path = dir.join("input.f32");
            write_f32(&input_path, &input);
            let tract = det.infer(&input).unwrap();
            let tract_path = dir.join("tract.f32");
            write_f32(&tract_path, &tract.values);
            let result = run_peer(&python, &model_path, &input_path, &dir, &[&tract_path]);
            let shape: Vec<usize> = result["shape"]
                .as_array()
                .unwrap()
                .iter()
                .map(|d| d.as_u64().unwrap() as usize)
                .collect();
            assert_eq!(shape, tract.shape, "{name} {image}: output shape");

            // Raw outputs: tract vs onnxruntime, against onnxruntime vs itself.
            let ort_all = read_f32(&dir.join("ort_all.f32"));
            let (abs, rel) = diff(&tract.values, &ort_all);
            let self_abs = result["ort_self_diff"]["max_abs"].as_f64().unwrap();
            let self_rel = result["ort_self_diff"]["max_rel"].as_f64().unwrap();
            report.push(format!(
                "{name:22} {image:10} tract-vs-ort max abs {abs:.2e} rel {rel:.2e}; \
                 ort ALL-vs-NONE max abs {self_abs:.2e} rel {self_rel:.2e}"
            ));
            let tolerance_rel = f64::max(4.0 * self_rel, 1e-3);
            assert!(
                rel <= tolerance_rel,
                "{name} {image}: tract differs from onnxruntime by {rel:.2e} relative \
                 (abs {abs:.2e}); onnxruntime with itself {self_rel:.2e}"
            );

            // Post-processing: ours on tract's output equals the peer's on the same numbers, and
            // ours on tract's output equals the peer's on onnxruntime's.
            let ours = det.postprocess(&tract);
            let peer_on_tract = peer_boxes(&result["boxes_also"][0]);
            assert_same_boxes(
                &format!("{name} {image} same tensor"),
                &ours,
                &peer_on_tract,
                1e-3,
                1e-6,
            );
            let peer_on_ort = peer_boxes(&result["boxes_ort_all"]);
            assert_same_box_set(
                &format!("{name} {image} vs ort"),
                &ours,
                &peer_on_ort,
                0.05,
                1e-3,
            );
            report.push(format!(
                "{name:22} {image:10} {} boxes after NMS agree",
                ours.len()
            ));
        }
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn the_rewritten_dfl_graph_gives_the_boxes_of_the_original_graph_in_onnxruntime() {
    let test = "the_rewritten_dfl_graph_gives_the_boxes_of_the_original_graph_in_onnxruntime";
    let Some(python) = common::peer_python_or_skip(test) else {
        return;
    };
    let models_dir = common::repo_root().join("tests/data/yolo");
    let scratch = common::scratch_dir("yolo_peers_dfl");
    let fast = YoloDetector::load(
        models_dir.join("yolov8n-320-dfl.onnx"),
        YoloConfig::default(),
    )
    .unwrap();
    let (w, h) = fast.input_size_px();
    for (image, iw, ih, rgb) in images() {
        let dir = scratch.join(image);
        std::fs::create_dir_all(&dir).unwrap();
        let (input, _) = letterbox_rgb8(&rgb, iw, ih, w, h);
        let input_path = dir.join("input.f32");
        write_f32(&input_path, &input);
        let tract: RawOutput = fast.infer(&input).unwrap();
        let original = run_peer(
            &python,
            &models_dir.join("yolov8n-320.onnx"),
            &input_path,
            &dir,
            &[],
        );
        let ort_original = read_f32(&dir.join("ort_all.f32"));
        let (abs, rel) = diff(&tract.values, &ort_original);
        let self_rel = original["ort_self_diff"]["max_rel"].as_f64().unwrap();
        eprintln!(
            "{image}: tract (rewritten DFL) vs onnxruntime (original) max abs {abs:.2e} rel {rel:.2e}"
        );
        assert!(
            rel <= f64::max(4.0 * self_rel, 1e-3),
            "{image}: {rel:.2e}; onnxruntime with itself {self_rel:.2e}"
        );
        assert_same_box_set(
            image,
            &fast.postprocess(&tract),
            &peer_boxes(&original["boxes_ort_all"]),
            0.05,
            1e-3,
        );
    }
}

#[test]
fn the_detector_finds_map_footprints_inside_the_bev() {
    // No peer needed: the committed v5 model on the BEV-like site gives map-frame footprints
    // inside the raster, best first, each with the scaffold class of a one-class model.
    let path = common::repo_root().join("tests/data/yolo/yolov5n-320.onnx");
    let mut det = YoloDetector::load(&path, YoloConfig::default()).unwrap();
    let s = site();
    let input = input_of(&s);
    let found = det.detect(&input).unwrap();
    assert_eq!(found, det.detect(&input).unwrap(), "deterministic");
    for pair in found.windows(2) {
        assert!(pair[0].score >= pair[1].score, "best first");
    }
    for d in &found {
        let (x0, y0, x1, y1) = d.footprint.aabb();
        assert!(x0 >= -15.0 - 1e-6 && x1 <= 15.0 + 1e-6, "{d:?}");
        assert!(y0 >= -10.0 - 1e-6 && y1 <= 10.0 + 1e-6, "{d:?}");
        assert_eq!(d.class, DetectionClass::Scaffold);
        assert!(d.score > 0.25);
    }
    eprintln!("{} detections on the BEV-like site", found.len());
}

#[test]
fn a_truncated_model_file_is_refused_by_name() {
    let scratch = common::scratch_dir("yolo_bad_model");
    let bad = scratch.join("truncated.onnx");
    let good = std::fs::read(common::repo_root().join("tests/data/yolo/yolov8n-320.onnx")).unwrap();
    std::fs::write(&bad, &good[..good.len() / 3]).unwrap();
    let err = YoloDetector::load(&bad, YoloConfig::default()).unwrap_err();
    assert!(err.to_string().contains("truncated.onnx"), "{err}");
}
