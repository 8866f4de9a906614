//! A simulated indoor building for seed 1's UGV: rooms off a corridor, doorways, and lab
//! clutter (shelves, benches and tables on legs, box stacks, pillars), generated from a seed.
//!
//! Owns [`IndoorConfig`], [`IndoorSite::generate`] and the building's truth ([`IndoorTruth`]:
//! rooms, doors and every obstacle's footprint with its height span), and the raster of the
//! true obstacles cut at a height ([`IndoorSite::occupied_cells`]) that map checks compare
//! with. The world is an ordinary [`Site`] (flat floor, boxes and cylinders, class
//! `Interior`), so the existing 2D laser, the UGV and [`super::Simulation`] work in it
//! unchanged. Where clutter may stand and what it is made of is `clutter`'s. Does not own the
//! sensors or the robot.
//!
//! Layout, in the map frame (metres): the corridor runs along x, centred on y = 0, from the
//! west wall's inner face at x = -`start_margin_m` (the robot starts at (0, 0) facing +x) to
//! the east wall; rooms of random widths line both sides, each with a door to the corridor and
//! sometimes one to its neighbour; one side may be a single lab hall with pillars. Placement
//! keeps the building passable and fully visible to a 2D laser: every clutter item either
//! stands flush against a wall (or in a corner) or leaves `passage_m` to walls and other items,
//! no item is inside a door's approach, and everything the robot's body could touch reaches up
//! through the laser's plane (boxes at least 0.6 m tall, tables on legs).
//!
//! Deterministic: one `rand_pcg` stream per seed; seeds from 10000 up are held out.

use nalgebra::{Point2, Point3, Vector3};
use rand::{Rng, RngExt};

use super::config::SiteConfig;
use super::ground::Ground;
use super::shapes::Shape;
use super::site::{Assembly, Site};
use super::truth::{GroundTruth, Region, StartTruth, TRUTH_FORMAT_VERSION};
use super::world::World;
use super::{Material, ObjectClass};

mod clutter;
use clutter::{place_corridor_boxes, place_item};

/// What an indoor building may look like. Ranges are `[min, max]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct IndoorConfig {
    /// Inner length along the corridor. 14-22 m: a university lab floor's wing.
    pub length_m: [f64; 2],
    /// Depth of the rooms on each side of the corridor. 3-5.5 m.
    pub room_depth_m: [f64; 2],
    /// Width of a room along the corridor. 3-6 m.
    pub room_width_m: [f64; 2],
    /// 1.6-2.2 m: an institutional corridor.
    pub corridor_width_m: [f64; 2],
    /// Clear door width. 1.1-1.4 m: double-leaf lab doors, wide enough for the UGV (0.7 m).
    pub door_width_m: [f64; 2],
    /// Free width kept between clutter items and between an item and a wall. 1.0 m: the UGV's
    /// 0.7 m body and a margin.
    pub passage_m: f64,
    /// Chance that a room gets a door to its neighbour as well.
    pub connecting_door_probability: f64,
    /// Chance that one side of the corridor is a single lab hall with pillars.
    pub lab_hall_probability: f64,
    /// Clutter items tried per square metre of room.
    pub clutter_per_m2: f64,
    /// The corridor's west end lies this far behind the start.
    pub start_margin_m: f64,
}

impl Default for IndoorConfig {
    fn default() -> Self {
        Self {
            length_m: [14.0, 22.0],
            room_depth_m: [3.0, 5.5],
            room_width_m: [3.0, 6.0],
            corridor_width_m: [1.6, 2.2],
            door_width_m: [1.1, 1.4],
            passage_m: 1.0,
            connecting_door_probability: 0.3,
            lab_hall_probability: 0.4,
            clutter_per_m2: 0.12,
            start_margin_m: 1.2,
        }
    }
}

