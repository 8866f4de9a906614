//! Clutter: site objects a scaffold detector could be fooled by.
//!
//! Owns the kinds (containers, stacked material and tube bundles, pipe racks, mesh fences,
//! hoardings, vehicles, trees, poles, people), drawing one's size ([`ClutterSpec::sample`]) and
//! building it ([`build_clutter`]) as one object (all its primitives share an object id) with
//! its [`ClutterTruth`]. It does not choose where clutter goes (`layout`, `demo`).
//!
//! An object's frame: x along its footprint's length, y across, centred, z up from its base
//! (the lowest ground under the footprint, so nothing floats on a slope).

use nalgebra::{Point3, Vector3};
use rand::{Rng, RngExt};

use super::ground::Ground;
use super::shapes::Shape;
use super::site::Assembly;
use super::truth::{ClutterTruth, Footprint};
use super::{Material, ObjectClass};

/// The clutter kinds, in the order of `config::ClutterWeights::as_array`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ClutterKind {
    Container,
    MaterialStack,
    PipeRack,
    Fence,
    Hoarding,
    Vehicle,
    Tree,
    Pole,
    Person,
}

impl ClutterKind {
    pub const ALL: [ClutterKind; 9] = [
        ClutterKind::Container,
        ClutterKind::MaterialStack,
        ClutterKind::PipeRack,
        ClutterKind::Fence,
        ClutterKind::Hoarding,
        ClutterKind::Vehicle,
        ClutterKind::Tree,
        ClutterKind::Pole,
        ClutterKind::Person,
    ];

    /// The name the config uses.
    pub fn name(self) -> &'static str {
        match self {
            ClutterKind::Container => "container",
            ClutterKind::MaterialStack => "material_stack",
            ClutterKind::PipeRack => "pipe_rack",
            ClutterKind::Fence => "fence",
            ClutterKind::Hoarding => "hoarding",
            ClutterKind::Vehicle => "vehicle",
            ClutterKind::Tree => "tree",
            ClutterKind::Pole => "pole",
            ClutterKind::Person => "person",
        }
    }

    pub fn class(self) -> ObjectClass {
        match self {
            ClutterKind::Container => ObjectClass::Container,
            ClutterKind::MaterialStack => ObjectClass::MaterialStack,
            ClutterKind::PipeRack => ObjectClass::PipeRack,
            ClutterKind::Fence => ObjectClass::Fence,
            ClutterKind::Hoarding => ObjectClass::Hoarding,
            ClutterKind::Vehicle => ObjectClass::Vehicle,
            ClutterKind::Tree => ObjectClass::Tree,
            ClutterKind::Pole => ObjectClass::Pole,
            ClutterKind::Person => ObjectClass::Person,
        }
    }
}

/// One clutter object, sized and placed.
#[derive(Debug, Clone, PartialEq)]
pub struct ClutterSpec {
    pub kind: ClutterKind,
    pub variant: &'static str,
    pub center: (f64, f64),
    pub yaw_rad: f64,
    /// Footprint: the object's full horizontal extent.
    pub length_m: f64,
    pub width_m: f64,
    pub height_m: f64,
    /// Repeats along the length: fence or hoarding panels, rack uprights, stack layers.
    pub count: u32,
}

