//! Beam physics shared by the simulated range sensors (the OS1 LiDAR, the 2D laser): which
//! surface a beam returns from when porous materials let some beams through, Gaussian noise,
//! and the seeded random streams that make a sweep independent of how it is split.
//!
//! Owns no sensor and no world; `lidar` and `laser2d` use it.

use nalgebra::{Point3, Vector3};
use rand::Rng;
use rand_pcg::Pcg32;

use super::fan::{Fan, FanScratch};
use super::{RayCaster, RayHit};

/// Most porous layers one beam may cross (netting on both faces of a scaffold, a hedge behind
/// a fence); a beam still passing after that gives no return.
pub const MAX_PASS_THROUGH_LAYERS: usize = 8;

/// How far past a porous hit the beam is cast again (1 cm: beyond the sheet, before anything
/// a scanner could tell apart from it).
pub const PASS_THROUGH_STEP_M: f64 = 0.01;

/// SplitMix64's finaliser: a cheap, well-mixing bijection of u64.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A random stream for one (seed, a, b), e.g. (sensor seed, sweep index, column): the draws of
/// one column never depend on which other columns were simulated, or in which order.
pub fn stream_rng(seed: u64, a: u64, b: u64) -> Pcg32 {
    let state = splitmix64(seed ^ splitmix64(a ^ splitmix64(b ^ 0x5173_5ca4)));
    Pcg32::new(state, splitmix64(state))
}

/// Uniform in [0, 1) with 24 bits.
#[inline]
pub fn uniform_f32<R: Rng + ?Sized>(rng: &mut R) -> f32 {
    (rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Two independent standard normal draws (Box-Muller), from two 32-bit uniforms.
#[inline]
pub fn normal_pair<R: Rng + ?Sized>(rng: &mut R) -> (f64, f64) {
    let bits = rng.next_u64();
    // u1 in (0, 1] so that ln(u1) is finite; u2 in [0, 1).
    let u1 = ((bits >> 32) as f64 + 1.0) * (1.0 / 4_294_967_296.0);
    let u2 = (bits & 0xffff_ffff) as f64 * (1.0 / 4_294_967_296.0);
    let radius = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    (radius * c, radius * s)
}

/// An approximately standard normal draw, cheaply: the Irwin-Hall sum of four 16-bit
/// uniforms, centred and scaled (mean 0, variance 1, bounded to +-3.46). For noise whose tails
/// do not matter (shot noise of an intensity).
#[inline]
pub fn irwin_hall_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let bits = rng.next_u64();
    let sum = (bits & 0xffff) + ((bits >> 16) & 0xffff) + ((bits >> 32) & 0xffff) + (bits >> 48);
    (sum as f64 * (1.0 / 65_536.0) - 2.0) * 3f64.sqrt()
}

/// Standard normal draws by Marsaglia and Tsang's ziggurat (256 layers, the layer index and
/// the abscissa taken from separate bits, as Doornik recommends): about one 64-bit draw and a
/// table look-up per sample, several times cheaper than Box-Muller.
#[derive(Debug)]
pub struct Ziggurat {
    /// Layer edges, `x[0]` the base strip's virtual width, `x[1] = R`, ..., `x[256] = 0`.
    x: [f64; 257],
    /// `exp(-x^2 / 2)` at each edge.
    f: [f64; 257],
}

/// Start of the tail and area of each layer for 256 layers of the unnormalised normal density.
const ZIGGURAT_R: f64 = 3.654_152_885_361_009;
const ZIGGURAT_V: f64 = 0.004_928_673_233_99;

impl Ziggurat {
    /// The tables, built once.
    pub fn standard() -> &'static Ziggurat {
        static TABLES: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
        TABLES.get_or_init(|| {
            let pdf = |x: f64| (-0.5 * x * x).exp();
            let mut x = [0.0; 257];
            x[0] = ZIGGURAT_V / pdf(ZIGGURAT_R);
            x[1] = ZIGGURAT_R;
            for i in 1..256 {
                let next = pdf(x[i]) + ZIGGURAT_V / x[i];
                x[i + 1] = if next >= 1.0 {
                    0.0
                } else {
                    (-2.0 * next.ln()).sqrt()
                };
            }
            x[256] = 0.0;
            Ziggurat { x, f: x.map(pdf) }
        })
    }

    /// One standard normal draw.
    #[inline]
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        loop {
            let bits = rng.next_u64();
            let i = (bits & 0xff) as usize;
            // Uniform in (-1, 1) from the top 53 bits.
            let u = ((bits >> 11) as f64 + 0.5) * (2.0 / 9_007_199_254_740_992.0) - 1.0;
            let x = u * self.x[i];
            if x.abs() < self.x[i + 1] {
                return x;
            }
            if i == 0 {
                return self.tail(rng, u < 0.0);
            }
            let y = self.f[i + 1] + (self.f[i] - self.f[i + 1]) * uniform_open(rng);
            if y < (-0.5 * x * x).exp() {
                return x;
            }
        }
    }

    /// Marsaglia's tail beyond R.
    #[cold]
    fn tail<R: Rng + ?Sized>(&self, rng: &mut R, negative: bool) -> f64 {
        loop {
            let x = -uniform_open(rng).ln() / ZIGGURAT_R;
            let y = -uniform_open(rng).ln();
            if 2.0 * y >= x * x {
                let z = ZIGGURAT_R + x;
                return if negative { -z } else { z };
            }
        }
    }
}

