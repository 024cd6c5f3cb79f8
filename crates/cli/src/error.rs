//! Telling bad input (exit code 2) from failures (exit code 1).

use std::fmt;

/// Marks an error as the user's input being wrong: a config, a flag, a problem file.
/// The CLI exits with code 2 for these, 1 for everything else.
#[derive(Debug)]
pub struct BadInput(pub String);

impl fmt::Display for BadInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// Wraps any error as bad input, keeping its message.
pub fn bad_input(e: impl fmt::Display) -> anyhow::Error {
    anyhow::Error::new(BadInput(e.to_string()))
}

/// The exit code an error maps to.
pub fn exit_code(err: &anyhow::Error) -> i32 {
    if err.chain().any(|c| c.is::<BadInput>()) {
        2
    } else {
        1
    }
}
