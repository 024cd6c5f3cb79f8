//! The agent's belief B_A and its Bayes filter.
//!
//! Per cell, a distribution over `T1..TK` (and `empty` when the configuration has it), stored
//! flat: cell `c` occupies `probs[c * V..(c + 1) * V]` with `V` values per cell. Objects sit at
//! distinct cells, so a cell holds at most one object and these values are exactly the cell's
//! state. The agent's own position and the cells where it recovered an object are known and
//! kept beside the distributions.

use super::action::{GridAction, GridObservation};
use super::config::GridConfig;

/// A cell is resolved when one value has at least this probability: 1 − 1e-9.
pub const RESOLVED_TOLERANCE: f64 = 1e-9;
/// Probabilities within this distance count as tied (ties break towards the lowest type
/// index, and an observation whose probability is exactly 1/2 is predicted negative).
pub const TIE_TOLERANCE: f64 = 1e-12;

/// A grid cell `(x, y)`: `x` grows east, `y` grows north.
pub type Cell = (usize, usize);

/// The agent's belief: its position, the per-cell distributions and what it has recovered.
#[derive(Debug, Clone, PartialEq)]
pub struct GridBelief {
    pub(crate) pos: Cell,
    pub(crate) probs: Vec<f64>,
    pub(crate) recovered: Vec<bool>,
    pub(crate) recovered_count: usize,
    pub(crate) values: usize,
}

impl GridBelief {
    /// The agent's (known) cell.
    pub fn pos(&self) -> Cell {
        self.pos
    }

    /// All per-cell distributions, cell after cell (`values_per_cell()` entries each).
    pub fn probs(&self) -> &[f64] {
        &self.probs
    }

    /// Number of values of each cell's distribution.
    pub fn values_per_cell(&self) -> usize {
        self.values
    }

    /// The distribution of cell index `c` (see [`GridDomain::cell_index`](super::GridDomain::cell_index)).
    pub fn cell(&self, c: usize) -> &[f64] {
        &self.probs[c * self.values..(c + 1) * self.values]
    }

    /// How many objects the agent has recovered.
    pub fn recovered_count(&self) -> usize {
        self.recovered_count
    }

    /// True when the agent recovered an object at cell index `c`.
    pub fn is_recovered(&self, c: usize) -> bool {
        self.recovered[c]
    }
}

/// The configuration's constants in the form the filter and planner use.
#[derive(Debug, Clone)]
pub(crate) struct Model {
    pub n: usize,
    pub m: usize,
    pub k: usize,
    pub values: usize,
    pub empty_value: bool,
    pub fp: f64,
    pub fnr: f64,
}

impl Model {
    pub fn new(config: &GridConfig) -> Self {
        Self {
            n: config.n,
            m: config.m,
            k: config.k_types,
            values: config.values_per_cell(),
            empty_value: config.empty_value,
            fp: config.detect_false_positive,
            fnr: config.detect_false_negative,
        }
    }

    pub fn cells(&self) -> usize {
        self.n * self.n
    }

    /// Cell index: `x * n + y`, so factors are in lexicographic `(x, y)` order.
    pub fn index(&self, (x, y): Cell) -> usize {
        x * self.n + y
    }

    pub fn cell(&self, c: usize) -> Cell {
        (c / self.n, c % self.n)
    }

    /// The uniform belief of §6.1 with the agent at `start`.
    pub fn uniform(&self, start: Cell) -> GridBelief {
        GridBelief {
            pos: start,
            probs: vec![1.0 / self.values as f64; self.cells() * self.values],
            recovered: vec![false; self.cells()],
            recovered_count: 0,
            values: self.values,
        }
    }

    /// P(Detect(t) reads positive) under a cell distribution.
    pub fn p_positive(&self, cell: &[f64], t: usize) -> f64 {
        let pt = cell[t];
        ((1.0 - self.fnr) * pt + self.fp * (1.0 - pt)).clamp(0.0, 1.0)
    }

