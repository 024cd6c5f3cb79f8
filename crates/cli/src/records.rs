//! The log contract's messages (docs/LOG_FORMAT.md) and the observer that
//! turns the runner's records into them.

use crate::config::{HumanSpec, LogConfig};
use infogive_core::belief::FactoredBelief;
use infogive_core::domain::FactorSpec;
use infogive_core::info::InfoSpace;
use infogive_core::observer::{
    EpisodeStart, EpisodeSummary, Observer, PlanRecord, StepRecord, TrainRecord,
};
use infogive_core::score::ScoreParams;
use serde::Serialize;

/// Simulated length of one timestep in the log's clock.
pub const STEP_NS: u64 = 100_000_000;

/// An information as logged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InfoMsg {
    /// Factor index.
    pub factor: usize,
    /// Values where it holds.
    pub values: Vec<usize>,
    /// Display text.
    pub text: String,
}

fn info_msg(space: &InfoSpace, j: Option<usize>) -> Option<InfoMsg> {
    j.map(|j| {
        let i = space.get(j);
        InfoMsg {
            factor: i.factor,
            values: i.values.clone(),
            text: i.text.clone(),
        }
    })
}

/// `/infogive/episode`.
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeMsg {
    /// Trial index within its row.
    pub trial: usize,
    /// Episode index within the trial.
    pub episode: usize,
    /// The trial's seed.
    pub seed: u64,
    /// Row label.
    pub row: String,
    /// Domain name.
    pub domain: String,
    /// The human-facing factors.
    pub factors: Vec<FactorSpec>,
    /// Per factor, per value.
    pub weights: Vec<Vec<f64>>,
    /// Per factor.
    pub factor_weights: Vec<f64>,
    /// Score parameters.
    pub score: ScoreMsg,
    /// ε of T_H.
    pub forward_epsilon: f64,
    /// B_H⁰.
    pub human_belief: Vec<Vec<f64>>,
    /// Every information, in index order.
    pub info_space: Vec<InfoMsg>,
}

/// The score parameters as logged.
#[derive(Debug, Clone, Serialize)]
pub struct ScoreMsg {
    /// f.
    pub f: String,
    /// Threshold.
    pub threshold: f64,
    /// Score below the threshold.
    pub below_threshold: f64,
    /// Null score.
    pub null: f64,
    /// Repeat penalty.
    pub repeat_penalty: f64,
}

impl From<&ScoreParams> for ScoreMsg {
    fn from(p: &ScoreParams) -> Self {
        Self {
            f: p.f.name().into(),
            threshold: p.threshold,
            below_threshold: p.below_threshold,
            null: p.null,
            repeat_penalty: p.repeat_penalty,
        }
    }
}

/// `/infogive/step`.
#[derive(Debug, Clone, Serialize)]
pub struct StepMsg {
    /// Trial.
    pub trial: usize,
    /// Episode.
    pub episode: usize,
    /// Timestep.
    pub t: usize,
    /// Action text.
    pub action: String,
    /// R_E.
    pub env_reward: f64,
    /// The information, or null.
    pub info: Option<InfoMsg>,
    /// B_A(info), or null.
    pub marginal: Option<f64>,
    /// B_A over the human-facing factors (null unless `[log] beliefs`).
    pub agent_belief: Option<Vec<Vec<f64>>>,
    /// B_H before (null unless `[log] beliefs`).
    pub human_belief_before: Option<Vec<Vec<f64>>>,
    /// B_H after (null unless `[log] beliefs`).
    pub human_belief_after: Option<Vec<Vec<f64>>>,
    /// Weighted gain.
    pub gain: Option<f64>,
    /// True score.
    pub score: f64,
    /// Noisy score (learning).
    pub noisy_score: Option<f64>,
    /// Predicted score (learning).
    pub predicted_score: Option<f64>,
    /// ε-greedy pick.
    pub explored: bool,
    /// Repeat penalty applied.
    pub history_penalty: f64,
}

/// `/infogive/plan`.
#[derive(Debug, Clone, Serialize)]
pub struct PlanMsg {
    /// Trial.
    pub trial: usize,
    /// Episode.
    pub episode: usize,
    /// Timestep the plan starts at.
    pub t: usize,
    /// Why.
    pub reason: String,
    /// exact or pruned.
    pub mode: String,
    /// B_H (null unless `[log] beliefs`).
    pub start_belief: Option<Vec<Vec<f64>>>,
    /// τ_{B_A} (null unless `[log] beliefs`).
    pub agent_belief_trajectory: Option<Vec<Vec<Vec<f64>>>>,
    /// Planned information per timestep.
    pub planned_info: Vec<Option<InfoMsg>>,
    /// Planned score.
    pub planned_score: f64,
    /// Nodes.
    pub nodes: u64,
    /// Edges scored.
    pub edges: u64,
    /// Merged.
    pub merged: u64,
    /// Pruned.
    pub pruned: u64,
    /// Wall-clock seconds of this replan (differs run to run).
    pub runtime_s: f64,
}