impl ClutterSpec {
    /// Draws a variant and its size, placed at the origin.
    pub fn sample<R: Rng>(kind: ClutterKind, rng: &mut R) -> ClutterSpec {
        let mut spec = ClutterSpec {
            kind,
            variant: "",
            center: (0.0, 0.0),
            yaw_rad: 0.0,
            length_m: 1.0,
            width_m: 1.0,
            height_m: 1.0,
            count: 1,
        };
        let (variant, l, w, h, n) = match kind {
            ClutterKind::Container => match rng.random_range(0..4) {
                0 => ("10ft", 2.99, 2.44, 2.59, 1),
                1 => ("stacked_20ft", 6.06, 2.44, 5.18, 2),
                _ => ("20ft", 6.06, 2.44, 2.59, 1),
            },
            ClutterKind::MaterialStack => match rng.random_range(0..4) {
                0 => (
                    "timber",
                    rng.random_range(3.0..4.8),
                    rng.random_range(1.0..1.25),
                    rng.random_range(0.4..1.2),
                    1,
                ),
                1 => (
                    "boards",
                    3.9,
                    1.2,
                    0.1 + 0.07 * rng.random_range(4..12) as f64,
                    1,
                ),
                2 => ("blocks", 1.25 * rng.random_range(2..5) as f64, 1.05, 1.0, 1),
                _ => {
                    let layers = rng.random_range(3..7);
                    (
                        "tube_bundle",
                        rng.random_range(3.0..6.4),
                        0.6,
                        0.1 + 0.05 * layers as f64,
                        layers,
                    )
                }
            },
            ClutterKind::PipeRack => {
                let uprights = rng.random_range(2..5);
                let spacing = rng.random_range(1.5..2.5);
                let double = rng.random_bool(0.5);
                let variant = if double { "double" } else { "single" };
                (
                    variant,
                    (uprights - 1) as f64 * spacing + 1.2,
                    if double { 2.2 } else { 1.3 },
                    rng.random_range(2.4..3.6),
                    uprights,
                )
            }
            ClutterKind::Fence => {
                let panels = rng.random_range(3..11);
                ("mesh", panels as f64 * 3.5, 0.7, 2.0, panels)
            }
            ClutterKind::Hoarding => {
                let panels = rng.random_range(3..9);
                ("plywood", panels as f64 * 2.44, 1.4, 2.4, panels)
            }
            ClutterKind::Vehicle => {
                if rng.random_bool(0.5) {
                    ("van", 5.4, 2.0, 2.5, 1)
                } else {
                    ("flatbed_truck", 8.0, 2.5, 3.2, 1)
                }
            }
            ClutterKind::Tree => {
                let crown = rng.random_range(1.2..2.8);
                let trunk = rng.random_range(1.8..4.0);
                (
                    "deciduous",
                    2.0 * crown,
                    2.0 * crown,
                    trunk + 1.6 * crown,
                    1,
                )
            }
            ClutterKind::Pole => {
                if rng.random_bool(0.5) {
                    ("lamp", 1.2, 0.4, rng.random_range(6.0..10.0), 1)
                } else {
                    ("utility", 1.8, 0.4, rng.random_range(7.0..11.0), 1)
                }
            }
            ClutterKind::Person => ("standing", 0.5, 0.5, rng.random_range(1.55..1.95), 1),
        };
        spec.variant = variant;
        (spec.length_m, spec.width_m, spec.height_m, spec.count) = (l, w, h, n);
        spec
    }

    pub fn footprint(&self) -> Footprint {
        Footprint {
            center_x_m: self.center.0,
            center_y_m: self.center.1,
            length_m: self.length_m,
            depth_m: self.width_m,
            yaw_rad: self.yaw_rad,
        }
    }
}

/// Adds primitives in the object's frame.
struct Local<'a> {
    spec: &'a ClutterSpec,
    base: f64,
    id: u32,
    asm: &'a mut Assembly,
}

impl Local<'_> {
    fn map(&self, x: f64, y: f64, z: f64) -> Point3<f64> {
        let (c, s) = (self.spec.yaw_rad.cos(), self.spec.yaw_rad.sin());
        Point3::new(
            self.spec.center.0 + c * x - s * y,
            self.spec.center.1 + s * x + c * y,
            self.base + z,
        )
    }

    fn cuboid(&mut self, min: [f64; 3], max: [f64; 3], material: Material) {
        let c = self.map(
            0.5 * (min[0] + max[0]),
            0.5 * (min[1] + max[1]),
            0.5 * (min[2] + max[2]),
        );
        let half = Vector3::new(
            0.5 * (max[0] - min[0]),
            0.5 * (max[1] - min[1]),
            0.5 * (max[2] - min[2]),
        );
        self.asm.add(
            Shape::yaw_box(c, self.spec.yaw_rad, half),
            material,
            self.id,
        );
    }

    fn tube(&mut self, a: [f64; 3], b: [f64; 3], radius_m: f64, material: Material) {
        let (pa, pb) = (self.map(a[0], a[1], a[2]), self.map(b[0], b[1], b[2]));
        self.asm
            .add(Shape::tube(pa, pb, radius_m), material, self.id);
    }

    fn sphere(&mut self, c: [f64; 3], radius_m: f64, material: Material) {
        let center = self.map(c[0], c[1], c[2]);
        self.asm
            .add(Shape::Sphere { center, radius_m }, material, self.id);
    }
}

