//! Comparisons between trajectories: path deviation at equal phase, and a reproduction's error
//! against the demonstration it came from.

use bilbo_config::JOINTS;
use bilbo_trajectory::{DT, JointDemo, Joints};

/// Max |a − b| per joint where `a` and `b` are sampled at phases `pa`, `pb` (both monotone, in
/// the same direction); `b` is interpolated linearly at each phase of `a`, clamped to its range.
pub fn deviation_at_equal_phase(a: &[Joints], pa: &[f64], b: &[Joints], pb: &[f64]) -> Joints {
    let mut out: Joints = [0.0; JOINTS];
    if b.is_empty() || pb.len() != b.len() || pa.len() != a.len() {
        return [f64::NAN; JOINTS];
    }
    let decreasing = pb.first() > pb.last();
    // Phases of `a` are monotone too, so one forward cursor over `b` suffices.
    let mut i = 0;
    for (k, &phase) in pa.iter().enumerate() {
        let ahead = |x: f64| if decreasing { x > phase } else { x < phase };
        while i + 1 < pb.len() && ahead(pb[i + 1]) {
            i += 1;
        }
        let y = if i + 1 >= pb.len() || !ahead(pb[i]) {
            b[i]
        } else {
            let span = pb[i + 1] - pb[i];
            let w = if span != 0.0 {
                (phase - pb[i]) / span
            } else {
                0.0
            };
            let w = w.clamp(0.0, 1.0);
            std::array::from_fn(|j| b[i][j] + w * (b[i + 1][j] - b[i][j]))
        };
        for j in 0..JOINTS {
            out[j] = out[j].max((a[k][j] - y[j]).abs());
        }
    }
    out
}

/// RMSE per joint of a 1 kHz reproduction against the demonstration, at the demonstration's
/// sample times (the reproduction interpolated linearly; samples past its end are skipped).
pub fn rmse_vs_demo(reproduction: &[Joints], demo: &JointDemo) -> Joints {
    let mut sum = [0.0; JOINTS];
    let mut count = 0usize;
    for (k, target) in demo.positions.iter().enumerate() {
        let t = k as f64 / demo.rate_hz;
        let p = t / DT;
        let i = p.floor() as usize;
        if i + 1 >= reproduction.len() {
            if i < reproduction.len() && (p - i as f64).abs() < 1e-9 {
                // exactly the last sample
            } else {
                continue;
            }
        }
        let w = p - i as f64;
        for j in 0..JOINTS {
            let y = if i + 1 < reproduction.len() {
                reproduction[i][j] * (1.0 - w) + reproduction[i + 1][j] * w
            } else {
                reproduction[i][j]
            };
            sum[j] += (y - target[j]).powi(2);
        }
        count += 1;
    }
    if count == 0 {
        return [f64::NAN; JOINTS];
    }
    sum.map(|s| (s / count as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_paths_at_different_speeds_have_zero_deviation() {
        let path = |s: f64| -> Joints { std::array::from_fn(|j| (s * (j + 1) as f64).sin()) };
        let pa: Vec<f64> = (0..=100).map(|k| 1.0 - k as f64 / 100.0).collect();
        let pb: Vec<f64> = (0..=1000).map(|k| 1.0 - k as f64 / 1000.0).collect();
        let a: Vec<Joints> = pa.iter().map(|&s| path(s)).collect();
        let b: Vec<Joints> = pb.iter().map(|&s| path(s)).collect();
        let d = deviation_at_equal_phase(&a, &pa, &b, &pb);
        assert!(d.iter().all(|v| *v < 5e-5), "{d:?}");
        let shifted: Vec<Joints> = a.iter().map(|r| r.map(|v| v + 0.1)).collect();
        let d = deviation_at_equal_phase(&shifted, &pa, &b, &pb);
        assert!(d.iter().all(|v| (*v - 0.1).abs() < 5e-5), "{d:?}");
    }

    #[test]
    fn rmse_of_an_exact_reproduction_is_zero() {
        let f = |t: f64| -> Joints { std::array::from_fn(|j| t * j as f64) };
        let demo = JointDemo::new(120.0, (0..=120).map(|k| f(k as f64 / 120.0)).collect()).unwrap();
        let repro: Vec<Joints> = (0..=1000).map(|k| f(k as f64 * DT)).collect();
        let r = rmse_vs_demo(&repro, &demo);
        assert!(r.iter().all(|v| *v < 1e-12), "{r:?}");
    }
}
