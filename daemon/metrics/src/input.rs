//! Input cleaning: which marker positions are usable at all.
//!
//! Mocap frames are untrusted input: a NaN from a lost marker, an infinite or absurd coordinate
//! from a corrupt sample. They are dropped and counted here, so the geometry below only ever sees
//! finite, physically plausible numbers.

/// Coordinates smaller than this in magnitude are set to exactly 0. Spade rejects non-zero values
/// below 2^-142 (its exact predicates would underflow); anything under a femtometre is far below
/// the resolution of any marker system, so flushing it changes no metric.
const FLUSH_TO_ZERO_BELOW_M: f64 = 1e-15;

/// The usable points of a frame, and how many were dropped for which reason.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CleanInput {
    pub points: Vec<[f64; 3]>,
    pub n_non_finite: usize,
    pub n_out_of_range: usize,
}

/// Drops points with a non-finite coordinate or one beyond `max_abs_m`, keeping the input order
/// (the BILBO duplicate rule depends on it).
pub(crate) fn clean_input(points: &[[f64; 3]], max_abs_m: f64) -> CleanInput {
    let mut out = CleanInput {
        points: Vec::with_capacity(points.len()),
        n_non_finite: 0,
        n_out_of_range: 0,
    };
    for p in points {
        if p.iter().any(|c| !c.is_finite()) {
            out.n_non_finite += 1;
        } else if p.iter().any(|c| c.abs() > max_abs_m) {
            out.n_out_of_range += 1;
        } else {
            out.points.push(p.map(|c| {
                if c.abs() < FLUSH_TO_ZERO_BELOW_M {
                    0.0
                } else {
                    c
                }
            }));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_and_counts() {
        let pts = [
            [0.1, 0.2, 0.3],
            [f64::NAN, 0.0, 0.0],
            [0.0, f64::INFINITY, 0.0],
            [1e3, 0.0, 0.0],
            [1e-300, 0.5, -0.5],
        ];
        let c = clean_input(&pts, 100.0);
        assert_eq!(c.points, vec![[0.1, 0.2, 0.3], [0.0, 0.5, -0.5]]);
        assert_eq!((c.n_non_finite, c.n_out_of_range), (2, 1));
    }
}