/// `/infogive/summary`.
#[derive(Debug, Clone, Serialize)]
pub struct SummaryMsg {
    /// Trial.
    pub trial: usize,
    /// Episode.
    pub episode: usize,
    /// Σ R_E.
    pub env_return: f64,
    /// Σ R_H.
    pub human_score: f64,
    /// Steps with information.
    pub infos_given: usize,
    /// Steps.
    pub steps: usize,
    /// infos_given / steps.
    pub info_per_step: f64,
    /// Wall-clock planning seconds (differs run to run).
    pub plan_runtime_s: f64,
    /// True when the episode reached a terminal state; false when the step cap cut it.
    pub terminated: bool,
}

/// `/infogive/train`.
#[derive(Debug, Clone, Serialize)]
pub struct TrainMsg {
    /// Trial.
    pub trial: usize,
    /// Episode.
    pub episode: usize,
    /// Timestep.
    pub t: usize,
    /// Loss.
    pub loss: f64,
    /// ε.
    pub epsilon: f64,
    /// Dataset rows.
    pub dataset_size: usize,
}

/// A topic of the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// `/infogive/episode`.
    Episode,
    /// `/infogive/step`.
    Step,
    /// `/infogive/plan`.
    Plan,
    /// `/infogive/summary`.
    Summary,
    /// `/infogive/train`.
    Train,
    /// `/scene` (foxglove.SceneUpdate).
    Scene,
}

impl Topic {
    /// The topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::Episode => "/infogive/episode",
            Topic::Step => "/infogive/step",
            Topic::Plan => "/infogive/plan",
            Topic::Summary => "/infogive/summary",
            Topic::Train => "/infogive/train",
            Topic::Scene => "/scene",
        }
    }
}

/// One serialized message with its position on the episode's simulated clock (in steps).
#[derive(Debug, Clone)]
pub struct LogMessage {
    /// Topic.
    pub topic: Topic,
    /// Position in steps from the episode's start (episode message 0, step t at t + 1,
    /// plans at their start step, the summary after the last step).
    pub slot: u64,
    /// The JSON bytes.
    pub json: Vec<u8>,
}

/// Per-step data the tests and plots use beyond the log.
#[derive(Debug, Clone, PartialEq)]
pub struct StepData {
    /// Info given.
    pub info: Option<usize>,
    /// True score.
    pub score: f64,
    /// Factor the information was about.
    pub factor: Option<usize>,
}

/// A hook that may add a message after each step (the zones scene).
pub type StepHook<'a> = Box<dyn FnMut(&StepRecord<'_>) -> Option<LogMessage> + 'a>;

/// Records an episode's messages in memory (one per trial, filled on a worker thread).
pub struct Recorder<'a> {
    trial: usize,
    episode: usize,
    seed: u64,
    row: &'a str,
    human: &'a HumanSpec,
    log: &'a LogConfig,
    info_space: Option<InfoSpace>,
    /// The messages, in order.
    pub messages: Vec<LogMessage>,
    /// Per-step data.
    pub steps: Vec<StepData>,
    /// The summary, once the episode ends.
    pub summary: Option<EpisodeSummary>,
    /// Extra messages to emit after each step (the zones scene), filled by the caller.
    pub after_step: Option<StepHook<'a>>,
    base: u64,
    last_slot: u64,
}

impl<'a> Recorder<'a> {
    /// A recorder for one episode.
    pub fn new(
        trial: usize,
        episode: usize,
        seed: u64,
        row: &'a str,
        human: &'a HumanSpec,
        log: &'a LogConfig,
    ) -> Self {
        Self {
            trial,
            episode,
            seed,
            row,
            human,
            log,
            info_space: None,
            messages: Vec::new(),
            steps: Vec::new(),
            summary: None,
            after_step: None,
            base: 0,
            last_slot: 0,
        }
    }

    /// Starts the next episode of the same trial.
    pub fn next_episode(&mut self) {
        self.episode += 1;
        self.base = self.last_slot + 1;
    }

