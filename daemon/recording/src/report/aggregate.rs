//! Several runs of the same kind as one line: padded to a common length with each run's final
//! value (the paper: "runs that needed less than 10 actions have the unused steps padded with
//! the final values in the figures"), then mean and spread per action index.

/// Mean and population standard deviation per index of several runs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeanSpread {
    /// Mean per index (`None` where no run has a value).
    pub mean: Vec<Option<f64>>,
    /// Standard deviation per index.
    pub std: Vec<Option<f64>>,
    /// Runs with a value per index.
    pub count: Vec<usize>,
}

impl MeanSpread {
    /// The band mean ± std.
    pub fn band(&self) -> Vec<Option<(f64, f64)>> {
        self.mean
            .iter()
            .zip(&self.std)
            .map(|(m, s)| match (m, s) {
                (Some(m), Some(s)) => Some((m - s, m + s)),
                _ => None,
            })
            .collect()
    }
}

/// `run` extended to `len` with its last defined value (a run with no value stays `None`).
pub fn pad_with_final(run: &[Option<f64>], len: usize) -> Vec<Option<f64>> {
    let mut out = run.to_vec();
    let last = run.iter().rev().find_map(|v| *v);
    out.resize(len.max(run.len()), last);
    out
}

/// Pads every run to the longest, then takes mean and spread per index.
pub fn mean_spread(runs: &[&[Option<f64>]]) -> MeanSpread {
    let len = runs.iter().map(|r| r.len()).max().unwrap_or(0);
    let padded: Vec<Vec<Option<f64>>> = runs.iter().map(|r| pad_with_final(r, len)).collect();
    let mut out = MeanSpread::default();
    for k in 0..len {
        let vals: Vec<f64> = padded.iter().filter_map(|r| r[k]).collect();
        out.count.push(vals.len());
        if vals.is_empty() {
            out.mean.push(None);
            out.std.push(None);
            continue;
        }
        let n = vals.len() as f64;
        let mean = vals.iter().sum::<f64>() / n;
        let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        out.mean.push(Some(mean));
        out.std.push(Some(var.sqrt()));
    }
    out
}

/// Mean and population standard deviation of the defined values.
pub fn mean_std(values: impl IntoIterator<Item = Option<f64>>) -> Option<(f64, f64, usize)> {
    let v: Vec<f64> = values.into_iter().flatten().collect();
    if v.is_empty() {
        return None;
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let s = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt();
    Some((m, s, v.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_runs_are_padded_with_their_final_value() {
        let a = [Some(0.1), Some(0.7)];
        let b = [Some(0.3), Some(0.5), Some(0.9)];
        let m = mean_spread(&[&a, &b]);
        assert_eq!(m.count, vec![2, 2, 2]);
        let mean: Vec<f64> = m.mean.iter().map(|v| v.unwrap()).collect();
        assert!((mean[0] - 0.2).abs() < 1e-12);
        assert!((mean[1] - 0.6).abs() < 1e-12);
        assert!(
            (mean[2] - 0.8).abs() < 1e-12,
            "a padded with 0.7: (0.7+0.9)/2"
        );
        assert!((m.std[2].unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(
            pad_with_final(&[None, Some(2.0), None], 5),
            vec![None, Some(2.0), None, Some(2.0), Some(2.0)]
        );
        assert_eq!(pad_with_final(&[None], 2), vec![None, None]);
    }

    #[test]
    fn mean_std_ignores_undefined() {
        let (m, s, n) = mean_std([Some(1.0), None, Some(3.0)]).unwrap();
        assert_eq!((m, s, n), (2.0, 1.0, 2));
        assert!(mean_std([None]).is_none());
    }
}
