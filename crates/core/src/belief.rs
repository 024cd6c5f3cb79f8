//! Factored discrete beliefs, stored flat.

use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// How far a factor's sum may stray from 1 before construction rejects it.
pub const NORMALIZATION_TOLERANCE: f64 = 1e-6;

/// The most entries a layout may hold over all its factors (2^28: a belief of it takes
/// 2 GiB), so that no layout asks for more memory than a belief can have.
pub const MAX_LAYOUT_LEN: usize = 1 << 28;

fn too_long(factors: usize, values: usize) -> CoreError {
    CoreError::Shape {
        what: "layout".into(),
        detail: format!(
            "{factors} factors of {values} values each, allowed: at most {MAX_LAYOUT_LEN} \
             values in all"
        ),
    }
}

/// The shape of a factored belief: how many values each factor has.
///
/// Offsets are cumulative, so factor `k` occupies `offsets[k]..offsets[k + 1]` in the flat array.
/// Deserializing checks the offsets as [`Layout::new`] checks sizes.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "RawLayout")]
pub struct Layout {
    offsets: Vec<usize>,
}

/// A layout as serialized, before its offsets are checked.
#[derive(Deserialize)]
struct RawLayout {
    offsets: Vec<usize>,
}

impl TryFrom<RawLayout> for Layout {
    type Error = CoreError;

    fn try_from(raw: RawLayout) -> Result<Self> {
        if raw.offsets.first() != Some(&0) {
            return Err(CoreError::Shape {
                what: "layout".into(),
                detail: format!("offsets {:?} must start at 0", raw.offsets),
            });
        }
        let sizes: Vec<usize> = raw
            .offsets
            .windows(2)
            .map(|w| w[1].saturating_sub(w[0]))
            .collect();
        if raw.offsets.windows(2).any(|w| w[1] < w[0]) {
            return Err(CoreError::Shape {
                what: "layout".into(),
                detail: format!("offsets {:?} must not decrease", raw.offsets),
            });
        }
        Self::new(&sizes)
    }
}

impl Layout {
    /// A layout from factor sizes; every factor must have at least one value, and all of
    /// them together at most [`MAX_LAYOUT_LEN`].
    pub fn new(sizes: &[usize]) -> Result<Self> {
        if sizes.is_empty() {
            return Err(CoreError::Shape {
                what: "layout".into(),
                detail: "a belief needs at least one factor".into(),
            });
        }
        if sizes.len() > MAX_LAYOUT_LEN {
            return Err(too_long(sizes.len(), 1));
        }
        let mut offsets: Vec<usize> = Vec::with_capacity(sizes.len() + 1);
        offsets.push(0);
        for (k, &n) in sizes.iter().enumerate() {
            if n == 0 {
                return Err(CoreError::Shape {
                    what: "layout".into(),
                    detail: format!("factor {k} has no values"),
                });
            }
            match offsets[k].checked_add(n) {
                Some(end) if end <= MAX_LAYOUT_LEN => offsets.push(end),
                _ => {
                    return Err(CoreError::Shape {
                        what: "layout".into(),
                        detail: format!(
                            "factor {k} of {n} values brings the layout past \
                             {MAX_LAYOUT_LEN} values, allowed: at most {MAX_LAYOUT_LEN} in all"
                        ),
                    });
                }
            }
        }
        Ok(Self { offsets })
    }

    /// A layout of `factors` factors with `values` values each.
    pub fn uniform(factors: usize, values: usize) -> Result<Self> {
        if factors.saturating_mul(values.max(1)) > MAX_LAYOUT_LEN {
            return Err(too_long(factors, values));
        }
        Self::new(&vec![values; factors])
    }

