//! Records the runner emits, and the observer trait that receives them (logs, statistics).

use crate::belief::FactoredBelief;
use crate::domain::FactorSpec;
use crate::info::InfoSpace;
use crate::planner::PlanStats;

/// Sent once when an episode starts.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeStart<'a> {
    /// The domain's name.
    pub domain: &'a str,
    /// The human-facing factors.
    pub factors: &'a [FactorSpec],
    /// The information space.
    pub info_space: &'a InfoSpace,
    /// B_H⁰.
    pub human_belief: &'a FactoredBelief,
}

/// Sent at every (re)plan. A step with nothing to tell (the deferred window,
/// docs/ARCHITECTURE.md) sends a plan of that one step, unsearched: `planned_info` is
/// `[None]`, `planned_score` the null score and `stats` all zero but `runtime_s`.
#[derive(Debug, Clone, Copy)]
pub struct PlanRecord<'a> {
    /// The timestep the plan starts at.
    pub t: usize,
    /// Why the agent planned: `start`, `observation` (a violated determinization),
    /// `exhausted` (the acting plan ran out), `horizon` (the information window ran out, or
    /// a deferred one is planned) or
    /// `explored` (the last step gave another information than the plan's).
    pub reason: &'static str,
    /// `exact` or `pruned`.
    pub mode: &'static str,
    /// B_H when planning.
    pub start_belief: &'a FactoredBelief,
    /// τ_{B_A}, one belief per planned timestep.
    pub agent_belief_trajectory: &'a [FactoredBelief],
    /// The planned information per timestep.
    pub planned_info: &'a [Option<usize>],
    /// The plan's total score under the planning score.
    pub planned_score: f64,
    /// Search statistics.
    pub stats: PlanStats,
    /// Wall-clock time of the whole replan (acting plan, τ and the DAG search).
    pub runtime_s: f64,
}

/// Sent once per timestep.
#[derive(Debug, Clone, Copy)]
pub struct StepRecord<'a> {
    /// The timestep.
    pub t: usize,
    /// The action, as text.
    pub action: &'a str,
    /// R_E of the action.
    pub env_reward: f64,
    /// The information given (index into the space), or null.
    pub info: Option<usize>,
    /// B_A(info), when information was given.
    pub marginal: Option<f64>,
    /// B_A over the human-facing factors when the information was chosen.
    pub agent_belief: &'a FactoredBelief,
    /// B_H at the start of the step.
    pub human_belief_before: &'a FactoredBelief,
    /// B_H after T_H and the update.
    pub human_belief_after: &'a FactoredBelief,
    /// S_w(before) − S_w(after) under the true weights (when the true score has them).
    pub gain: Option<f64>,
    /// The true human score R_H.
    pub score: f64,
    /// The noisy score the agent saw, when learning.
    pub noisy_score: Option<f64>,
    /// The agent's predicted score for this step, when learning.
    pub predicted_score: Option<f64>,
    /// True when the information was an ε-greedy exploration pick.
    pub explored: bool,
    /// The repeat penalty the true score applied this step (0 when none).
    pub history_penalty: f64,
}

/// Sent once per learning step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainRecord {
    /// The timestep.
    pub t: usize,
    /// The minibatch loss.
    pub loss: f64,
    /// The exploration rate in use.
    pub epsilon: f64,
    /// Rows in the dataset.
    pub dataset_size: usize,
}

/// Sent once when an episode ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeSummary {
    /// Σ R_E.
    pub env_return: f64,
    /// Σ R_H (true scores).
    pub human_score: f64,
    /// Timesteps with non-null information.
    pub infos_given: usize,
    /// Timesteps taken.
    pub steps: usize,
    /// `infos_given / steps` (0 for an empty episode).
    pub info_per_step: f64,
    /// Wall-clock planning time over the episode.
    pub plan_runtime_s: f64,
    /// Number of (re)plans, the unsearched plans of deferred windows included.
    pub plans: usize,
    /// True when the domain reached a terminal state (false: step cap or stuck).
    pub terminated: bool,
}

/// Receives the runner's records. Every method defaults to doing nothing.
pub trait Observer {
    /// An episode starts.
    fn episode_start(&mut self, _record: &EpisodeStart<'_>) {}
    /// The agent (re)planned.
    fn plan(&mut self, _record: &PlanRecord<'_>) {}
    /// A timestep happened.
    fn step(&mut self, _record: &StepRecord<'_>) {}
    /// The agent trained its score model.
    fn train(&mut self, _record: &TrainRecord) {}
    /// The episode ended.
    fn episode_end(&mut self, _summary: &EpisodeSummary) {}
}

/// An observer that ignores everything.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoObserver;

impl Observer for NoObserver {}
