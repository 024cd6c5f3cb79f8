//! Weighted entropy (§3.2) of factored beliefs (§5.1).
//!
//! S_w(p) = −Σ_{p_v > 0} w_v p_v ln p_v with the natural log. Zero entries are skipped, which
//! is the limit of p ln p as p → 0, so log 0 never appears. A factored belief's entropy is
//! the sum over factors, each multiplied by an optional factor weight v_k (default 1).

use crate::belief::{FactoredBelief, Layout};
use crate::error::{CoreError, Result};
use crate::score::{MAX_SCORE_MAGNITUDE, compact};

/// The human's weights: one per value of every factor, plus one per factor.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    layout: Layout,
    values: Vec<f64>,
    factors: Vec<f64>,
}

impl Weights {
    /// Weights from per-factor lists and optional per-factor weights (default all 1).
    pub fn new(per_value: &[Vec<f64>], factor_weights: Option<&[f64]>) -> Result<Self> {
        let sizes: Vec<usize> = per_value.iter().map(Vec::len).collect();
        let layout = Layout::new(&sizes).map_err(|e| match e {
            CoreError::Shape { detail, .. } => CoreError::Shape {
                what: "weights".into(),
                detail,
            },
            o => o,
        })?;
        for (k, row) in per_value.iter().enumerate() {
            for (v, &w) in row.iter().enumerate() {
                check_weight("weights", k, v, w)?;
            }
        }
        let factors = match factor_weights {
            None => vec![1.0; layout.num_factors()],
            Some(f) => {
                if f.len() != layout.num_factors() {
                    return Err(CoreError::Shape {
                        what: "factor_weights".into(),
                        detail: format!(
                            "{} factor weights given for {} factors",
                            f.len(),
                            layout.num_factors()
                        ),
                    });
                }
                for (k, &w) in f.iter().enumerate() {
                    check_weight("factor_weights", k, 0, w)?;
                    // A factor's entropy is weighted by both, so their product is bounded too.
                    for (v, &x) in per_value[k].iter().enumerate() {
                        if x * w > MAX_SCORE_MAGNITUDE {
                            return Err(CoreError::OutOfRange {
                                name: format!("weights × factor_weights: factor {k}, value {v}"),
                                found: format!(
                                    "{} × {} = {}",
                                    compact(x),
                                    compact(w),
                                    compact(x * w)
                                ),
                                allowed: format!(
                                    "at most {MAX_SCORE_MAGNITUDE:e} (a value's weight times its \
                                     factor's weight)"
                                ),
                            });
                        }
                    }
                }
                f.to_vec()
            }
        };
        Ok(Self {
            layout,
            values: per_value.concat(),
            factors,
        })
    }

    /// The same per-value weights `w` for every one of `factors` factors (the paper's setup).
    pub fn repeated(w: &[f64], factors: usize) -> Result<Self> {
        Self::new(&vec![w.to_vec(); factors], None)
    }

    /// All weights 1: weighted entropy becomes Shannon entropy.
    pub fn ones(layout: &Layout) -> Self {
        Self {
            layout: layout.clone(),
            values: vec![1.0; layout.len()],
            factors: vec![1.0; layout.num_factors()],
        }
    }

    /// The layout these weights apply to.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Weights of factor `k`'s values.
    pub fn factor(&self, k: usize) -> &[f64] {
        &self.values[self.layout.range(k)]
    }

    /// The flat per-value weights.
    pub fn as_flat(&self) -> &[f64] {
        &self.values
    }

    /// The weight v_k of factor `k`.
    pub fn factor_weight(&self, k: usize) -> f64 {
        self.factors[k]
    }

    /// All factor weights.
    pub fn factor_weights(&self) -> &[f64] {
        &self.factors
    }

    /// Per-factor lists, the log format.
    pub fn to_factors(&self) -> Vec<Vec<f64>> {
        (0..self.layout.num_factors())
            .map(|k| self.factor(k).to_vec())
            .collect()
    }

    /// Fails unless `layout` is the layout these weights were made for.
    pub fn check_layout(&self, layout: &Layout, what: &str) -> Result<()> {
        if &self.layout != layout {
            return Err(CoreError::Shape {
                what: what.into(),
                detail: format!(
                    "factor sizes {:?} do not match the weights' {:?}",
                    layout.sizes(),
                    self.layout.sizes()
                ),
            });
        }
        Ok(())
    }
}

fn check_weight(what: &str, factor: usize, value: usize, w: f64) -> Result<()> {
    if !(0.0..=MAX_SCORE_MAGNITUDE).contains(&w) {
        return Err(CoreError::BadNumber {
            what: what.into(),
            factor,
            value,
            found: w,
            allowed: "in [0, 1e100]",
        });
    }
    Ok(())
}

/// −p ln p, with the documented rule 0 ln 0 = 0.
#[inline]
pub fn neg_p_ln_p(p: f64) -> f64 {
    if p > 0.0 { -p * p.ln() } else { 0.0 }
}

/// Weighted entropy of one distribution: −Σ_{p_v>0} w_v p_v ln p_v.
#[inline]
pub fn weighted_entropy_of(p: &[f64], w: &[f64]) -> f64 {
    p.iter().zip(w).map(|(&p, &w)| w * neg_p_ln_p(p)).sum()
}

/// Weighted entropy of a factored belief: Σ_k v_k S_{w_k}(B\[k\]).
///
/// # Panics
/// If the belief is not on the weights' layout (callers that accept user input check it
/// once with [`Weights::check_layout`]).
pub fn weighted_entropy(belief: &FactoredBelief, weights: &Weights) -> f64 {
    assert_eq!(
        belief.layout(),
        weights.layout(),
        "weighted_entropy: belief and weights layouts"
    );
    (0..belief.num_factors())
        .map(|k| {
            weights.factor_weight(k) * weighted_entropy_of(belief.factor(k), weights.factor(k))
        })
        .sum()
}

/// Weighted information gain S_w(before) − S_w(after).
pub fn weighted_gain(before: &FactoredBelief, after: &FactoredBelief, weights: &Weights) -> f64 {
    weighted_entropy(before, weights) - weighted_entropy(after, weights)
}
