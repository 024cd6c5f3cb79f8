//! `infogive plan PROBLEM.json`: the planner for users of other languages.
//!
//! The fields use the log contract's names (docs/PLAN_JSON.md has an example).

use crate::error::bad_input;
use anyhow::{Context, Result};
use infogive_core::planner::{InfoPlanner, PlanMode, PlanProblem, PlanStats};
use infogive_core::prelude::*;
use serde::{Deserialize, Serialize};

/// The largest problem file (or stdin) `infogive plan` reads: 1 GiB.
pub const MAX_PROBLEM_BYTES: u64 = 1 << 30;
/// The widest beam (`beam_width`), the same bound as `[planner] beam_width` in configs.
pub const MAX_BEAM_WIDTH: usize = 100_000;
/// The largest node limit (`max_nodes`) in exact mode; the memory budget usually binds first.
pub const MAX_MAX_NODES: usize = 10_000_000;
/// The planner's estimated working memory may not exceed this: 4 GiB.
pub const MEMORY_BUDGET_BYTES: u64 = 4 << 30;
/// The value masks of the information space (one byte per information per value of its
/// factor) may take at most this: 256 MiB.
pub const MAX_INFO_MASK_BYTES: u64 = 1 << 28;
/// Estimated bytes of one candidate edge in pruned mode (measured: about 50).
const CANDIDATE_BYTES_PRUNED: u64 = 64;
/// Estimated bytes of one candidate edge in exact mode, where every candidate of a layer is
/// hashed and kept until the layer is merged (measured: about 240).
const CANDIDATE_BYTES_EXACT: u64 = 256;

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
    let shape = Shape::of(&p, start.layout());
    if shape.mask_bytes > MAX_INFO_MASK_BYTES {
        return Err(bad_input(format!(
            "info_space: {} informations need {} bytes of value masks (one byte per value of \
             each information's factor), allowed: at most {MAX_INFO_MASK_BYTES} (256 MiB)",
            p.info_space.len(),
            shape.mask_bytes
        )));
    }
    let (mode, lowered_default) = plan_mode(&p, &shape)?;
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
        .map_err(|e| match (e, lowered_default) {
            (e @ CoreError::NodeLimit { .. }, Some(cap)) => anyhow::Error::new(e).context(format!(
                "max_nodes was not given and defaulted to {cap}, not {}, to keep this \
                 problem's search within {} GiB",
                PlanMode::DEFAULT_MAX_NODES,
                MEMORY_BUDGET_BYTES >> 30
            )),
            (e @ CoreError::NodeLimit { .. }, None) => anyhow::Error::new(e),
            (other, _) => bad_input(other),
        })
        .context("planning")?;
    if !plan.score.is_finite() {
        return Err(bad_input(format!(
            "the plan's total score is {}: the problem's weights or score parameters are too \
             large, allowed: magnitudes at most {:e}",
            plan.score,
            infogive_core::score::MAX_SCORE_MAGNITUDE
        )));
    }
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

/// The sizes the planner's memory grows with.
struct Shape {
    /// Values of a belief, all factors together.
    width: u64,
    /// Factors.
    factors: u64,
    /// Planned timesteps.
    steps: u64,
    /// Informations, null included: the candidate edges of a node.
    edges: u64,
    /// Bytes of the information space's value masks.
    mask_bytes: u64,
}

impl Shape {
    fn of(p: &ProblemJson, layout: &Layout) -> Self {
        let mask_bytes = p
            .info_space
            .iter()
            .filter(|i| i.factor < layout.num_factors())
            .map(|i| layout.size(i.factor) as u64)
            .fold(0u64, u64::saturating_add);
        Self {
            width: layout.len() as u64,
            factors: layout.num_factors() as u64,
            steps: p.agent_belief_trajectory.len() as u64,
            edges: p.info_space.len() as u64 + 1,
            mask_bytes,
        }
    }