    /// Slots used so far (the trial's length on the log clock).
    pub fn slots(&self) -> u64 {
        self.last_slot + 1
    }

    fn push(&mut self, topic: Topic, slot: u64, msg: &impl Serialize) {
        let json = serde_json::to_vec(msg).expect("log messages serialize");
        let slot = self.base + slot;
        self.last_slot = self.last_slot.max(slot);
        self.messages.push(LogMessage { topic, slot, json });
    }

    fn beliefs(&self, b: &FactoredBelief) -> Option<Vec<Vec<f64>>> {
        self.log.beliefs.then(|| b.to_factors())
    }
}

impl Observer for Recorder<'_> {
    fn episode_start(&mut self, r: &EpisodeStart<'_>) {
        self.info_space = Some(r.info_space.clone());
        let factors = r.factors.to_vec();
        let msg = EpisodeMsg {
            trial: self.trial,
            episode: self.episode,
            seed: self.seed,
            row: self.row.to_string(),
            domain: r.domain.to_string(),
            weights: vec![self.human.weights.clone(); factors.len()],
            factor_weights: vec![1.0; factors.len()],
            factors,
            score: ScoreMsg::from(&self.human.score),
            forward_epsilon: self.human.forward_epsilon,
            human_belief: r.human_belief.to_factors(),
            info_space: (0..r.info_space.len())
                .filter_map(|j| info_msg(r.info_space, Some(j)))
                .collect(),
        };
        self.push(Topic::Episode, 0, &msg);
    }

    fn plan(&mut self, r: &PlanRecord<'_>) {
        let space = self.info_space.as_ref().expect("episode started");
        let msg = PlanMsg {
            trial: self.trial,
            episode: self.episode,
            t: r.t,
            reason: r.reason.into(),
            mode: r.mode.into(),
            start_belief: self.beliefs(r.start_belief),
            agent_belief_trajectory: self.log.beliefs.then(|| {
                r.agent_belief_trajectory
                    .iter()
                    .map(FactoredBelief::to_factors)
                    .collect()
            }),
            planned_info: r.planned_info.iter().map(|&j| info_msg(space, j)).collect(),
            planned_score: r.planned_score,
            nodes: r.stats.nodes,
            edges: r.stats.edges,
            merged: r.stats.merged,
            pruned: r.stats.pruned,
            runtime_s: r.runtime_s,
        };
        self.push(Topic::Plan, r.t as u64 + 1, &msg);
    }

    fn step(&mut self, r: &StepRecord<'_>) {
        let space = self.info_space.as_ref().expect("episode started");
        let msg = StepMsg {
            trial: self.trial,
            episode: self.episode,
            t: r.t,
            action: r.action.to_string(),
            env_reward: r.env_reward,
            info: info_msg(space, r.info),
            marginal: r.marginal,
            agent_belief: self.beliefs(r.agent_belief),
            human_belief_before: self.beliefs(r.human_belief_before),
            human_belief_after: self.beliefs(r.human_belief_after),
            gain: r.gain,
            score: r.score,
            noisy_score: r.noisy_score,
            predicted_score: r.predicted_score,
            explored: r.explored,
            history_penalty: r.history_penalty,
        };
        self.steps.push(StepData {
            info: r.info,
            score: r.score,
            factor: r.info.map(|j| space.get(j).factor),
        });
        self.push(Topic::Step, r.t as u64 + 1, &msg);
        if let Some(hook) = self.after_step.as_mut()
            && let Some(mut m) = hook(r)
        {
            m.slot += self.base;
            self.last_slot = self.last_slot.max(m.slot);
            self.messages.push(m);
        }
    }

    fn train(&mut self, r: &TrainRecord) {
        let msg = TrainMsg {
            trial: self.trial,
            episode: self.episode,
            t: r.t,
            loss: r.loss,
            epsilon: r.epsilon,
            dataset_size: r.dataset_size,
        };
        self.push(Topic::Train, r.t as u64 + 1, &msg);
    }

    fn episode_end(&mut self, s: &EpisodeSummary) {
        self.summary = Some(*s);
        let msg = SummaryMsg {
            trial: self.trial,
            episode: self.episode,
            env_return: s.env_return,
            human_score: s.human_score,
            infos_given: s.infos_given,
            steps: s.steps,
            info_per_step: s.info_per_step,
            plan_runtime_s: s.plan_runtime_s,
            terminated: s.terminated,
        };
        let slot = s.steps as u64 + 1;
        self.push(Topic::Summary, slot, &msg);
    }
}
