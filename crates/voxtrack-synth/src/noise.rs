//! Seeded, counter-based randomness: hashes for per-pixel sensor noise and procedural textures.
//!
//! Every random number is a pure function of (seed, stream, index), so frames can be
//! rendered in any order, in parallel, and still be bit-identical for a seed.

/// Hash bits per Gaussian table index.
const GAUSSIAN_TABLE_BITS: u32 = 12;
/// Number of entries in the Gaussian table: 4096 `i16` (8 KB) stays in the L1 cache, and its
/// 1/4096 probability steps are far finer than the whole grey levels it outputs.
const GAUSSIAN_TABLE_LEN: usize = 1 << GAUSSIAN_TABLE_BITS;

/// SplitMix64 finaliser: a good 64-bit mixing function.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A 64-bit key for one random stream, from a seed and up to three stream coordinates.
pub fn stream_key(seed: u64, a: u64, b: u64, c: u64) -> u64 {
    mix64(mix64(mix64(seed ^ 0x5EED) ^ a) ^ b.rotate_left(21) ^ c.rotate_left(42))
}

/// Uniform in [0, 1) from a hash.
#[inline]
pub fn unit_from_hash(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Acklam's rational approximation of the standard normal quantile (relative error < 1.2e-9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] =
        [7.784_695_709_041_462e-3, 3.224_671_290_700_398e-1, 2.445_134_137_142_996, 3.754_408_661_907_416];
    const P_LOW: f64 = 0.02425;
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    if p < P_LOW {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - P_LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    }
}

/// Additive Gaussian sensor noise in 8-bit levels: a table of 4,096 equally likely values
/// (the normal quantiles at the bin centres, scaled by σ and rounded), indexed by hash bits.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseTable {
    offsets: Vec<i16>,
}

impl NoiseTable {
    /// A table for noise of standard deviation `sigma_levels` (8-bit grey levels; ≤ 0 gives none).
    pub fn new(sigma_levels: f64) -> Self {
        let sigma = if sigma_levels.is_finite() { sigma_levels.max(0.0) } else { 0.0 };
        let offsets = (0..GAUSSIAN_TABLE_LEN)
            .map(|k| {
                let p = (k as f64 + 0.5) / GAUSSIAN_TABLE_LEN as f64;
                (sigma * normal_quantile(p)).round().clamp(-255.0, 255.0) as i16
            })
            .collect();
        Self { offsets }
    }

    /// Three noise values (one per channel) for pixel `index` of the stream `key`.
    #[inline]
    pub fn rgb(&self, key: u64, index: u64) -> [i16; 3] {
        let h = mix64(key ^ index.wrapping_mul(0xD6E8_FEB8_6659_FD93));
        let mask = (GAUSSIAN_TABLE_LEN - 1) as u64;
        let b = GAUSSIAN_TABLE_BITS;
        [
            self.offsets[(h & mask) as usize],
            self.offsets[((h >> b) & mask) as usize],
            self.offsets[((h >> (2 * b)) & mask) as usize],
        ]
    }
}

/// Side of the noise texture, texels (a power of two).
pub const NOISE_FIELD_SIZE: usize = 1024;

/// Per-pixel sensor noise for whole images, cheaply: a seeded `NOISE_FIELD_SIZE²` texture of
/// independent Gaussian RGB values (from [`NoiseTable`]), read at a random offset per
/// (frame, camera) stream and wrapped. Within an image every pixel gets its own texel, so the
/// noise is independent across pixels and channels; two images use different offsets (20
/// random bits each), so a pixel's noise is independent from frame to frame. Values are
/// clamped to ±127 levels (σ up to about 40).
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseField {
    texels: Vec<[i8; 3]>,
}

impl NoiseField {
    /// The texture for noise of σ = `sigma_levels`, from `seed`.
    pub fn new(sigma_levels: f64, seed: u64) -> Self {
        let table = NoiseTable::new(sigma_levels);
        let key = stream_key(seed, 0x0015_E7E1, 0, 0);
        let texels = (0..NOISE_FIELD_SIZE * NOISE_FIELD_SIZE)
            .map(|i| table.rgb(key, i as u64).map(|v| v.clamp(-127, 127) as i8))
            .collect();
        Self { texels }
    }

