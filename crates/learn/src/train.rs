//! The domain-free pieces of Algorithm 3 (§5.2): the dataset D of (transition, noisy
//! score) pairs (line 8), minibatches sampled from it (line 9), the MSE step (lines
//! 10–11), the ε of the ε-greedy information policy (line 7) and a simulated human whose
//! score arrives with Gaussian noise. The episode loop itself, which needs a domain and
//! the planner, lives with the runner.

use crate::error::{LearnError, Result};
use crate::features::FeatureSpec;
use crate::learned_score::{LearnedScore, LearnedScoreConfig};
use crate::mlp::{Mlp, MlpConfig};
use infogive_core::score::{Score, ScoreInput};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The replay dataset D: feature rows (flat, all of one width) and their noisy scores.
///
/// Unbounded by default, as in the paper. With a capacity it is a ring: once full, each
/// new row replaces the oldest (useful when preferences change and old scores are stale).
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    width: usize,
    capacity: Option<usize>,
    rows: Vec<f64>,
    targets: Vec<f64>,
    next: usize,
}

impl Dataset {
    /// An empty dataset of rows `width` wide (≥ 1), unbounded or holding at most
    /// `capacity` rows (≥ 1).
    pub fn new(width: usize, capacity: Option<usize>) -> Result<Self> {
        if width == 0 {
            return Err(LearnError::out_of_range("dataset.width", 0, ">= 1"));
        }
        if capacity == Some(0) {
            return Err(LearnError::out_of_range(
                "dataset.capacity",
                0,
                ">= 1, or none for unbounded",
            ));
        }
        Ok(Self {
            width,
            capacity,
            rows: Vec::new(),
            targets: Vec::new(),
            next: 0,
        })
    }

    /// Features per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows held.
    pub fn len(&self) -> usize {
        self.targets.len()
    }

    /// True when no row is held.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// Adds a row and its target (replacing the oldest row when at capacity).
    ///
    /// # Panics
    /// When `row` is not [`Dataset::width`] long.
    pub fn push(&mut self, row: &[f64], target: f64) {
        assert_eq!(row.len(), self.width, "dataset: row has the wrong width");
        match self.capacity {
            Some(cap) if self.len() == cap => {
                let i = self.next;
                self.rows[i * self.width..(i + 1) * self.width].copy_from_slice(row);
                self.targets[i] = target;
                self.next = (i + 1) % cap;
            }
            _ => {
                self.rows.extend_from_slice(row);
                self.targets.push(target);
            }
        }
    }

    /// Row `i` (storage order, which is insertion order until a ring wraps).
    pub fn row(&self, i: usize) -> &[f64] {
        &self.rows[i * self.width..(i + 1) * self.width]
    }

    /// Target `i`.
    pub fn target(&self, i: usize) -> f64 {
        self.targets[i]
    }

    /// All rows, flat.
    pub fn rows(&self) -> &[f64] {
        &self.rows
    }

    /// All targets.
    pub fn targets(&self) -> &[f64] {
        &self.targets
    }
}

/// Draws training batches T ∼ D with its own seeded RNG and reused buffers.
#[derive(Debug, Clone)]
pub struct MinibatchSampler {
    rng: ChaCha8Rng,
    batch_size: usize,
    x: Vec<f64>,
    y: Vec<f64>,
}

impl MinibatchSampler {
    /// A sampler of `batch_size` rows (≥ 1; the paper's is 100), seeded with `seed`.
    pub fn new(batch_size: usize, seed: u64) -> Result<Self> {
        if batch_size == 0 {
            return Err(LearnError::out_of_range("sampler.batch_size", 0, ">= 1"));
        }
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            batch_size,
            x: Vec::new(),
            y: Vec::new(),
        })
    }

    /// Rows per batch.
    pub fn batch_size(&self) -> usize {
        self.batch_size
    }

    /// A batch `(rows flat, targets)`: `batch_size` rows drawn uniformly with
    /// replacement, or, when D holds fewer rows than that, all of D in storage order
    /// (no randomness used then). Empty when D is.
    pub fn sample(&mut self, data: &Dataset) -> (&[f64], &[f64]) {
        let w = data.width();
        self.x.clear();
        self.y.clear();
        if data.len() <= self.batch_size {
            self.x.extend_from_slice(data.rows());
            self.y.extend_from_slice(data.targets());
        } else {
            for _ in 0..self.batch_size {
                let i = self.rng.random_range(0..data.len());
                self.x.extend_from_slice(&data.rows()[i * w..(i + 1) * w]);
                self.y.push(data.targets()[i]);
            }
        }
        (&self.x, &self.y)
    }
}

