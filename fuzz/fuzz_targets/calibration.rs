//! Every calibration importer (format detected from content, as `load_any` does) on arbitrary text.
#![no_main]

use libfuzzer_sys::fuzz_target;
use voxtrack_camera::calibration::{ImportOptions, rig_from_any_str};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let options = ImportOptions::default();
    // The file name steers format detection for extension-less formats; try the common ones.
    for file in ["calibration.toml", "config.xml", "camera.yml", "Calib.qca.txt", "P.txt"] {
        let _ = rig_from_any_str(text, file, &options);
    }
});
