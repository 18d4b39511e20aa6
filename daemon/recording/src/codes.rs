//! Wire codes as names in the recording, and back.
//!
//! A recording is read by people (Foxglove) and by the report, so enum codes are stored by
//! their stable wire name (`"moving"`, `"opt"`). The recorder records what it is given, which
//! after a fault may be a sample with a code that names nothing; such a code is stored as
//! `"unknown(N)"`, so nothing is lost and the round trip is exact.

use bilbo_shm_types::WireCode;

/// The name of `code`, or `unknown(code)`.
pub(crate) fn name_of<T: WireCode>(code: u8) -> String {
    match T::from_code(code) {
        Some(v) => v.name().to_string(),
        None => format!("unknown({code})"),
    }
}

/// The code of a name written by [`name_of`].
pub(crate) fn code_of<T: WireCode>(name: &str) -> Result<u8, String> {
    if let Some(v) = T::ALL.iter().find(|v| v.name() == name) {
        return Ok(v.code());
    }
    name.strip_prefix("unknown(")
        .and_then(|r| r.strip_suffix(')'))
        .and_then(|n| n.parse::<u8>().ok())
        .ok_or_else(|| {
            let known: Vec<&str> = T::ALL.iter().map(|v| v.name()).collect();
            format!("`{name}` is not one of {} nor unknown(N)", known.join(", "))
        })
}

/// The names of the set bits of a flag word; a bit that names no flag is `bit_N`.
pub(crate) fn flag_names(bits: u64, all: &[(u64, &'static str)]) -> Vec<String> {
    let mut out = Vec::new();
    let mut known = 0u64;
    for &(bit, name) in all {
        known |= bit;
        if bits & bit != 0 {
            out.push(name.to_string());
        }
    }
    for i in 0..64 {
        let b = 1u64 << i;
        if bits & b != 0 && known & b == 0 {
            out.push(format!("bit_{i}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_shm_types::{ArmMode, MethodCode};

    #[test]
    fn names_round_trip_including_unknown_codes() {
        for code in 0..=255u8 {
            let n = name_of::<ArmMode>(code);
            assert_eq!(code_of::<ArmMode>(&n).unwrap(), code, "{n}");
        }
        assert_eq!(name_of::<MethodCode>(4), "opt");
        assert_eq!(name_of::<MethodCode>(0), "unknown(0)");
        let e = code_of::<MethodCode>("fast").unwrap_err();
        assert!(e.contains("opt") && e.contains("`fast`"), "{e}");
    }

    #[test]
    fn flags_name_unknown_bits() {
        let all = [(1u64, "a"), (4u64, "c")];
        assert_eq!(flag_names(0b1101, &all), ["a", "c", "bit_3"]);
        assert!(flag_names(0, &all).is_empty());
    }
}
