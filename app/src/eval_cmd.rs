//! `sitescan eval detect`: scaffold detection scored against the simulator's ground truth.
//!
//! Owns the edge of the evaluation: per site (in parallel, one site per rayon task) the survey
//! accumulation, the map, the BEV over the site's region of interest, the detector, and the
//! matching against the visible truth runs; then the sums over sites and the report (the
//! paper's Table 1 plus oriented F1 and height / position errors). The algorithms are all
//! `sitescan_core` (`sim::survey_scan`, `map`, `bev`, `detect`, `metrics`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use rayon::prelude::*;
use serde::Serialize;
use sitescan_core::bev::{Bev, BevGrid, Image8};
use sitescan_core::detect::geometric::GeometricDetector;
use sitescan_core::detect::yolo::{YoloConfig, YoloDetector};
use sitescan_core::detect::{DetectInput, Detection, Detector};
use sitescan_core::map::{MapConfig, VoxelMap};
use sitescan_core::metrics::{
    DEFAULT_IOU_THRESHOLD, DetectionCounts, IouKind, Visibility, VisibilityParams, run_visibility,
};
use sitescan_core::sim::survey_scan::{SurveyScanConfig, survey_sweeps};
use sitescan_core::sim::{ObjectClass, Site, SiteConfig};
use sitescan_core::types::{Footprint, Time};

/// Which detector to evaluate.
#[derive(Debug, Clone, PartialEq)]
pub enum DetectorChoice {
    Geometric,
    /// A YOLO ONNX model (`onnx:PATH`), keeping boxes scored above `min_score`.
    Onnx {
        path: PathBuf,
        min_score: f32,
    },
}

impl DetectorChoice {
    /// The same choice with an ONNX model's least kept score set (no effect on `geometric`).
    pub fn with_min_score(self, score: Option<f32>) -> DetectorChoice {
        match (self, score) {
            (DetectorChoice::Onnx { path, .. }, Some(min_score)) => {
                DetectorChoice::Onnx { path, min_score }
            }
            (choice, _) => choice,
        }
    }
}

impl std::str::FromStr for DetectorChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "geometric" => Ok(DetectorChoice::Geometric),
            _ => match s.strip_prefix("onnx:") {
                Some(path) if !path.is_empty() => Ok(DetectorChoice::Onnx {
                    path: PathBuf::from(path),
                    min_score: YoloConfig::default().confidence,
                }),
                _ => Err(format!(
                    "unknown detector `{s}`: expected `geometric` or `onnx:PATH`"
                )),
            },
        }
    }
}

/// Parses `A..B` (half-open) or a single seed `A`.
pub fn parse_sites(s: &str) -> Result<std::ops::Range<u64>, String> {
    let bad = || format!("site range `{s}`: expected A..B (B excluded) or one seed A");
    match s.split_once("..") {
        Some((a, b)) => {
            let (a, b): (u64, u64) = (
                a.trim().parse().map_err(|_| bad())?,
                b.trim().parse().map_err(|_| bad())?,
            );
            if a >= b {
                return Err(format!("site range `{s}` is empty"));
            }
            Ok(a..b)
        }
        None => {
            let a: u64 = s.trim().parse().map_err(|_| bad())?;
            Ok(a..a + 1)
        }
    }
}

/// A site surveyed and projected: what both the evaluation and the dataset need.
pub struct SurveyedSite {
    pub site: Site,
    pub map: VoxelMap,
    pub bev: Bev,
    pub visibility: Visibility,
    pub sweeps: usize,
}

/// The BEV grid over a site's region of interest at 0.05 m/px (60 m: 1200 x 1200 px).
pub fn roi_grid(site: &Site) -> anyhow::Result<BevGrid> {
    let r = &site.truth.region;
    BevGrid::centered(
        0.5 * (r.min_x_m + r.max_x_m),
        0.5 * (r.min_y_m + r.max_y_m),
        r.max_x_m - r.min_x_m,
        r.max_y_m - r.min_y_m,
        0.05,
    )
    .with_context(|| format!("BEV grid of site {}", site.seed))
}

