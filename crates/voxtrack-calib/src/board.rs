//! The checkerboard: its inner-corner grid and the board frame.

use nalgebra::Point3;
use serde::Serialize;

use crate::error::CalibError;

/// A checkerboard counted by its inner corners (OpenCV's convention: the 9×7-square board of
/// the utrecht data is 8×6).
///
/// Board frame: origin at the first inner corner, x along a row (`cols` corners), y along a
/// column (`rows` corners), z = x × y, metres. The detector orders corners so that z points
/// towards the camera (out of the printed face); corner `(col, row)` has index
/// `row * cols + col` and board coordinates `(col · square_m, row · square_m, 0)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Board {
    /// Inner corners along a row (the board's x).
    pub cols: usize,
    /// Inner corners along a column (the board's y).
    pub rows: usize,
    /// Side of one square, metres.
    pub square_m: f64,
}

/// Smallest inner-corner count along a side: the grid search needs a 3×3 seed.
pub const MIN_CORNERS_PER_SIDE: usize = 3;

impl Board {
    /// A board of `cols` × `rows` inner corners with squares of `square_m` metres.
    pub fn new(cols: usize, rows: usize, square_m: f64) -> Result<Self, CalibError> {
        for (field, n) in [("cols", cols), ("rows", rows)] {
            if n < MIN_CORNERS_PER_SIDE {
                return Err(CalibError::InvalidBoard {
                    field,
                    value: n.to_string(),
                    reason: "a board needs at least 3 inner corners per side",
                });
            }
        }
        if !(square_m.is_finite() && square_m > 0.0) {
            return Err(CalibError::InvalidBoard {
                field: "square_m",
                value: square_m.to_string(),
                reason: "the square size must be a positive number of metres",
            });
        }
        Ok(Self { cols, rows, square_m })
    }

    /// Parses `COLSxROWS` (`8x6`) with the square size in metres.
    pub fn parse(spec: &str, square_m: f64) -> Result<Self, CalibError> {
        let bad = || CalibError::InvalidBoard {
            field: "spec",
            value: spec.to_string(),
            reason: "expected COLSxROWS inner corners, like 8x6",
        };
        let lower = spec.trim().to_ascii_lowercase();
        let (c, r) = lower.split_once('x').ok_or_else(bad)?;
        let cols = c.trim().parse::<usize>().map_err(|_| bad())?;
        let rows = r.trim().parse::<usize>().map_err(|_| bad())?;
        Self::new(cols, rows, square_m)
    }

    /// Number of inner corners.
    pub fn corner_count(&self) -> usize {
        self.cols * self.rows
    }

    /// The inner corners in the board frame (z = 0), in corner-index order.
    pub fn object_points(&self) -> Vec<Point3<f64>> {
        let mut out = Vec::with_capacity(self.corner_count());
        for row in 0..self.rows {
            for col in 0..self.cols {
                out.push(Point3::new(col as f64 * self.square_m, row as f64 * self.square_m, 0.0));
            }
        }
        out
    }
}
