//! A flattened four-wide bounding volume hierarchy over the world's primitives.
//!
//! Why our own and not parry3d's: a 10 Hz OS1-128 needs >= 6.6 M rays/s on one core (5x real
//! time). parry3d's `Compound` of the same cylinders, boxes and balls (glam f32, its own BVH,
//! a shape-trait ray cast per leaf) cast the demo site's objects at 1.6 M rays/s, this tree at
//! 7.8 M rays/s (one OS1-128 sweep from the start, one core, release build). Here a binary tree is
//! built with the binned surface area heuristic (16 bins, leaves of at most 4), then collapsed
//! into nodes of four children whose bounds are stored lane by lane (f32, padded so rounding
//! never culls a true hit), so one node's four slab tests compile to packed SIMD. A lane packs
//! its child (node index, or first primitive and count) into one word; stack entries carry the
//! entry distance in their high bits, so children sort by distance as plain integers (a
//! five-exchange network). Traversal goes front to back, straight into the nearest child, and
//! drops a subtree once its entry lies beyond the nearest hit found. Primitives are reordered
//! into leaf order; their exact tests stay in f64 (`shapes`). The heightfield is not in the tree
//! (`ground` marches it on its own).
//!
//! Owns the build and the three queries: first hit along a ray, primitives whose bounds meet a
//! plane (a LiDAR column, see `fan`), and candidates overlapping a box.

use nalgebra::{Point3, Vector3};

use super::shapes::Aabb;

/// Padding of every node's bounds, metres: covers f32 rounding for sites within ~10 km.
const PAD_M: f32 = 2e-3;
const BINS: usize = 16;
const MAX_LEAF: usize = 4;
/// Entries of the traversal stack (each level of the tree adds at most three); a deeper tree
/// takes the slower path with a heap stack.
const STACK: usize = 32;
/// Leaves hold at most this many primitives (a lane packs the count in 4 bits).
const MAX_LEAF_COUNT: usize = 15;
/// Bounds of an unused child slot: far away, never entered.
const FAR: f32 = 1e30;

/// A binary node, during the build only.
#[derive(Debug, Clone, Copy)]
struct BinNode {
    bounds: Aabb,
    /// Interior: index of the left child (the right one follows). Leaf: first primitive.
    first: u32,
    /// 0 for an interior node, else the number of primitives in the leaf.
    count: u32,
}

/// Four children, bounds lane by lane.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(16))]
struct Node4 {
    /// `lo[axis][lane]`, `hi[axis][lane]`.
    lo: [[f32; 4]; 3],
    hi: [[f32; 4]; 3],
    /// Per lane `index << 4 | count`: an interior child (count 0) by node index, a leaf by its
    /// first primitive and count. An unused slot reads as an interior child whose bounds are
    /// never entered.
    meta: [u32; 4],
}

impl Node4 {
    const EMPTY: Node4 = Node4 {
        lo: [[FAR; 4]; 3],
        hi: [[FAR; 4]; 3],
        meta: [0; 4],
    };
}

/// A stack entry: entry distance bits above, lane meta below, so that entries sort by distance.
#[inline(always)]
fn entry(t: f32, meta: u32) -> u64 {
    ((t.to_bits() as u64) << 32) | meta as u64
}

/// Number of set bits of a 4-bit mask.
const POPCOUNT4: [u8; 16] = [0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4];

/// The tree. Primitive indices it reports refer to the order given by [`Bvh::order`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Bvh {
    nodes: Vec<Node4>,
    order: Vec<u32>,
    depth: usize,
}

/// A ray prepared for f32 slab tests.
struct SlabRay {
    origin: [f32; 3],
    inv_dir: [f32; 3],
}

