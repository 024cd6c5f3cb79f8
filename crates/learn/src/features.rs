//! The network's input (§6): for every entry p_i of the human's flat belief, the change
//! in p_i ln p_i between B_H and B_H', with 0 ln 0 = 0:
//! `feature_i = after_i ln after_i − before_i ln before_i`.
//!
//! Why this input: the true score is f(S_w(B_H) − S_w(B_H')), and
//! S_w(B_H) − S_w(B_H') = Σ_i w_i (after_i ln after_i − before_i ln before_i), so the
//! weighted gain is a *linear* function of these features; the network only has to find
//! the weights w (one linear unit) and the shape of f (the rest).
//!
//! Two optional bits may follow the belief entries, in this order:
//! - `given` (1 when an information was given, 0 for null). Null information still moves
//!   the belief through T_H, and an information the human already believed changes
//!   nothing at all, so without this bit a null step and a non-null step with the same
//!   belief change look identical to the network. The paper scores them differently
//!   (null: 1e−3; an uninformative information: below the threshold, −10), so a network
//!   that is to learn the null score itself needs the bit
//!   (see [`crate::learned_score::LearnedScoreConfig::learn_null`]).
//! - `history` (1 when an information was given on the previous step): the input a
//!   history-based f needs (Fig. 3 right, penalizing information two steps in a row).

use crate::error::{LearnError, Result};
use serde::{Deserialize, Serialize};

/// p ln p with 0 ln 0 = 0 (and anything non-positive taken as 0).
#[inline]
pub fn p_ln_p(p: f64) -> f64 {
    if p > 0.0 { p * p.ln() } else { 0.0 }
}

/// Which features the network sees, and how wide the input is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct FeatureSpec {
    /// Entries of the human's flat belief (the layout's total length).
    pub belief_len: usize,
    /// Append the `given` bit (see the module docs).
    pub given_bit: bool,
    /// Append the `history` bit (see the module docs).
    pub history_bit: bool,
}

impl FeatureSpec {
    /// Belief-change features only, for a flat belief of `belief_len` entries (≥ 1).
    pub fn new(belief_len: usize) -> Result<Self> {
        if belief_len == 0 {
            return Err(LearnError::out_of_range("features.belief_len", 0, ">= 1"));
        }
        Ok(Self {
            belief_len,
            given_bit: false,
            history_bit: false,
        })
    }

    /// The same spec with the `given` bit on or off.
    pub fn with_given_bit(mut self, on: bool) -> Self {
        self.given_bit = on;
        self
    }

    /// The same spec with the `history` bit on or off.
    pub fn with_history_bit(mut self, on: bool) -> Self {
        self.history_bit = on;
        self
    }

    /// Features per row: `belief_len`, plus one per bit switched on.
    pub fn width(&self) -> usize {
        self.belief_len + usize::from(self.given_bit) + usize::from(self.history_bit)
    }

    /// Writes one row into `out` (of length [`FeatureSpec::width`]).
    ///
    /// # Panics
    /// When `before`, `after` or `out` have the wrong length.
    pub fn write(
        &self,
        before: &[f64],
        after: &[f64],
        given: bool,
        previous_given: bool,
        out: &mut [f64],
    ) {
        let n = self.belief_len;
        assert_eq!(before.len(), n, "features: before has the wrong length");
        assert_eq!(after.len(), n, "features: after has the wrong length");
        assert_eq!(
            out.len(),
            self.width(),
            "features: out has the wrong length"
        );
        for ((o, &b), &a) in out.iter_mut().zip(before).zip(after) {
            *o = if a == b { 0.0 } else { p_ln_p(a) - p_ln_p(b) };
        }
        self.write_bits(given, previous_given, &mut out[n..]);
    }

