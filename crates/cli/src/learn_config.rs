//! The `[learn]` section of a config (docs/LEARNING.md): what it may hold, checked once
//! into a [`LearnConfig`] whose every value is in range.

use crate::config::Row;
use crate::error::bad_input;
use anyhow::Result;
use infogive_core::score::MAX_SCORE_MAGNITUDE;
use infogive_learn::prelude::*;
use serde::{Deserialize, Serialize};

/// The most episodes a trial may ask for.
pub const MAX_EPISODES: usize = 100_000;
/// A window of this many episodes must reach the target ratio to count as recovered.
pub const RECOVERY_WINDOW: usize = 3;
/// The fraction of the oracle's score that counts as learned.
pub const TARGET_RATIO: f64 = 0.9;
use infogive_learn::mlp::param_count;
/// The network's bounds are the learn crate's: the CLI checks them first, to name its keys.
pub use infogive_learn::mlp::{
    MAX_BATCH, MAX_BATCH_VALUES, MAX_HIDDEN_LAYERS, MAX_HIDDEN_WIDTH, MAX_PARAMS,
};

/// `[learn.epsilon]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawEpsilon {
    /// ε at the first episode (default 1).
    pub start: f64,
    /// The floor (default 0.01).
    pub end: f64,
    /// Episodes from start to end (default 20).
    pub decay_episodes: f64,
}

impl Default for RawEpsilon {
    fn default() -> Self {
        Self {
            start: 1.0,
            end: 0.01,
            decay_episodes: 20.0,
        }
    }
}

/// `[learn.mlp]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawMlp {
    /// Hidden widths (default [100, 50]).
    pub hidden: Vec<usize>,
    /// Step size (default 0.1).
    pub learning_rate: f64,
    /// ℓ2 scale (default 1e-7).
    pub l2: f64,
    /// Batch rows (default 100).
    pub batch: usize,
    /// The hidden layers' activation: `sigmoid` (default, the paper's), `tanh` or `relu`.
    pub activation: Activation,
}

impl Default for RawMlp {
    fn default() -> Self {
        let m = MlpConfig::default();
        Self {
            hidden: m.hidden,
            learning_rate: m.learning_rate,
            l2: m.l2,
            batch: m.batch_size,
            activation: m.activation,
        }
    }
}

/// `[[learn.changes]]`: the human's preferences change at an episode.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PreferenceChange {
    /// The first episode (0-based) with the new weights.
    pub episode: usize,
    /// The new weights (same shape as `human.weights`).
    pub weights: Vec<f64>,
    /// ε restarts its decay from this value.
    pub epsilon: f64,
    /// Episodes over which the restarted ε decays to `epsilon.end` (default: the first
    /// decay's `decay_episodes`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decay_episodes: Option<f64>,
}

/// `[learn]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawLearn {
    /// Independent trials (default 5).
    pub trials: usize,
    /// Episodes per trial (default 60).
    pub episodes: usize,
    /// σ of the human's score noise (default 1).
    pub noise_sigma: f64,
    /// The ε schedule.
    pub epsilon: RawEpsilon,
    /// The network.
    pub mlp: RawMlp,
    /// History-based f: the network sees the previous step's bit (needs
    /// `human.repeat_penalty` > 0). Default false.
    pub history: bool,
    /// The `given` bit in the network's input (default false).
    pub given_bit: bool,
    /// Targets are divided by this for training (default 1).
    pub target_scale: f64,
    /// Minibatch steps per timestep (default 1, Algorithm 3's).
    pub train_steps: usize,
    /// Sum the input features over factors per value (the human's weights are the same
    /// for every factor); default false (the paper's input, one feature per entry).
    pub fold_factors: bool,
    /// Bound on the dataset D, rows (default none: unbounded); once full, new rows
    /// replace the oldest, so stale scores leave D after a preference change.
    pub capacity: Option<usize>,
    /// Preference changes, by episode.
    pub changes: Vec<PreferenceChange>,
}

/// Trials of a learn config without `learn.trials`.
pub const DEFAULT_TRIALS: usize = 5;

impl Default for RawLearn {
    fn default() -> Self {
        Self {
            trials: DEFAULT_TRIALS,
            episodes: 60,
            noise_sigma: infogive_learn::train::DEFAULT_NOISE_SIGMA,
            epsilon: RawEpsilon::default(),
            mlp: RawMlp::default(),
            history: false,
            given_bit: false,
            target_scale: 1.0,
            train_steps: 1,
            fold_factors: false,
            capacity: None,
            changes: Vec::new(),
        }
    }
}

/// `[learn]`, checked.
#[derive(Debug, Clone)]
pub struct LearnConfig {
    /// Trials.
    pub trials: usize,
    /// Episodes per trial.
    pub episodes: usize,
    /// The agent's settings.
    pub agent: AgentConfig,
    /// σ of the simulated human's score noise.
    pub noise_sigma: f64,
    /// ε decay length, episodes.
    pub decay_episodes: f64,
    /// Preference changes, sorted by episode.
    pub changes: Vec<PreferenceChange>,
}

