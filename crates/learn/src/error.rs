use thiserror::Error;

/// Everything that can be wrong with a configuration or an input handed to this crate.
///
/// Each variant names the field or input and what is allowed, so a caller can show it to a
/// user as is (the CLI prints it under the config key it came from).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LearnError {
    /// A parameter outside its allowed range.
    #[error("{name} = {found} is out of range, allowed: {allowed}")]
    OutOfRange {
        /// Field name, e.g. `mlp.learning_rate`.
        name: String,
        /// The value found, as text.
        found: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// Two pieces that must agree on a size do not.
    #[error("{what}: {detail}")]
    Shape {
        /// Which input, e.g. `learned_score`.
        what: String,
        /// What disagrees.
        detail: String,
    },
}

impl LearnError {
    pub(crate) fn out_of_range(
        name: &str,
        found: impl ToString,
        allowed: impl Into<String>,
    ) -> Self {
        Self::OutOfRange {
            name: name.into(),
            found: found.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// This crate's result type.
pub type Result<T, E = LearnError> = std::result::Result<T, E>;
