//! The human's score R_H (§5.1, §6) and the trait a learned score implements.

use crate::belief::Layout;
use crate::entropy::{Weights, weighted_entropy_of};
use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// What a score sees of one step: the human's belief before the step and after T_H and the
/// update (both flat, in the human layout), whether an information was given, and whether
/// one was given on the previous step (for history-based scores).
#[derive(Debug, Clone, Copy)]
pub struct ScoreInput<'a> {
    /// B_H at the start of the step, flat.
    pub before: &'a [f64],
    /// B_H' after T_H and Jeffrey's rule, flat.
    pub after: &'a [f64],
    /// False for null information.
    pub given: bool,
    /// True when an information was given on the previous step.
    pub previous_given: bool,
}

/// A score R_H(B_H, B_H'). The planner maximizes its sum; a learned score plugs in here.
///
/// The contract: the score may depend only on the fields of [`ScoreInput`], not on which
/// information caused the change. That lets the planner score once for all informations
/// that leave the belief unchanged. A score that is not a finite number (NaN, ±∞) is taken
/// by the planner as the worst possible, so such an edge is never on a plan; brute force and
/// the runner report it as it is.
pub trait Score: Send + Sync {
    /// The score of one step.
    fn score(&self, input: &ScoreInput<'_>) -> f64;

    /// Scores of many steps from the same `before`: `afters` holds one flat row per step.
    fn score_batch(
        &self,
        before: &[f64],
        afters: &[f64],
        given: &[bool],
        previous_given: bool,
        out: &mut [f64],
    ) {
        let width = before.len();
        for ((row, &g), o) in afters.chunks_exact(width).zip(given).zip(out.iter_mut()) {
            *o = self.score(&ScoreInput {
                before,
                after: row,
                given: g,
                previous_given,
            });
        }
    }

    /// True when the score depends on `previous_given`; the planner then keeps it in nodes.
    fn uses_history(&self) -> bool {
        false
    }

    /// The closed form, when this is the weighted-entropy score; the planner uses it to
    /// score edges without building the updated belief.
    fn entropy_form(&self) -> Option<&EntropyScore> {
        None
    }
}

/// The function f of the weighted information gain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GainFn {
    /// f(g) = g.
    Identity,
    /// f(g) = g².
    Square,
    /// f(g) = ln g (needs a positive threshold, so g > 0).
    Log,
}

impl GainFn {
    /// f(g) for g at or above a positive threshold.
    #[inline]
    pub fn apply(self, g: f64) -> f64 {
        match self {
            GainFn::Identity => g,
            GainFn::Square => g * g,
            GainFn::Log => g.ln(),
        }
    }

    /// The name used in configs and logs.
    pub fn name(self) -> &'static str {
        match self {
            GainFn::Identity => "identity",
            GainFn::Square => "square",
            GainFn::Log => "log",
        }
    }
}

/// Parameters of the weighted-entropy score, as configs and logs spell them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScoreParams {
    /// f.
    pub f: GainFn,
    /// Gains below this score `below_threshold` (paper: 1).
    pub threshold: f64,
    /// The score of a gain below the threshold (paper: −10).
    pub below_threshold: f64,
    /// The score of null information (paper: 1e-3).
    pub null: f64,
    /// Subtracted when information is given on two consecutive steps (0: no history).
    pub repeat_penalty: f64,
}

impl Default for ScoreParams {
    fn default() -> Self {
        Self {
            f: GainFn::Identity,
            threshold: 1.0,
            below_threshold: -10.0,
            null: 1e-3,
            repeat_penalty: 0.0,
        }
    }
}

/// The largest magnitude of a score parameter and of a weight: a plan sums scores over up
/// to millions of steps, and squares gains, so larger values could overflow to infinity.
pub const MAX_SCORE_MAGNITUDE: f64 = 1e100;

