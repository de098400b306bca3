//! The `dataset.toml` manifest parser and its checks on arbitrary text.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use voxtrack_capture::Manifest;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = Manifest::from_str_at(text, Path::new("/nonexistent/dataset.toml"));
});
