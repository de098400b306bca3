//! Clean-up of given silhouettes before carving (thesis §4.1: "filters to remove the isolated
//! pixels and to fill the small gaps"), plain per-pixel code.
//!
//! The same operations and conventions as `voxtrack_silhouette::CleanupConfig` (which this
//! crate does not depend on, so that a hull build never waits on the silhouette stage):
//! 8-connectivity; square structuring elements `(2r+1) × (2r+1)`; dilation sees outside the
//! image as empty and erosion sees it as set; order isolated pixels → opening → closing →
//! components.

use voxtrack_core::Mask;

/// Settings of [`clean_mask`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaskCleanup {
    /// Clear set pixels with no set 8-neighbour.
    pub remove_isolated: bool,
    /// Radius of the opening, pixels (0: none): removes strands thinner than `2r + 1` and cuts
    /// them off the silhouette.
    pub opening_radius_px: usize,
    /// Radius of the closing, pixels (0: none): fills gaps narrower than `2r + 1`.
    pub closing_radius_px: usize,
    /// Drop 8-connected components smaller than this many pixels.
    pub min_component_area_px: usize,
    /// Drop components smaller than this fraction of the largest (0 keeps all).
    pub keep_fraction_of_largest: f64,
}

impl MaskCleanup {
    /// No clean-up.
    pub const NONE: MaskCleanup = MaskCleanup {
        remove_isolated: false,
        opening_radius_px: 0,
        closing_radius_px: 0,
        min_component_area_px: 0,
        keep_fraction_of_largest: 0.0,
    };
}

/// Pixels as bytes (0 / 1), row-major, for the morphology passes.
fn to_bytes(mask: &Mask) -> Vec<u8> {
    let (w, h) = (mask.width(), mask.height());
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            out[y * w + x] = u8::from(mask.get(x, y));
        }
    }
    out
}

fn to_mask(bytes: &[u8], w: usize, h: usize) -> Mask {
    Mask::from_fn(w, h, |x, y| bytes[y * w + x] != 0)
}

/// Square erosion (`dilate = false`) or dilation of radius `r`: a min / max over the window,
/// rows then columns. Outside the image counts as set for erosion, empty for dilation.
fn morph(src: &[u8], w: usize, h: usize, r: usize, dilate: bool) -> Vec<u8> {
    let outside = u8::from(!dilate);
    let pick = |a: u8, b: u8| if dilate { a.max(b) } else { a.min(b) };
    let mut rows = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut v = src[y * w + x];
            for d in 1..=r {
                let left = if x >= d { src[y * w + x - d] } else { outside };
                let right = if x + d < w { src[y * w + x + d] } else { outside };
                v = pick(v, pick(left, right));
            }
            rows[y * w + x] = v;
        }
    }
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut v = rows[y * w + x];
            for d in 1..=r {
                let up = if y >= d { rows[(y - d) * w + x] } else { outside };
                let down = if y + d < h { rows[(y + d) * w + x] } else { outside };
                v = pick(v, pick(up, down));
            }
            out[y * w + x] = v;
        }
    }
    out
}

/// 8-connected component labels (1-based; 0 = background) and each label's area.
fn components(px: &[u8], w: usize, h: usize) -> (Vec<u32>, Vec<usize>) {
    let mut label = vec![0u32; w * h];
    let mut area = vec![0usize];
    let mut stack = Vec::new();
    for start in 0..w * h {
        if px[start] == 0 || label[start] != 0 {
            continue;
        }
        let id = area.len() as u32;
        area.push(0);
        label[start] = id;
        stack.push(start);
        while let Some(p) = stack.pop() {
            area[id as usize] += 1;
            let (x, y) = (p % w, p / w);
            for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                for nx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                    let q = ny * w + nx;
                    if px[q] != 0 && label[q] == 0 {
                        label[q] = id;
                        stack.push(q);
                    }
                }
            }
        }
    }
    (label, area)
}

/// The cleaned silhouette (see the module docs for the order of the steps).
pub fn clean_mask(mask: &Mask, config: &MaskCleanup) -> Mask {
    let (w, h) = (mask.width(), mask.height());
    if w == 0 || h == 0 {
        return mask.clone();
    }
    let mut px = to_bytes(mask);
    if config.remove_isolated {
        let (label, area) = components(&px, w, h);
        for (p, l) in px.iter_mut().zip(&label) {
            if *l != 0 && area[*l as usize] == 1 {
                *p = 0;
            }
        }
    }
    if config.opening_radius_px > 0 {
        let r = config.opening_radius_px;
        px = morph(&morph(&px, w, h, r, false), w, h, r, true);
    }
    if config.closing_radius_px > 0 {
        let r = config.closing_radius_px;
        px = morph(&morph(&px, w, h, r, true), w, h, r, false);
    }
    if config.min_component_area_px > 0 || config.keep_fraction_of_largest > 0.0 {
        let (label, area) = components(&px, w, h);
        let largest = area.iter().copied().max().unwrap_or(0);
        let threshold = ((config.keep_fraction_of_largest * largest as f64).ceil() as usize)
            .max(config.min_component_area_px);
        for (p, l) in px.iter_mut().zip(&label) {
            if *l != 0 && area[*l as usize] < threshold {
                *p = 0;
            }
        }
    }
    to_mask(&px, w, h)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn draw(w: usize, h: usize, f: impl Fn(usize, usize) -> bool) -> Mask {
        Mask::from_fn(w, h, f)
    }

    /// A blob with a 2 px strand attached, a speck and an isolated pixel: the default dataset
    /// clean-up keeps the blob (filled), and drops the rest.
    #[test]
    fn strand_speck_and_isolated_pixel_go_blob_stays() {
        let blob =
            |x: usize, y: usize| (10..40).contains(&x) && (10..50).contains(&y) && !(x == 25 && y == 30);
        let strand = |x: usize, y: usize| (40..70).contains(&x) && (20..22).contains(&y);
        let speck = |x: usize, y: usize| (70..74).contains(&x) && (60..64).contains(&y);
        let lone = |x: usize, y: usize| x == 5 && y == 70;
        let m = draw(80, 80, |x, y| blob(x, y) || strand(x, y) || speck(x, y) || lone(x, y));
        let config = crate::dataset::GIVEN_SILHOUETTE_CLEANUP;
        let c = clean_mask(&m, &config);
        let expected = draw(80, 80, |x, y| (10..40).contains(&x) && (10..50).contains(&y));
        assert_eq!(c, expected);
        // Nothing to do: unchanged.
        assert_eq!(clean_mask(&m, &MaskCleanup::NONE), m);
    }

    /// A closing never removes pixels; an opening never adds any.
    #[test]
    fn closing_is_extensive_opening_anti_extensive() {
        let m = draw(37, 23, |x, y| (x * 7 + y * 13) % 5 < 2 || (x > 20 && y > 5));
        let close = MaskCleanup { closing_radius_px: 2, ..MaskCleanup::NONE };
        let open = MaskCleanup { opening_radius_px: 2, ..MaskCleanup::NONE };
        let (c, o) = (clean_mask(&m, &close), clean_mask(&m, &open));
        for y in 0..23 {
            for x in 0..37 {
                assert!(!m.get(x, y) || c.get(x, y));
                assert!(!o.get(x, y) || m.get(x, y));
            }
        }
        // A full image survives an opening (outside counts as set for the erosion).
        let full = draw(9, 9, |_, _| true);
        assert_eq!(clean_mask(&full, &open), full);
    }
}
