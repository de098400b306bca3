//! Camera ids, timestamps, images and frame sets.

use crate::CoreError;
use serde::{Deserialize, Serialize};

/// Index of a camera in its rig (0-based, in rig order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct CameraId(pub usize);

/// A moment of capture, in seconds from the start of the sequence.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
pub struct Timestamp {
    /// Seconds from the start of the sequence.
    pub secs: f64,
}

impl Timestamp {
    /// A timestamp at `secs` seconds.
    pub fn from_secs(secs: f64) -> Self {
        Self { secs }
    }
}

/// An 8-bit RGB image, row-major, 3 bytes per pixel, no padding.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    width: usize,
    height: usize,
    data: Vec<u8>,
}

impl RgbImage {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Self {
        Self { width, height, data: vec![0; width * height * 3] }
    }

    /// Wraps an existing buffer of `width * height * 3` bytes.
    pub fn from_raw(width: usize, height: usize, data: Vec<u8>) -> Result<Self, CoreError> {
        let expected = width * height * 3;
        if data.len() != expected {
            return Err(CoreError::BufferSize { width, height, expected, actual: data.len() });
        }
        Ok(Self { width, height, data })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The raw bytes, row-major RGB.
    pub fn as_raw(&self) -> &[u8] {
        &self.data
    }

    /// The raw bytes, mutable.
    pub fn as_raw_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// Consumes the image and returns its bytes.
    pub fn into_raw(self) -> Vec<u8> {
        self.data
    }

    /// The pixel at column `x`, row `y`, or `None` outside the image.
    pub fn get(&self, x: usize, y: usize) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y * self.width + x) * 3;
        Some([self.data[i], self.data[i + 1], self.data[i + 2]])
    }

    /// Sets the pixel at column `x`, row `y`; ignored outside the image.
    pub fn put(&mut self, x: usize, y: usize, rgb: [u8; 3]) {
        if x < self.width && y < self.height {
            let i = (y * self.width + x) * 3;
            self.data[i..i + 3].copy_from_slice(&rgb);
        }
    }
}

/// One image per camera, all taken at the same moment.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSet {
    /// Frame number in the sequence (0-based).
    pub index: usize,
    /// When the images were taken.
    pub timestamp: Timestamp,
    /// One image per camera, in rig order.
    pub images: Vec<RgbImage>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_raw_checks_size() {
        assert!(RgbImage::from_raw(2, 2, vec![0; 12]).is_ok());
        assert_eq!(
            RgbImage::from_raw(2, 2, vec![0; 11]),
            Err(CoreError::BufferSize { width: 2, height: 2, expected: 12, actual: 11 })
        );
    }

    #[test]
    fn get_put_round_trip() {
        let mut image = RgbImage::new(3, 2);
        image.put(2, 1, [1, 2, 3]);
        assert_eq!(image.get(2, 1), Some([1, 2, 3]));
        assert_eq!(image.get(3, 1), None);
    }
}
