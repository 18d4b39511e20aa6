//! Fixed-capacity UTF-8 text for wire messages (bag names, error texts, event texts).
//!
//! Shared memory cannot hold a `String` (it points into one process's heap), so text travels as
//! a byte array plus a length. The rules that make such a field safe to read from an untrusted
//! peer are all checked by [`FixedText::validate`]: the length fits the array, the bytes are
//! UTF-8, and every byte past the length is zero (so two equal texts are equal byte for byte and
//! no stale text from an earlier message can leak into a later one). Building one never
//! truncates silently: text that does not fit is an error.

use core::fmt;

use iceoryx2::prelude::ZeroCopySend;

use crate::error::{Field, WireError};

/// Capacity of a name field (bag names), in bytes.
pub const NAME_CAPACITY: usize = 32;
/// Capacity of a free-text field (error texts, event texts), in bytes.
pub const TEXT_CAPACITY: usize = 256;

/// A name: non-empty, no control characters, at most [`NAME_CAPACITY`] bytes of UTF-8.
pub type Name = FixedText<NAME_CAPACITY>;
/// Free text: at most [`TEXT_CAPACITY`] bytes of UTF-8 (may be empty, may contain newlines).
pub type Text = FixedText<TEXT_CAPACITY>;

/// UTF-8 text of at most `N` bytes stored inline. Layout: `len: u32`, then `N` bytes.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("bilbo::v1::FixedText")]
pub struct FixedText<const N: usize> {
    /// Number of bytes in use.
    pub len: u32,
    /// The text, then zeros.
    pub bytes: [u8; N],
}

/// Why a `&str` cannot be stored in a [`FixedText`] (the writer's side of the contract).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum TextError {
    /// The text is longer than the field.
    #[error("text of {len} bytes does not fit a field of {capacity} bytes")]
    TooLong {
        /// The text's length in bytes.
        len: usize,
        /// The field's capacity.
        capacity: usize,
    },
    /// A name must not be empty.
    #[error("a name must not be empty")]
    EmptyName,
    /// A name must not contain control characters.
    #[error("a name must not contain control characters (found U+{code:04X})")]
    ControlCharacter {
        /// The offending character.
        code: u32,
    },
}

impl<const N: usize> Default for FixedText<N> {
    fn default() -> Self {
        FixedText {
            len: 0,
            bytes: [0; N],
        }
    }
}

impl<const N: usize> FixedText<N> {
    /// The field's capacity in bytes.
    pub const CAPACITY: usize = N;

    /// The empty text.
    pub const fn empty() -> Self {
        FixedText {
            len: 0,
            bytes: [0; N],
        }
    }

    /// Stores `s`, or says why it does not fit. Never truncates.
    pub fn new(s: &str) -> Result<Self, TextError> {
        let len = s.len();
        if len > N {
            return Err(TextError::TooLong { len, capacity: N });
        }
        let mut bytes = [0u8; N];
        bytes[..len].copy_from_slice(s.as_bytes());
        Ok(FixedText {
            len: len as u32,
            bytes,
        })
    }

