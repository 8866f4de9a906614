//! Debug pictures of a site, coloured by object class, for people to look at (nothing reads
//! them back).
//!
//! Owns [`render_top_view_png`]: a top-down orthographic ray-cast image of the region. Each
//! pixel casts 3 x 3 rays straight down and keeps the highest non-ground hit, so 48 mm tubes
//! show at 10 px/m. Brighter is higher (full brightness at 20 m); the ground is grey, shaded by
//! its slope; the start is a red cross. [`render_top_view_region`] does the same for a square
//! part of the site, and [`render_panorama_png`] shows what a sensor at a point sees (azimuth
//! across, elevation up, nearer is brighter).

use std::io::BufWriter;
use std::path::Path;

use nalgebra::{Point3, Vector3};

use super::site::Site;
use super::{ObjectClass, RayCaster};

/// The colour of a class, at full brightness.
pub fn class_colour(class: ObjectClass) -> [u8; 3] {
    match class {
        ObjectClass::Ground => [140, 140, 140],
        ObjectClass::Building => [170, 110, 90],
        ObjectClass::Scaffold => [255, 200, 0],
        ObjectClass::ScaffoldCover => [0, 200, 90],
        ObjectClass::Container => [40, 100, 230],
        ObjectClass::MaterialStack => [190, 120, 50],
        ObjectClass::PipeRack => [220, 60, 220],
        ObjectClass::Fence => [230, 230, 230],
        ObjectClass::Hoarding => [140, 80, 30],
        ObjectClass::Vehicle => [230, 40, 40],
        ObjectClass::Tree => [30, 140, 30],
        ObjectClass::Pole => [255, 255, 255],
        ObjectClass::Person => [255, 120, 170],
        ObjectClass::Interior => [110, 110, 110],
    }
}

/// RGB8 pixels of the region (plus 2 m round it), row 0 at the north (+y) edge; returns
/// (width, height, pixels).
pub fn render_top_view(site: &Site, px_per_m: f64) -> (u32, u32, Vec<u8>) {
    let r = &site.truth.region;
    let margin = 2.0;
    let center = (0.5 * (r.min_x_m + r.max_x_m), 0.5 * (r.min_y_m + r.max_y_m));
    let size = (r.max_x_m - r.min_x_m).max(r.max_y_m - r.min_y_m) + 2.0 * margin;
    render_top_view_region(site, center, size, px_per_m)
}

/// RGB8 pixels of the square of side `size_m` centred on `center` (map frame).
pub fn render_top_view_region(
    site: &Site,
    center: (f64, f64),
    size_m: f64,
    px_per_m: f64,
) -> (u32, u32, Vec<u8>) {
    let px = px_per_m.clamp(0.5, 200.0);
    let size = size_m.clamp(1.0, 2000.0);
    let (x0, y1) = (center.0 - 0.5 * size, center.1 + 0.5 * size);
    let width = ((size * px).ceil() as u32).clamp(1, 8192);
    let height = width;
    let px = width as f64 / size;
    let bounds = site.world.bounds();
    let (ground_lo, ground_hi) = site.world.ground().z_range();
    let top = bounds.max.z.max(ground_hi) + 5.0;
    let down = -Vector3::z();
    let sun = Vector3::new(-0.5, 0.5, 1.0).normalize();
    let mut pixels = Vec::with_capacity((width * height * 3) as usize);
    for row in 0..height {
        for col in 0..width {
            let mut best: Option<(f64, ObjectClass)> = None;
            let mut ground_shade = 0.0;
            for s in 0..9 {
                let x = x0 + (col as f64 + (s % 3) as f64 / 3.0 + 1.0 / 6.0) / px;
                let y = y1 - (row as f64 + (s / 3) as f64 / 3.0 + 1.0 / 6.0) / px;
                let Some(hit) =
                    site.world
                        .cast_ray(&Point3::new(x, y, top), &down, top - ground_lo + 10.0)
                else {
                    continue;
                };
                let z = top - hit.distance_m;
                let class = site
                    .object(hit.object_id)
                    .map_or(ObjectClass::Ground, |o| o.class);
                if class == ObjectClass::Ground {
                    ground_shade += hit.normal.dot(&sun).max(0.0) / 9.0;
                } else if best.is_none_or(|(bz, _)| z > bz) {
                    best = Some((z, class));
                }
            }
            let rgb = match best {
                Some((z, class)) => {
                    let base = site
                        .world
                        .ground()
                        .height_at(x0 + col as f64 / px, y1 - row as f64 / px);
                    let bright = 0.45 + 0.55 * ((z - base) / 20.0).clamp(0.0, 1.0);
                    class_colour(class).map(|c| (c as f64 * bright) as u8)
                }
                None => {
                    let g = (80.0 + 120.0 * ground_shade).clamp(0.0, 255.0) as u8;
                    [g, g, g]
                }
            };
            pixels.extend_from_slice(&rgb);
        }
    }
    // The start: a red cross 1 m wide.
    let start = site.start_pose();
    let (sc, sr) = (
        (start.translation.x - x0) * px,
        (y1 - start.translation.y) * px,
    );
    for k in -(px as i64)..=(px as i64) {
        for (c, r) in [
            (sc as i64 + k / 2, sr as i64),
            (sc as i64, sr as i64 + k / 2),
        ] {
            if c >= 0 && r >= 0 && (c as u32) < width && (r as u32) < height {
                let i = ((r as u32 * width + c as u32) * 3) as usize;
                pixels[i..i + 3].copy_from_slice(&[255, 0, 0]);
            }
        }
    }
    (width, height, pixels)
}

