//! Information fluents (§4): a fluent over one factor, true on a set of that factor's values.

use crate::belief::{FactoredBelief, Layout};
use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// One piece of information: the factor it is about and the values where it holds.
///
/// `At(t, l)` is `(l, {t})`; `NotAt(t, l)` is `(l, every value but t)`; `In(o, z)` is
/// `(o, {z})`; `NotIn(o, z)` is `(o, every zone but z)`. Values are kept sorted and unique.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Information {
    /// Index of the factor the fluent is about.
    pub factor: usize,
    /// The factor's values where the fluent holds, sorted ascending.
    pub values: Vec<usize>,
    /// Display text such as `At(T1, (2, 3))`.
    #[serde(default)]
    pub text: String,
}

impl Information {
    /// A fluent over `factor` holding on `values` (sorted and deduplicated here).
    pub fn new(factor: usize, mut values: Vec<usize>, text: impl Into<String>) -> Self {
        values.sort_unstable();
        values.dedup();
        Self {
            factor,
            values,
            text: text.into(),
        }
    }

    /// The fluent "factor takes value `value`" (At, In).
    pub fn is_value(factor: usize, value: usize, text: impl Into<String>) -> Self {
        Self::new(factor, vec![value], text)
    }

    /// The fluent "factor takes any value but `value`" (NotAt, NotIn), for a factor of `size` values.
    pub fn is_not_value(factor: usize, value: usize, size: usize, text: impl Into<String>) -> Self {
        Self::new(factor, (0..size).filter(|&v| v != value).collect(), text)
    }

    /// The marginal B(i) = Σ_{v ∈ values} B\[factor\](v), through
    /// [`snap_marginal`](crate::human::snap_marginal): in [0, 1], and exactly 0 or 1 within
    /// rounding of them.
    pub fn marginal(&self, belief: &FactoredBelief) -> f64 {
        let dist = belief.factor(self.factor);
        crate::human::snap_marginal(self.values.iter().map(|&v| dist[v]).sum::<f64>())
    }

    /// Checks the fluent against a layout: factor in range, values in range, a proper,
    /// non-empty subset (a fluent true everywhere or nowhere carries no information).
    pub fn check(&self, layout: &Layout, what: &str) -> Result<()> {
        self.check_named(layout, || what.to_string())
    }

    /// [`Information::check`], naming the fluent `what()` only when the check fails: the
    /// planner checks every information of every plan, and formatting each name cost more
    /// than the checks.
    pub(crate) fn check_named(&self, layout: &Layout, what: impl FnOnce() -> String) -> Result<()> {
        if self.factor >= layout.num_factors() {
            return Err(CoreError::BadInformation {
                what: what(),
                detail: format!(
                    "factor {} is out of range, allowed: 0..{}",
                    self.factor,
                    layout.num_factors()
                ),
            });
        }
        let size = layout.size(self.factor);
        if let Some(&v) = self.values.iter().find(|&&v| v >= size) {
            return Err(CoreError::BadInformation {
                what: what(),
                detail: format!(
                    "value {v} is out of range for factor {}, allowed: 0..{size}",
                    self.factor
                ),
            });
        }
        if self.values.windows(2).any(|w| w[0] >= w[1]) {
            return Err(CoreError::BadInformation {
                what: what(),
                detail: format!(
                    "values {:?} must be sorted and distinct (Information::new sorts them)",
                    self.values
                ),
            });
        }
        if self.values.is_empty() || self.values.len() == size {
            return Err(CoreError::BadInformation {
                what: what(),
                detail: format!(
                    "the value set must be a non-empty proper subset of factor {}'s {size} values",
                    self.factor
                ),
            });
        }
        Ok(())
    }
}

/// The information space I: every non-null information, in index order. Null is implicit
/// and always available; plans write it as `None`.
#[derive(Debug, Clone, PartialEq)]
pub struct InfoSpace {
    infos: Vec<Information>,
    /// Per information, a membership mask over its factor's values (flat, for hot loops).
    masks: Vec<Vec<bool>>,
}

impl InfoSpace {
    /// A space from a list of fluents, each checked against `layout`.
    pub fn new(infos: Vec<Information>, layout: &Layout) -> Result<Self> {
        let mut masks = Vec::with_capacity(infos.len());
        for (j, info) in infos.iter().enumerate() {
            info.check_named(layout, || format!("info_space[{j}]"))?;
            let mut mask = vec![false; layout.size(info.factor)];
            for &v in &info.values {
                mask[v] = true;
            }
            masks.push(mask);
        }
        Ok(Self { infos, masks })
    }

    /// At(v, k) and NotAt(v, k) for every factor and every value in `values_of(k)`, using the
    /// `name` callbacks for display text: the paper's spaces for both domains. A factor of
    /// one value has nothing to tell and gets none.
    pub fn is_and_is_not(
        layout: &Layout,
        values_of: impl Fn(usize) -> Vec<usize>,
        mut name: impl FnMut(bool, usize, usize) -> String,
    ) -> Result<Self> {
        let mut infos = Vec::new();
        for k in (0..layout.num_factors()).filter(|&k| layout.size(k) > 1) {
            for v in values_of(k) {
                infos.push(Information::is_value(k, v, name(true, k, v)));
                infos.push(Information::is_not_value(
                    k,
                    v,
                    layout.size(k),
                    name(false, k, v),
                ));
            }
        }
        Self::new(infos, layout)
    }

    /// Number of non-null informations (|I| − 1).
    pub fn len(&self) -> usize {
        self.infos.len()
    }

    /// True when only null is available.
    pub fn is_empty(&self) -> bool {
        self.infos.is_empty()
    }

    /// Information number `j`.
    pub fn get(&self, j: usize) -> &Information {
        &self.infos[j]
    }

    /// All informations in index order.
    pub fn iter(&self) -> impl Iterator<Item = &Information> {
        self.infos.iter()
    }

    /// Membership mask of information `j` over its factor's values.
    pub fn mask(&self, j: usize) -> &[bool] {
        &self.masks[j]
    }
}