/// Generates site `seed`, walks its survey, maps it and projects the BEV over its region.
pub fn survey_site(seed: u64) -> anyhow::Result<SurveyedSite> {
    let site = Site::generate(seed, &SiteConfig::default());
    let mut map = VoxelMap::new(MapConfig::default()).context("map config")?;
    // Label points of scaffold parts only: visibility reads nothing else.
    let is_scaffold: Vec<bool> = site
        .objects
        .iter()
        .map(|o| matches!(o.class, ObjectClass::Scaffold | ObjectClass::ScaffoldCover))
        .collect();
    let (mut label_positions, mut label_ids) = (Vec::new(), Vec::new());
    let mut insert_error = None;
    let summary = survey_sweeps(&site, &SurveyScanConfig::default(), |cloud, ids| {
        for (p, &id) in cloud.positions_m.iter().zip(ids) {
            if is_scaffold.get(id as usize).copied().unwrap_or(false) {
                label_positions.push(*p);
                label_ids.push(id);
            }
        }
        if let Err(e) = map.insert(cloud)
            && insert_error.is_none()
        {
            insert_error = Some(e);
        }
    });
    if let Some(e) = insert_error {
        return Err(e).with_context(|| format!("mapping site {seed}"));
    }
    let bev = Bev::project(roi_grid(&site)?, &map);
    let visibility = run_visibility(
        &site.truth,
        &label_positions,
        &label_ids,
        &VisibilityParams::default(),
    )
    .with_context(|| format!("visibility on site {seed}"))?;
    Ok(SurveyedSite {
        site,
        map,
        bev,
        visibility,
        sweeps: summary.world_from_sensor.len(),
    })
}

/// The BEV planes of a surveyed site as a detector's input.
pub struct Planes {
    pub grid: BevGrid,
    pub height_m: Vec<f32>,
    pub density: Vec<f32>,
    pub intensity: Vec<f32>,
}

impl Planes {
    pub fn of(s: &SurveyedSite) -> Planes {
        Planes {
            grid: *s.bev.grid(),
            height_m: s.bev.height_plane(s.map.ground()),
            density: s.bev.density_plane(),
            intensity: s
                .bev
                .intensity_plane()
                .iter()
                .map(|i| (i / 1000.0).clamp(0.0, 1.0))
                .collect(),
        }
    }

    pub fn input(&self) -> DetectInput<'_> {
        DetectInput {
            stamp: Time::ZERO,
            width: self.grid.width_px as usize,
            height: self.grid.height_px as usize,
            resolution_m: self.grid.resolution_m,
            left_x_m: self.grid.min_x_m,
            top_y_m: self.grid.max_y_m(),
            height_above_ground_m: &self.height_m,
            density: &self.density,
            intensity: &self.intensity,
        }
    }
}

pub fn make_detector(choice: &DetectorChoice) -> anyhow::Result<Box<dyn Detector>> {
    match choice {
        DetectorChoice::Geometric => Ok(Box::new(GeometricDetector::default())),
        DetectorChoice::Onnx { path, min_score } => {
            let config = YoloConfig {
                confidence: *min_score,
                ..YoloConfig::default()
            };
            let detector = YoloDetector::load(path, config)
                .with_context(|| format!("detector onnx:{}", path.display()))?;
            Ok(Box::new(detector))
        }
    }
}

/// One site's result.
#[derive(Debug, Clone, Serialize)]
pub struct SiteResult {
    pub seed: u64,
    pub counts: DetectionCounts,
    pub counts_oriented: DetectionCounts,
    pub runs: usize,
    pub excluded: usize,
    pub detections: usize,
    /// Per matched pair (axis-aligned matching): |height error| and position error, metres.
    pub height_errors_m: Vec<f64>,
    pub position_errors_m: Vec<f64>,
    pub sweeps: usize,
    pub seconds: f64,
}