/// Writes the top view of the region as a PNG.
pub fn render_top_view_png(site: &Site, path: &Path, px_per_m: f64) -> std::io::Result<()> {
    let (width, height, pixels) = render_top_view(site, px_per_m);
    write_png(path, width, height, &pixels)
}

/// Writes the top view of a square part of the site as a PNG.
pub fn render_top_view_region_png(
    site: &Site,
    center: (f64, f64),
    size_m: f64,
    path: &Path,
    px_per_m: f64,
) -> std::io::Result<()> {
    let (width, height, pixels) = render_top_view_region(site, center, size_m, px_per_m);
    write_png(path, width, height, &pixels)
}

/// What a sensor at `origin` sees: azimuth -180..180 deg across (+x in the middle, +y to the
/// left of it), elevation -30..+40 deg up, `px_per_deg` pixels per degree; nearer is brighter
/// (full at 2 m, dark at 60 m), sky is black.
pub fn render_panorama_png(
    site: &Site,
    origin: &Point3<f64>,
    path: &Path,
    px_per_deg: f64,
) -> std::io::Result<()> {
    let px = px_per_deg.clamp(0.5, 20.0);
    let (width, height) = ((360.0 * px) as u32, (70.0 * px) as u32);
    let mut pixels = Vec::with_capacity((width * height * 3) as usize);
    for row in 0..height {
        let el = (40.0 - (row as f64 + 0.5) / px).to_radians();
        for col in 0..width {
            let az = (180.0 - (col as f64 + 0.5) / px).to_radians();
            let dir = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let rgb = match site.world.cast_ray(origin, &dir, 200.0) {
                Some(hit) => {
                    let class = site
                        .object(hit.object_id)
                        .map_or(ObjectClass::Ground, |o| o.class);
                    let bright = 1.0 - 0.8 * ((hit.distance_m - 2.0) / 58.0).clamp(0.0, 1.0);
                    class_colour(class).map(|c| (c as f64 * bright) as u8)
                }
                None => [0, 0, 0],
            };
            pixels.extend_from_slice(&rgb);
        }
    }
    write_png(path, width, height, &pixels)
}

fn write_png(path: &Path, width: u32, height: u32, pixels: &[u8]) -> std::io::Result<()> {
    let file = std::fs::File::create(path)?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
    writer
        .write_image_data(pixels)
        .map_err(std::io::Error::other)?;
    writer.finish().map_err(std::io::Error::other)
}
