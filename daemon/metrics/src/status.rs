//! Status flags: what happened to a frame on its way to the metrics.
//!
//! Every degenerate case of the pipeline (`docs/metrics.md`) sets a flag instead of panicking or
//! silently producing a number, so a consumer can tell "the bag is closed" from "the rim could not
//! be seen". The names are part of the wire/recording format: they are stable, snake_case, and
//! serialised as a list of names (never as raw bits, so adding a flag never changes an old one).
//! The wire carries the same bits and names as `bilbo_shm_types::MetricsStatus`; a test in
//! bilbo-perception (the crate that sees both) fails when one list changes without the other.

use core::fmt;
use core::ops::{BitOr, BitOrAssign};

use serde::de::{self, SeqAccess, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A set of [`StatusFlags`] constants.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct StatusFlags(u32);

macro_rules! flags {
    ($( $(#[$doc:meta])* $name:ident = $bit:expr, $text:literal; )*) => {
        impl StatusFlags {
            $( $(#[$doc])* pub const $name: StatusFlags = StatusFlags(1 << $bit); )*

            /// Every flag with its stable name, in bit order.
            pub const ALL: &'static [(StatusFlags, &'static str)] = &[ $( (StatusFlags::$name, $text), )* ];
        }
    };
}

flags! {
    /// Points with a NaN or infinite coordinate were dropped.
    NON_FINITE_DROPPED = 0, "non_finite_dropped";
    /// Points with a coordinate beyond `max_abs_coordinate_m` were dropped.
    OUT_OF_RANGE_DROPPED = 1, "out_of_range_dropped";
    /// Fewer than 4 usable points: nothing was computed.
    TOO_FEW_POINTS = 2, "too_few_points";
    /// The median box filter dropped points (informational).
    BOX_OUTLIERS_DROPPED = 3, "box_outliers_dropped";
    /// The 1 mm rule dropped points closer than 1 mm to an earlier point (informational).
    DUPLICATES_DROPPED = 4, "duplicates_dropped";
    /// Robust mode: near-duplicate groups were merged into their centroids (informational).
    DUPLICATES_MERGED = 5, "duplicates_merged";
    /// Robust mode: the outlier filter removed points (informational).
    OUTLIERS_REMOVED = 6, "outliers_removed";
    /// The height spread is under the flat threshold, so every point counts as rim.
    FLAT_ALL_RIM = 7, "flat_all_rim";
    /// The 3-D hull is flat or could not be built: volume set to 0.
    DEGENERATE_VOLUME = 8, "degenerate_volume";
    /// Fewer than 3 non-collinear rim points: hull area 0, alpha area and elongation undefined.
    DEGENERATE_RIM = 9, "degenerate_rim";
    /// Fewer than 4 rim points: the alpha area is the convex-hull area (alphashape's rule).
    FEW_RIM_POINTS_CONVEX_FALLBACK = 10, "few_rim_points_convex_fallback";
    /// alpha <= 0: the alpha area is the convex-hull area (alphashape's rule).
    ALPHA_NON_POSITIVE_CONVEX_FALLBACK = 11, "alpha_non_positive_convex_fallback";
    /// No Delaunay triangle passed the circumradius test: alpha area 0.
    EMPTY_ALPHA_SHAPE = 12, "empty_alpha_shape";
    /// The elongation (and what depends on it) is undefined.
    ELONGATION_UNDEFINED = 13, "elongation_undefined";
    /// The Delaunay triangulation rejected the rim points: alpha area undefined.
    TRIANGULATION_FAILED = 14, "triangulation_failed";
    /// The 3-D hull algorithm reported an internal failure (not flatness): volume set to 0.
    HULL_ALGORITHM_ERROR = 15, "hull_algorithm_error";
}

impl StatusFlags {
    /// No flag set.
    pub const fn empty() -> Self {
        StatusFlags(0)
    }

    /// The raw bits (for compact in-memory use; persist [`StatusFlags::names`] instead).
    pub const fn bits(self) -> u32 {
        self.0
    }

    /// The set with these bits, or `None` if a bit names no flag.
    pub fn from_bits(bits: u32) -> Option<Self> {
        let known = Self::ALL.iter().fold(0, |acc, (f, _)| acc | f.0);
        (bits & !known == 0).then_some(StatusFlags(bits))
    }

    /// Whether every flag of `other` is set in `self`.
    pub const fn contains(self, other: StatusFlags) -> bool {
        self.0 & other.0 == other.0
    }

    /// Whether any flag of `other` is set in `self`.
    pub const fn intersects(self, other: StatusFlags) -> bool {
        self.0 & other.0 != 0
    }

    /// Whether no flag is set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Sets the flags of `other`.
    pub fn insert(&mut self, other: StatusFlags) {
        self.0 |= other.0;
    }

    /// The stable names of the set flags, in bit order.
    pub fn names(self) -> Vec<&'static str> {
        Self::ALL
            .iter()
            .filter(|(f, _)| self.contains(*f))
            .map(|(_, n)| *n)
            .collect()
    }

    /// The flag with this stable name.
    pub fn from_name(name: &str) -> Option<StatusFlags> {
        Self::ALL.iter().find(|(_, n)| *n == name).map(|(f, _)| *f)
    }
}

impl BitOr for StatusFlags {
    type Output = StatusFlags;
    fn bitor(self, rhs: StatusFlags) -> StatusFlags {
        StatusFlags(self.0 | rhs.0)
    }
}

impl BitOrAssign for StatusFlags {
    fn bitor_assign(&mut self, rhs: StatusFlags) {
        self.0 |= rhs.0;
    }
}

impl fmt::Debug for StatusFlags {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_set().entries(self.names()).finish()
    }
}

impl fmt::Display for StatusFlags {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("ok");
        }
        f.write_str(&self.names().join(","))
    }
}