#[inline(always)]
fn min(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

impl SlabRay {
    fn new(origin: &Point3<f64>, dir: &Vector3<f64>) -> SlabRay {
        let inv = |d: f64| {
            let d = if d.abs() < 1e-20 {
                1e-20_f64.copysign(d)
            } else {
                d
            };
            (1.0 / d) as f32
        };
        SlabRay {
            origin: [origin.x as f32, origin.y as f32, origin.z as f32],
            inv_dir: [inv(dir.x), inv(dir.y), inv(dir.z)],
        }
    }

    /// Entry distance into each child's box and the mask of the children entered before
    /// `t_max`. Written lane-wise without branches so that it compiles to packed SIMD.
    #[inline(always)]
    fn enter4(&self, node: &Node4, t_max: f32) -> ([f32; 4], u32) {
        let mut near = [0.0f32; 4];
        let mut far = [t_max; 4];
        for axis in 0..3 {
            let (o, inv) = (self.origin[axis], self.inv_dir[axis]);
            let (lo, hi) = (&node.lo[axis], &node.hi[axis]);
            for lane in 0..4 {
                let a = (lo[lane] - o) * inv;
                let b = (hi[lane] - o) * inv;
                near[lane] = max(near[lane], min(a, b));
                far[lane] = min(far[lane], max(a, b));
            }
        }
        let mut mask = 0u32;
        for lane in 0..4 {
            mask |= u32::from(near[lane] <= far[lane]) << lane;
        }
        (near, mask)
    }
}

struct BuildItem {
    bounds: Aabb,
    centroid: Point3<f64>,
    index: u32,
}

impl Bvh {
    /// Builds the tree over the given bounds (one per primitive). Lanes pack indices in 28
    /// bits: up to 268 million primitives.
    pub fn build(bounds: &[Aabb]) -> Bvh {
        debug_assert!(bounds.len() < 1 << 28, "too many primitives for the tree");
        let mut items: Vec<BuildItem> = bounds
            .iter()
            .enumerate()
            .map(|(i, b)| BuildItem {
                bounds: *b,
                centroid: b.center(),
                index: i as u32,
            })
            .collect();
        if items.is_empty() {
            return Bvh::default();
        }
        let mut binary = vec![BinNode {
            bounds: Aabb::EMPTY,
            first: 0,
            count: 0,
        }];
        let n = items.len();
        build_binary(&mut binary, 0, &mut items, 0, n);
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(binary.len() / 2 + 1),
            order: items.iter().map(|it| it.index).collect(),
            depth: 0,
        };
        if binary[0].count > 0 {
            // A single leaf: one node with one used lane.
            let mut root = Node4::EMPTY;
            set_lane(&mut root, 0, &binary[0]);
            root.meta[0] = binary[0].count;
            bvh.nodes.push(root);
            bvh.depth = 1;
        } else {
            bvh.depth = collapse(&binary, 0, &mut bvh.nodes, 1);
        }
        bvh
    }

    /// Primitive `i` of the tree's order is input primitive `order()[i]`.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Levels of four-wide nodes.
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// The nearest hit along the ray: `hit(i, t_best)` tests tree primitive `i` and returns its
    /// entry distance if nearer than `t_best`. Returns the nearest distance and primitive.
    #[inline]
    pub fn cast<F>(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        t_max: f64,
        mut hit: F,
    ) -> Option<(f64, u32)>
    where
        F: FnMut(u32, f64) -> Option<f64>,
    {
        if self.nodes.is_empty() {
            return None;
        }
        let ray = SlabRay::new(origin, dir);
        let mut best_t = t_max;
        let mut limit = t_max as f32 + PAD_M;
        let mut best: Option<u32> = None;
        let mut stack = [0u64; STACK];
        let mut heap: Vec<u64> = Vec::new();
        let deep = 3 * self.depth + 2 > STACK;
        let mut top = 0usize;
        // The entry to visit next without a trip through the stack: the root, then always the
        // nearest child entered.
        let mut next: Option<u64> = Some(0);
        loop {
            let e = if let Some(e) = next.take() {
                e
            } else if top > 0 {
                top -= 1;
                stack[top]
            } else if let Some(e) = heap.pop() {
                e
            } else {
                break;
            };
            if f32::from_bits((e >> 32) as u32) > limit {
                continue;
            }
            let (index, count) = ((e as u32) >> 4, (e as u32) & 15);
            if count > 0 {
                for p in index..index + count {
                    if let Some(t) = hit(p, best_t)
                        && t < best_t
                    {
                        best_t = t;
                        limit = t as f32 + PAD_M;
                        best = Some(p);
                    }
                }
                continue;
            }
            let node = &self.nodes[index as usize];
            let (t, mask) = ray.enter4(node, limit);
            match POPCOUNT4[mask as usize] {
                0 => {}
                1 => {
                    let lane = mask.trailing_zeros() as usize;
                    next = Some(entry(t[lane], node.meta[lane]));
                }
                n => {
                    // Missed lanes sort last as infinity; a five-exchange network, no branches.
                    let key = |lane: usize| {
                        let tl = if mask & (1 << lane) != 0 {
                            t[lane]
                        } else {
                            f32::INFINITY
                        };
                        entry(tl, node.meta[lane])
                    };
                    let mut keys = [key(0), key(1), key(2), key(3)];
                    for (a, b) in [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)] {
                        let (lo, hi) = (keys[a].min(keys[b]), keys[a].max(keys[b]));
                        keys[a] = lo;
                        keys[b] = hi;
                    }
                    // The farther ones wait on the stack, farthest deepest; the nearest is next.
                    for &key in keys[1..n as usize].iter().rev() {
                        if !deep && top < STACK {
                            stack[top] = key;
                            top += 1;
                        } else {
                            heap.push(key);
                        }
                    }
                    next = Some(keys[0]);
                }
            }
        }
        best.map(|p| (best_t, p))
    }

    /// Calls `visit(i)` for every tree primitive whose leaf bounds meet the plane through
    /// `origin` with unit `normal`, on the side where `(p - origin) . front >= 0`, within
    /// `range_m` of `origin` (a superset: bounds are padded and tests rounded outward). The four
    /// lanes of a node are tested together, written lane-wise so that it compiles to packed SIMD.
    pub fn visit_plane<F>(
        &self,
        origin: &Point3<f64>,
        normal: &Vector3<f64>,
        front: &Vector3<f64>,
        range_m: f64,
        mut visit: F,
    ) where
        F: FnMut(u32),
    {
        if self.nodes.is_empty() {
            return;
        }
        let o = [origin.x as f32, origin.y as f32, origin.z as f32];
        let n = [normal.x as f32, normal.y as f32, normal.z as f32];
        let f = [front.x as f32, front.y as f32, front.z as f32];
        let range_sq = (range_m as f32 + 1e-3) * (range_m as f32 + 1e-3);
        let mut stack = [0u32; STACK];
        let mut heap: Vec<u32> = Vec::new();
        let mut top = 1usize;
        loop {
            let index = if top > 0 {
                top -= 1;
                stack[top]
            } else if let Some(index) = heap.pop() {
                index
            } else {
                break;
            };
            let node = &self.nodes[index as usize];
            let (mut along_n, mut spread_n, mut along_f, mut spread_f, mut gap_sq) = (
                [0.0f32; 4],
                [0.0f32; 4],
                [0.0f32; 4],
                [0.0f32; 4],
                [0.0f32; 4],
            );
            for axis in 0..3 {
                let (lo, hi) = (&node.lo[axis], &node.hi[axis]);
                for lane in 0..4 {
                    let c = 0.5 * (lo[lane] + hi[lane]) - o[axis];
                    let e = 0.5 * (hi[lane] - lo[lane]);
                    along_n[lane] += n[axis] * c;
                    spread_n[lane] += n[axis].abs() * e;
                    along_f[lane] += f[axis] * c;
                    spread_f[lane] += f[axis].abs() * e;
                    let gap = max(c.abs() - e, 0.0);
                    gap_sq[lane] += gap * gap;
                }
            }
            for lane in 0..4 {
                let meets = along_n[lane].abs() <= spread_n[lane] + 1e-3
                    && along_f[lane] + spread_f[lane] >= -1e-3
                    && gap_sq[lane] <= range_sq
                    && node.lo[0][lane] != FAR;
                if !meets {
                    continue;
                }
                let (child, count) = (node.meta[lane] >> 4, node.meta[lane] & 15);
                if count > 0 {
                    (child..child + count).for_each(&mut visit);
                } else if top < STACK {
                    stack[top] = child;
                    top += 1;
                } else {
                    heap.push(child);
                }
            }
        }
    }

    /// Calls `visit(i)` for every tree primitive whose leaf bounds overlap `query`; stops early
    /// and returns what `visit` returns once it is `Some`.
    pub fn find_overlapping<T, F>(&self, query: &Aabb, mut visit: F) -> Option<T>
    where
        F: FnMut(u32) -> Option<T>,
    {
        if self.nodes.is_empty() {
            return None;
        }
        let q_lo = [0, 1, 2].map(|i| query.min[i] as f32);
        let q_hi = [0, 1, 2].map(|i| query.max[i] as f32);
        let mut stack = vec![0u32];
        while let Some(index) = stack.pop() {
            let node = &self.nodes[index as usize];
            for lane in 0..4 {
                let overlaps =
                    (0..3).all(|a| node.lo[a][lane] <= q_hi[a] && q_lo[a] <= node.hi[a][lane]);
                if !overlaps || node.lo[0][lane] == FAR {
                    continue;
                }
                let (index, count) = (node.meta[lane] >> 4, node.meta[lane] & 15);
                if count > 0 {
                    for p in index..index + count {
                        if let Some(found) = visit(p) {
                            return Some(found);
                        }
                    }
                } else {
                    stack.push(index);
                }
            }
        }
        None
    }
}

