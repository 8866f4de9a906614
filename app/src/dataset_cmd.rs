//! `sitescan sim dataset`: BEV training images and YOLO labels from simulated sites.
//!
//! Owns the dataset layout (ultralytics YOLO: `images/{train,val}/site_NNNNN.png`,
//! `labels/{train,val}/site_NNNNN.txt` with one `class cx cy w h` line per box, normalised to
//! 0..1, and `data.yaml` naming the one class `scaffold`), the split (every fifth seed, `seed % 5
//! == 0`, to `val`) and the resizing: the whole region of interest (60 m, 1200 x 1200 px at 0.05
//! m/px) max-pooled to `size_px` (default 640: 9.4 cm/px), so one tube still lights its pixel. The
//! boxes are the axis-aligned boxes of the visible truth runs. The survey, map and BEV are
//! `eval_cmd`'s, so the images are what the detectors are evaluated on.

use std::path::Path;

use anyhow::Context;
use rayon::prelude::*;
use sitescan_core::bev::{BevScale, Image8, PixelFormat};
use sitescan_core::detect::yolo::max_pool_rgb8;

use crate::eval_cmd::survey_site;

/// What was written.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DatasetSummary {
    pub images_train: usize,
    pub images_val: usize,
    pub boxes: usize,
    pub excluded: usize,
    pub size_px: u32,
}

/// `src` (RGB) max-pooled to `size` x `size` (the YOLO detector pools a BEV the same way).
fn max_pool(src: &Image8, size: u32) -> Image8 {
    Image8 {
        width_px: size,
        height_px: size,
        format: PixelFormat::Rgb8,
        pixels: max_pool_rgb8(
            &src.pixels,
            src.width_px as usize,
            src.height_px as usize,
            size as usize,
            size as usize,
        ),
    }
}

/// Writes the dataset of `sites` into `out` (see the module doc).
pub fn run(
    sites: std::ops::Range<u64>,
    out: &Path,
    size_px: u32,
) -> anyhow::Result<DatasetSummary> {
    anyhow::ensure!(
        (32..=4096).contains(&size_px),
        "image size {size_px} px: expected 32..=4096"
    );
    for split in ["train", "val"] {
        for kind in ["images", "labels"] {
            let dir = out.join(kind).join(split);
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    }
    let yaml = format!(
        "# sitescan BEV scaffold dataset: R = height above ground (0-10 m), G = density, B = \
         intensity\npath: {}\ntrain: images/train\nval: images/val\nnames: [scaffold]\n",
        std::path::absolute(out)
            .unwrap_or_else(|_| out.to_path_buf())
            .display()
    );
    let yaml_path = out.join("data.yaml");
    std::fs::write(&yaml_path, yaml).with_context(|| format!("writing {}", yaml_path.display()))?;
    let per_site: Vec<(bool, usize, usize)> = sites
        .into_par_iter()
        .map(|seed| -> anyhow::Result<(bool, usize, usize)> {
            let s = survey_site(seed)?;
            let grid = *s.bev.grid();
            let image = max_pool(
                &s.bev.to_rgb8(s.map.ground(), &BevScale::default()),
                size_px,
            );
            let (w_m, h_m) = (grid.max_x_m() - grid.min_x_m, grid.max_y_m() - grid.min_y_m);
            let mut labels = String::new();
            let truths = s.visibility.visible_truths();
            for t in &truths {
                let (x0, y0, x1, y1) = t.footprint.aabb();
                // Image coordinates: x from the west edge, y from the north edge, clipped.
                let u0 = ((x0 - grid.min_x_m) / w_m).clamp(0.0, 1.0);
                let u1 = ((x1 - grid.min_x_m) / w_m).clamp(0.0, 1.0);
                let v0 = ((grid.max_y_m() - y1) / h_m).clamp(0.0, 1.0);
                let v1 = ((grid.max_y_m() - y0) / h_m).clamp(0.0, 1.0);
                labels.push_str(&format!(
                    "0 {:.6} {:.6} {:.6} {:.6}\n",
                    0.5 * (u0 + u1),
                    0.5 * (v0 + v1),
                    u1 - u0,
                    v1 - v0
                ));
            }
            let val = seed % 5 == 0;
            let split = if val { "val" } else { "train" };
            let name = format!("site_{seed:05}");
            let png = out.join("images").join(split).join(format!("{name}.png"));
            image
                .write_png(&png)
                .with_context(|| format!("writing {}", png.display()))?;
            let txt = out.join("labels").join(split).join(format!("{name}.txt"));
            std::fs::write(&txt, labels).with_context(|| format!("writing {}", txt.display()))?;
            Ok((val, truths.len(), s.visibility.excluded))
        })
        .collect::<anyhow::Result<_>>()?;
    Ok(DatasetSummary {
        images_train: per_site.iter().filter(|s| !s.0).count(),
        images_val: per_site.iter().filter(|s| s.0).count(),
        boxes: per_site.iter().map(|s| s.1).sum(),
        excluded: per_site.iter().map(|s| s.2).sum(),
        size_px,
    })
}
