//! Shared helpers for the integration tests: reading the golden CSVs, comparing poses.

#![allow(dead_code)]

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{
    Isometry3, IsometryMatrix3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3,
};

/// A CSV file of numbers (and `NaN`) with a header row; the first two columns may be text.
pub struct Table {
    pub header: HashMap<String, usize>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub fn read(path: &Path) -> Table {
        let text = std::fs::read_to_string(path).expect("golden CSV readable");
        let mut lines = text.lines();
        let header = lines
            .next()
            .expect("header row")
            .split(',')
            .enumerate()
            .map(|(i, h)| (h.trim().to_string(), i))
            .collect();
        let rows = lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| l.split(',').map(|c| c.trim().to_string()).collect())
            .collect();
        Table { header, rows }
    }

    pub fn col(&self, name: &str) -> usize {
        *self
            .header
            .get(name)
            .unwrap_or_else(|| panic!("column {name} missing"))
    }

    pub fn text<'a>(&self, row: &'a [String], name: &str) -> &'a str {
        &row[self.col(name)]
    }

    pub fn num(&self, row: &[String], name: &str) -> f64 {
        let s = self.text(row, name);
        s.parse::<f64>()
            .unwrap_or_else(|_| panic!("column {name}: {s} is not a number"))
    }

    pub fn q(&self, row: &[String], prefix: &str) -> [f64; 7] {
        std::array::from_fn(|j| self.num(row, &format!("{prefix}{}", j + 1)))
    }

    /// A 4x4 column-major pose from columns `{prefix}0..{prefix}15`.
    pub fn pose(&self, row: &[String], prefix: &str) -> IsometryMatrix3<f64> {
        let m: [f64; 16] = std::array::from_fn(|k| self.num(row, &format!("{prefix}{k}")));
        let r = Matrix3::new(m[0], m[4], m[8], m[1], m[5], m[9], m[2], m[6], m[10]);
        IsometryMatrix3::from_parts(
            Translation3::new(m[12], m[13], m[14]),
            Rotation3::from_matrix_unchecked(r),
        )
    }
}

/// Largest absolute difference over the top three rows of the two 4x4 matrices (the golden
/// data's `pose_err` column).
pub fn pose_error(a: &IsometryMatrix3<f64>, b: &IsometryMatrix3<f64>) -> f64 {
    let dr = (a.rotation.matrix() - b.rotation.matrix()).abs().max();
    let dp = (a.translation.vector - b.translation.vector).abs().max();
    dr.max(dp)
}

/// The same for a quaternion pose against a matrix pose.
pub fn pose_error_iso(a: &Isometry3<f64>, b: &IsometryMatrix3<f64>) -> f64 {
    pose_error(
        &IsometryMatrix3::from_parts(a.translation, a.rotation.to_rotation_matrix()),
        b,
    )
}

/// A matrix pose as a quaternion pose (the API's input type).
pub fn to_iso(t: &IsometryMatrix3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        t.translation,
        UnitQuaternion::from_rotation_matrix(&t.rotation),
    )
}

pub fn max_abs_diff(a: &[f64; 7], b: &[f64; 7]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

pub fn all_finite(q: &[f64; 7]) -> bool {
    q.iter().all(|v| v.is_finite())
}

pub fn position(t: &IsometryMatrix3<f64>) -> Vector3<f64> {
    t.translation.vector
}
