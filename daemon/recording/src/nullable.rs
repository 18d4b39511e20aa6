//! Non-finite numbers in JSON: written as `null`, read back as NaN.
//!
//! JSON has no NaN or infinity, and serde_json writes a non-finite `f64` as `null` but refuses to
//! read `null` back into an `f64`. Wire values are NaN where a metric is undefined (and a rogue
//! peer can send NaN anywhere), so every float field that may hold one goes through these
//! helpers: `null` on the way out, NaN on the way in. Infinities come back as NaN too: the
//! recording keeps "not a finite number", not which one. Finite values round-trip exactly
//! (serde_json prints the shortest representation that parses back to the same `f64`).

use serde::{Deserialize, Deserializer, Serialize, Serializer};

fn to_option(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// One `f64`: `#[serde(with = "crate::nullable::number")]`.
pub mod number {
    use super::*;

    /// Finite → number, otherwise `null`.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        to_option(*v).serialize(s)
    }

    /// Number → itself, `null` → NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// A fixed array of `f64` (joint vectors): `#[serde(with = "crate::nullable::array")]`.
pub mod array {
    use super::*;

    /// Each element as [`super::number`].
    pub fn serialize<S: Serializer, const N: usize>(v: &[f64; N], s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let mut t = s.serialize_tuple(N)?;
        for x in v {
            t.serialize_element(&to_option(*x))?;
        }
        t.end()
    }

    /// Exactly `N` numbers or nulls.
    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<[f64; N], D::Error> {
        let v = Vec::<Option<f64>>::deserialize(d)?;
        if v.len() != N {
            return Err(serde::de::Error::invalid_length(
                v.len(),
                &format!("an array of {N} numbers").as_str(),
            ));
        }
        let mut out = [f64::NAN; N];
        for (o, x) in out.iter_mut().zip(v) {
            *o = x.unwrap_or(f64::NAN);
        }
        Ok(out)
    }
}

/// A fixed array of fixed arrays (a joint-vector history):
/// `#[serde(with = "crate::nullable::rows")]`.
pub mod rows {
    use super::*;

    /// Each row as [`super::array`].
    pub fn serialize<S: Serializer, const N: usize, const M: usize>(
        v: &[[f64; N]; M],
        s: S,
    ) -> Result<S::Ok, S::Error> {
        let rows: Vec<Vec<Option<f64>>> = v
            .iter()
            .map(|r| r.iter().map(|x| to_option(*x)).collect())
            .collect();
        rows.serialize(s)
    }

    /// Exactly `M` rows of exactly `N` numbers or nulls.
    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize, const M: usize>(
        d: D,
    ) -> Result<[[f64; N]; M], D::Error> {
        let rows = Vec::<Vec<Option<f64>>>::deserialize(d)?;
        if rows.len() != M || rows.iter().any(|r| r.len() != N) {
            return Err(serde::de::Error::invalid_length(
                rows.len(),
                &format!("{M} rows of {N} numbers").as_str(),
            ));
        }
        let mut out = [[f64::NAN; N]; M];
        for (o, r) in out.iter_mut().zip(rows) {
            for (x, v) in o.iter_mut().zip(r) {
                *x = v.unwrap_or(f64::NAN);
            }
        }
        Ok(out)
    }
}

/// A list of points `[[x, y, z], …]`: `#[serde(with = "crate::nullable::points")]`.
pub mod points {
    use super::*;

    /// Each coordinate as [`super::number`].
    pub fn serialize<S: Serializer>(v: &[[f64; 3]], s: S) -> Result<S::Ok, S::Error> {
        let rows: Vec<[Option<f64>; 3]> = v.iter().map(|p| p.map(to_option)).collect();
        rows.serialize(s)
    }

    /// Numbers or nulls, three per point.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; 3]>, D::Error> {
        let rows = Vec::<[Option<f64>; 3]>::deserialize(d)?;
        Ok(rows
            .into_iter()
            .map(|p| p.map(|x| x.unwrap_or(f64::NAN)))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    #[derive(serde::Serialize, serde::Deserialize, Debug)]
    struct T {
        #[serde(with = "super::number")]
        a: f64,
        #[serde(with = "super::array")]
        b: [f64; 3],
        #[serde(with = "super::points")]
        c: Vec<[f64; 3]>,
    }

    #[test]
    fn non_finite_is_null_and_comes_back_as_nan() {
        let t = T {
            a: f64::NAN,
            b: [1.5, f64::INFINITY, -0.1],
            c: vec![[0.1, f64::NEG_INFINITY, 3.0]],
        };
        let s = serde_json::to_string(&t).unwrap();
        assert_eq!(s, r#"{"a":null,"b":[1.5,null,-0.1],"c":[[0.1,null,3.0]]}"#);
        let back: T = serde_json::from_str(&s).unwrap();
        assert!(back.a.is_nan());
        assert_eq!(back.b[0], 1.5);
        assert!(back.b[1].is_nan());
        assert_eq!(back.b[2], -0.1);
        assert!(back.c[0][1].is_nan());
        assert_eq!(back.c[0][2], 3.0);
    }

    #[test]
    fn wrong_length_is_an_error() {
        let e = serde_json::from_str::<T>(r#"{"a":1,"b":[1,2],"c":[]}"#).unwrap_err();
        assert!(e.to_string().contains("array of 3 numbers"), "{e}");
    }
}
