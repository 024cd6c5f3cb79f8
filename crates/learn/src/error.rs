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
        found: impl FoundValue,
        allowed: impl Into<String>,
    ) -> Self {
        Self::OutOfRange {
            name: name.into(),
            found: found.text(),
            allowed: allowed.into(),
        }
    }
}

/// A value an error quotes: floats compactly (`1e300`, not three hundred digits).
pub(crate) trait FoundValue {
    fn text(&self) -> String;
}

impl FoundValue for f64 {
    fn text(&self) -> String {
        infogive_core::score::compact(*self)
    }
}

macro_rules! found_as_is {
    ($($t:ty),*) => {
        $(impl FoundValue for $t {
            fn text(&self) -> String {
                self.to_string()
            }
        })*
    };
}

found_as_is!(usize, u64, u32, i64, i32, &str, String);

/// This crate's result type.
pub type Result<T, E = LearnError> = std::result::Result<T, E>;