fn set_lane(node: &mut Node4, lane: usize, child: &BinNode) {
    for axis in 0..3 {
        node.lo[axis][lane] = child.bounds.min[axis] as f32 - PAD_M;
        node.hi[axis][lane] = child.bounds.max[axis] as f32 + PAD_M;
    }
}

/// Turns the binary subtree at `index` (interior) into four-wide nodes; returns its depth.
fn collapse(binary: &[BinNode], index: usize, out: &mut Vec<Node4>, depth: usize) -> usize {
    // Open the largest interior child until there are four.
    let first = binary[index].first as usize;
    let mut kids = vec![first, first + 1];
    while kids.len() < 4 {
        let widest = kids
            .iter()
            .enumerate()
            .filter(|(_, k)| binary[**k].count == 0)
            .max_by(|a, b| {
                binary[*a.1]
                    .bounds
                    .half_area()
                    .total_cmp(&binary[*b.1].bounds.half_area())
            });
        let Some((pos, &k)) = widest else { break };
        kids.remove(pos);
        let f = binary[k].first as usize;
        kids.extend([f, f + 1]);
    }
    let slot = out.len();
    out.push(Node4::EMPTY);
    let mut deepest = depth;
    for (lane, &k) in kids.iter().enumerate() {
        let mut node = out[slot];
        set_lane(&mut node, lane, &binary[k]);
        if binary[k].count > 0 {
            node.meta[lane] = binary[k].first << 4 | binary[k].count;
            out[slot] = node;
        } else {
            node.meta[lane] = (out.len() as u32) << 4;
            out[slot] = node;
            deepest = deepest.max(collapse(binary, k, out, depth + 1));
        }
    }
    deepest
}

