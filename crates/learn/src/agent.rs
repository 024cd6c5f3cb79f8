//! The learning agent of Algorithm 3 (§5.2) as core's [`InfoAgent`]: the runner acts and
//! plans, this agent picks the information ε-greedily, hears the simulated human's noisy
//! score s̃ = R_H + N(0, σ²) (a [`NoisyHuman`](crate::train::NoisyHuman) the runner holds,
//! [`run_episode_reported`](infogive_core::runner::run_episode_reported): the agent never
//! sees R_H), stores `(B_H, B_H', s̃)` and takes a minibatch step every timestep (lines
//! 7–11). The runner replans at each episode start, on every violated determinization,
//! when the acting plan or the information window runs out, and at the step after an
//! explored information other than the plan's, with whatever
//! [`InfoAgent::planning_score`] returns then: the current network.
//!
//! # Target scale
//! The network regresses `s̃ / target_scale` and the planning score multiplies its output
//! back ([`ScaledScore`]). With scale 1 this is the paper's setup. Scores of the paper's
//! weights run into the hundreds, and plain gradient descent at learning rate 0.1 on a
//! linear output fed by 50 sigmoid units overshoots targets that large; a scale near the
//! typical score keeps the step size the paper's (see docs/LEARNING.md).
//!
//! # Knobs beyond the paper's loop
//! [`AgentConfig::train_steps`] takes several minibatch steps per timestep (Algorithm 3:
//! one), and [`AgentConfig::fold_values`] sums the input over factors ([`Input::Folded`]).
//! Both default to the paper's behaviour; docs/LEARNING.md has the measurements.
//!
//! # History
//! With [`AgentConfig::history`] the network's input carries the previous-step bit
//! ([`FeatureSpec::history_bit`]), so [`Score::uses_history`] is true and the planner keeps
//! "information given on the previous step" in its nodes (Figure 3 right).
//!
//! # Determinism
//! Every random draw of the agent (initial weights, minibatches, ε-greedy) comes from a
//! ChaCha8 stream seeded from [`LearningAgent::new`]'s seed, and the simulated human's
//! noise from [`human_noise_seed`] of the same seed, so one seed gives one run, whatever the
//! thread count.

use crate::cache::{PredictionCache, next_network_id};
use crate::error::{LearnError, Result};
use crate::features::FeatureSpec;
use crate::learned_score::{LearnedScore, LearnedScoreConfig};
use crate::mlp::{Mlp, MlpConfig, Scratch};
use crate::train::{Dataset, EpsilonSchedule, MinibatchSampler};
use infogive_core::info::InfoSpace;
use infogive_core::observer::TrainRecord;
use infogive_core::runner::{Choice, Feedback, InfoAgent};
use infogive_core::score::{Score, ScoreInput};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cell::{OnceCell, RefCell};

/// Settings of a [`LearningAgent`].
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    /// The network (its `seed` is replaced by one derived from the agent's seed).
    pub mlp: MlpConfig,
    /// The ε schedule (1 → 1e−2 over 20 episodes by default, the paper's).
    pub epsilon: EpsilonSchedule,
    /// Targets are divided by this before training, predictions multiplied (> 0, default 1).
    pub target_scale: f64,
    /// Give the network the `given` bit (default false).
    pub given_bit: bool,
    /// Give the network the previous-step bit, for a history-based f (default false).
    pub history: bool,
    /// Null information (default: the fixed 1e−3, not learned).
    pub score: LearnedScoreConfig,
    /// Bound on the dataset D (default none: unbounded, as in the paper).
    pub capacity: Option<usize>,
    /// Minibatch steps per timestep (≥ 1; default 1, Algorithm 3's).
    pub train_steps: usize,
    /// Fold the input over factors (see [`Input::Folded`]): `Some(values per factor)`.
    /// Default none (the paper's input, one feature per belief entry).
    pub fold_values: Option<usize>,
}

impl Default for AgentConfig {
    fn default() -> Self {
        Self {
            mlp: MlpConfig::default(),
            epsilon: EpsilonSchedule::default(),
            target_scale: 1.0,
            given_bit: false,
            history: false,
            score: LearnedScoreConfig::default(),
            capacity: None,
            train_steps: 1,
            fold_values: None,
        }
    }
}