    /// Number of factors.
    pub fn num_factors(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Total number of entries over all factors.
    pub fn len(&self) -> usize {
        *self.offsets.last().unwrap_or(&0)
    }

    /// True when there are no entries (never, for a valid layout).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of values of factor `k`.
    pub fn size(&self, k: usize) -> usize {
        self.offsets[k + 1] - self.offsets[k]
    }

    /// The flat range of factor `k`.
    pub fn range(&self, k: usize) -> std::ops::Range<usize> {
        self.offsets[k]..self.offsets[k + 1]
    }

    /// The factor sizes.
    pub fn sizes(&self) -> Vec<usize> {
        (0..self.num_factors()).map(|k| self.size(k)).collect()
    }
}

/// A factored discrete belief: one distribution per factor, stored in one flat `Vec<f64>`.
///
/// Construction checks every entry (finite, non-negative), every factor (sums to 1 within
/// [`NORMALIZATION_TOLERANCE`], then renormalized). After that the belief is valid by type.
#[derive(Debug, Clone, PartialEq)]
pub struct FactoredBelief {
    layout: Layout,
    probs: Vec<f64>,
}

impl FactoredBelief {
    /// A belief from per-factor probability lists; `what` names the input in errors.
    pub fn from_factors(factors: &[Vec<f64>], what: &str) -> Result<Self> {
        let sizes: Vec<usize> = factors.iter().map(Vec::len).collect();
        let layout = Layout::new(&sizes).map_err(|e| rename(e, what))?;
        let probs = factors.concat();
        Self::from_flat(layout, probs, what)
    }

    /// A belief from a layout and flat probabilities, checked and renormalized.
    pub fn from_flat(layout: Layout, mut probs: Vec<f64>, what: &str) -> Result<Self> {
        if probs.len() != layout.len() {
            return Err(CoreError::Shape {
                what: what.into(),
                detail: format!(
                    "{} entries given, the layout needs {}",
                    probs.len(),
                    layout.len()
                ),
            });
        }
        for k in 0..layout.num_factors() {
            let range = layout.range(k);
            let mut sum = 0.0;
            for (v, &p) in probs[range.clone()].iter().enumerate() {
                if !p.is_finite() || p < 0.0 {
                    return Err(CoreError::BadNumber {
                        what: what.into(),
                        factor: k,
                        value: v,
                        found: p,
                        allowed: "in [0, 1]",
                    });
                }
                sum += p;
            }
            if (sum - 1.0).abs() > NORMALIZATION_TOLERANCE {
                return Err(CoreError::NotNormalized {
                    what: what.into(),
                    factor: k,
                    sum,
                    tolerance: NORMALIZATION_TOLERANCE,
                });
            }
            for p in &mut probs[range] {
                *p /= sum;
            }
        }
        Ok(Self { layout, probs })
    }

    /// The uniform belief over a layout.
    pub fn uniform(layout: Layout) -> Self {
        let mut probs = vec![0.0; layout.len()];
        for k in 0..layout.num_factors() {
            let n = layout.size(k) as f64;
            for p in &mut probs[layout.range(k)] {
                *p = 1.0 / n;
            }
        }
        Self { layout, probs }
    }

    /// The shape of this belief.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Number of factors.
    pub fn num_factors(&self) -> usize {
        self.layout.num_factors()
    }

    /// The distribution of factor `k`.
    pub fn factor(&self, k: usize) -> &[f64] {
        &self.probs[self.layout.range(k)]
    }

    /// All entries, factor after factor.
    pub fn as_flat(&self) -> &[f64] {
        &self.probs
    }

    /// Per-factor lists, the log format.
    pub fn to_factors(&self) -> Vec<Vec<f64>> {
        (0..self.num_factors())
            .map(|k| self.factor(k).to_vec())
            .collect()
    }

    /// Mutable access for the crate's own updates, which keep every factor normalized.
    pub(crate) fn flat_mut(&mut self) -> &mut [f64] {
        &mut self.probs
    }

    /// Replace one factor's distribution by another, checked like construction.
    pub fn set_factor(&mut self, k: usize, dist: &[f64]) -> Result<()> {
        if k >= self.num_factors() || dist.len() != self.layout.size(k) {
            return Err(CoreError::Shape {
                what: "set_factor".into(),
                detail: format!("factor {k} with {} values does not fit", dist.len()),
            });
        }
        let one = FactoredBelief::from_factors(&[dist.to_vec()], "set_factor")?;
        let range = self.layout.range(k);
        self.probs[range].copy_from_slice(one.as_flat());
        Ok(())
    }
}

fn rename(e: CoreError, what: &str) -> CoreError {
    match e {
        CoreError::Shape { detail, .. } => CoreError::Shape {
            what: what.into(),
            detail,
        },
        other => other,
    }
}