/// Evaluates one site; with `bev_dir`, writes its BEV with truth (green: visible, yellow:
/// excluded) and detections (white) drawn on it.
pub fn evaluate_site(
    seed: u64,
    choice: &DetectorChoice,
    bev_dir: Option<&Path>,
) -> anyhow::Result<SiteResult> {
    let started = Instant::now();
    let mut detector = make_detector(choice)?;
    let surveyed = survey_site(seed)?;
    let planes = Planes::of(&surveyed);
    let detections = detector
        .detect(&planes.input())
        .with_context(|| format!("detecting on site {seed}"))?;
    let vis = &surveyed.visibility;
    let aligned = vis.match_detections(&detections, IouKind::AxisAligned, DEFAULT_IOU_THRESHOLD);
    let oriented = vis.match_detections(&detections, IouKind::Oriented, DEFAULT_IOU_THRESHOLD);
    let height_errors_m = aligned
        .pairs
        .iter()
        .filter_map(|p| p.height_error_m.map(f64::abs))
        .collect();
    let position_errors_m = aligned.pairs.iter().map(|p| p.position_error_m).collect();
    if let Some(dir) = bev_dir {
        write_debug_png(&surveyed, &detections, dir)?;
        if let DetectorChoice::Geometric = choice {
            let candidates = GeometricDetector::default()
                .candidates(&planes.input())
                .with_context(|| format!("candidates on site {seed}"))?;
            let path = dir.join(format!("site_{seed:05}.json"));
            let text = serde_json::to_string_pretty(&serde_json::json!({
                "candidates": candidates,
                "runs": vis.runs,
                "unmatched_truths": aligned.unmatched_truths,
                "unmatched_detections": aligned.unmatched_detections,
            }))?;
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    Ok(SiteResult {
        seed,
        counts: aligned.counts,
        counts_oriented: oriented.counts,
        runs: vis.runs.len(),
        excluded: vis.excluded,
        detections: detections.len(),
        height_errors_m,
        position_errors_m,
        sweeps: surveyed.sweeps,
        seconds: started.elapsed().as_secs_f64(),
    })
}

fn write_debug_png(s: &SurveyedSite, detections: &[Detection], dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut image = s
        .bev
        .to_rgb8(s.map.ground(), &sitescan_core::bev::BevScale::default());
    let grid = *s.bev.grid();
    for run in &s.visibility.runs {
        let colour = if run.visible {
            [0, 255, 0]
        } else {
            [255, 255, 0]
        };
        draw_footprint(&mut image, &grid, &run.truth.footprint, colour);
    }
    for d in detections {
        draw_footprint(&mut image, &grid, &d.footprint, [255, 255, 255]);
    }
    let path = dir.join(format!("site_{:05}.png", s.site.seed));
    image
        .write_png(&path)
        .with_context(|| format!("writing {}", path.display()))
}

/// Draws a footprint's outline into an RGB image of the grid.
pub fn draw_footprint(image: &mut Image8, grid: &BevGrid, f: &Footprint, rgb: [u8; 3]) {
    let corners = f.corners();
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        let n = (((b.0 - a.0).hypot(b.1 - a.1)) / (0.5 * grid.resolution_m)).ceil() as usize;
        for i in 0..=n.max(1) {
            let t = i as f64 / n.max(1) as f64;
            if let Some((c, r)) = grid.pixel_of(a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t) {
                let at = (r as usize * grid.width_px as usize + c as usize) * 3;
                if let Some(px) = image.pixels.get_mut(at..at + 3) {
                    px.copy_from_slice(&rgb);
                }
            }
        }
    }
}

/// The sums over sites, as printed and as JSON.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub detector: String,
    pub sites: usize,
    /// Visible (counted) truth runs.
    pub scaffolds: u64,
    pub excluded: usize,
    pub precision: Option<f64>,
    pub recall: Option<f64>,
    pub f1: Option<f64>,
    pub f1_oriented: Option<f64>,
    pub precision_oriented: Option<f64>,
    pub recall_oriented: Option<f64>,
    pub height_mae_m: Option<f64>,
    pub position_mae_m: Option<f64>,
    pub true_positives: u64,
    pub false_positives: u64,
    pub false_negatives: u64,
    pub iou_threshold: f64,
    pub seconds: f64,
    /// Sites with a false positive or a false negative (axis-aligned).
    pub failures: Vec<SiteFailure>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SiteFailure {
    pub seed: u64,
    pub false_positives: u64,
    pub false_negatives: u64,
    pub excluded: usize,
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Evaluates every site of `sites` (in parallel) and sums them.
pub fn evaluate(
    sites: std::ops::Range<u64>,
    choice: &DetectorChoice,
    bev_dir: Option<&Path>,
) -> anyhow::Result<EvalReport> {
    let started = Instant::now();
    // Fail early on a detector that cannot be made, before any site is surveyed.
    make_detector(choice)?;
    let results: Vec<SiteResult> = sites
        .into_par_iter()
        .map(|seed| evaluate_site(seed, choice, bev_dir))
        .collect::<anyhow::Result<_>>()?;
    let counts = DetectionCounts::sum(results.iter().map(|r| &r.counts));
    let oriented = DetectionCounts::sum(results.iter().map(|r| &r.counts_oriented));
    let heights: Vec<f64> = results
        .iter()
        .flat_map(|r| r.height_errors_m.iter().copied())
        .collect();
    let positions: Vec<f64> = results
        .iter()
        .flat_map(|r| r.position_errors_m.iter().copied())
        .collect();
    Ok(EvalReport {
        detector: match choice {
            DetectorChoice::Geometric => "geometric".to_string(),
            DetectorChoice::Onnx { path, min_score } => {
                format!("onnx:{} (min score {min_score})", path.display())
            }
        },
        sites: results.len(),
        scaffolds: counts.true_positives + counts.false_negatives,
        excluded: results.iter().map(|r| r.excluded).sum(),
        precision: counts.precision(),
        recall: counts.recall(),
        f1: counts.f1(),
        f1_oriented: oriented.f1(),
        precision_oriented: oriented.precision(),
        recall_oriented: oriented.recall(),
        height_mae_m: mean(&heights),
        position_mae_m: mean(&positions),
        true_positives: counts.true_positives,
        false_positives: counts.false_positives,
        false_negatives: counts.false_negatives,
        iou_threshold: DEFAULT_IOU_THRESHOLD,
        seconds: started.elapsed().as_secs_f64(),
        failures: results
            .iter()
            .filter(|r| r.counts.false_positives + r.counts.false_negatives > 0)
            .map(|r| SiteFailure {
                seed: r.seed,
                false_positives: r.counts.false_positives,
                false_negatives: r.counts.false_negatives,
                excluded: r.excluded,
            })
            .collect(),
    })
}

/// Prints the report: JSON, or the paper's Table 1 and the rest as text.
pub fn print_report(report: &EvalReport, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(report)?);
        return Ok(());
    }
    let pct = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.1} %", 100.0 * v));
    let m = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2} m"));
    println!(
        "detector {}: {} sites, {} visible scaffold runs ({} excluded as not visible), {:.1} s",
        report.detector, report.sites, report.scaffolds, report.excluded, report.seconds
    );
    println!(
        "IoU >= {} (axis-aligned boxes, as seed 0's Table 1):",
        report.iou_threshold
    );
    println!(
        "  {:<10} {:>10} {:>10} {:>10}",
        "", "Precision", "Recall", "F1-score"
    );
    println!(
        "  {:<10} {:>10} {:>10} {:>10}",
        "Scaffold",
        pct(report.precision),
        pct(report.recall),
        pct(report.f1)
    );
    println!(
        "  TP {}  FP {}  FN {}",
        report.true_positives, report.false_positives, report.false_negatives
    );
    println!(
        "oriented footprints: F1 {} (P {}, R {})",
        pct(report.f1_oriented),
        pct(report.precision_oriented),
        pct(report.recall_oriented)
    );
    println!(
        "matched scaffolds: height error {} (mean absolute), position error {} (mean)",
        m(report.height_mae_m),
        m(report.position_mae_m)
    );
    for f in &report.failures {
        println!(
            "  site {}: {} false positives, {} false negatives ({} runs excluded)",
            f.seed, f.false_positives, f.false_negatives, f.excluded
        );
    }
    Ok(())
}