impl IndoorConfig {
    /// A small building (one or two rooms a side) for fast tests.
    pub fn small() -> Self {
        Self {
            length_m: [7.0, 8.0],
            room_depth_m: [3.0, 3.5],
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<(), String> {
        let ranges = [
            ("length_m", self.length_m, 4.0),
            ("room_depth_m", self.room_depth_m, 2.0),
            ("room_width_m", self.room_width_m, 2.0),
            ("corridor_width_m", self.corridor_width_m, 1.0),
            ("door_width_m", self.door_width_m, 0.8),
        ];
        for (name, [lo, hi], least) in ranges {
            if !(lo.is_finite() && hi.is_finite() && lo >= least && hi >= lo) {
                return Err(format!(
                    "{name} = [{lo}, {hi}] (need {least} <= min <= max)"
                ));
            }
        }
        if self.door_width_m[1] + 0.6 > self.room_width_m[0] {
            return Err("door_width_m must leave 0.3 m on each side within room_width_m".into());
        }
        for (name, v) in [
            ("passage_m", self.passage_m),
            ("clutter_per_m2", self.clutter_per_m2),
            ("start_margin_m", self.start_margin_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} = {v}"));
            }
        }
        for (name, p) in [
            (
                "connecting_door_probability",
                self.connecting_door_probability,
            ),
            ("lab_hall_probability", self.lab_hall_probability),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("{name} = {p} (a probability)"));
            }
        }
        Ok(())
    }
}

/// An axis-aligned rectangle, map frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Rect {
    pub min_x_m: f64,
    pub min_y_m: f64,
    pub max_x_m: f64,
    pub max_y_m: f64,
}

impl Rect {
    pub fn new(x0: f64, y0: f64, x1: f64, y1: f64) -> Rect {
        Rect {
            min_x_m: x0.min(x1),
            min_y_m: y0.min(y1),
            max_x_m: x0.max(x1),
            max_y_m: y0.max(y1),
        }
    }

    pub fn area_m2(&self) -> f64 {
        (self.max_x_m - self.min_x_m) * (self.max_y_m - self.min_y_m)
    }

    /// Gap between two rectangles (0 when they touch or overlap).
    pub fn gap_m(&self, o: &Rect) -> f64 {
        let dx = (o.min_x_m - self.max_x_m)
            .max(self.min_x_m - o.max_x_m)
            .max(0.0);
        let dy = (o.min_y_m - self.max_y_m)
            .max(self.min_y_m - o.max_y_m)
            .max(0.0);
        dx.hypot(dy)
    }

    pub fn overlaps(&self, o: &Rect) -> bool {
        self.min_x_m < o.max_x_m
            && o.min_x_m < self.max_x_m
            && self.min_y_m < o.max_y_m
            && o.min_y_m < self.max_y_m
    }

    fn grown(&self, by: f64) -> Rect {
        Rect::new(
            self.min_x_m - by,
            self.min_y_m - by,
            self.max_x_m + by,
            self.max_y_m + by,
        )
    }
}

/// An obstacle's outline in plan view.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outline {
    Rect(Rect),
    Circle { x_m: f64, y_m: f64, radius_m: f64 },
}

impl Outline {
    fn bounds(&self) -> Rect {
        match *self {
            Outline::Rect(r) => r,
            Outline::Circle { x_m, y_m, radius_m } => Rect::new(
                x_m - radius_m,
                y_m - radius_m,
                x_m + radius_m,
                y_m + radius_m,
            ),
        }
    }

    /// Whether the outline overlaps the square cell `r`.
    fn overlaps_cell(&self, r: &Rect) -> bool {
        match *self {
            Outline::Rect(o) => o.overlaps(r),
            Outline::Circle { x_m, y_m, radius_m } => {
                let cx = x_m.clamp(r.min_x_m, r.max_x_m);
                let cy = y_m.clamp(r.min_y_m, r.max_y_m);
                (cx - x_m).hypot(cy - y_m) < radius_m
            }
        }
    }
}

/// What an obstacle is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    Wall,
    Shelf,
    BoxStack,
    TableLeg,
    TableTop,
    Pillar,
}

/// One solid of the building, as the truth knows it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Obstacle {
    pub kind: ObstacleKind,
    pub outline: Outline,
    pub bottom_m: f64,
    pub top_m: f64,
    pub object_id: u32,
}

/// A doorway: the gap in a wall, as a rectangle through the wall's thickness.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Door {
    pub gap: Rect,
    pub width_m: f64,
}

