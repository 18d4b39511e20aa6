//! What can go wrong when a surrogate bag is set up.

use thiserror::Error;

/// A surrogate bag's parameters are unusable: which bag, which field, its value and why.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SurrogateError {
    /// A field is outside its domain.
    #[error("surrogate bag {bag:?}: `{field}` = {value} is invalid: {reason}")]
    InvalidParam {
        /// The bag's name.
        bag: String,
        /// The parameter's key (as in the TOML table).
        field: &'static str,
        /// The value given.
        value: String,
        /// What the field must be.
        reason: String,
    },
}

impl SurrogateError {
    pub(crate) fn invalid(
        bag: &str,
        field: &'static str,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        SurrogateError::InvalidParam {
            bag: bag.to_string(),
            field,
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}
