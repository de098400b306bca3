//! The `voxtrack` command line: argument parsing only; the work is in the library.

fn main() {}
