//! The clearance transform: for every cell, the distance to the nearest obstacle cell.
//!
//! Owns the exact Euclidean distance transform of Felzenszwalb and Huttenlocher (2012,
//! "Distance Transforms of Sampled Functions"): a 1D lower envelope of parabolas along every
//! column, then along every row, O(cells). Does not own what counts as an obstacle (the
//! traversability grid decides and hands in a mask).

/// A squared distance (cells squared) that stands for "no obstacle in this line": far beyond any
/// grid's squared diagonal, and small enough that f64 still resolves whole cells next to it.
const FAR: f64 = 1.0e12;

/// Distance (metres, between cell centres) from every cell of a `cols` x `rows` grid
/// (row-major) to the nearest cell where `is_source` holds; `f32::INFINITY` everywhere when no
/// cell is a source.
pub fn distance_transform_m(
    cols: usize,
    rows: usize,
    cell_m: f64,
    is_source: impl Fn(usize) -> bool,
) -> Vec<f32> {
    let n = cols * rows;
    let mut d2: Vec<f64> = (0..n)
        .map(|i| if is_source(i) { 0.0 } else { FAR })
        .collect();
    if !d2.contains(&0.0) {
        return vec![f32::INFINITY; n];
    }
    let len = cols.max(rows);
    let mut scratch = Scratch {
        f: vec![0.0; len],
        out: vec![0.0; len],
        v: vec![0; len],
        z: vec![0.0; len + 1],
    };
    // Columns first (stride `cols`), then rows (contiguous).
    for c in 0..cols {
        for r in 0..rows {
            scratch.f[r] = d2[r * cols + c];
        }
        scratch.transform_1d(rows);
        for r in 0..rows {
            d2[r * cols + c] = scratch.out[r];
        }
    }
    for r in 0..rows {
        let line = &mut d2[r * cols..(r + 1) * cols];
        scratch.f[..cols].copy_from_slice(line);
        scratch.transform_1d(cols);
        line.copy_from_slice(&scratch.out[..cols]);
    }
    d2.iter()
        .map(|&s| {
            if s >= FAR {
                f32::INFINITY
            } else {
                (s.sqrt() * cell_m) as f32
            }
        })
        .collect()
}

struct Scratch {
    f: Vec<f64>,
    out: Vec<f64>,
    v: Vec<usize>,
    z: Vec<f64>,
}

impl Scratch {
    /// `out[q] = min_p (q - p)^2 + f[p]` over the first `n` entries (FH, Algorithm 1).
    fn transform_1d(&mut self, n: usize) {
        let (f, v, z) = (&self.f, &mut self.v, &mut self.z);
        let mut k = 0usize;
        v[0] = 0;
        z[0] = f64::NEG_INFINITY;
        z[1] = f64::INFINITY;
        let sq = |q: usize| (q * q) as f64;
        for q in 1..n {
            // Where the parabola of q overtakes the rightmost one kept; z[0] = -inf stops the
            // walk back at the first.
            let mut s;
            loop {
                let p = v[k];
                s = ((f[q] + sq(q)) - (f[p] + sq(p))) / (2.0 * (q - p) as f64);
                if s <= z[k] {
                    k -= 1;
                } else {
                    break;
                }
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
        }
        k = 0;
        for q in 0..n {
            while z[k + 1] < q as f64 {
                k += 1;
            }
            let p = v[k];
            let d = q.abs_diff(p) as f64;
            self.out[q] = d * d + f[p];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_transform_matches_brute_force() {
        let (cols, rows) = (23, 17);
        let sources = [(3usize, 4usize), (20, 2), (11, 15), (0, 16)];
        let is_source = |i: usize| sources.contains(&(i % cols, i / cols));
        let d = distance_transform_m(cols, rows, 0.1, is_source);
        for r in 0..rows {
            for c in 0..cols {
                let brute = sources
                    .iter()
                    .map(|&(sc, sr)| {
                        let (dx, dy) = (c as f64 - sc as f64, r as f64 - sr as f64);
                        (dx * dx + dy * dy).sqrt() * 0.1
                    })
                    .fold(f64::INFINITY, f64::min);
                let got = f64::from(d[r * cols + c]);
                assert!((got - brute).abs() < 1e-5, "({c}, {r}): {got} vs {brute}");
            }
        }
    }

    #[test]
    fn no_source_means_infinite_clearance() {
        let d = distance_transform_m(4, 3, 0.1, |_| false);
        assert!(d.iter().all(|v| v.is_infinite()));
    }
}