/// Everything the generator knows about the building.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IndoorTruth {
    /// Outer faces of the outer walls.
    pub footprint: Rect,
    pub corridor: Rect,
    /// Each room's free floor (inner wall faces).
    pub rooms: Vec<Rect>,
    pub doors: Vec<Door>,
    pub obstacles: Vec<Obstacle>,
}

/// A generated building: the world the simulator runs in and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct IndoorSite {
    pub site: Site,
    pub truth: IndoorTruth,
}

const WALL_HEIGHT_M: f64 = 2.6;
const OUTER_WALL_M: f64 = 0.25;
const INNER_WALL_M: f64 = 0.12;
/// A door's approach: kept free this deep on both sides of the wall.
const DOOR_APPROACH_M: f64 = 1.3;

/// Where things stand while the building is made.
struct Builder {
    asm: Assembly,
    obstacles: Vec<Obstacle>,
    wall_id: u32,
}

impl Builder {
    fn solid(
        &mut self,
        kind: ObstacleKind,
        r: Rect,
        bottom_m: f64,
        top_m: f64,
        id: u32,
        m: Material,
    ) {
        let center = Point3::new(
            0.5 * (r.min_x_m + r.max_x_m),
            0.5 * (r.min_y_m + r.max_y_m),
            0.5 * (bottom_m + top_m),
        );
        let half = Vector3::new(
            0.5 * (r.max_x_m - r.min_x_m),
            0.5 * (r.max_y_m - r.min_y_m),
            0.5 * (top_m - bottom_m),
        );
        self.asm.add(Shape::yaw_box(center, 0.0, half), m, id);
        self.obstacles.push(Obstacle {
            kind,
            outline: Outline::Rect(r),
            bottom_m,
            top_m,
            object_id: id,
        });
    }

    /// A wall along x (y0..y1 its thickness) from x0 to x1 with gaps (x spans).
    fn wall_x(&mut self, y0: f64, y1: f64, x0: f64, x1: f64, gaps: &[(f64, f64)]) {
        for (a, b) in solid_spans(x0, x1, gaps) {
            let id = self.wall_id;
            self.solid(
                ObstacleKind::Wall,
                Rect::new(a, y0, b, y1),
                0.0,
                WALL_HEIGHT_M,
                id,
                Material::Concrete,
            );
        }
    }

    /// A wall along y (x0..x1 its thickness) from y0 to y1 with gaps (y spans).
    fn wall_y(&mut self, x0: f64, x1: f64, y0: f64, y1: f64, gaps: &[(f64, f64)]) {
        for (a, b) in solid_spans(y0, y1, gaps) {
            let id = self.wall_id;
            self.solid(
                ObstacleKind::Wall,
                Rect::new(x0, a, x1, b),
                0.0,
                WALL_HEIGHT_M,
                id,
                Material::Concrete,
            );
        }
    }
}

/// The parts of [from, to] outside the gaps.
fn solid_spans(from: f64, to: f64, gaps: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut gaps = gaps.to_vec();
    gaps.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Vec::new();
    let mut at = from;
    for (a, b) in gaps {
        if a > at + 1e-9 {
            out.push((at, a.min(to)));
        }
        at = at.max(b);
    }
    if to > at + 1e-9 {
        out.push((at, to));
    }
    out
}

fn uniform<R: Rng>(rng: &mut R, [lo, hi]: [f64; 2]) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

/// Splits `len` into widths within `[lo, hi]` (the last absorbs the rest).
fn split<R: Rng>(rng: &mut R, len: f64, [lo, hi]: [f64; 2]) -> Vec<f64> {
    let mut out = Vec::new();
    let mut left = len;
    while left > hi {
        let w = uniform(rng, [lo, hi.min(left - lo).max(lo)]);
        out.push(w);
        left -= w;
    }
    match out.last_mut() {
        Some(last) if left < lo => *last += left,
        _ => out.push(left),
    }
    out
}