fn build_binary(
    nodes: &mut Vec<BinNode>,
    node: usize,
    items: &mut [BuildItem],
    start: usize,
    end: usize,
) {
    let slice = &mut items[start..end];
    let bounds = slice
        .iter()
        .fold(Aabb::EMPTY, |acc, it| acc.union(&it.bounds));
    nodes[node].bounds = bounds;
    let mut split = if slice.len() > 1 {
        sah_split(slice, &bounds)
    } else {
        None
    };
    if split.is_none() && slice.len() > MAX_LEAF_COUNT {
        // Many primitives with one centroid: halve them as they come.
        split = Some(slice.len() / 2);
    }
    let Some(mid) = split else {
        nodes[node].first = start as u32;
        nodes[node].count = (end - start) as u32;
        return;
    };
    let left = nodes.len();
    nodes.push(BinNode {
        bounds: Aabb::EMPTY,
        first: 0,
        count: 0,
    });
    nodes.push(BinNode {
        bounds: Aabb::EMPTY,
        first: 0,
        count: 0,
    });
    nodes[node].first = left as u32;
    nodes[node].count = 0;
    build_binary(nodes, left, items, start, start + mid);
    build_binary(nodes, left + 1, items, start + mid, end);
}

/// Binned surface-area-heuristic split: reorders `items` and returns the split index, or `None`
/// when a leaf is cheaper.
fn sah_split(items: &mut [BuildItem], bounds: &Aabb) -> Option<usize> {
    let cb = items
        .iter()
        .fold(Aabb::EMPTY, |acc, it| acc.grow(&it.centroid));
    let extent = cb.max - cb.min;
    let mut best: Option<(f64, usize, usize)> = None; // cost, axis, bin
    for axis in 0..3 {
        if extent[axis] <= 1e-9 {
            continue;
        }
        let scale = BINS as f64 / extent[axis];
        let bin_of = |c: f64| (((c - cb.min[axis]) * scale) as usize).min(BINS - 1);
        let mut bin_bounds = [Aabb::EMPTY; BINS];
        let mut bin_count = [0usize; BINS];
        for it in items.iter() {
            let b = bin_of(it.centroid[axis]);
            bin_bounds[b] = bin_bounds[b].union(&it.bounds);
            bin_count[b] += 1;
        }
        let mut right_area = [0.0; BINS];
        let mut right_n = [0usize; BINS];
        let mut acc = Aabb::EMPTY;
        let mut acc_n = 0;
        for b in (1..BINS).rev() {
            acc = acc.union(&bin_bounds[b]);
            acc_n += bin_count[b];
            right_area[b] = acc.half_area();
            right_n[b] = acc_n;
        }
        let mut left = Aabb::EMPTY;
        let mut left_n = 0;
        for b in 0..BINS - 1 {
            left = left.union(&bin_bounds[b]);
            left_n += bin_count[b];
            let rn = right_n[b + 1];
            if left_n == 0 || rn == 0 {
                continue;
            }
            let cost = left.half_area() * left_n as f64 + right_area[b + 1] * rn as f64;
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, b));
            }
        }
    }
    // Traversal costs one unit, a primitive test one unit.
    let (cost, axis, bin) = best?;
    let split_cost = 1.0 + cost / bounds.half_area().max(1e-12);
    if items.len() <= MAX_LEAF && split_cost >= items.len() as f64 {
        return None;
    }
    let scale = BINS as f64 / extent[axis];
    let mut mid = 0;
    for i in 0..items.len() {
        let b = (((items[i].centroid[axis] - cb.min[axis]) * scale) as usize).min(BINS - 1);
        if b <= bin {
            items.swap(i, mid);
            mid += 1;
        }
    }
    (mid > 0 && mid < items.len()).then_some(mid)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box(x: f64, y: f64, z: f64) -> Aabb {
        Aabb {
            min: Point3::new(x, y, z),
            max: Point3::new(x + 1.0, y + 1.0, z + 1.0),
        }
    }

    #[test]
    fn the_nearest_of_many_boxes_along_a_ray_is_found() {
        let bounds: Vec<Aabb> = (0..200)
            .map(|i| unit_box(i as f64 * 2.0, 0.0, 0.0))
            .collect();
        let bvh = Bvh::build(&bounds);
        let order = bvh.order().to_vec();
        for (from, dir, nearest) in [(51.0, 1.0, 26), (51.0, -1.0, 25), (-5.0, 1.0, 0)] {
            let origin = Point3::new(from, 0.5, 0.5);
            let hit = bvh.cast(&origin, &Vector3::new(dir, 0.0, 0.0), 1000.0, |p, best| {
                let b = &bounds[order[p as usize] as usize];
                let t = if dir > 0.0 {
                    b.min.x - origin.x
                } else {
                    origin.x - b.max.x
                };
                (t >= 0.0 && t < best).then_some(t)
            });
            let (_, p) = hit.unwrap();
            assert_eq!(order[p as usize], nearest);
        }
        assert!(bvh.depth() < 10, "{}", bvh.depth());
    }

    #[test]
    fn a_single_primitive_is_found_and_missed() {
        let bounds = vec![unit_box(3.0, 0.0, 0.0)];
        let bvh = Bvh::build(&bounds);
        let hit = bvh.cast(&Point3::new(0.0, 0.5, 0.5), &Vector3::x(), 10.0, |_, _| {
            Some(3.0)
        });
        assert_eq!(hit, Some((3.0, 0)));
        assert!(
            bvh.cast(&Point3::new(0.0, 5.0, 0.5), &Vector3::x(), 10.0, |_, _| {
                Some(3.0)
            })
            .is_none()
        );
    }

    #[test]
    fn overlap_queries_report_only_nearby_boxes() {
        let bounds: Vec<Aabb> = (0..100)
            .map(|i| unit_box((i % 10) as f64 * 3.0, (i / 10) as f64 * 3.0, 0.0))
            .collect();
        let bvh = Bvh::build(&bounds);
        let mut seen = Vec::new();
        let q = Aabb {
            min: Point3::new(2.5, 2.5, 0.0),
            max: Point3::new(3.5, 3.5, 1.0),
        };
        bvh.find_overlapping::<(), _>(&q, |p| {
            seen.push(bvh.order()[p as usize]);
            None
        });
        assert_eq!(seen, vec![11]);
    }
}
