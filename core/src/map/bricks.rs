//! The voxel index: which store index a voxel has, through a hash of 4 x 4 x 4-voxel bricks.
//!
//! Owns [`VoxelIndex`]. Why bricks and not one hash entry per voxel: a scan's consecutive points
//! (neighbouring columns of a ring) mostly land in the same 20 cm brick, so a one-entry cache of
//! the last brick skips most hash lookups, and the hash holds ~10x fewer entries, so it stays
//! in cache longer and its growth (a rehash of every entry) costs ~10x less on the scan where
//! it happens. Measured in `benches/bev.rs` (BENCHMARKS.md, "BEV projection").

use std::collections::HashMap;

use super::hash::GridBuildHasher;
use super::voxel::VoxelKey;

/// Voxels along a brick's side, as a shift: 4.
const BRICK_SHIFT: i32 = 2;
const BRICK_MASK: i32 = (1 << BRICK_SHIFT) - 1;
const BRICK_VOXELS: usize = 1 << (3 * BRICK_SHIFT);

/// Brick coordinates: voxel coordinates shifted right (floor division, also for negatives).
type BrickKey = (i32, i32, i32);

#[inline]
fn split(key: &VoxelKey) -> (BrickKey, usize) {
    let brick = (
        key.x >> BRICK_SHIFT,
        key.y >> BRICK_SHIFT,
        key.z >> BRICK_SHIFT,
    );
    let local = (key.x & BRICK_MASK)
        | ((key.y & BRICK_MASK) << BRICK_SHIFT)
        | ((key.z & BRICK_MASK) << (2 * BRICK_SHIFT));
    (brick, local as usize)
}

/// Voxel key -> store index (a `u32` below `u32::MAX`), through a hash of 4 x 4 x 4-voxel
/// bricks (see the module doc).
#[derive(Debug, Clone, Default)]
pub struct VoxelIndex {
    slots: HashMap<BrickKey, u32, GridBuildHasher>,
    /// Per brick, store index + 1 of each voxel (0: the voxel is empty).
    bricks: Vec<[u32; BRICK_VOXELS]>,
    last: Option<(BrickKey, u32)>,
}

impl VoxelIndex {
    /// The index of a voxel, and whether it is new: a new voxel gets `new_index()` (which must
    /// be below `u32::MAX`).
    #[inline]
    pub fn get_or_insert_with(
        &mut self,
        key: &VoxelKey,
        new_index: impl FnOnce() -> u32,
    ) -> (u32, bool) {
        let slot = self.slot_mut(key);
        if *slot == 0 {
            let index = new_index();
            *slot = index.saturating_add(1);
            (index, true)
        } else {
            (*slot - 1, false)
        }
    }

    /// The slot of a voxel (store index + 1, or 0 when empty), opening its brick if needed.
    #[inline]
    fn slot_mut(&mut self, key: &VoxelKey) -> &mut u32 {
        let (brick, local) = split(key);
        let b = match self.last {
            Some((k, b)) if k == brick => b,
            _ => {
                let next = self.bricks.len() as u32;
                let b = *self.slots.entry(brick).or_insert(next);
                if b == next {
                    self.bricks.push([0; BRICK_VOXELS]);
                }
                self.last = Some((brick, b));
                b
            }
        };
        &mut self.bricks[b as usize][local]
    }

    /// The store index of a voxel, if the map has it.
    pub fn get(&self, key: &VoxelKey) -> Option<u32> {
        let (brick, local) = split(key);
        let b = *self.slots.get(&brick)?;
        let slot = self.bricks.get(b as usize)?[local];
        slot.checked_sub(1)
    }

    /// Number of bricks opened (256 B each, plus their hash entry).
    pub fn bricks(&self) -> usize {
        self.bricks.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_voxels_fall_in_their_own_brick_cell() {
        let mut b = VoxelIndex::default();
        let keys = [
            VoxelKey { x: -1, y: 0, z: 0 },
            VoxelKey { x: 3, y: 0, z: 0 },
            VoxelKey {
                x: -4,
                y: -4,
                z: -4,
            },
            VoxelKey {
                x: -5,
                y: -4,
                z: -4,
            },
            VoxelKey { x: 0, y: 0, z: 0 },
        ];
        for (i, k) in keys.iter().enumerate() {
            assert_eq!(
                b.get_or_insert_with(k, || i as u32),
                (i as u32, true),
                "{k:?}"
            );
        }
        assert_eq!(b.get_or_insert_with(&keys[2], || 99), (2, false));
        for (i, k) in keys.iter().enumerate() {
            assert_eq!(b.get(k), Some(i as u32), "{k:?}");
        }
        assert_eq!(b.get(&VoxelKey { x: 1, y: 0, z: 0 }), None);
        assert_eq!(
            b.bricks(),
            4,
            "(3, 0, 0) and (0, 0, 0) share the brick (0, 0, 0)"
        );
    }
}