impl IndoorSite {
    /// The building of this seed. A config that does not validate is an error naming the field.
    pub fn generate(seed: u64, config: &IndoorConfig) -> Result<IndoorSite, String> {
        config
            .validate()
            .map_err(|e| format!("indoor config: {e}"))?;
        let mut rng = super::site::stream(seed, super::site::Stream::Layout);
        let mut asm = Assembly::new();
        let wall_id = asm.object(ObjectClass::Interior, None, None);
        let mut b = Builder {
            asm,
            obstacles: Vec::new(),
            wall_id,
        };
        let length = uniform(&mut rng, config.length_m);
        let cw = uniform(&mut rng, config.corridor_width_m);
        let (x0, x1) = (-config.start_margin_m, length - config.start_margin_m);
        let (c0, c1) = (-0.5 * cw, 0.5 * cw);
        let depth_s = uniform(&mut rng, config.room_depth_m);
        let depth_n = uniform(&mut rng, config.room_depth_m);
        let (y0, y1) = (c0 - INNER_WALL_M - depth_s, c1 + INNER_WALL_M + depth_n);
        let hall_side = rng
            .random_bool(config.lab_hall_probability)
            .then(|| rng.random_bool(0.5));

        let mut rooms = Vec::new();
        let mut doors = Vec::new();
        let mut corridor_gaps: [Vec<(f64, f64)>; 2] = [Vec::new(), Vec::new()];
        for (side, north) in [false, true].into_iter().enumerate() {
            let widths = if hall_side == Some(north) {
                vec![length]
            } else {
                split(&mut rng, length, config.room_width_m)
            };
            let (ry0, ry1) = if north {
                (c1 + INNER_WALL_M, y1)
            } else {
                (y0, c0 - INNER_WALL_M)
            };
            let mut x = x0;
            let mut prev_room: Option<usize> = None;
            for (k, w) in widths.iter().enumerate() {
                let last = k + 1 == widths.len();
                let (rx0, rx1) = (
                    if k == 0 { x } else { x + 0.5 * INNER_WALL_M },
                    if last {
                        x + w
                    } else {
                        x + w - 0.5 * INNER_WALL_M
                    },
                );
                let room = Rect::new(rx0, ry0, rx1, ry1);
                let room_id = rooms.len();
                rooms.push(room);
                // The door to the corridor; a hall gets two.
                let n_doors = if widths.len() == 1 { 2 } else { 1 };
                for d in 0..n_doors {
                    let dw = uniform(&mut rng, config.door_width_m);
                    let span = (rx1 - rx0) / n_doors as f64;
                    let lo = rx0 + d as f64 * span + 0.3 + 0.5 * dw;
                    let hi = rx0 + (d + 1) as f64 * span - 0.3 - 0.5 * dw;
                    let u = uniform(&mut rng, [lo, hi.max(lo)]);
                    corridor_gaps[side].push((u - 0.5 * dw, u + 0.5 * dw));
                    let (wy0, wy1) = if north {
                        (c1, c1 + INNER_WALL_M)
                    } else {
                        (c0 - INNER_WALL_M, c0)
                    };
                    let door = Door {
                        gap: Rect::new(u - 0.5 * dw, wy0, u + 0.5 * dw, wy1),
                        width_m: dw,
                    };
                    doors.push(door);
                }
                // The partition wall to the previous room, maybe with a door.
                if prev_room.is_some() {
                    let (wx0, wx1) = (x - 0.5 * INNER_WALL_M, x + 0.5 * INNER_WALL_M);
                    let mut gaps = Vec::new();
                    if rng.random_bool(config.connecting_door_probability) {
                        let dw = uniform(&mut rng, config.door_width_m);
                        let lo = ry0 + 0.3 + 0.5 * dw;
                        let hi = ry1 - 0.3 - 0.5 * dw;
                        if hi > lo {
                            let v = uniform(&mut rng, [lo, hi]);
                            gaps.push((v - 0.5 * dw, v + 0.5 * dw));
                            let door = Door {
                                gap: Rect::new(wx0, v - 0.5 * dw, wx1, v + 0.5 * dw),
                                width_m: dw,
                            };
                            doors.push(door);
                        }
                    }
                    b.wall_y(wx0, wx1, ry0, ry1, &gaps);
                }
                prev_room = Some(room_id);
                x += w;
            }
        }
        // Corridor walls and the outer shell.
        b.wall_x(c0 - INNER_WALL_M, c0, x0, x1, &corridor_gaps[0]);
        b.wall_x(c1, c1 + INNER_WALL_M, x0, x1, &corridor_gaps[1]);
        let t = OUTER_WALL_M;
        b.wall_x(y0 - t, y0, x0 - t, x1 + t, &[]);
        b.wall_x(y1, y1 + t, x0 - t, x1 + t, &[]);
        b.wall_y(x0 - t, x0, y0, y1, &[]);
        b.wall_y(x1, x1 + t, y0, y1, &[]);

        let corridor = Rect::new(x0, c0, x1, c1);
        // Clutter: rooms first, then the corridor.
        let mut placed: Vec<Rect> = Vec::new();
        let keep_out: Vec<Rect> = doors.iter().map(|d| d.gap.grown(DOOR_APPROACH_M)).collect();
        for room in &rooms {
            let is_hall =
                rooms.len() > 1 && room.max_x_m - room.min_x_m > config.room_width_m[1] + 1.0;
            let tries = (room.area_m2() * config.clutter_per_m2).round() as usize;
            for _ in 0..tries {
                place_item(
                    &mut rng,
                    &mut b,
                    room,
                    &keep_out,
                    &mut placed,
                    config.passage_m,
                    is_hall,
                );
            }
        }
        let corridor_keep_out: Vec<Rect> = doors
            .iter()
            .map(|d| d.gap.grown(DOOR_APPROACH_M))
            .chain(std::iter::once(Rect::new(x0, c0, 3.0, c1)))
            .collect();
        for _ in 0..(length / 5.0).round() as usize {
            place_corridor_boxes(
                &mut rng,
                &mut b,
                &corridor,
                &corridor_keep_out,
                &mut placed,
                config.passage_m,
            );
        }

        let footprint = Rect::new(x0 - t, y0 - t, x1 + t, y1 + t);
        let truth = IndoorTruth {
            footprint,
            corridor,
            rooms,
            doors,
            obstacles: b.obstacles,
        };
        let ground = Ground::flat(0.0);
        let mut ground_truth = GroundTruth {
            format_version: TRUTH_FORMAT_VERSION,
            generator_version: env!("CARGO_PKG_VERSION").to_string(),
            seed,
            region: Region {
                min_x_m: footprint.min_x_m,
                min_y_m: footprint.min_y_m,
                max_x_m: footprint.max_x_m,
                max_y_m: footprint.max_y_m,
            },
            start: StartTruth {
                x_m: 0.0,
                y_m: 0.0,
                yaw_rad: 0.0,
                clear_radius_m: 0.5 * cw,
            },
            scaffolds: Vec::new(),
            buildings: Vec::new(),
            clutter: Vec::new(),
        };
        ground_truth.round();
        let world = World::new(b.asm.primitives, ground);
        let site = Site {
            seed,
            config: SiteConfig::default(),
            objects: b.asm.objects,
            truth: ground_truth,
            world,
        };
        Ok(IndoorSite { site, truth })
    }