    /// Estimated bytes per node a layer may hold (per beam slot, or per node of exact mode's
    /// limit): the node's belief and factor entropies in two layers, its back-pointer in
    /// every layer, bookkeeping, and its candidate edges.
    fn slot_bytes(&self, exact: bool) -> u64 {
        let per_edge = if exact {
            CANDIDATE_BYTES_EXACT
        } else {
            CANDIDATE_BYTES_PRUNED
        };
        [
            64,
            self.width.saturating_mul(16),
            self.factors.saturating_mul(16),
            self.steps.saturating_mul(8),
            self.edges.saturating_mul(per_edge),
        ]
        .into_iter()
        .fold(0u64, u64::saturating_add)
    }

    /// The most nodes per layer whose estimated memory fits [`MEMORY_BUDGET_BYTES`].
    fn node_cap(&self, exact: bool) -> usize {
        let budget = MEMORY_BUDGET_BYTES.saturating_sub(self.mask_bytes);
        usize::try_from(budget / self.slot_bytes(exact)).unwrap_or(usize::MAX)
    }

    /// Why the limit is what it is, for messages.
    fn why(&self, exact: bool) -> String {
        format!(
            "the search's estimated memory, about {} bytes per node for {} belief values, {} \
             informations and {} timesteps, must stay within {} GiB",
            self.slot_bytes(exact),
            self.width,
            self.edges - 1,
            self.steps,
            MEMORY_BUDGET_BYTES >> 30
        )
    }
}

/// The search mode with its limit checked; the second value is set when exact mode's default
/// limit had to be lowered to fit the memory budget.
fn plan_mode(p: &ProblemJson, shape: &Shape) -> Result<(PlanMode, Option<usize>)> {
    // The other mode's limit, when given, is checked against its own range too: a bad
    // value is never silently ignored.
    let (unused_key, unused, unused_max) = if p.mode == "exact" {
        ("beam_width", p.beam_width, MAX_BEAM_WIDTH)
    } else {
        ("max_nodes", p.max_nodes, MAX_MAX_NODES)
    };
    if let Some(n) = unused.filter(|&n| n == 0 || n > unused_max) {
        return Err(bad_input(format!(
            "{unused_key} = {n} is out of range, allowed: 1..={unused_max} (checked though \
             mode = {:?} does not use it)",
            p.mode
        )));
    }
    let (exact, key, hard_max) = match p.mode.as_str() {
        "exact" => (true, "max_nodes", MAX_MAX_NODES),
        "pruned" => (false, "beam_width", MAX_BEAM_WIDTH),
        other => {
            return Err(bad_input(format!(
                "mode = {other:?} is not allowed, allowed: \"exact\" or \"pruned\""
            )));
        }
    };
    let cap = shape.node_cap(exact).min(hard_max);
    if cap == 0 {
        return Err(bad_input(format!(
            "the problem is too large to plan: not even {key} = 1 fits ({})",
            shape.why(exact)
        )));
    }
    let given = if exact { p.max_nodes } else { p.beam_width };
    let (limit, lowered) = match given {
        Some(n) if n == 0 || n > hard_max => {
            return Err(bad_input(format!(
                "{key} = {n} is out of range, allowed: 1..={cap}{}",
                if cap < hard_max {
                    format!(" for this problem ({})", shape.why(exact))
                } else {
                    String::new()
                }
            )));
        }
        Some(n) if n > cap => {
            return Err(bad_input(format!(
                "{key} = {n} is out of range for this problem, allowed: 1..={cap} ({})",
                shape.why(exact)
            )));
        }
        Some(n) => (n, None),
        None if exact && PlanMode::DEFAULT_MAX_NODES > cap => (cap, Some(cap)),
        None if exact => (PlanMode::DEFAULT_MAX_NODES, None),
        None if PlanMode::DEFAULT_BEAM_WIDTH > cap => {
            return Err(bad_input(format!(
                "beam_width (default {}) is out of range for this problem, allowed: 1..={cap} \
                 ({}); set a smaller beam_width",
                PlanMode::DEFAULT_BEAM_WIDTH,
                shape.why(exact)
            )));
        }
        None => (PlanMode::DEFAULT_BEAM_WIDTH, None),
    };
    let mode = if exact {
        PlanMode::Exact { max_nodes: limit }
    } else {
        PlanMode::Pruned { beam_width: limit }
    };
    Ok((mode, lowered))
}
