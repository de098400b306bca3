//! One module per subcommand: arguments → library calls → printed report.

pub mod bench;
pub mod calibrate;
pub mod calibration;
pub mod demo;
pub mod eval;
pub mod hull;
pub mod learn;
pub mod recognize;
pub mod silhouettes;
pub mod suite;
pub mod synth;
pub mod track;