fn out_of_range(key: &str, found: impl std::fmt::Display, allowed: &str) -> anyhow::Error {
    bad_input(format!(
        "{key} = {found} is out of range, allowed: {allowed}"
    ))
}

fn hidden_list(hidden: &[usize]) -> String {
    let widths: Vec<String> = hidden.iter().map(ToString::to_string).collect();
    format!("[{}]", widths.join(", "))
}

/// The limits of `[learn.mlp]` that do not depend on the domain: every hidden width, the
/// number of hidden layers, the parameters behind the first hidden layer, the batch and
/// its activations.
fn check_mlp_shape(hidden: &[usize], batch: usize) -> Result<()> {
    if hidden.len() > MAX_HIDDEN_LAYERS {
        return Err(bad_input(format!(
            "learn.mlp.hidden has {} layers, allowed: at most {MAX_HIDDEN_LAYERS}",
            hidden.len()
        )));
    }
    for (i, &h) in hidden.iter().enumerate() {
        if !(1..=MAX_HIDDEN_WIDTH).contains(&h) {
            return Err(out_of_range(
                &format!("learn.mlp.hidden[{i}]"),
                h,
                &format!("1..={MAX_HIDDEN_WIDTH}"),
            ));
        }
    }
    let mut dims = hidden.to_vec();
    dims.push(1);
    let params = param_count(&dims);
    if params > MAX_PARAMS {
        return Err(bad_input(format!(
            "learn.mlp.hidden = {} has {params} parameters after the input layer, allowed: at most {MAX_PARAMS} in all (weights and biases, the input layer included)",
            hidden_list(hidden)
        )));
    }
    if !(1..=MAX_BATCH).contains(&batch) {
        return Err(out_of_range(
            "learn.mlp.batch",
            batch,
            &format!("1..={MAX_BATCH}"),
        ));
    }
    let units = hidden.iter().sum::<usize>() + 1;
    if batch.saturating_mul(units) > MAX_BATCH_VALUES {
        return Err(bad_input(format!(
            "learn.mlp.batch = {batch} with learn.mlp.hidden = {} needs {} activations a batch (batch x (sum of hidden widths + 1)), allowed: at most {MAX_BATCH_VALUES}; lower learn.mlp.batch or the hidden widths",
            hidden_list(hidden),
            batch.saturating_mul(units)
        )));
    }
    Ok(())
}

/// The limits of `[learn.mlp]` that depend on the network's input width (known once the
/// domain is built): all parameters, and the rows of a batch.
pub fn check_network_size(mlp: &MlpConfig, input_width: usize) -> Result<()> {
    let mut dims = vec![input_width];
    dims.extend_from_slice(&mlp.hidden);
    dims.push(1);
    let params = param_count(&dims);
    if params > MAX_PARAMS {
        return Err(bad_input(format!(
            "learn.mlp.hidden = {} on this domain's input of {input_width} features has {params} parameters, allowed: at most {MAX_PARAMS} (weights and biases, the input layer included); lower the hidden widths (the first one above all) or set learn.fold_factors = true",
            hidden_list(&mlp.hidden)
        )));
    }
    let values = mlp.batch_size.saturating_mul(input_width);
    if values > MAX_BATCH_VALUES {
        return Err(bad_input(format!(
            "learn.mlp.batch = {} on this domain's input of {input_width} features needs {values} values a batch (batch x input width), allowed: at most {MAX_BATCH_VALUES}; lower learn.mlp.batch",
            mlp.batch_size
        )));
    }
    Ok(())
}

