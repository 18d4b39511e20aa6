//! How enums and flag sets travel: as plain integers, decoded with a check.
//!
//! A Rust `enum` or `bool` read from shared memory with a byte pattern that names no variant is
//! undefined behaviour, and a peer (a Python tool, an older build, a half-written sample) can put
//! any byte there. So every wire struct stores codes as `u8` and flag sets as `u32`/`u64`, and
//! these macros generate the typed view plus the checked conversion. Code 0 is never assigned:
//! a zeroed (never written) field is always rejected rather than read as the first variant.

/// Why a raw code could not be converted into its enum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{code} is not a known {what} code")]
pub struct UnknownCodeError {
    /// The enum that was asked for.
    pub what: &'static str,
    /// The code found.
    pub code: u8,
}

/// The API every wire enum has (each is defined with `wire_code!`), as a trait, so that code
/// generic over the enums (a recording storing codes by name, a client listing the choices)
/// needs no list of its own. The inherent methods of the same names are `const`; these call them.
pub trait WireCode: Sized + Copy + 'static {
    /// Every variant, in code order.
    const ALL: &'static [Self];
    /// The variant with this code, if any.
    fn from_code(code: u8) -> Option<Self>;
    /// The code stored on the wire.
    fn code(self) -> u8;
    /// A stable snake_case name (for logs, recordings and the CLI).
    fn name(self) -> &'static str;
}

/// Defines a wire enum stored as a `u8` code.
macro_rules! wire_code {
    (
        $(#[$meta:meta])*
        pub enum $name:ident : $what:literal {
            $( $(#[$vmeta:meta])* $variant:ident = $code:literal, $text:literal; )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $( $(#[$vmeta])* $variant = $code, )+
        }

        impl $name {
            /// Every variant, in code order.
            pub const ALL: &'static [$name] = &[ $( $name::$variant, )+ ];

            /// The code stored on the wire.
            pub const fn code(self) -> u8 {
                self as u8
            }

            /// The variant with this code, if any.
            pub const fn from_code(code: u8) -> Option<Self> {
                match code {
                    $( $code => Some($name::$variant), )+
                    _ => None,
                }
            }

            /// A stable snake_case name (for logs, recordings and the CLI).
            pub const fn name(self) -> &'static str {
                match self {
                    $( $name::$variant => $text, )+
                }
            }

            /// The variant with this [`name`](Self::name), if any.
            pub fn from_name(name: &str) -> Option<Self> {
                Self::ALL.iter().copied().find(|v| v.name() == name)
            }

            /// Decodes the code of field `at`, naming the field if the code is unknown.
            pub fn decode(code: u8, at: $crate::error::Field) -> Result<Self, $crate::error::WireError> {
                Self::from_code(code).ok_or($crate::error::WireError::UnknownCode {
                    at,
                    code: u64::from(code),
                    what: $what,
                })
            }
        }

        impl $crate::codes::WireCode for $name {
            const ALL: &'static [$name] = $name::ALL;
            fn from_code(code: u8) -> Option<Self> {
                $name::from_code(code)
            }
            fn code(self) -> u8 {
                $name::code(self)
            }
            fn name(self) -> &'static str {
                $name::name(self)
            }
        }

        impl TryFrom<u8> for $name {
            type Error = $crate::codes::UnknownCodeError;
            fn try_from(code: u8) -> Result<Self, $crate::codes::UnknownCodeError> {
                Self::from_code(code).ok_or($crate::codes::UnknownCodeError { what: $what, code })
            }
        }

        impl From<$name> for u8 {
            fn from(v: $name) -> u8 {
                v.code()
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}

/// Defines a flag set stored as an unsigned integer, with a stable name per bit.
macro_rules! wire_flags {
    (
        $(#[$meta:meta])*
        pub struct $name:ident($int:ty) {
            $( $(#[$fmeta:meta])* $flag:ident = $bit:literal, $text:literal; )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
        pub struct $name($int);

        impl $name {
            $( $(#[$fmeta])* pub const $flag: $name = $name(1 << $bit); )+

            /// Every flag with its stable name, in bit order.
            pub const ALL: &'static [($name, &'static str)] = &[ $( ($name::$flag, $text), )+ ];

            /// The union of all assigned bits.
            pub const KNOWN_BITS: $int = 0 $( | (1 << $bit) )+;

            /// No flag set.
            pub const fn empty() -> Self {
                $name(0)
            }

            /// The raw bits as stored on the wire.
            pub const fn bits(self) -> $int {
                self.0
            }

            /// The set with these bits, or `None` if a bit names no flag.
            pub const fn from_bits(bits: $int) -> Option<Self> {
                if bits & !Self::KNOWN_BITS == 0 { Some($name(bits)) } else { None }
            }

            /// Decodes field `at`, naming the field and the unassigned bits if there are any.
            pub fn decode(bits: $int, at: $crate::error::Field) -> Result<Self, $crate::error::WireError> {
                Self::from_bits(bits).ok_or($crate::error::WireError::UnknownFlags {
                    at,
                    bits: bits as u64,
                    unknown: (bits & !Self::KNOWN_BITS) as u64,
                })
            }

            /// True when every flag of `other` is set.
            pub const fn contains(self, other: Self) -> bool {
                self.0 & other.0 == other.0
            }

            /// True when no flag is set.
            pub const fn is_empty(self) -> bool {
                self.0 == 0
            }

            /// This set plus the flags of `other`.
            pub const fn union(self, other: Self) -> Self {
                $name(self.0 | other.0)
            }

            /// The names of the set flags, in bit order.
            pub fn names(self) -> impl Iterator<Item = &'static str> {
                Self::ALL.iter().filter(move |(f, _)| self.contains(*f)).map(|(_, n)| *n)
            }
        }

        impl core::ops::BitOr for $name {
            type Output = $name;
            fn bitor(self, rhs: $name) -> $name {
                self.union(rhs)
            }
        }

        impl core::ops::BitOrAssign for $name {
            fn bitor_assign(&mut self, rhs: $name) {
                *self = self.union(rhs);
            }
        }

        impl core::fmt::Debug for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                write!(f, "{}(", stringify!($name))?;
                let mut first = true;
                for n in self.names() {
                    if !first {
                        f.write_str(" | ")?;
                    }
                    f.write_str(n)?;
                    first = false;
                }
                let unknown = self.0 & !Self::KNOWN_BITS;
                if unknown != 0 {
                    write!(f, "{}{unknown:#x}", if first { "" } else { " | " })?;
                }
                f.write_str(")")
            }
        }
    };
}

pub(crate) use {wire_code, wire_flags};