    /// The maximum-likelihood observation of `action` (the determinization).
    pub fn predict(&self, belief: &GridBelief, action: &GridAction) -> GridObservation {
        let c = self.index(belief.pos);
        match *action {
            GridAction::Move(_) => GridObservation::Moved,
            GridAction::Detect(t) => {
                let p = if t >= self.k {
                    0.0
                } else if belief.recovered[c] {
                    self.fp
                } else {
                    self.p_positive(belief.cell(c), t)
                };
                GridObservation::Detect(p > 0.5 + TIE_TOLERANCE)
            }
            GridAction::Recover(t) => GridObservation::Recover(
                t < self.k && !belief.recovered[c] && belief.cell(c)[t] > 0.5 + TIE_TOLERANCE,
            ),
        }
    }

    /// The Bayes filter, in place.
    pub fn update_in_place(
        &self,
        belief: &mut GridBelief,
        action: &GridAction,
        observation: &GridObservation,
    ) {
        let c = self.index(belief.pos);
        let range = c * self.values..(c + 1) * self.values;
        match (*action, *observation) {
            (GridAction::Move(d), _) => {
                belief.pos = d.step(belief.pos, self.n).unwrap_or(belief.pos);
            }
            // A recovered cell is known: the agent removed the object itself.
            _ if belief.recovered[c] => {}
            (GridAction::Detect(t), GridObservation::Detect(positive)) if t < self.k => {
                detect_update(&mut belief.probs[range], t, positive, self.fp, self.fnr);
            }
            (GridAction::Recover(t), GridObservation::Recover(true)) if t < self.k => {
                let v = if self.empty_value { self.k } else { t };
                set_certain(&mut belief.probs[range], v);
                belief.recovered[c] = true;
                belief.recovered_count += 1;
                if belief.recovered_count >= self.m && self.empty_value {
                    // The agent knows M: with every object recovered, the rest is empty.
                    for (cell, done) in belief.recovered.iter().enumerate() {
                        if !done {
                            let r = cell * self.values..(cell + 1) * self.values;
                            set_certain(&mut belief.probs[r], self.k);
                        }
                    }
                }
            }
            (GridAction::Recover(t), GridObservation::Recover(false)) if t < self.k => {
                exclude(&mut belief.probs[range], t);
            }
            // An observation that does not belong to the action carries no evidence.
            _ => {}
        }
    }
}

/// Bayes rule for one Detect(t) reading on a cell distribution.
///
/// Likelihoods: positive is `1 − fnr` where the value is `t`, `fp` elsewhere; negative is
/// `fnr` where the value is `t`, `1 − fp` elsewhere. An observation impossible under the
/// prior (posterior mass 0) resets the cell to the likelihood normalized, i.e. the posterior
/// from a uniform prior.
pub(crate) fn detect_update(cell: &mut [f64], t: usize, positive: bool, fp: f64, fnr: f64) {
    let (hit, miss) = if positive {
        (1.0 - fnr, fp)
    } else {
        (fnr, 1.0 - fp)
    };
    let mut sum = 0.0;
    for (v, p) in cell.iter_mut().enumerate() {
        *p *= if v == t { hit } else { miss };
        sum += *p;
    }
    if sum > 0.0 && sum.is_finite() {
        for p in cell.iter_mut() {
            *p /= sum;
        }
    } else {
        let total = hit + miss * (cell.len() - 1) as f64;
        for (v, p) in cell.iter_mut().enumerate() {
            *p = if v == t { hit } else { miss } / total;
        }
    }
}

/// A failed Recover(t): t is certainly not there (recovery is noise-free).
pub(crate) fn exclude(cell: &mut [f64], t: usize) {
    cell[t] = 0.0;
    let sum: f64 = cell.iter().sum();
    if sum > 0.0 && sum.is_finite() {
        for p in cell.iter_mut() {
            *p /= sum;
        }
    } else {
        let rest = 1.0 / (cell.len() - 1) as f64;
        for (v, p) in cell.iter_mut().enumerate() {
            *p = if v == t { 0.0 } else { rest };
        }
    }
}

/// Puts all mass on value `v`.
pub(crate) fn set_certain(cell: &mut [f64], v: usize) {
    cell.fill(0.0);
    cell[v] = 1.0;
}

/// The value a cell is resolved on (probability ≥ 1 − [`RESOLVED_TOLERANCE`]), if any.
pub(crate) fn resolved(cell: &[f64]) -> Option<usize> {
    let mut best = 0;
    for (v, &p) in cell.iter().enumerate() {
        if p > cell[best] {
            best = v;
        }
    }
    (cell[best] >= 1.0 - RESOLVED_TOLERANCE).then_some(best)
}
