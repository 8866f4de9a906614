//! A fast hasher for small integer grid keys (voxels, ground cells, BEV tiles).
//!
//! Owns [`GridHasher`]: the multiply-rotate hash of rustc's `FxHasher`, which is a few
//! instructions per key where `std`'s SipHash (built against hash flooding, which map keys
//! computed from our own sensor do not need) costs several times that. Measured on a 100k-point
//! scan in `benches/bev.rs` (see BENCHMARKS.md, "BEV projection"); no dependency needed for it.

use std::hash::{BuildHasherDefault, Hasher};

/// FxHash-style hasher for integer keys. Not for keys an attacker chooses.
#[derive(Debug, Default, Clone, Copy)]
pub struct GridHasher(u64);

/// The `BuildHasher` of [`GridHasher`], for `HashMap::with_hasher`.
pub type GridBuildHasher = BuildHasherDefault<GridHasher>;

const K: u64 = 0xf135_7aea_2e62_a9c5;

impl GridHasher {
    #[inline]
    fn add(&mut self, word: u64) {
        self.0 = self.0.wrapping_add(word).wrapping_mul(K);
    }
}

impl Hasher for GridHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.add(u64::from_le_bytes(word));
        }
    }

    #[inline]
    fn write_u32(&mut self, v: u32) {
        self.add(u64::from(v));
    }

    #[inline]
    fn write_i32(&mut self, v: i32) {
        self.add(u64::from(v as u32));
    }

    #[inline]
    fn write_u64(&mut self, v: u64) {
        self.add(v);
    }

    #[inline]
    fn finish(&self) -> u64 {
        // The product's high bits are its best mixed; hashbrown takes the bucket from the low
        // bits and the tag from the top 7, so rotate the good bits into both (rustc-hash 2).
        self.0.rotate_left(26)
    }
}