    /// Which cells of a grid (corner `origin`, `cols` x `rows` cells of `cell_m`, axis-aligned
    /// in the map frame) an obstacle overlaps at height `z_m` (row-major).
    pub fn occupied_cells(
        &self,
        z_m: f64,
        origin: Point2<f64>,
        cell_m: f64,
        cols: usize,
        rows: usize,
    ) -> Vec<bool> {
        let mut out = vec![false; cols * rows];
        for o in &self.truth.obstacles {
            if !(o.bottom_m <= z_m && z_m <= o.top_m) {
                continue;
            }
            let bb = o.outline.bounds();
            let c0 = ((bb.min_x_m - origin.x) / cell_m).floor().max(0.0) as usize;
            let r0 = ((bb.min_y_m - origin.y) / cell_m).floor().max(0.0) as usize;
            let c1 = (((bb.max_x_m - origin.x) / cell_m).ceil().max(0.0) as usize).min(cols);
            let r1 = (((bb.max_y_m - origin.y) / cell_m).ceil().max(0.0) as usize).min(rows);
            for r in r0..r1 {
                for c in c0..c1 {
                    let x = origin.x + c as f64 * cell_m;
                    let y = origin.y + r as f64 * cell_m;
                    if o.outline
                        .overlaps_cell(&Rect::new(x, y, x + cell_m, y + cell_m))
                    {
                        out[r * cols + c] = true;
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests;