impl Serialize for StatusFlags {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let names = self.names();
        let mut seq = serializer.serialize_seq(Some(names.len()))?;
        for n in names {
            seq.serialize_element(n)?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for StatusFlags {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct NamesVisitor;
        impl<'de> Visitor<'de> for NamesVisitor {
            type Value = StatusFlags;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a list of status flag names")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<StatusFlags, A::Error> {
                let mut flags = StatusFlags::empty();
                while let Some(name) = seq.next_element::<String>()? {
                    let flag = StatusFlags::from_name(&name).ok_or_else(|| {
                        de::Error::custom(format!("unknown status flag `{name}`"))
                    })?;
                    flags.insert(flag);
                }
                Ok(flags)
            }
        }
        deserializer.deserialize_seq(NamesVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_snake_case_and_bits_distinct() {
        let mut seen_bits = 0u32;
        let mut names: Vec<&str> = Vec::new();
        for (flag, name) in StatusFlags::ALL {
            assert_eq!(flag.bits().count_ones(), 1, "{name}");
            assert_eq!(seen_bits & flag.bits(), 0, "{name} reuses a bit");
            seen_bits |= flag.bits();
            assert!(
                name.chars().all(|c| c.is_ascii_lowercase() || c == '_'),
                "{name}"
            );
            assert!(!names.contains(name), "{name} twice");
            names.push(name);
            assert_eq!(StatusFlags::from_name(name), Some(*flag));
        }
    }

    #[test]
    fn serde_round_trip_uses_names() {
        let flags = StatusFlags::DEGENERATE_RIM | StatusFlags::ELONGATION_UNDEFINED;
        let json = serde_json::to_string(&flags).unwrap();
        assert_eq!(json, r#"["degenerate_rim","elongation_undefined"]"#);
        let back: StatusFlags = serde_json::from_str(&json).unwrap();
        assert_eq!(back, flags);
        let err = serde_json::from_str::<StatusFlags>(r#"["no_such_flag"]"#).unwrap_err();
        assert!(err.to_string().contains("no_such_flag"));
    }

    #[test]
    fn from_bits_rejects_unknown_bits() {
        assert_eq!(
            StatusFlags::from_bits(StatusFlags::TOO_FEW_POINTS.bits()),
            Some(StatusFlags::TOO_FEW_POINTS)
        );
        assert_eq!(StatusFlags::from_bits(1 << 31), None);
        assert_eq!(StatusFlags::empty().to_string(), "ok");
    }
}