/// Builds one clutter object.
pub fn build_clutter<R: Rng>(
    spec: &ClutterSpec,
    ground: &Ground,
    rng: &mut R,
    asm: &mut Assembly,
) -> ClutterTruth {
    let id = asm.object(spec.kind.class(), None, None);
    let (hl, hw, h) = (spec.length_m * 0.5, spec.width_m * 0.5, spec.height_m);
    let base = match spec.kind {
        ClutterKind::Tree | ClutterKind::Pole | ClutterKind::Person => {
            ground.height_at(spec.center.0, spec.center.1) - 0.05
        }
        _ => {
            ground
                .range_under_rect(spec.center, (hl, hw), spec.yaw_rad)
                .0
        }
    };
    let mut o = Local {
        spec,
        base,
        id,
        asm,
    };
    let n = spec.count;
    match (spec.kind, spec.variant) {
        (ClutterKind::Container, _) => {
            let level = h / n as f64;
            for k in 0..n {
                let z = k as f64 * level;
                o.cuboid(
                    [-hl, -hw, z],
                    [hl, hw, z + level - 0.01],
                    Material::PaintedMetal,
                );
            }
        }
        (ClutterKind::MaterialStack, "tube_bundle") => {
            // Scaffold tubes in layers on two bearers.
            o.cuboid(
                [-hl * 0.7, -hw, 0.0],
                [-hl * 0.7 + 0.1, hw, 0.1],
                Material::Timber,
            );
            o.cuboid(
                [hl * 0.7 - 0.1, -hw, 0.0],
                [hl * 0.7, hw, 0.1],
                Material::Timber,
            );
            let per_layer = (spec.width_m / 0.05).floor() as usize;
            for layer in 0..n {
                let z = 0.1 + 0.024 + layer as f64 * 0.05;
                let ragged = rng.random_range(0.0..0.3);
                for k in 0..per_layer {
                    let y = -hw + 0.025 + k as f64 * 0.05;
                    o.tube(
                        [-hl + ragged, y, z],
                        [hl - 0.3 + ragged, y, z],
                        0.02415,
                        Material::Steel,
                    );
                }
            }
        }
        (ClutterKind::MaterialStack, "boards") => {
            for col in 0..4 {
                let y0 = -hw + col as f64 * 0.3;
                let mut z = 0.1;
                for xb in [-hl * 0.7, hl * 0.7 - 0.1] {
                    o.cuboid([xb, y0, 0.0], [xb + 0.1, y0 + 0.225, 0.1], Material::Timber);
                }
                while z + 0.063 <= h {
                    o.cuboid([-hl, y0, z], [hl, y0 + 0.225, z + 0.063], Material::Timber);
                    z += 0.07;
                }
            }
        }
        (ClutterKind::MaterialStack, "blocks") => {
            let pallets = (spec.length_m / 1.25).round() as usize;
            for k in 0..pallets {
                let x0 = -hl + k as f64 * 1.25;
                o.cuboid([x0, -hw, 0.0], [x0 + 1.2, hw, 0.15], Material::Timber);
                o.cuboid(
                    [x0 + 0.05, -hw + 0.05, 0.15],
                    [x0 + 1.15, hw - 0.05, rng.random_range(0.6..h)],
                    Material::Concrete,
                );
            }
        }
        (ClutterKind::MaterialStack, _) => {
            o.cuboid(
                [-hl * 0.7, -hw, 0.0],
                [-hl * 0.7 + 0.1, hw, 0.1],
                Material::Timber,
            );
            o.cuboid(
                [hl * 0.7 - 0.1, -hw, 0.0],
                [hl * 0.7, hw, 0.1],
                Material::Timber,
            );
            o.cuboid([-hl, -hw, 0.1], [hl, hw, h], Material::Timber);
        }
        (ClutterKind::PipeRack, variant) => {
            // Cantilever uprights on feet, arms at three or four levels, pipes across the arms.
            let double = variant == "double";
            let spacing = if n > 1 {
                (spec.length_m - 1.2) / (n - 1) as f64
            } else {
                0.0
            };
            let y_post = if double { 0.0 } else { hw - 0.2 };
            let (y_lo, y_hi) = if double { (-hw, hw) } else { (-hw, y_post) };
            let levels = rng.random_range(3..5);
            for k in 0..n {
                let x = -hl + 0.6 + k as f64 * spacing;
                o.cuboid(
                    [x - 0.08, -hw, 0.0],
                    [x + 0.08, hw, 0.12],
                    Material::PaintedMetal,
                );
                o.cuboid(
                    [x - 0.075, y_post - 0.075, 0.12],
                    [x + 0.075, y_post + 0.075, h],
                    Material::PaintedMetal,
                );
                for l in 0..levels {
                    let z = 0.5 + (h - 0.7) * l as f64 / (levels - 1) as f64;
                    o.cuboid(
                        [x - 0.04, y_lo, z - 0.08],
                        [x + 0.04, y_hi, z],
                        Material::PaintedMetal,
                    );
                }
            }
            for l in 0..levels {
                let z = 0.5 + (h - 0.7) * l as f64 / (levels - 1) as f64;
                let mut y = y_lo + 0.05;
                while y < y_hi - 0.1 {
                    let r = [0.02415, 0.03, 0.045, 0.06, 0.08][rng.random_range(0..5)];
                    let clear_of_post = !double || (y + r).abs() > r + 0.09;
                    if rng.random_bool(0.8) && clear_of_post {
                        o.tube([-hl, y + r, z + r], [hl, y + r, z + r], r, Material::Steel);
                    }
                    y += 2.0 * r + 0.02;
                }
            }
        }
        (ClutterKind::Fence, _) => {
            for k in 0..=n {
                // Feet at every joint, across the line.
                let x = (-hl + k as f64 * 3.5).clamp(-hl + 0.1, hl - 0.1);
                o.cuboid(
                    [x - 0.1, -hw + 0.03, 0.0],
                    [x + 0.1, hw - 0.03, 0.14],
                    Material::Concrete,
                );
            }
            for k in 0..n {
                let x0 = -hl + k as f64 * 3.5;
                let (a, b) = (x0 + 0.03, x0 + 3.47);
                for x in [a, b] {
                    o.tube([x, 0.0, 0.1], [x, 0.0, 2.0], 0.02, Material::Steel);
                }
                for z in [0.12, 1.98] {
                    o.tube([a, 0.0, z], [b, 0.0, z], 0.02, Material::Steel);
                }
                o.cuboid([a, -0.002, 0.12], [b, 0.002, 1.98], Material::Netting);
            }
        }
        (ClutterKind::Hoarding, _) => {
            o.cuboid([-hl, -hw, 0.0], [hl, -hw + 0.018, h], Material::Timber);
            for k in 0..=n {
                let x = (-hl + k as f64 * 2.44).clamp(-hl + 0.05, hl - 0.05);
                o.cuboid(
                    [x - 0.05, -hw + 0.018, 0.0],
                    [x + 0.05, -hw + 0.118, h - 0.1],
                    Material::Timber,
                );
                o.tube(
                    [x, -hw + 0.12, 1.8],
                    [x, hw - 0.05, 0.0],
                    0.04,
                    Material::Timber,
                );
            }
        }
        (ClutterKind::Vehicle, "van") => {
            o.cuboid([-hl, -hw, 0.35], [hl - 1.6, hw, h], Material::PaintedMetal);
            o.cuboid(
                [hl - 1.6, -hw, 0.35],
                [hl, hw, h - 0.5],
                Material::PaintedMetal,
            );
            wheels(&mut o, [-hl + 0.9, hl - 0.9], hw);
        }
        (ClutterKind::Vehicle, _) => {
            o.cuboid([hl - 2.2, -hw, 0.6], [hl, hw, h], Material::PaintedMetal);
            o.cuboid([-hl, -hw, 0.8], [hl - 2.3, hw, 1.2], Material::PaintedMetal);
            // A load of tube bundles or a pallet on the bed.
            if rng.random_bool(0.5) {
                for k in 0..12 {
                    let y = -0.3 + k as f64 * 0.05;
                    o.tube(
                        [-hl + 0.2, y, 1.225],
                        [hl - 2.6, y, 1.225],
                        0.02415,
                        Material::Steel,
                    );
                }
            } else {
                o.cuboid(
                    [-hl + 0.5, -0.6, 1.2],
                    [-hl + 1.7, 0.6, 2.2],
                    Material::Concrete,
                );
            }
            wheels(&mut o, [-hl + 1.2, -hl + 2.4, hl - 1.2], hw);
        }
        (ClutterKind::Tree, _) => {
            let crown = hl;
            let trunk_top = h - 1.6 * crown;
            o.tube(
                [0.0, 0.0, 0.0],
                [0.0, 0.0, trunk_top + 0.5 * crown],
                rng.random_range(0.1..0.25),
                Material::Timber,
            );
            o.sphere(
                [0.0, 0.0, trunk_top + 0.8 * crown],
                0.8 * crown,
                Material::Vegetation,
            );
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let off = 0.3 * crown;
            o.sphere(
                [off * a.cos(), off * a.sin(), trunk_top + 0.9 * crown],
                0.65 * crown,
                Material::Vegetation,
            );
        }
        (ClutterKind::Pole, variant) => {
            let (r, material) = if variant == "lamp" {
                (0.08, Material::Steel)
            } else {
                (0.14, Material::Timber)
            };
            o.tube([0.0, 0.0, 0.0], [0.0, 0.0, h], r, material);
            if variant == "lamp" {
                o.cuboid(
                    [0.0, -0.1, h - 0.25],
                    [hl, 0.1, h - 0.1],
                    Material::PaintedMetal,
                );
            } else {
                o.cuboid([-hl, -0.05, h - 0.8], [hl, 0.05, h - 0.7], Material::Timber);
            }
        }
        (ClutterKind::Person, _) => {
            let head = 0.11;
            let body_top = h - 2.0 * head - 0.03;
            o.tube(
                [0.0, -0.09, 0.0],
                [0.0, -0.09, body_top * 0.5],
                0.07,
                Material::Fabric,
            );
            o.tube(
                [0.0, 0.09, 0.0],
                [0.0, 0.09, body_top * 0.5],
                0.07,
                Material::Fabric,
            );
            o.tube(
                [0.0, 0.0, body_top * 0.5],
                [0.0, 0.0, body_top],
                0.19,
                Material::Fabric,
            );
            o.sphere([0.0, 0.0, h - head], head, Material::Fabric);
        }
    }
    ClutterTruth {
        object_id: id,
        class: spec.kind.class(),
        kind: spec.kind.name().to_string(),
        variant: spec.variant.to_string(),
        footprint: spec.footprint(),
        base_height_m: base,
        height_m: h,
    }
}

fn wheels(o: &mut Local, axles: impl IntoIterator<Item = f64>, hw: f64) {
    for x in axles {
        for side in [-1.0, 1.0] {
            let y = side * (hw - 0.15);
            o.tube(
                [x, y - 0.13, 0.4],
                [x, y + 0.13, 0.4],
                0.4,
                Material::Plastic,
            );
        }
    }
}

#[cfg(test)]
mod tests;