    /// Stores the longest prefix of `s` that fits and ends on a character boundary, for
    /// diagnostics where a cut message beats no message (error texts). Returns whether it cut.
    pub fn new_truncated(s: &str) -> (Self, bool) {
        let mut end = s.len().min(N);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0u8; N];
        bytes[..end].copy_from_slice(&s.as_bytes()[..end]);
        (
            FixedText {
                len: end as u32,
                bytes,
            },
            end < s.len(),
        )
    }

    /// Stores a name: like [`FixedText::new`], and also non-empty without control characters.
    pub fn new_name(s: &str) -> Result<Self, TextError> {
        if s.is_empty() {
            return Err(TextError::EmptyName);
        }
        if let Some(c) = s.chars().find(|c| c.is_control()) {
            return Err(TextError::ControlCharacter { code: c as u32 });
        }
        Self::new(s)
    }

    /// The text, checked (`at` names the field in the error).
    pub fn to_str(&self, at: Field) -> Result<&str, WireError> {
        let len = self.len as usize;
        if len > N {
            return Err(WireError::OverCapacity {
                at,
                count: u64::from(self.len),
                capacity: N as u64,
            });
        }
        core::str::from_utf8(&self.bytes[..len]).map_err(|e| WireError::NotUtf8 {
            at,
            valid_up_to: e.valid_up_to() as u32,
        })
    }

    /// The text if it is valid, `None` otherwise (for logging and `Debug`).
    pub fn as_str(&self) -> Option<&str> {
        let len = self.len as usize;
        if len > N {
            return None;
        }
        core::str::from_utf8(&self.bytes[..len]).ok()
    }

    /// True when no bytes are in use.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Checks a free-text field: length within capacity, UTF-8, zero padding.
    pub fn validate(&self, at: Field) -> Result<(), WireError> {
        self.to_str(at)?;
        if self.bytes[self.len as usize..].iter().any(|&b| b != 0) {
            return Err(WireError::Inconsistent {
                at,
                reason: "bytes past the text's length are not zero",
            });
        }
        Ok(())
    }

    /// Checks a name field: [`FixedText::validate`], non-empty, no control characters.
    pub fn validate_name(&self, at: Field) -> Result<(), WireError> {
        self.validate(at)?;
        let s = self.to_str(at)?;
        if s.is_empty() {
            return Err(WireError::Inconsistent {
                at,
                reason: "a name must not be empty",
            });
        }
        if s.chars().any(char::is_control) {
            return Err(WireError::Inconsistent {
                at,
                reason: "a name must not contain control characters",
            });
        }
        Ok(())
    }
}

impl<const N: usize> fmt::Debug for FixedText<N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.as_str() {
            Some(s) => write!(f, "{s:?}"),
            None => write!(
                f,
                "<invalid text: len {} of {N}, bytes {:?}>",
                self.len,
                &self.bytes[..(self.len as usize).min(N)]
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const AT: Field = Field::new("Test", "text");

    #[test]
    fn round_trip_and_zero_padding() {
        let t = Name::new("bag C").unwrap();
        assert_eq!(t.to_str(AT).unwrap(), "bag C");
        assert!(t.bytes[5..].iter().all(|&b| b == 0));
        t.validate_name(AT).unwrap();
        assert_eq!(format!("{t:?}"), "\"bag C\"");
    }

    #[test]
    fn too_long_is_an_error_not_a_cut() {
        let s = "x".repeat(NAME_CAPACITY + 1);
        assert_eq!(
            Name::new(&s),
            Err(TextError::TooLong {
                len: NAME_CAPACITY + 1,
                capacity: NAME_CAPACITY
            })
        );
        assert!(Name::new(&s[..NAME_CAPACITY]).is_ok());
    }

    #[test]
    fn truncation_respects_char_boundaries() {
        // 31 ASCII bytes then a 2-byte 'é': the cut must drop the whole 'é'.
        let s = format!("{}é", "a".repeat(31));
        let (t, cut) = Name::new_truncated(&s);
        assert!(cut);
        assert_eq!(t.len, 31);
        t.validate(AT).unwrap();
        let (t, cut) = Name::new_truncated("short");
        assert!(!cut);
        assert_eq!(t.as_str(), Some("short"));
    }

    #[test]
    fn names_reject_empty_and_control_characters() {
        assert_eq!(Name::new_name(""), Err(TextError::EmptyName));
        assert_eq!(
            Name::new_name("a\nb"),
            Err(TextError::ControlCharacter { code: 0x0a })
        );
        let e = Name::empty().validate_name(AT).unwrap_err();
        assert!(matches!(e, WireError::Inconsistent { .. }));
    }

    #[test]
    fn corrupted_fields_are_rejected() {
        let mut t = Name::new("abc").unwrap();
        t.len = NAME_CAPACITY as u32 + 1;
        assert!(matches!(
            t.validate(AT),
            Err(WireError::OverCapacity { count: 33, .. })
        ));
        assert!(t.as_str().is_none());
        let mut t = Name::new("abc").unwrap();
        t.bytes[1] = 0xff;
        assert_eq!(
            t.validate(AT),
            Err(WireError::NotUtf8 {
                at: AT,
                valid_up_to: 1
            })
        );
        let mut t = Name::new("abc").unwrap();
        t.bytes[10] = b'x';
        assert!(matches!(
            t.validate(AT),
            Err(WireError::Inconsistent { .. })
        ));
    }
}