/// ε of the ε-greedy information policy: exponential decay from `start` to `end` over
/// `decay_episodes` episodes, then `end`:
/// `ε(e) = max(end, start · (end / start)^(e / decay_episodes))`, e counted from the last
/// reset. The default is the paper's 1 → 1e−2 over the first 20 episodes. A start at or
/// below `end` stays constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpsilonSchedule {
    start: f64,
    end: f64,
    decay_episodes: f64,
    episode: u64,
}

impl Default for EpsilonSchedule {
    fn default() -> Self {
        Self {
            start: 1.0,
            end: 1e-2,
            decay_episodes: 20.0,
            episode: 0,
        }
    }
}

impl EpsilonSchedule {
    /// A schedule; `start` in [0, 1], `end` in (0, 1], `decay_episodes` finite and > 0.
    pub fn new(start: f64, end: f64, decay_episodes: f64) -> Result<Self> {
        check_probability("epsilon.start", start)?;
        if !(end > 0.0 && end <= 1.0) {
            return Err(LearnError::out_of_range("epsilon.end", end, "(0, 1]"));
        }
        if !(decay_episodes.is_finite() && decay_episodes > 0.0) {
            return Err(LearnError::out_of_range(
                "epsilon.decay_episodes",
                decay_episodes,
                "a finite number > 0",
            ));
        }
        Ok(Self {
            start,
            end,
            decay_episodes,
            episode: 0,
        })
    }

    /// ε after `episodes` episodes since the last reset (a negative count is 0).
    pub fn at(&self, episodes: f64) -> f64 {
        let episodes = episodes.max(0.0);
        if self.start <= self.end {
            return self.start;
        }
        let decayed = self.start * (self.end / self.start).powf(episodes / self.decay_episodes);
        decayed.max(self.end)
    }

    /// ε for the current episode.
    pub fn epsilon(&self) -> f64 {
        self.at(self.episode as f64)
    }

    /// Episodes since the last reset.
    pub fn episode(&self) -> u64 {
        self.episode
    }

    /// Advances to the next episode.
    pub fn next_episode(&mut self) {
        self.episode += 1;
    }

    /// Restarts the decay from `value` (in [0, 1]), e.g. when the human's preferences
    /// change (§5.2), over the decay length in force (the last [`EpsilonSchedule::restart`]'s,
    /// or the schedule's own).
    pub fn reset(&mut self, value: f64) -> Result<()> {
        self.restart(value, self.decay_episodes)
    }

    /// Restarts the decay from `value` (in [0, 1]) towards the same end, over
    /// `decay_episodes` (finite and > 0) from now on.
    pub fn restart(&mut self, value: f64, decay_episodes: f64) -> Result<()> {
        check_probability("epsilon.reset", value)?;
        if !(decay_episodes.is_finite() && decay_episodes > 0.0) {
            return Err(LearnError::out_of_range(
                "epsilon.reset_decay_episodes",
                decay_episodes,
                "a finite number > 0",
            ));
        }
        self.start = value;
        self.decay_episodes = decay_episodes;
        self.episode = 0;
        Ok(())
    }

    /// One ε-greedy draw: true (explore: give a random information) with probability ε.
    pub fn explore<R: Rng + ?Sized>(&self, rng: &mut R) -> bool {
        rng.random_bool(self.epsilon())
    }
}

fn check_probability(name: &str, p: f64) -> Result<()> {
    if !(0.0..=1.0).contains(&p) {
        return Err(LearnError::out_of_range(name, p, "[0, 1]"));
    }
    Ok(())
}

/// The default σ of [`NoisyHuman`]'s noise, in score units. The paper says the score is
/// noisy but not how noisy; 1.0 is our choice (a tenth of the −10 penalty's size).
pub const DEFAULT_NOISE_SIGMA: f64 = 1.0;