/// A learned score whose network predicts `score / scale`: outputs are multiplied back.
/// Null steps score the configured null score (not scaled) unless null is learned.
#[derive(Debug, Clone)]
pub struct ScaledScore {
    inner: LearnedScore,
    scale: f64,
    null_score: f64,
}

impl ScaledScore {
    /// Wraps `inner` (built with null score `null_score / scale`) at `scale`.
    pub fn new(inner: LearnedScore, scale: f64, null_score: f64) -> Self {
        Self {
            inner,
            scale,
            null_score,
        }
    }

    /// The network-backed score in training units.
    pub fn inner(&self) -> &LearnedScore {
        &self.inner
    }

    /// The target scale.
    pub fn scale(&self) -> f64 {
        self.scale
    }
}

impl Score for ScaledScore {
    fn score(&self, input: &ScoreInput<'_>) -> f64 {
        if !input.given && !self.inner.config().learn_null {
            return self.null_score;
        }
        self.scale * self.inner.score(input)
    }

    fn score_batch(
        &self,
        before: &[f64],
        afters: &[f64],
        given: &[bool],
        previous_given: bool,
        out: &mut [f64],
    ) {
        self.inner
            .score_batch(before, afters, given, previous_given, out);
        let learn_null = self.inner.config().learn_null;
        for (o, &g) in out.iter_mut().zip(given) {
            *o = if g || learn_null {
                *o * self.scale
            } else {
                self.null_score
            };
        }
    }

    fn uses_history(&self) -> bool {
        self.inner.uses_history()
    }
}

/// The network's input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// The paper's (§6): the change in p ln p of every belief entry, then the bits.
    Entries(FeatureSpec),
    /// The same changes summed over factors, per value index (every factor has `values`
    /// values), then the bits. When every factor has the same weights (as in all of the
    /// paper's experiments, §6), the weighted gain Σ_k Σ_v w_v Δ(p ln p)_{k,v} depends on
    /// the belief change only through these sums, so nothing the score needs is lost,
    /// and what is learned about one factor holds for all of them.
    Folded {
        /// The entry features and bits before folding.
        spec: FeatureSpec,
        /// Values per factor.
        values: usize,
    },
}

impl Input {
    /// Features per network input row.
    pub fn width(&self) -> usize {
        match self {
            Input::Entries(spec) => spec.width(),
            Input::Folded { spec, values } => spec.width() - spec.belief_len + values,
        }
    }

    /// The entry-level spec.
    pub fn spec(&self) -> &FeatureSpec {
        match self {
            Input::Entries(spec) | Input::Folded { spec, .. } => spec,
        }
    }

    /// Writes one row into `out` (`self.width()` long); `entries` is scratch.
    fn write(&self, step: &ScoreInput<'_>, entries: &mut Vec<f64>, out: &mut [f64]) {
        match self {
            Input::Entries(spec) => spec.write(
                step.before,
                step.after,
                step.given,
                step.previous_given,
                out,
            ),
            Input::Folded { spec, values } => {
                entries.resize(spec.width(), 0.0);
                spec.write(
                    step.before,
                    step.after,
                    step.given,
                    step.previous_given,
                    entries,
                );
                fold(entries, spec.belief_len, *values, out);
            }
        }
    }
}

/// Sums `entries[..n]` by value index (period `values`) into `out[..values]`, then copies
/// the bits after entry `n`.
fn fold(entries: &[f64], n: usize, values: usize, out: &mut [f64]) {
    out[..values].iter_mut().for_each(|o| *o = 0.0);
    for chunk in entries[..n].chunks_exact(values) {
        for (o, &x) in out.iter_mut().zip(chunk) {
            *o += x;
        }
    }
    out[values..].copy_from_slice(&entries[n..]);
}

