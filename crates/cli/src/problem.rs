//! `infogive plan PROBLEM.json`: the planner for users of other languages.
//!
//! The fields use the log contract's names (docs/PLAN_JSON.md has an example).

use crate::error::bad_input;
use anyhow::{Context, Result};
use infogive_core::planner::{InfoPlanner, PlanMode, PlanProblem, PlanStats};
use infogive_core::prelude::*;
use serde::{Deserialize, Serialize};

/// An information as JSON: `{"factor", "values", "text"}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InfoJson {
    /// Factor index.
    pub factor: usize,
    /// Values where the fluent holds.
    pub values: Vec<usize>,
    /// Display text (optional on input).
    #[serde(default)]
    pub text: String,
}

impl From<&Information> for InfoJson {
    fn from(i: &Information) -> Self {
        Self {
            factor: i.factor,
            values: i.values.clone(),
            text: i.text.clone(),
        }
    }
}

/// The score section: every field optional, defaulting to the paper's values.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreJson {
    /// `identity`, `square` or `log`.
    pub f: GainFn,
    /// Threshold t (default 1).
    pub threshold: f64,
    /// Score below the threshold (default −10).
    pub below_threshold: f64,
    /// Null score (default 1e-3).
    pub null: f64,
    /// Repeat penalty (default 0: no history).
    pub repeat_penalty: f64,
}

impl Default for ScoreJson {
    fn default() -> Self {
        let p = ScoreParams::default();
        Self {
            f: p.f,
            threshold: p.threshold,
            below_threshold: p.below_threshold,
            null: p.null,
            repeat_penalty: p.repeat_penalty,
        }
    }
}

impl ScoreJson {
    /// As core parameters.
    pub fn params(&self) -> ScoreParams {
        ScoreParams {
            f: self.f,
            threshold: self.threshold,
            below_threshold: self.below_threshold,
            null: self.null,
            repeat_penalty: self.repeat_penalty,
        }
    }
}

fn default_mode() -> String {
    "pruned".into()
}

/// A planning problem as JSON.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemJson {
    /// Per factor, per value.
    pub weights: Vec<Vec<f64>>,
    /// Per factor (default all 1).
    #[serde(default)]
    pub factor_weights: Option<Vec<f64>>,
    /// The score.
    #[serde(default)]
    pub score: ScoreJson,
    /// ε of T_H (default 0).
    #[serde(default)]
    pub forward_epsilon: f64,
    /// B_H now.
    pub start_belief: Vec<Vec<f64>>,
    /// τ_{B_A}.
    pub agent_belief_trajectory: Vec<Vec<Vec<f64>>>,
    /// The information space (null is implicit).
    pub info_space: Vec<InfoJson>,
    /// `exact` or `pruned` (default).
    #[serde(default = "default_mode")]
    pub mode: String,
    /// Beam width in pruned mode (default 16).
    #[serde(default)]
    pub beam_width: Option<usize>,
    /// Node limit per layer in exact mode (default 1,000,000).
    #[serde(default)]
    pub max_nodes: Option<usize>,
    /// Whether information was given just before the plan starts (default false).
    #[serde(default)]
    pub previous_given: bool,
}

/// The answer.
#[derive(Debug, Clone, Serialize)]
pub struct PlanJson {
    /// Per timestep: null or the information.
    pub planned_info: Vec<Option<InfoJson>>,
    /// Total score of the plan.
    pub planned_score: f64,
    /// Search statistics (`nodes`, `edges`, `merged`, `pruned`, `runtime_s`).
    pub stats: PlanStats,
}

/// Parses, checks and solves a problem; every input error is [`crate::error::BadInput`].
pub fn solve_json(text: &str) -> Result<PlanJson> {
    let p: ProblemJson =
        serde_json::from_str(text).map_err(|e| bad_input(format!("problem JSON: {e}")))?;
    let start = FactoredBelief::from_factors(&p.start_belief, "start_belief").map_err(bad_input)?;
    let weights = Weights::new(&p.weights, p.factor_weights.as_deref()).map_err(bad_input)?;
    weights
        .check_layout(start.layout(), "start_belief")
        .map_err(bad_input)?;
    let trajectory = p
        .agent_belief_trajectory
        .iter()
        .enumerate()
        .map(|(t, b)| {
            let b = FactoredBelief::from_factors(b, &format!("agent_belief_trajectory[{t}]"))?;
            weights.check_layout(b.layout(), &format!("agent_belief_trajectory[{t}]"))?;
            Ok(b)
        })
        .collect::<Result<Vec<_>, CoreError>>()
        .map_err(bad_input)?;
    let infos = InfoSpace::new(
        p.info_space
            .iter()
            .map(|i| Information::new(i.factor, i.values.clone(), i.text.clone()))
            .collect(),
        start.layout(),
    )
    .map_err(bad_input)?;
    let forward = SymmetricNoise::new(p.forward_epsilon).map_err(bad_input)?;
    let score = EntropyScore::new(weights, p.score.params()).map_err(bad_input)?;
    let mode = match p.mode.as_str() {
        "exact" => PlanMode::Exact {
            max_nodes: p.max_nodes.unwrap_or(PlanMode::DEFAULT_MAX_NODES),
        },
        "pruned" => PlanMode::Pruned {
            beam_width: p.beam_width.unwrap_or(PlanMode::DEFAULT_BEAM_WIDTH),
        },
        other => {
            return Err(bad_input(format!(
                "mode = {other:?} is not allowed, allowed: \"exact\" or \"pruned\""
            )));
        }
    };
    let problem = PlanProblem {
        forward: &forward,
        score: &score,
        start: &start,
        trajectory: &trajectory,
        infos: &infos,
        previous_given: p.previous_given,
    };
    let plan = InfoPlanner::new(mode)
        .plan(&problem)
        .map_err(|e| match e {
            CoreError::NodeLimit { .. } => anyhow::Error::new(e),
            other => bad_input(other),
        })
        .context("planning")?;
    Ok(PlanJson {
        planned_info: plan
            .infos
            .iter()
            .map(|c| c.map(|j| InfoJson::from(infos.get(j))))
            .collect(),
        planned_score: plan.score,
        stats: plan.stats,
    })
}