/// A simulated human whose score s̃ = R_H + N(0, σ²), from a seeded ChaCha8 RNG.
#[derive(Debug, Clone)]
pub struct NoisyHuman {
    rng: ChaCha8Rng,
    noise: Normal<f64>,
}

impl NoisyHuman {
    /// Noise of standard deviation `sigma` (in [0, 1e100], the scores' own bound; 0 gives
    /// the true score).
    pub fn new(sigma: f64, seed: u64) -> Result<Self> {
        let bad = || LearnError::out_of_range("noise.sigma", sigma, "a number in [0, 1e100]");
        if !(0.0..=1e100).contains(&sigma) {
            return Err(bad());
        }
        let noise = Normal::new(0.0, sigma).map_err(|_| bad())?;
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            noise,
        })
    }

    /// The noise's standard deviation.
    pub fn sigma(&self) -> f64 {
        self.noise.std_dev()
    }

    /// `score` plus one draw of noise.
    pub fn noisy(&mut self, score: f64) -> f64 {
        score + self.noise.sample(&mut self.rng)
    }

    /// The true score of a step and its noisy observation `(R_H, s̃)`.
    pub fn observe(&mut self, score: &dyn Score, input: &ScoreInput<'_>) -> (f64, f64) {
        let s = score.score(input);
        (s, self.noisy(s))
    }
}

/// The human of Algorithm 3 reports s̃ = R_H + noise to the agent.
impl infogive_core::runner::ScoreReport for NoisyHuman {
    fn report(&mut self, true_score: f64) -> f64 {
        self.noisy(true_score)
    }
}

/// Lines 8–11 of Algorithm 3 in one place: record transitions with their noisy scores,
/// take MSE steps on sampled batches, and hand the planner a snapshot of the score.
#[derive(Debug, Clone)]
pub struct OnlineLearner {
    mlp: Mlp,
    features: FeatureSpec,
    score_config: LearnedScoreConfig,
    data: Dataset,
    sampler: MinibatchSampler,
    row: Vec<f64>,
}

impl OnlineLearner {
    /// A fresh network on `features`; batches of `mlp.batch_size` drawn with `sampler_seed`;
    /// `capacity` bounds the dataset (none: unbounded).
    pub fn new(
        features: FeatureSpec,
        mlp: &MlpConfig,
        score_config: LearnedScoreConfig,
        sampler_seed: u64,
        capacity: Option<usize>,
    ) -> Result<Self> {
        score_config.check()?;
        let width = features.width();
        Ok(Self {
            mlp: Mlp::new(width, mlp)?,
            features,
            score_config,
            data: Dataset::new(width, capacity)?,
            sampler: MinibatchSampler::new(mlp.batch_size, sampler_seed)?,
            row: vec![0.0; width],
        })
    }

    /// Line 8: stores `(B_H, B_H', s̃)` as a feature row. Null steps are skipped (returns
    /// false) unless the null score is learned, and so is a score that is not a finite
    /// number (it would turn every parameter into NaN).
    pub fn record(&mut self, input: &ScoreInput<'_>, noisy_score: f64) -> bool {
        if (!input.given && !self.score_config.learn_null) || !noisy_score.is_finite() {
            return false;
        }
        self.features.write(
            input.before,
            input.after,
            input.given,
            input.previous_given,
            &mut self.row,
        );
        self.data.push(&self.row, noisy_score);
        true
    }

    /// Lines 9–11: one step on a sampled batch; the batch MSE before the step, or `None`
    /// while D is empty.
    pub fn train_step(&mut self) -> Option<f64> {
        if self.data.is_empty() {
            return None;
        }
        let (x, y) = self.sampler.sample(&self.data);
        Some(self.mlp.train_step(x, y))
    }

    /// The current network as a score, for the next (re)plan.
    pub fn score(&self) -> LearnedScore {
        LearnedScore::new(self.mlp.clone(), self.features, self.score_config)
            .expect("widths agree by construction")
    }

    /// The network being trained.
    pub fn mlp(&self) -> &Mlp {
        &self.mlp
    }

    /// The dataset D.
    pub fn dataset(&self) -> &Dataset {
        &self.data
    }

    /// The features recorded.
    pub fn features(&self) -> &FeatureSpec {
        &self.features
    }
}
