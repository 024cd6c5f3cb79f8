//! Hooks the zones domain's 3D scene into the log (`/scene`, foxglove.SceneUpdate).

use crate::config::Experiment;
use crate::experiment::{TrialResult, run_trial};
use anyhow::Result;

/// The scene channel's schema (name, JSON Schema text), when this experiment logs scenes.
pub fn scene_schema(_exp: &Experiment) -> Option<(&'static str, &'static str)> {
    None
}

/// Runs one trial, with `/scene` messages when the experiment logs scenes.
pub fn run_trial_logged(exp: &Experiment, row: usize, trial: usize) -> Result<TrialResult> {
    run_trial(exp, row, trial)
}
