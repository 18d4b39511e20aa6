//! Synthetic marker clouds shared by the tests.
#![allow(dead_code)]

/// A 10 cm rim ring of 16 markers (inside-rim markers 1.5 cm lower) above 6 bottom markers,
/// OptiTrack frame (Y up), as in the bilbo-metrics crate example; `scale` widens the ring so
/// that consecutive frames have different metrics.
pub fn round_rim(scale: f64) -> Vec<[f64; 3]> {
    let mut cloud = Vec::new();
    for i in 0..16 {
        let t = i as f64 * std::f64::consts::TAU / 16.0;
        cloud.push([0.1 * scale * t.sin(), 1.0, 0.1 * scale * t.cos()]);
        cloud.push([
            0.09 * scale * (t + 0.2).sin(),
            0.985,
            0.09 * scale * (t + 0.2).cos(),
        ]);
    }
    for i in 0..6 {
        let t = i as f64 * std::f64::consts::TAU / 6.0;
        cloud.push([0.04 * t.sin(), 0.75, 0.04 * t.cos()]);
    }
    cloud
}