    /// One row per step that shares `before`: row `r` of `out` from row `r` of `afters`
    /// (flat, `belief_len` each) and `given[r]`. `before_terms` is scratch for the
    /// `before_i ln before_i`, computed once per call.
    ///
    /// # Panics
    /// When the lengths disagree.
    pub fn write_batch(
        &self,
        before: &[f64],
        afters: &[f64],
        given: &[bool],
        previous_given: bool,
        out: &mut [f64],
        before_terms: &mut Vec<f64>,
    ) {
        let n = self.belief_len;
        let w = self.width();
        assert_eq!(before.len(), n, "features: before has the wrong length");
        assert_eq!(afters.len(), given.len() * n, "features: afters/given");
        assert_eq!(
            out.len(),
            given.len() * w,
            "features: out has the wrong length"
        );
        self.before_terms(before, before_terms);
        for ((row, after), &g) in out
            .chunks_exact_mut(w)
            .zip(afters.chunks_exact(n))
            .zip(given)
        {
            self.write_with_terms((before, before_terms), after, g, previous_given, row);
        }
    }

    /// `before_i ln before_i` for every entry, into `terms`.
    pub(crate) fn before_terms(&self, before: &[f64], terms: &mut Vec<f64>) {
        terms.clear();
        terms.extend(before.iter().map(|&p| p_ln_p(p)));
    }

    /// One row from `before` and its precomputed `before_i ln before_i` (lengths checked by
    /// the callers).
    pub(crate) fn write_with_terms(
        &self,
        (before, before_terms): (&[f64], &[f64]),
        after: &[f64],
        given: bool,
        previous_given: bool,
        row: &mut [f64],
    ) {
        let n = self.belief_len;
        // An entry the step left as it was gives x − x = 0 exactly: its logarithm is
        // skipped (an edge without T_H noise changes one factor of the belief).
        for (((o, &bt), &a), &b) in row.iter_mut().zip(before_terms).zip(after).zip(before) {
            *o = if a == b { 0.0 } else { p_ln_p(a) - bt };
        }
        self.write_bits(given, previous_given, &mut row[n..]);
    }

    fn write_bits(&self, given: bool, previous_given: bool, out: &mut [f64]) {
        let mut k = 0;
        if self.given_bit {
            out[k] = f64::from(u8::from(given));
            k += 1;
        }
        if self.history_bit {
            out[k] = f64::from(u8::from(previous_given));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_log_zero_is_zero() {
        assert_eq!(p_ln_p(0.0), 0.0);
        assert_eq!(p_ln_p(1.0), 0.0);
        assert!((p_ln_p(0.5) - 0.5 * 0.5f64.ln()).abs() < 1e-16);
    }

    #[test]
    fn width_and_bits() {
        let s = FeatureSpec::new(3).unwrap();
        assert_eq!(s.width(), 3);
        let s = s.with_given_bit(true).with_history_bit(true);
        assert_eq!(s.width(), 5);
        let mut out = [9.0; 5];
        s.write(&[0.5, 0.5, 0.0], &[1.0, 0.0, 0.0], true, false, &mut out);
        let h = 0.5 * 0.5f64.ln();
        assert_eq!(out, [-h, -h, 0.0, 1.0, 0.0]);
        let h_only = FeatureSpec::new(3).unwrap().with_history_bit(true);
        let mut out = [9.0; 4];
        h_only.write(&[0.5, 0.5, 0.0], &[0.5, 0.5, 0.0], false, true, &mut out);
        assert_eq!(out, [0.0, 0.0, 0.0, 1.0]);
        assert!(FeatureSpec::new(0).is_err());
    }

    #[test]
    fn batch_equals_rows() {
        let s = FeatureSpec::new(2).unwrap().with_given_bit(true);
        let before = [0.3, 0.7];
        let afters = [0.1, 0.9, 0.0, 1.0, 0.3, 0.7];
        let given = [true, false, true];
        let mut batch = vec![0.0; 9];
        s.write_batch(&before, &afters, &given, false, &mut batch, &mut Vec::new());
        for r in 0..3 {
            let mut row = [0.0; 3];
            s.write(
                &before,
                &afters[2 * r..2 * r + 2],
                given[r],
                false,
                &mut row,
            );
            assert_eq!(&batch[3 * r..3 * r + 3], &row);
        }
    }
}
