//! Telling bad input (exit code 2) and interruptions (130) from failures (exit code 1).

use std::fmt;

/// Marks an error as the user's input being wrong: a config, a flag, a problem file.
/// The CLI exits with code 2 for these, 1 for everything else.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// Wraps any error as bad input, keeping its message.
pub fn bad_input(e: impl fmt::Display) -> anyhow::Error {
    anyhow::Error::new(BadInput(e.to_string()))
}

/// Marks a run stopped by Ctrl-C, SIGTERM or SIGHUP (whatever it wrote of the finished
/// trials): exit code 130, as a shell reports an interrupted command, so that a script
/// does not carry on as if the run were whole.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Interrupted(pub String);

/// The exit code of an interrupted run.
pub const INTERRUPTED_EXIT_CODE: i32 = 130;

/// The exit code an error maps to.
pub fn exit_code(err: &anyhow::Error) -> i32 {
    if err.chain().any(|c| c.is::<BadInput>()) {
        2
    } else if err.chain().any(|c| c.is::<Interrupted>()) {
        INTERRUPTED_EXIT_CODE
    } else {
        1
    }
}