/// Uniform in (0, 1) with 53 bits.
#[inline]
fn uniform_open<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / 9_007_199_254_740_992.0)
}

/// One standard normal draw.
#[inline]
pub fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    normal_pair(rng).0
}

/// The surface a beam returns from. A hit on a material with pass-through probability `p`
/// (netting, sheeting, vegetation, glass) lets the beam through with probability `p`; it is then
/// cast again from [`PASS_THROUGH_STEP_M`] beyond the hit with the range that remains. The
/// returned distance is from `origin`. Draws from `rng` only at porous hits.
#[inline]
pub fn cast_through<W: RayCaster + ?Sized, R: Rng + ?Sized>(
    world: &W,
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    max_range_m: f64,
    rng: &mut R,
) -> Option<RayHit> {
    pass_through(max_range_m, rng, |travelled_m, range_m| {
        let start = if travelled_m == 0.0 {
            *origin
        } else {
            origin + dir * travelled_m
        };
        world.cast_ray(&start, dir, range_m)
    })
}

/// [`cast_through`] for beam `beam` of a fan prepared with [`RayCaster::prepare_fan`].
#[inline]
pub fn cast_through_fan<W: RayCaster + ?Sized, R: Rng + ?Sized>(
    world: &W,
    fan: &Fan<'_>,
    scratch: &FanScratch,
    beam: usize,
    rng: &mut R,
) -> Option<RayHit> {
    pass_through(fan.max_range_m, rng, |travelled_m, range_m| {
        world.cast_fan_beam(fan, scratch, beam, travelled_m, range_m)
    })
}

/// The pass-through loop over `cast(travelled_m, range_m)`, a cast from `travelled_m` along the
/// beam within `range_m` of there.
#[inline]
fn pass_through<R, C>(max_range_m: f64, rng: &mut R, mut cast: C) -> Option<RayHit>
where
    R: Rng + ?Sized,
    C: FnMut(f64, f64) -> Option<RayHit>,
{
    let mut travelled_m = 0.0;
    for _ in 0..=MAX_PASS_THROUGH_LAYERS {
        let hit = cast(travelled_m, max_range_m - travelled_m)?;
        let p = hit.material.pass_through();
        if p > 0.0 && uniform_f32(rng) < p {
            travelled_m += hit.distance_m + PASS_THROUGH_STEP_M;
            if travelled_m >= max_range_m {
                return None;
            }
            continue;
        }
        return Some(RayHit {
            distance_m: travelled_m + hit.distance_m,
            ..hit
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_draws_have_unit_variance() {
        let mut rng = stream_rng(7, 0, 0);
        let n = 200_000;
        let (mut sum, mut sum_sq) = (0.0, 0.0);
        for _ in 0..n / 2 {
            let (a, b) = normal_pair(&mut rng);
            sum += a + b;
            sum_sq += a * a + b * b;
        }
        let mean = sum / n as f64;
        let var = sum_sq / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
        let draws: Vec<f64> = (0..n).map(|_| irwin_hall_normal(&mut rng)).collect();
        let mean = draws.iter().sum::<f64>() / n as f64;
        let var = draws.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.02,
            "Irwin-Hall {mean} {var}"
        );
    }

    #[test]
    fn ziggurat_draws_are_standard_normal_out_to_the_tails() {
        let zig = Ziggurat::standard();
        assert!(
            zig.x[255] > 0.0 && zig.x[255] < 0.3,
            "table closes near 0: {}",
            zig.x[255]
        );
        let mut rng = stream_rng(8, 0, 0);
        let n = 400_000;
        let draws: Vec<f64> = (0..n).map(|_| zig.sample(&mut rng)).collect();
        let mean = draws.iter().sum::<f64>() / n as f64;
        let var = draws.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.006 && (var - 1.0).abs() < 0.01,
            "{mean} {var}"
        );
        // P(|z| > 1) = 0.3173, P(|z| > 2) = 0.0455, P(|z| > 3) = 0.0027, P(|z| > 3.65) = 0.00026.
        for (k, p) in [
            (1.0, 0.3173),
            (2.0, 0.0455),
            (3.0, 0.0027),
            (ZIGGURAT_R, 0.000258),
        ] {
            let share = draws.iter().filter(|z| z.abs() > k).count() as f64 / n as f64;
            let sd = (p * (1.0 - p) / n as f64).sqrt();
            assert!(
                (share - p).abs() < 5.0 * sd,
                "P(|z| > {k}) = {share}, expected {p}"
            );
        }
    }

    #[test]
    fn streams_differ_by_every_key() {
        let first = |s, a, b| stream_rng(s, a, b).next_u64();
        let base = first(1, 2, 3);
        assert_ne!(base, first(2, 2, 3));
        assert_ne!(base, first(1, 3, 3));
        assert_ne!(base, first(1, 2, 4));
        assert_eq!(base, first(1, 2, 3));
    }
}
