//! Synthetic multi-camera scenes rendered from motion capture, with ground truth.
