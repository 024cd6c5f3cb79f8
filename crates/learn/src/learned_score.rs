//! The learned score R̂_H: a trained [`Mlp`] behind core's [`Score`] trait, so the planner
//! can maximize it exactly as it maximizes the true score.
//!
//! # Null information
//! By default ([`LearnedScoreConfig::learn_null`] = false) a null step scores the fixed
//! [`LearnedScoreConfig::null_score`] (default 1e−3) and never reaches the network. The
//! paper's null score is a constant of the score model (§6: "if the information is null,
//! then f returns 10⁻³"), part of f's form that Algorithm 3 does not need to learn, and
//! the agent can only gain from knowing it: the planner compares every information
//! against null at every step, and a network's guess at the null score — from noisy
//! samples that get rarer as ε decays — would bias every one of those comparisons.
//! Set `learn_null` to predict null steps with the network too; give the network the
//! `given` bit then ([`FeatureSpec::given_bit`]), or null steps and uninformative
//! informations (the same belief change) are indistinguishable to it.
//!
//! # Threads
//! [`LearnedScore`] is `Send + Sync`: the network is read-only, and each thread keeps its
//! own feature and activation buffers in a thread-local, reused across calls (the
//! planner's rayon workers call it concurrently). [`Score::score_batch`] builds the
//! feature rows of all non-null steps and runs one batched forward pass over those this
//! thread has not yet predicted with this network; the others' predictions are remembered,
//! keyed by the row's bits, and are exactly what the network would return (a row's
//! prediction does not depend on its batch).

use crate::cache::{PredictionCache, next_network_id};
use crate::error::{LearnError, Result};
use crate::features::FeatureSpec;
use crate::mlp::{Mlp, Scratch};
use infogive_core::score::{Score, ScoreInput};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;

/// How the learned score treats null information.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnedScoreConfig {
    /// The score of null information when it is not learned; finite. Default 1e−3
    /// (the paper's).
    pub null_score: f64,
    /// Predict null steps with the network instead of returning `null_score`.
    /// Default false (see the module docs).
    pub learn_null: bool,
}

impl Default for LearnedScoreConfig {
    fn default() -> Self {
        Self {
            null_score: 1e-3,
            learn_null: false,
        }
    }
}

impl LearnedScoreConfig {
    /// Checks the ranges: a finite `null_score`.
    pub fn check(&self) -> Result<()> {
        if !self.null_score.is_finite() {
            return Err(LearnError::out_of_range(
                "learned_score.null_score",
                self.null_score,
                "a finite number",
            ));
        }
        Ok(())
    }
}

/// A trained network used as the human's score.
#[derive(Debug, Clone)]
pub struct LearnedScore {
    mlp: Mlp,
    /// The network's identity for the prediction cache.
    network: u64,
    features: FeatureSpec,
    config: LearnedScoreConfig,
}

#[derive(Default)]
struct ThreadScratch {
    before_terms: Vec<f64>,
    rows: Vec<f64>,
    picked: Vec<usize>,
    pred: Vec<f64>,
    mlp: Scratch,
    cache: PredictionCache,
}

thread_local! {
    static SCRATCH: RefCell<ThreadScratch> = RefCell::new(ThreadScratch::default());
}

fn with_scratch<R>(f: impl FnOnce(&mut ThreadScratch) -> R) -> R {
    SCRATCH.with(|cell| match cell.try_borrow_mut() {
        Ok(mut s) => f(&mut s),
        // Re-entered on this thread (a score calling a score): use a fresh scratch.
        Err(_) => f(&mut ThreadScratch::default()),
    })
}

impl LearnedScore {
    /// Wraps `mlp`, which must take `features.width()` inputs.
    pub fn new(mlp: Mlp, features: FeatureSpec, config: LearnedScoreConfig) -> Result<Self> {
        config.check()?;
        if mlp.input_width() != features.width() {
            return Err(LearnError::Shape {
                what: "learned_score".into(),
                detail: format!(
                    "the network takes {} inputs, the features are {} wide",
                    mlp.input_width(),
                    features.width()
                ),
            });
        }
        Ok(Self {
            mlp,
            network: next_network_id(),
            features,
            config,
        })
    }

    /// The network.
    pub fn mlp(&self) -> &Mlp {
        &self.mlp
    }

    /// The features the network reads.
    pub fn features(&self) -> &FeatureSpec {
        &self.features
    }

    /// The null-information settings.
    pub fn config(&self) -> &LearnedScoreConfig {
        &self.config
    }
}

impl Score for LearnedScore {
    fn score(&self, input: &ScoreInput<'_>) -> f64 {
        if !input.given && !self.config.learn_null {
            return self.config.null_score;
        }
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

    /// One forward pass over every step the network scores.
    ///
    /// # Panics
    /// When `afters`, `given` and `out` disagree in length with each other or with the
    /// belief length of the features.
    fn score_batch(
        &self,
        before: &[f64],
        afters: &[f64],
        given: &[bool],
        previous_given: bool,
        out: &mut [f64],
    ) {
        let n = self.features.belief_len;
        let w = self.features.width();
        assert_eq!(
            before.len(),
            n,
            "learned score: before has the wrong length"
        );
        assert_eq!(afters.len(), given.len() * n, "learned score: afters/given");
        assert_eq!(out.len(), given.len(), "learned score: out/given");
        with_scratch(|s| {
            s.picked.clear();
            s.picked.extend(
                given
                    .iter()
                    .enumerate()
                    .filter(|&(_, &g)| g || self.config.learn_null)
                    .map(|(r, _)| r),
            );
            for (o, &g) in out.iter_mut().zip(given) {
                if !g && !self.config.learn_null {
                    *o = self.config.null_score;
                }
            }
            let k = s.picked.len();
            if k == 0 {
                return;
            }
            self.features.before_terms(before, &mut s.before_terms);
            s.rows.resize(k * w, 0.0);
            for (row, &r) in s.rows.chunks_exact_mut(w).zip(&s.picked) {
                self.features.write_with_terms(
                    (before, &s.before_terms),
                    &afters[r * n..(r + 1) * n],
                    given[r],
                    previous_given,
                    row,
                );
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
                out[r] = p;
            }
        });
    }

    fn uses_history(&self) -> bool {
        self.features.history_bit
    }
}