impl LearnConfig {
    /// Parses and checks `[learn]` (absent: all defaults) against the experiment's row.
    pub fn from_table(table: Option<toml::Table>, row: &Row) -> Result<Self> {
        let raw: RawLearn = match table {
            None => RawLearn::default(),
            Some(t) => RawLearn::deserialize(toml::Value::Table(t))
                .map_err(|e| bad_input(format!("[learn]: {e}")))?,
        };
        if !(1..=crate::config::MAX_TRIALS).contains(&raw.trials) {
            return Err(out_of_range(
                "learn.trials",
                raw.trials,
                &format!("1..={}", crate::config::MAX_TRIALS),
            ));
        }
        if !(1..=MAX_EPISODES).contains(&raw.episodes) {
            return Err(out_of_range(
                "learn.episodes",
                raw.episodes,
                &format!("1..={MAX_EPISODES}"),
            ));
        }
        if !(0.0..=MAX_SCORE_MAGNITUDE).contains(&raw.noise_sigma) {
            return Err(out_of_range(
                "learn.noise_sigma",
                infogive_core::score::compact(raw.noise_sigma),
                "a number in [0, 1e100]",
            ));
        }
        let e = &raw.epsilon;
        if !(0.0..=1.0).contains(&e.start) {
            return Err(out_of_range("learn.epsilon.start", e.start, "[0, 1]"));
        }
        if !(e.end > 0.0 && e.end <= 1.0) {
            return Err(out_of_range("learn.epsilon.end", e.end, "(0, 1]"));
        }
        if !(e.decay_episodes.is_finite() && e.decay_episodes > 0.0) {
            return Err(out_of_range(
                "learn.epsilon.decay_episodes",
                e.decay_episodes,
                "a finite number > 0",
            ));
        }
        let epsilon = EpsilonSchedule::new(e.start, e.end, e.decay_episodes).map_err(bad_input)?;
        let m = &raw.mlp;
        check_mlp_shape(&m.hidden, m.batch)?;
        let mlp = MlpConfig {
            hidden: m.hidden.clone(),
            learning_rate: m.learning_rate,
            l2: m.l2,
            batch_size: m.batch,
            activation: m.activation,
            ..MlpConfig::default()
        };
        mlp.check().map_err(|e| {
            bad_input(format!("learn.{}", e).replace("mlp.batch_size", "mlp.batch"))
        })?;
        use infogive_learn::agent::{MAX_TARGET_SCALE, MIN_TARGET_SCALE};
        if !(MIN_TARGET_SCALE..=MAX_TARGET_SCALE).contains(&raw.target_scale) {
            return Err(out_of_range(
                "learn.target_scale",
                infogive_core::score::compact(raw.target_scale),
                "a number in [1e-100, 1e100]",
            ));
        }
        if !(1..=1000).contains(&raw.train_steps) {
            return Err(out_of_range(
                "learn.train_steps",
                raw.train_steps,
                "1..=1000",
            ));
        }
        if raw.capacity == Some(0) {
            return Err(out_of_range(
                "learn.capacity",
                0,
                ">= 1, or absent for unbounded",
            ));
        }
        if raw.history && row.human.score.repeat_penalty <= 0.0 {
            return Err(bad_input(
                "learn.history = true needs human.repeat_penalty > 0 (the penalty for information on consecutive steps)",
            ));
        }
        // Checked in the file's order, so an error names the entry as the file numbers it
        // (`learn.changes[i]` is the i-th `[[learn.changes]]`, from 0), sorted after.
        let mut first_at = std::collections::HashMap::new();
        for (i, c) in raw.changes.iter().enumerate() {
            if c.episode == 0 || c.episode >= raw.episodes {
                return Err(out_of_range(
                    &format!("learn.changes[{i}].episode"),
                    c.episode,
                    &format!("1..{} (within learn.episodes)", raw.episodes),
                ));
            }
            if let Some(j) = first_at.insert(c.episode, i) {
                return Err(bad_input(format!(
                    "learn.changes[{i}].episode = {} repeats learn.changes[{j}].episode, allowed: one change per episode",
                    c.episode
                )));
            }
            if !(0.0..=1.0).contains(&c.epsilon) {
                return Err(out_of_range(
                    &format!("learn.changes[{i}].epsilon"),
                    c.epsilon,
                    "[0, 1]",
                ));
            }
            if let Some(d) = c.decay_episodes
                && !(d.is_finite() && d > 0.0)
            {
                return Err(out_of_range(
                    &format!("learn.changes[{i}].decay_episodes"),
                    infogive_core::score::compact(d),
                    "a finite number > 0",
                ));
            }
            if c.weights.len() != row.human.weights.len() {
                return Err(bad_input(format!(
                    "learn.changes[{i}].weights has {} entries, allowed: exactly {} (as human.weights)",
                    c.weights.len(),
                    row.human.weights.len()
                )));
            }
            if let Some((j, w)) = c
                .weights
                .iter()
                .enumerate()
                .find(|(_, w)| !(0.0..=MAX_SCORE_MAGNITUDE).contains(*w))
            {
                return Err(out_of_range(
                    &format!("learn.changes[{i}].weights[{j}]"),
                    infogive_core::score::compact(*w),
                    &format!("a number in [0, {MAX_SCORE_MAGNITUDE:e}] (as [human] weights)"),
                ));
            }
        }
        let mut changes = raw.changes.clone();
        changes.sort_by_key(|c| c.episode);
        Ok(Self {
            trials: raw.trials,
            episodes: raw.episodes,
            agent: AgentConfig {
                mlp,
                epsilon,
                target_scale: raw.target_scale,
                given_bit: raw.given_bit,
                history: raw.history,
                train_steps: raw.train_steps,
                capacity: raw.capacity,
                // Set per domain in `run_trial_in` (values per factor).
                fold_values: raw.fold_factors.then_some(0),
                ..AgentConfig::default()
            },
            noise_sigma: raw.noise_sigma,
            decay_episodes: e.decay_episodes,
            changes,
        })
    }

    /// The true weights in force at `episode`.
    pub fn weights_at<'a>(&'a self, base: &'a [f64], episode: usize) -> &'a [f64] {
        self.changes
            .iter()
            .rev()
            .find(|c| c.episode <= episode)
            .map_or(base, |c| &c.weights)
    }
}
