//! Clutter of the simulated building: where a shelf, bench, table or box stack may stand in a
//! room or along the corridor, and the solids that make it up.
//!
//! Owns the placement rule (flush against a wall or leaving `passage_m` all round, never in a
//! door's approach) and each item's build (tables on legs that reach the laser's plane). Does
//! not own the rooms or doors ([`super::IndoorSite::generate`]).

use nalgebra::Point3;
use rand::{Rng, RngExt};

use super::{Builder, Obstacle, ObstacleKind, Outline, Rect, WALL_HEIGHT_M};
use crate::sim::shapes::Shape;
use crate::sim::{Material, ObjectClass};

/// Tries one clutter item in a room; keeps it only where it leaves the room passable.
pub(super) fn place_item<R: Rng>(
    rng: &mut R,
    b: &mut Builder,
    room: &Rect,
    keep_out: &[Rect],
    placed: &mut Vec<Rect>,
    passage_m: f64,
    is_hall: bool,
) {
    let roll: f64 = rng.random_range(0.0..1.0);
    let (kind, free_standing) = match roll {
        r if r < 0.3 => (ObstacleKind::Shelf, false),
        r if r < 0.55 => (ObstacleKind::BoxStack, rng.random_bool(0.3)),
        r if r < 0.9 => (ObstacleKind::TableTop, rng.random_bool(0.5)),
        _ if is_hall => (ObstacleKind::Pillar, true),
        _ => (ObstacleKind::BoxStack, false),
    };
    let (along, across) = match kind {
        ObstacleKind::Shelf => (rng.random_range(0.8..2.0), rng.random_range(0.35..0.5)),
        ObstacleKind::BoxStack => {
            let s = rng.random_range(0.4..0.8);
            (s, s * rng.random_range(0.8..1.2))
        }
        ObstacleKind::TableTop => (rng.random_range(1.2..1.8), rng.random_range(0.6..0.8)),
        _ => {
            let d = 2.0 * rng.random_range(0.15..0.25);
            (d, d)
        }
    };
    let rect = if free_standing {
        let alongx = rng.random_bool(0.5);
        let (w, h) = if alongx {
            (along, across)
        } else {
            (across, along)
        };
        let (lo_x, hi_x) = (room.min_x_m + passage_m, room.max_x_m - passage_m - w);
        let (lo_y, hi_y) = (room.min_y_m + passage_m, room.max_y_m - passage_m - h);
        if hi_x <= lo_x || hi_y <= lo_y {
            return;
        }
        let (x, y) = (rng.random_range(lo_x..hi_x), rng.random_range(lo_y..hi_y));
        Rect::new(x, y, x + w, y + h)
    } else {
        // Flush against one wall; snapped into the corner when the gap would be too narrow.
        let wall = rng.random_range(0..4u32);
        let horizontal = wall < 2;
        let (w, h) = if horizontal {
            (along, across)
        } else {
            (across, along)
        };
        let span = if horizontal {
            (room.min_x_m, room.max_x_m - w)
        } else {
            (room.min_y_m, room.max_y_m - h)
        };
        if span.1 <= span.0 {
            return;
        }
        let mut u = rng.random_range(span.0..span.1);
        if u - span.0 < passage_m {
            u = span.0;
        }
        if span.1 - u < passage_m {
            u = span.1;
        }
        match wall {
            0 => Rect::new(u, room.min_y_m, u + w, room.min_y_m + h),
            1 => Rect::new(u, room.max_y_m - h, u + w, room.max_y_m),
            2 => Rect::new(room.min_x_m, u, room.min_x_m + w, u + h),
            _ => Rect::new(room.max_x_m - w, u, room.max_x_m, u + h),
        }
    };
    // Free standing: the passage to every wall (the placement range) and item; flush: to every
    // other item.
    if keep_out.iter().any(|k| k.overlaps(&rect)) {
        return;
    }
    if placed.iter().any(|p| p.gap_m(&rect) < passage_m) {
        return;
    }
    placed.push(rect);
    build_item(rng, b, kind, rect);
}

/// Box stacks flush against the corridor walls, away from doors and the start.
pub(super) fn place_corridor_boxes<R: Rng>(
    rng: &mut R,
    b: &mut Builder,
    corridor: &Rect,
    keep_out: &[Rect],
    placed: &mut Vec<Rect>,
    passage_m: f64,
) {
    let s = rng.random_range(0.4..0.6);
    let w = s * rng.random_range(1.0..2.0);
    let x = rng.random_range(corridor.min_x_m..(corridor.max_x_m - w));
    let rect = if rng.random_bool(0.5) {
        Rect::new(x, corridor.min_y_m, x + w, corridor.min_y_m + s)
    } else {
        Rect::new(x, corridor.max_y_m - s, x + w, corridor.max_y_m)
    };
    let width_left = corridor.max_y_m - corridor.min_y_m - s;
    if width_left < passage_m + 0.2
        || keep_out.iter().any(|k| k.overlaps(&rect))
        || placed.iter().any(|p| p.gap_m(&rect) < passage_m)
    {
        return;
    }
    placed.push(rect);
    build_item(rng, b, ObstacleKind::BoxStack, rect);
}

/// The solids of one item.
fn build_item<R: Rng>(rng: &mut R, b: &mut Builder, kind: ObstacleKind, r: Rect) {
    match kind {
        ObstacleKind::Shelf => {
            let id = b.asm.object(ObjectClass::Interior, None, None);
            let top = rng.random_range(1.8..2.1);
            b.solid(kind, r, 0.0, top, id, Material::PaintedMetal);
        }
        ObstacleKind::BoxStack => {
            let id = b.asm.object(ObjectClass::Interior, None, None);
            let top = rng.random_range(0.6..1.2);
            b.solid(kind, r, 0.0, top, id, Material::Timber);
        }
        ObstacleKind::TableTop => {
            let id = b.asm.object(ObjectClass::Interior, None, None);
            let top = rng.random_range(0.72..0.76);
            let leg = 0.05;
            b.solid(kind, r, top - 0.04, top, id, Material::Timber);
            let inset = 0.03;
            for (x, y) in [
                (r.min_x_m + inset, r.min_y_m + inset),
                (r.max_x_m - inset - leg, r.min_y_m + inset),
                (r.min_x_m + inset, r.max_y_m - inset - leg),
                (r.max_x_m - inset - leg, r.max_y_m - inset - leg),
            ] {
                b.solid(
                    ObstacleKind::TableLeg,
                    Rect::new(x, y, x + leg, y + leg),
                    0.0,
                    top - 0.04,
                    id,
                    Material::Steel,
                );
            }
        }
        ObstacleKind::Pillar | ObstacleKind::Wall | ObstacleKind::TableLeg => {
            let id = b.asm.object(ObjectClass::Interior, None, None);
            let radius_m = 0.5 * (r.max_x_m - r.min_x_m);
            let (x_m, y_m) = (0.5 * (r.min_x_m + r.max_x_m), 0.5 * (r.min_y_m + r.max_y_m));
            b.asm.add(
                Shape::tube(
                    Point3::new(x_m, y_m, 0.0),
                    Point3::new(x_m, y_m, WALL_HEIGHT_M),
                    radius_m,
                ),
                Material::Concrete,
                id,
            );
            b.obstacles.push(Obstacle {
                kind: ObstacleKind::Pillar,
                outline: Outline::Circle { x_m, y_m, radius_m },
                bottom_m: 0.0,
                top_m: WALL_HEIGHT_M,
                object_id: id,
            });
        }
    }
}