/// A number as an error message shows it: in exponent form when huge or tiny, so that 1e308
/// is not printed as 309 digits.
pub fn compact(x: f64) -> String {
    if x != 0.0 && !(1e-6..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

impl ScoreParams {
    /// Checks the ranges: numbers of magnitude at most [`MAX_SCORE_MAGNITUDE`], the repeat
    /// penalty ≥ 0; a positive threshold for f = log. Errors name the keys `score.*`. (A
    /// negative threshold with f = square scores a loss of information as its gain would:
    /// allowed, for fitting the bare g².)
    pub fn check(&self) -> Result<()> {
        self.check_in("score")
    }

    /// [`ScoreParams::check`], naming the keys `<section>.*` (a config's `human.null`, say).
    pub fn check_in(&self, section: &str) -> Result<()> {
        let max = MAX_SCORE_MAGNITUDE;
        let checks = [
            ("threshold", self.threshold, -max),
            ("below_threshold", self.below_threshold, -max),
            ("null", self.null, -max),
            ("repeat_penalty", self.repeat_penalty, 0.0),
        ];
        for (name, x, low) in checks {
            if !(low..=max).contains(&x) {
                return Err(CoreError::OutOfRange {
                    name: format!("{section}.{name}"),
                    found: compact(x),
                    allowed: format!("a number in [{}, {max:e}]", compact(low)),
                });
            }
        }
        if self.f == GainFn::Log && self.threshold <= 0.0 {
            return Err(CoreError::OutOfRange {
                name: format!("{section}.threshold"),
                found: compact(self.threshold),
                allowed: "> 0 when f = \"log\"".into(),
            });
        }
        Ok(())
    }

    /// The score of a given information with weighted gain `gain`, before any history term.
    #[inline]
    pub fn of_gain(&self, gain: f64) -> f64 {
        if gain < self.threshold || gain.is_nan() {
            self.below_threshold
        } else {
            self.f.apply(gain)
        }
    }
}

/// R_H = f(S_w(B_H) − S_w(B_H')) with threshold, null score and optional repeat penalty.
#[derive(Debug, Clone, PartialEq)]
pub struct EntropyScore {
    weights: Weights,
    params: ScoreParams,
}

impl EntropyScore {
    /// The paper's score for the given weights and parameters (checked).
    pub fn new(weights: Weights, params: ScoreParams) -> Result<Self> {
        params.check()?;
        Ok(Self { weights, params })
    }

    /// The human's weights.
    pub fn weights(&self) -> &Weights {
        &self.weights
    }

    /// The parameters.
    pub fn params(&self) -> &ScoreParams {
        &self.params
    }

    /// The layout the weights apply to.
    pub fn layout(&self) -> &Layout {
        self.weights.layout()
    }

    /// S_w of a flat belief in this score's layout.
    ///
    /// # Panics
    /// If `flat` is not of the layout's length.
    pub fn entropy_flat(&self, flat: &[f64]) -> f64 {
        let layout = self.weights.layout();
        assert_eq!(flat.len(), layout.len(), "entropy_flat: belief length");
        (0..layout.num_factors())
            .map(|k| {
                self.weights.factor_weight(k)
                    * weighted_entropy_of(&flat[layout.range(k)], self.weights.factor(k))
            })
            .sum()
    }

    /// The score of a step whose weighted gain is `gain`.
    #[inline]
    pub fn of_gain(&self, gain: f64, given: bool, previous_given: bool) -> f64 {
        if !given {
            return self.params.null;
        }
        let penalty = if previous_given {
            self.params.repeat_penalty
        } else {
            0.0
        };
        self.params.of_gain(gain) - penalty
    }
}

impl Score for EntropyScore {
    fn score(&self, input: &ScoreInput<'_>) -> f64 {
        if !input.given {
            return self.params.null;
        }
        let gain = self.entropy_flat(input.before) - self.entropy_flat(input.after);
        self.of_gain(gain, true, input.previous_given)
    }

    fn uses_history(&self) -> bool {
        self.params.repeat_penalty != 0.0
    }

    fn entropy_form(&self) -> Option<&EntropyScore> {
        Some(self)
    }
}
