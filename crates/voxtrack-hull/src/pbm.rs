//! Reading binary silhouettes from PBM files (Netpbm P1 ASCII and P4 raw).

use std::path::Path;

use voxtrack_core::Mask;

use crate::HullError;

/// Which PBM value is the silhouette. In PBM, 1 is black; silhouette files usually draw the
/// person white (0) on black, as dancer-8view does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PbmForeground {
    /// Pixels stored as 0 (white) are the silhouette.
    White,
    /// Pixels stored as 1 (black) are the silhouette.
    Black,
}

/// Reads a P1 or P4 PBM file into a mask (set = silhouette).
pub fn read_pbm_mask(path: &Path, foreground: PbmForeground) -> Result<Mask, HullError> {
    let bytes = std::fs::read(path).map_err(|source| HullError::Io { path: path.to_path_buf(), source })?;
    parse_pbm(&bytes, foreground).map_err(|reason| HullError::Pbm { path: path.to_path_buf(), reason })
}

/// Parses PBM bytes.
pub(crate) fn parse_pbm(bytes: &[u8], foreground: PbmForeground) -> Result<Mask, String> {
    let mut pos = 0;
    let token = |pos: &mut usize| -> Result<String, String> {
        loop {
            while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
                *pos += 1;
            }
            if *pos < bytes.len() && bytes[*pos] == b'#' {
                while *pos < bytes.len() && bytes[*pos] != b'\n' {
                    *pos += 1;
                }
                continue;
            }
            break;
        }
        let start = *pos;
        while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() && bytes[*pos] != b'#' {
            *pos += 1;
        }
        if start == *pos {
            return Err("unexpected end of header".into());
        }
        Ok(String::from_utf8_lossy(&bytes[start..*pos]).into_owned())
    };
    let magic = token(&mut pos)?;
    let width: usize = token(&mut pos)?.parse().map_err(|e| format!("width: {e}"))?;
    let height: usize = token(&mut pos)?.parse().map_err(|e| format!("height: {e}"))?;
    let set_value = foreground == PbmForeground::Black;
    let mut mask = Mask::new(width, height);
    match magic.as_str() {
        "P4" => {
            pos += 1; // exactly one whitespace byte ends the header
            let row_bytes = width.div_ceil(8);
            let need = row_bytes * height;
            let data = bytes.get(pos..pos + need).ok_or_else(|| {
                format!("raster has {} bytes, need {need}", bytes.len().saturating_sub(pos))
            })?;
            for y in 0..height {
                for x in 0..width {
                    let black = data[y * row_bytes + x / 8] >> (7 - x % 8) & 1 == 1;
                    if black == set_value {
                        mask.set(x, y, true);
                    }
                }
            }
        }
        "P1" => {
            let mut n = 0;
            for &b in &bytes[pos..] {
                let black = match b {
                    b'0' => false,
                    b'1' => true,
                    _ => continue,
                };
                if n >= width * height {
                    break;
                }
                if black == set_value {
                    mask.set(n % width, n / width, true);
                }
                n += 1;
            }
            if n < width * height {
                return Err(format!("{n} pixels, need {}", width * height));
            }
        }
        other => return Err(format!("magic {other:?} is not P1 or P4")),
    }
    Ok(mask)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn p1_and_p4_agree() {
        let p1 = b"P1\n# c\n10 2\n1 0 0 0 0 0 0 0 0 1\n0 1 0 0 0 0 0 0 1 0\n";
        let p4 = [b"P4\n10 2\n".as_slice(), &[0b1000_0000, 0b0100_0000, 0b0100_0000, 0b1000_0000]].concat();
        let a = parse_pbm(p1, PbmForeground::Black).unwrap();
        let b = parse_pbm(&p4, PbmForeground::Black).unwrap();
        assert_eq!(a, b);
        assert!(a.get(0, 0) && a.get(9, 0) && a.get(1, 1) && a.get(8, 1));
        assert_eq!(a.count_ones(), 4);
        let w = parse_pbm(p1, PbmForeground::White).unwrap();
        assert_eq!(w.count_ones(), 16);
        assert!(parse_pbm(b"P4\n10 2\n", PbmForeground::Black).is_err());
    }
}