    /// The texel offset (x, y) of a stream.
    pub fn offset(key: u64) -> (usize, usize) {
        let h = mix64(key);
        let m = (NOISE_FIELD_SIZE - 1) as u64;
        ((h & m) as usize, ((h >> 32) & m) as usize)
    }

    /// The row of texels that pixel row `y` reads at `offset` (index it with
    /// `(x + offset.0) & (NOISE_FIELD_SIZE - 1)`).
    #[inline]
    pub fn row(&self, y: usize, offset: (usize, usize)) -> &[[i8; 3]] {
        let r = (y + offset.1) & (NOISE_FIELD_SIZE - 1);
        &self.texels[r * NOISE_FIELD_SIZE..(r + 1) * NOISE_FIELD_SIZE]
    }
}

/// Smooth 2-D value noise in [0, 1) on a unit lattice (smoothstep-blended lattice hashes).
pub fn value_noise(key: u64, x: f64, y: f64) -> f64 {
    let (xf, yf) = (x.floor(), y.floor());
    let (ix, iy) = (xf as i64, yf as i64);
    let (tx, ty) = (x - xf, y - yf);
    let smooth = |t: f64| t * t * (3.0 - 2.0 * t);
    let lattice = |i: i64, j: i64| unit_from_hash(mix64(key ^ mix64(i as u64 ^ (j as u64).rotate_left(32))));
    let (sx, sy) = (smooth(tx), smooth(ty));
    let top = lattice(ix, iy) * (1.0 - sx) + lattice(ix + 1, iy) * sx;
    let bottom = lattice(ix, iy + 1) * (1.0 - sx) + lattice(ix + 1, iy + 1) * sx;
    top * (1.0 - sy) + bottom * sy
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_table_has_the_asked_spread() {
        let t = NoiseTable::new(3.0);
        let n = t.offsets.len() as f64;
        let mean = t.offsets.iter().map(|v| f64::from(*v)).sum::<f64>() / n;
        let var = t.offsets.iter().map(|v| (f64::from(*v) - mean).powi(2)).sum::<f64>() / n;
        assert!(mean.abs() < 1e-3);
        assert!((var.sqrt() - 3.0).abs() < 0.05, "{}", var.sqrt());
        assert!(NoiseTable::new(0.0).offsets.iter().all(|v| *v == 0));
    }

    #[test]
    fn noise_field_is_gaussian_and_offsets_differ() {
        let f = NoiseField::new(2.0, 3);
        let n = f.texels.len() as f64;
        let var = f.texels.iter().map(|t| f64::from(t[1]).powi(2)).sum::<f64>() / n;
        assert!((var.sqrt() - 2.0).abs() < 0.05, "{}", var.sqrt());
        // Neighbouring texels and channels are uncorrelated.
        let cov = f.texels.windows(2).map(|w| f64::from(w[0][0]) * f64::from(w[1][0])).sum::<f64>() / n;
        let cross = f.texels.iter().map(|t| f64::from(t[0]) * f64::from(t[2])).sum::<f64>() / n;
        assert!(cov.abs() < 0.02 * var && cross.abs() < 0.02 * var, "{cov} {cross}");
        let offsets: std::collections::HashSet<_> =
            (0..100).map(|k| NoiseField::offset(stream_key(1, 2, k, 0))).collect();
        assert_eq!(offsets.len(), 100);
        assert_eq!(f, NoiseField::new(2.0, 3));
    }

    #[test]
    fn quantile_is_symmetric_and_known() {
        assert!(normal_quantile(0.5).abs() < 1e-12);
        assert!((normal_quantile(0.975) - 1.959_963_985).abs() < 1e-7);
        assert!((normal_quantile(0.01) + normal_quantile(0.99)).abs() < 1e-9);
    }

    #[test]
    fn value_noise_is_deterministic_and_bounded() {
        for i in 0..100 {
            let (x, y) = (i as f64 * 0.37, i as f64 * -0.21);
            let v = value_noise(7, x, y);
            assert!((0.0..1.0).contains(&v));
            assert_eq!(v, value_noise(7, x, y));
        }
    }
}
