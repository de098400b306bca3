//! Cameras: pinhole model with OpenCV distortion, rigs, triangulation, calibration files.
