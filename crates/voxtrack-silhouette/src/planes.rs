//! RGB bytes into channel planes, 64 pixels (one mask word) at a time.
//!
//! The fast form loads 16 pixels as three 16-byte vectors, splits them into one vector
//! per channel with four rounds of SSE2 byte interleaving (`punpcklbw` / `punpckhqdq`,
//! 24 shuffles per 16 pixels) and widens each to two i16x8 (`punpck*bw` with zero).
//! [`deinterleave_plain`] is the plain loop, and a property test checks that the two
//! agree.

use wide::bytemuck::cast;
use wide::{i16x8, u8x16, u64x2};

/// Pixels per block: one mask word.
pub(crate) const LANES: usize = 64;
/// i16x8 vectors per block.
pub(crate) const VECS: usize = LANES / 8;

/// Channel planes of one block, each channel value in `0..=255` as an i16.
pub type Planes = [[i16x8; VECS]; 3];

/// `x`'s upper 8 bytes, in both halves (SSE2 `punpckhqdq x, x`).
#[inline(always)]
fn high_half(x: u8x16) -> u8x16 {
    let q: u64x2 = cast(x);
    cast(q.unpack_hi(q))
}

/// Bytes `[a0, b0, a1, b1, …, a7, b7]` (SSE2 `punpcklbw`).
#[inline(always)]
fn zip_low(a: u8x16, b: u8x16) -> u8x16 {
    u8x16::unpack_low(a, b)
}

/// 16 RGB pixels (48 bytes in three vectors) into one vector per channel: four rounds of
/// byte interleaving (the SSE2 form of OpenCV's `v_load_deinterleave` for 3 × u8, which
/// needs no `pshufb`). Each round maps byte `i` of the stream to a position that, after
/// four rounds, groups the bytes by `i mod 3`.
#[inline(always)]
fn split16(t0: u8x16, t1: u8x16, t2: u8x16) -> [u8x16; 3] {
    let round = |t0: u8x16, t1: u8x16, t2: u8x16| {
        [zip_low(t0, high_half(t1)), zip_low(high_half(t0), t2), zip_low(t1, high_half(t2))]
    };
    let [a, b, c] = round(t0, t1, t2);
    let [a, b, c] = round(a, b, c);
    let [a, b, c] = round(a, b, c);
    round(a, b, c)
}

/// The first `n ≤ 64` pixels of `rgb` into `planes` (lanes past `n` are zero). Uses the
/// fast form when `n` is 64 (and `rgb` holds the 192 bytes).
#[inline(always)]
pub fn deinterleave(rgb: &[u8], n: usize, planes: &mut Planes) {
    match rgb.first_chunk::<{ 3 * LANES }>() {
        Some(block) if n == LANES => {
            let (vectors, _) = block.as_chunks::<16>();
            for g in 0..LANES / 16 {
                let split = split16(
                    u8x16::new(vectors[3 * g]),
                    u8x16::new(vectors[3 * g + 1]),
                    u8x16::new(vectors[3 * g + 2]),
                );
                for c in 0..3 {
                    planes[c][2 * g] = i16x8::from_u8x16_low(split[c]);
                    planes[c][2 * g + 1] = i16x8::from_u8x16_high(split[c]);
                }
            }
        }
        _ => deinterleave_plain(rgb, n, planes),
    }
}

/// The plain loop: the first `n ≤ 64` pixels of `rgb` into `planes` (lanes past `n` zero).
pub fn deinterleave_plain(rgb: &[u8], n: usize, planes: &mut Planes) {
    let mut out = [[0i16; LANES]; 3];
    for (l, p) in rgb.chunks_exact(3).take(n.min(LANES)).enumerate() {
        for c in 0..3 {
            out[c][l] = i16::from(p[c]);
        }
    }
    for c in 0..3 {
        for v in 0..VECS {
            planes[c][v] = i16x8::new(std::array::from_fn(|l| out[c][8 * v + l]));
        }
    }
}

/// `(a·b) >> 16` (floor), as SSE2's `pmulhw`.
#[inline(always)]
pub(crate) fn mulhi(a: i16, b: i16) -> i16 {
    ((i32::from(a) * i32::from(b)) >> 16) as i16
}

/// `(a·b + 2^15) >> 16`: `a·b / 65536` rounded half up, from the high and low halves (the
/// plain twin of [`mul_round_v`], shared by both models' fixed-point paths).
#[inline(always)]
pub(crate) fn mul_round(a: i16, b: i16) -> i16 {
    mulhi(a, b).wrapping_add(((a.wrapping_mul(b) as u16) >> 15) as i16)
}

/// [`mul_round`] on 8 lanes (SSE2 `pmulhw` + `pmullw`).
#[inline(always)]
pub(crate) fn mul_round_v(a: wide::i16x8, b: wide::i16x8) -> wide::i16x8 {
    let low: wide::u16x8 = (a * b).cast_unsigned() >> 15;
    a.mul_keep_high(b) + low.cast_signed()
}