/// A network on folded features ([`Input::Folded`]) as a score, outputs multiplied by a
/// scale; batched like [`LearnedScore`], with per-thread buffers.
#[derive(Debug, Clone)]
pub struct FoldedScore {
    mlp: Mlp,
    /// The network's identity for the prediction cache.
    network: u64,
    input: Input,
    scale: f64,
    null_score: f64,
    learn_null: bool,
}

#[derive(Default)]
struct FoldScratch {
    entries: Vec<f64>,
    rows: Vec<f64>,
    picked: Vec<usize>,
    pred: Vec<f64>,
    mlp: Scratch,
    cache: PredictionCache,
}

thread_local! {
    static FOLD_SCRATCH: RefCell<FoldScratch> = RefCell::new(FoldScratch::default());
}

impl Score for FoldedScore {
    fn score(&self, input: &ScoreInput<'_>) -> f64 {
        let mut out = [0.0];
        self.score_batch(
            input.before,
            input.after,
            &[input.given],
            input.previous_given,
            &mut out,
        );
        out[0]
    }

    fn score_batch(
        &self,
        before: &[f64],
        afters: &[f64],
        given: &[bool],
        previous_given: bool,
        out: &mut [f64],
    ) {
        let n = self.input.spec().belief_len;
        let w = self.input.width();
        assert_eq!(afters.len(), given.len() * n, "folded score: afters/given");
        assert_eq!(out.len(), given.len(), "folded score: out/given");
        let mut run = |s: &mut FoldScratch| {
            s.picked.clear();
            for (r, (&g, o)) in given.iter().zip(out.iter_mut()).enumerate() {
                if g || self.learn_null {
                    s.picked.push(r);
                } else {
                    *o = self.null_score;
                }
            }
            let k = s.picked.len();
            if k == 0 {
                return;
            }
            s.rows.resize(k * w, 0.0);
            for (row, &r) in s.rows.chunks_exact_mut(w).zip(&s.picked) {
                let step = ScoreInput {
                    before,
                    after: &afters[r * n..(r + 1) * n],
                    given: given[r],
                    previous_given,
                };
                self.input.write(&step, &mut s.entries, row);
            }
            s.pred.resize(k, 0.0);
            s.cache.predict(
                (&self.mlp, self.network),
                &s.rows,
                w,
                &mut s.pred,
                &mut s.mlp,
            );
            for (&r, &p) in s.picked.iter().zip(&s.pred) {
                out[r] = self.scale * p;
            }
        };
        FOLD_SCRATCH.with(|cell| match cell.try_borrow_mut() {
            Ok(mut s) => run(&mut s),
            Err(_) => run(&mut FoldScratch::default()),
        });
    }

    fn uses_history(&self) -> bool {
        self.input.spec().history_bit
    }
}

/// The learning agent's planning score: the paper's input or the folded one.
#[derive(Debug, Clone)]
pub enum AgentScore {
    /// [`Input::Entries`].
    Entries(ScaledScore),
    /// [`Input::Folded`].
    Folded(FoldedScore),
}

impl Score for AgentScore {
    fn score(&self, input: &ScoreInput<'_>) -> f64 {
        match self {
            AgentScore::Entries(s) => s.score(input),
            AgentScore::Folded(s) => s.score(input),
        }
    }

    fn score_batch(
        &self,
        before: &[f64],
        afters: &[f64],
        given: &[bool],
        previous_given: bool,
        out: &mut [f64],
    ) {
        match self {
            AgentScore::Entries(s) => s.score_batch(before, afters, given, previous_given, out),
            AgentScore::Folded(s) => s.score_batch(before, afters, given, previous_given, out),
        }
    }

    fn uses_history(&self) -> bool {
        match self {
            AgentScore::Entries(s) => s.uses_history(),
            AgentScore::Folded(s) => s.uses_history(),
        }
    }
}

/// The seed of the simulated human's noise in a trial whose agent is seeded with
/// `agent_seed`: the fourth stream of that seed (the agent's own are the first three).
pub fn human_noise_seed(agent_seed: u64) -> u64 {
    derive(agent_seed, 3)
}

