//! Prints the `voxtrack bench` hull figures: `cargo run --release -p voxtrack-hull --example timings`.
#![allow(clippy::unwrap_used, clippy::expect_used)]
fn main() -> Result<(), voxtrack_hull::HullError> {
    let t = voxtrack_hull::bench::hull_timings(50)?;
    println!("{t:?}");
    Ok(())
}
