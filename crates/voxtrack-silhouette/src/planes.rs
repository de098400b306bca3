//! RGB bytes into channel planes, 64 pixels (one mask word) at a time.
//!
//! The fast form gathers eight pixels as eight little-endian u32 loads at a 3-byte stride
//! (each holds one pixel's R, G, B and the next byte), masks and shifts the channels out
//! in i32 lanes and packs them to i16 (SSE2 `packssdw`). It reads one byte past the 64th
//! pixel, so it is used only when that byte exists; [`deinterleave_plain`] is the plain
//! loop, and a property test checks that the two agree.

use wide::{i16x8, i32x8};

/// Pixels per block: one mask word.
pub(crate) const LANES: usize = 64;
/// i16x8 vectors per block.
pub(crate) const VECS: usize = LANES / 8;

/// Channel planes of one block, each channel value in `0..=255` as an i16.
pub type Planes = [[i16x8; VECS]; 3];

#[inline(always)]
fn load_u32(rgb: &[u8], at: usize) -> i32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&rgb[at..at + 4]);
    i32::from_le_bytes(b)
}

/// The first `n ≤ 64` pixels of `rgb` into `planes` (lanes past `n` are zero). Uses the
/// fast form when `rgb` holds at least `3·64 + 1` bytes.
#[inline(always)]
pub fn deinterleave(rgb: &[u8], n: usize, planes: &mut Planes) {
    if n == LANES && rgb.len() > 3 * LANES {
        let byte = i32x8::splat(0xFF);
        for v in 0..VECS {
            let base = 24 * v;
            let x = i32x8::new(std::array::from_fn(|l| load_u32(rgb, base + 3 * l)));
            planes[0][v] = i16x8::from_i32x8_saturate(x & byte);
            planes[1][v] = i16x8::from_i32x8_saturate((x >> 8) & byte);
            planes[2][v] = i16x8::from_i32x8_saturate((x >> 16) & byte);
        }
    } else {
        deinterleave_plain(rgb, n, planes);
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