/// SplitMix64 of `seed` and a stream index: independent seeds for the agent's RNGs.
fn derive(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Algorithm 3's agent: learns R̂_H online from noisy scores and plans with it.
#[derive(Debug, Clone)]
pub struct LearningAgent {
    /// Set once a training step's loss was not a finite number: the network diverged.
    diverged: bool,
    mlp: Mlp,
    input: Input,
    data: Dataset,
    sampler: MinibatchSampler,
    epsilon: EpsilonSchedule,
    explore_rng: ChaCha8Rng,
    scale: f64,
    null_score: f64,
    learn_null: bool,
    /// The planning score, rebuilt lazily after the network changed.
    snapshot: OnceCell<AgentScore>,
    row: Vec<f64>,
    entries: Vec<f64>,
    steps: u64,
    gradient_steps: u64,
    train_steps: usize,
}

/// The smallest `target_scale`: scores up to 1e100 (their bound) divided by it stay finite.
pub const MIN_TARGET_SCALE: f64 = 1e-100;
/// The largest `target_scale`.
pub const MAX_TARGET_SCALE: f64 = 1e100;

impl LearningAgent {
    /// An agent for a human belief of `belief_len` flat entries, seeded with `seed`.
    pub fn new(belief_len: usize, config: &AgentConfig, seed: u64) -> Result<Self> {
        if !(MIN_TARGET_SCALE..=MAX_TARGET_SCALE).contains(&config.target_scale) {
            return Err(LearnError::out_of_range(
                "target_scale",
                config.target_scale,
                format!("[{MIN_TARGET_SCALE:e}, {MAX_TARGET_SCALE:e}]"),
            ));
        }
        config.score.check()?;
        if !(config.score.null_score / config.target_scale).is_finite() {
            return Err(LearnError::out_of_range(
                "score.null_score / target_scale",
                config.score.null_score / config.target_scale,
                "a finite number",
            ));
        }
        if config.train_steps == 0 {
            return Err(LearnError::out_of_range("train_steps", 0, ">= 1"));
        }
        let spec = FeatureSpec::new(belief_len)?
            .with_given_bit(config.given_bit)
            .with_history_bit(config.history);
        let input = match config.fold_values {
            None => Input::Entries(spec),
            Some(v) => {
                if v == 0 || !belief_len.is_multiple_of(v) {
                    return Err(LearnError::out_of_range(
                        "fold_values",
                        v,
                        format!("a divisor of the belief length {belief_len}"),
                    ));
                }
                Input::Folded { spec, values: v }
            }
        };
        let mlp_config = MlpConfig {
            seed: derive(seed, 0),
            ..config.mlp.clone()
        };
        let width = input.width();
        Ok(Self {
            mlp: Mlp::new(width, &mlp_config)?,
            input,
            data: Dataset::new(width, config.capacity)?,
            sampler: MinibatchSampler::new(mlp_config.batch_size, derive(seed, 1))?,
            row: vec![0.0; width],
            entries: Vec::new(),
            epsilon: config.epsilon,
            explore_rng: ChaCha8Rng::seed_from_u64(derive(seed, 2)),
            scale: config.target_scale,
            null_score: config.score.null_score,
            learn_null: config.score.learn_null,
            snapshot: OnceCell::new(),
            steps: 0,
            gradient_steps: 0,
            train_steps: config.train_steps,
            diverged: false,
        })
    }

    /// ε for the current episode.
    pub fn epsilon(&self) -> f64 {
        self.epsilon.epsilon()
    }

    /// The schedule.
    pub fn schedule(&self) -> &EpsilonSchedule {
        &self.epsilon
    }

    /// Call after each episode: advances the ε decay.
    pub fn next_episode(&mut self) {
        self.epsilon.next_episode();
    }

    /// Restarts the ε decay from `value` (in [0, 1]), for when the human's preferences
    /// change (§5.2). The network and D are kept.
    pub fn reset_epsilon(&mut self, value: f64) -> Result<()> {
        self.epsilon.reset(value)
    }

    /// Restarts the ε decay from `value` (in [0, 1]) over `decay_episodes` (finite, > 0)
    /// from now on. The network and D are kept.
    pub fn restart_epsilon(&mut self, value: f64, decay_episodes: f64) -> Result<()> {
        self.epsilon.restart(value, decay_episodes)
    }

    /// The current learned score (a copy of the network), in score units.
    pub fn score(&self) -> AgentScore {
        self.snapshot().clone()
    }

    /// The network being trained.
    pub fn mlp(&self) -> &Mlp {
        &self.mlp
    }

    /// The dataset D (targets in training units: s̃ / target scale).
    pub fn dataset(&self) -> &Dataset {
        &self.data
    }

    /// The network's input.
    pub fn input(&self) -> &Input {
        &self.input
    }

    /// Timesteps seen so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Minibatch gradient steps taken so far (`train_steps` a timestep once D holds a row).
    pub fn gradient_steps(&self) -> u64 {
        self.gradient_steps
    }

    /// True once a training step's loss was not a finite number: the network diverged
    /// (a learning rate or target scale too large for the scores), and its predictions mean
    /// nothing from then on.
    pub fn diverged(&self) -> bool {
        self.diverged
    }

    fn snapshot(&self) -> &AgentScore {
        self.snapshot.get_or_init(|| match self.input {
            Input::Entries(spec) => {
                let config = LearnedScoreConfig {
                    null_score: self.null_score / self.scale,
                    learn_null: self.learn_null,
                };
                let inner = LearnedScore::new(self.mlp.clone(), spec, config)
                    .expect("widths agree by construction");
                AgentScore::Entries(ScaledScore::new(inner, self.scale, self.null_score))
            }
            Input::Folded { .. } => AgentScore::Folded(FoldedScore {
                mlp: self.mlp.clone(),
                network: next_network_id(),
                input: self.input,
                scale: self.scale,
                null_score: self.null_score,
                learn_null: self.learn_null,
            }),
        })
    }

    /// The current network's prediction of a step, in score units.
    pub fn predict(&mut self, step: &ScoreInput<'_>) -> f64 {
        if !step.given && !self.learn_null {
            return self.null_score;
        }
        self.input.write(step, &mut self.entries, &mut self.row);
        self.scale * self.mlp.predict(&self.row)
    }
}

impl InfoAgent for LearningAgent {
    fn planning_score(&self) -> &dyn Score {
        self.snapshot()
    }

    /// Line 7: with probability ε a uniformly random information from I, null included
    /// (index `|I|` stands for null); otherwise the plan's.
    fn choose(&mut self, planned: Option<usize>, infos: &InfoSpace) -> Choice {
        if self.epsilon.explore(&mut self.explore_rng) {
            let j = self.explore_rng.random_range(0..=infos.len());
            Choice {
                info: (j < infos.len()).then_some(j),
                explored: true,
            }
        } else {
            Choice {
                info: planned,
                explored: false,
            }
        }
    }

    /// Lines 8–11: hear s̃, store the step (null steps only when null is learned), then
    /// `train_steps` minibatch steps.
    fn feedback(&mut self, t: usize, step: &ScoreInput<'_>, heard: f64) -> Feedback {
        let noisy = heard;
        let predicted = self.predict(step);
        // A target that is not a finite number would turn every parameter into NaN.
        if (step.given || self.learn_null) && (noisy / self.scale).is_finite() {
            self.input.write(step, &mut self.entries, &mut self.row);
            self.data.push(&self.row, noisy / self.scale);
        }
        let mut loss = None;
        if !self.data.is_empty() {
            for k in 0..self.train_steps {
                let (x, y) = self.sampler.sample(&self.data);
                let l = self.mlp.train_step(x, y);
                self.gradient_steps += 1;
                self.diverged |= !l.is_finite();
                if k == 0 {
                    loss = Some(l);
                }
            }
        }
        self.snapshot.take();
        self.steps += 1;
        Feedback {
            noisy_score: Some(noisy),
            predicted_score: Some(predicted),
            train: loss.map(|l| TrainRecord {
                t,
                loss: l * self.scale * self.scale,
                epsilon: self.epsilon.epsilon(),
                dataset_size: self.data.len(),
            }),
        }
    }
}
