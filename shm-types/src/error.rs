//! Why a wire value was rejected, and exactly where.
//!
//! Everything read from shared memory is untrusted (`docs/architecture.md`, "Invariants"): a
//! peer may be an older build, a Python tool, or a process that died half-way through writing. Validation names
//! the message type, the field, the element (trajectory sample) and the index (joint, marker) of
//! the first bad value, plus the value and the rule it broke. The error is `Copy` and never
//! allocates, so the 1 kHz loop can validate — and even reject — without touching the heap.

use core::fmt;

/// Where in a wire message a bad value sits, e.g. `BimanualSample[812].q_left[3]` or
/// `EpisodeEvent.metrics → BagMetricsMsg.volume_l`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// The message type (the Rust name without the `bilbo::v1::` prefix).
    pub ty: &'static str,
    /// The field inside that type.
    pub name: &'static str,
    /// The element of a slice payload (trajectory sample index), if any.
    pub element: Option<u32>,
    /// The index inside an array field (joint 0..7, marker 0..512, axis 0..3), if any.
    pub index: Option<u32>,
    /// The enclosing message and field when this type is embedded in another one.
    pub within: Option<(&'static str, &'static str)>,
}

impl Field {
    /// A plain field of a message.
    pub const fn new(ty: &'static str, name: &'static str) -> Self {
        Field {
            ty,
            name,
            element: None,
            index: None,
            within: None,
        }
    }

    /// The same field at an array index.
    pub const fn at(self, index: usize) -> Self {
        Field {
            index: Some(index as u32),
            ..self
        }
    }

    /// The same field in element `element` of a slice payload.
    pub const fn in_element(self, element: usize) -> Self {
        Field {
            element: Some(element as u32),
            ..self
        }
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some((outer_ty, outer_field)) = self.within {
            write!(f, "{outer_ty}.{outer_field} → ")?;
        }
        f.write_str(self.ty)?;
        if let Some(e) = self.element {
            write!(f, "[{e}]")?;
        }
        write!(f, ".{}", self.name)?;
        if let Some(i) = self.index {
            write!(f, "[{i}]")?;
        }
        Ok(())
    }
}

/// A wire value that must not be used.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum WireError {
    /// The message was written by a build that speaks another wire version.
    #[error("{at} = {found}: this build speaks wire version {expected}")]
    Version {
        /// Always the `version` field.
        at: Field,
        /// What the message carries.
        found: u32,
        /// [`crate::WIRE_VERSION`].
        expected: u32,
    },
    /// NaN or ±∞ where a number is required.
    #[error("{at} = {value} is not a finite number")]
    NotFinite {
        /// The field.
        at: Field,
        /// The value found.
        value: f64,
    },
    /// A finite number outside its plausible range.
    #[error("{at} = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// The field.
        at: Field,
        /// The value found.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// An integer outside its accepted range.
    #[error("{at} = {value} is outside [{min}, {max}]")]
    IntOutOfRange {
        /// The field.
        at: Field,
        /// The value found.
        value: u64,
        /// Smallest accepted value.
        min: u64,
        /// Largest accepted value.
        max: u64,
    },
    /// A code that names no variant of its enum.
    #[error("{at} = {code} is not a known {what} code")]
    UnknownCode {
        /// The field.
        at: Field,
        /// The code found.
        code: u64,
        /// The enum it should name.
        what: &'static str,
    },
    /// A bit set that has bits no flag is assigned to.
    #[error("{at} = {bits:#x} has unassigned bits {unknown:#x}")]
    UnknownFlags {
        /// The field.
        at: Field,
        /// The whole set.
        bits: u64,
        /// The bits that name no flag.
        unknown: u64,
    },
    /// A count larger than the array it counts.
    #[error("{at} = {count} exceeds the capacity {capacity}")]
    OverCapacity {
        /// The field.
        at: Field,
        /// The count found.
        count: u64,
        /// The array's capacity.
        capacity: u64,
    },
    /// A declared length that disagrees with the payload actually received.
    #[error("{at} = {declared}, but the payload holds {actual} elements")]
    LengthMismatch {
        /// The field that declares the length.
        at: Field,
        /// The declared length.
        declared: u64,
        /// The received length.
        actual: u64,
    },
    /// A text field whose bytes are not UTF-8.
    #[error("{at} is not UTF-8 (valid up to byte {valid_up_to})")]
    NotUtf8 {
        /// The field.
        at: Field,
        /// Length of the longest valid prefix.
        valid_up_to: u32,
    },
    /// Values that are each fine but contradict each other (or a placeholder rule).
    #[error("{at}: {reason}")]
    Inconsistent {
        /// The field at fault.
        at: Field,
        /// The rule that was broken.
        reason: &'static str,
    },
}

impl WireError {
    /// The field the error is about.
    pub fn at(&self) -> Field {
        match *self {
            WireError::Version { at, .. }
            | WireError::NotFinite { at, .. }
            | WireError::OutOfRange { at, .. }
            | WireError::IntOutOfRange { at, .. }
            | WireError::UnknownCode { at, .. }
            | WireError::UnknownFlags { at, .. }
            | WireError::OverCapacity { at, .. }
            | WireError::LengthMismatch { at, .. }
            | WireError::NotUtf8 { at, .. }
            | WireError::Inconsistent { at, .. } => at,
        }
    }

    /// The same error, reported as part of `outer_ty.outer_field` (for embedded messages).
    pub fn within(mut self, outer_ty: &'static str, outer_field: &'static str) -> Self {
        let at = match &mut self {
            WireError::Version { at, .. }
            | WireError::NotFinite { at, .. }
            | WireError::OutOfRange { at, .. }
            | WireError::IntOutOfRange { at, .. }
            | WireError::UnknownCode { at, .. }
            | WireError::UnknownFlags { at, .. }
            | WireError::OverCapacity { at, .. }
            | WireError::LengthMismatch { at, .. }
            | WireError::NotUtf8 { at, .. }
            | WireError::Inconsistent { at, .. } => at,
        };
        at.within = Some((outer_ty, outer_field));
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_display_names_type_element_field_and_index() {
        let f = Field::new("BimanualSample", "q_left").in_element(812).at(3);
        assert_eq!(f.to_string(), "BimanualSample[812].q_left[3]");
        let e = WireError::NotFinite {
            at: Field::new("BagMetricsMsg", "volume_l"),
            value: f64::NAN,
        }
        .within("EpisodeEvent", "metrics");
        assert_eq!(
            e.to_string(),
            "EpisodeEvent.metrics → BagMetricsMsg.volume_l = NaN is not a finite number"
        );
        assert_eq!(e.at().name, "volume_l");
    }
}
