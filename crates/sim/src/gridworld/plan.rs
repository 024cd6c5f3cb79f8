//! The acting plan under the maximum-likelihood determinization (see the module docs).

use super::action::{Dir, GridAction};
use super::belief::{Cell, GridBelief, Model, TIE_TOLERANCE, detect_update, exclude, resolved};

/// The planner's reusable scratch buffers (no allocation per cell besides the plan itself).
#[derive(Debug, Clone, Default)]
pub(crate) struct Planner {
    /// Per cell: the cell still needs a visit.
    needs: Vec<bool>,
    /// The cell being simulated.
    cell: Vec<f64>,
    /// Per type: already detected during this visit.
    tried: Vec<bool>,
}

/// One of the 24 candidate visiting orders: a snake along `axis` from `corner`, split at the
/// agent's place in it in one of three ways.
#[derive(Debug, Clone, Copy)]
struct Sweep {
    /// 0: rows (x varies fastest); 1: columns (y varies fastest).
    axis: u8,
    /// Bit 0: start at high x; bit 1: start at high y.
    corner: u8,
    /// 0: from the agent forward, then the part before it backwards; 1: from the agent
    /// backwards, then the part after it forward; 2: the whole snake from its corner.
    variant: u8,
}

impl Sweep {
    /// The `i`-th cell of the snake.
    fn cell(self, n: usize, i: usize) -> Cell {
        let major = i / n;
        let mut minor = i % n;
        if major % 2 == 1 {
            minor = n - 1 - minor;
        }
        let (mut x, mut y) = if self.axis == 0 {
            (minor, major)
        } else {
            (major, minor)
        };
        if self.corner & 1 != 0 {
            x = n - 1 - x;
        }
        if self.corner & 2 != 0 {
            y = n - 1 - y;
        }
        (x, y)
    }

    /// The position of `cell` in the snake (the inverse of [`Sweep::cell`]).
    fn position(self, n: usize, (mut x, mut y): Cell) -> usize {
        if self.corner & 1 != 0 {
            x = n - 1 - x;
        }
        if self.corner & 2 != 0 {
            y = n - 1 - y;
        }
        let (major, mut minor) = if self.axis == 0 { (y, x) } else { (x, y) };
        if major % 2 == 1 {
            minor = n - 1 - minor;
        }
        major * n + minor
    }

    /// Snake positions in visiting order.
    fn order(self, n: usize, agent: Cell) -> impl Iterator<Item = usize> {
        let len = n * n;
        let p = self.position(n, agent);
        let variant = self.variant;
        (0..len).map(move |j| match variant {
            0 if j < len - p => p + j,
            0 => len - 1 - j,
            1 if j <= p => p - j,
            _ => j,
        })
    }
}

fn manhattan(a: Cell, b: Cell) -> usize {
    a.0.abs_diff(b.0) + a.1.abs_diff(b.1)
}

/// Appends the moves of a shortest path from `from` to `to`: along x first, then along y.
fn push_moves(plan: &mut Vec<GridAction>, from: Cell, to: Cell) {
    let (dx, dy) = (
        if to.0 > from.0 { Dir::E } else { Dir::W },
        if to.1 > from.1 { Dir::N } else { Dir::S },
    );
    plan.extend(std::iter::repeat_n(
        GridAction::Move(dx),
        from.0.abs_diff(to.0),
    ));
    plan.extend(std::iter::repeat_n(
        GridAction::Move(dy),
        from.1.abs_diff(to.1),
    ));
}

/// The most probable type not yet tried at this visit with non-zero probability; ties
/// (within [`TIE_TOLERANCE`]) go to the lowest type index.
fn next_type(cell: &[f64], tried: &[bool]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (t, &done) in tried.iter().enumerate() {
        if done || cell[t] <= 0.0 {
            continue;
        }
        if best.is_none_or(|b| cell[t] > cell[b] + TIE_TOLERANCE) {
            best = Some(t);
        }
    }
    best
}

impl Planner {
    /// The acting plan from `belief` (see the module docs for the rules).
    pub fn plan(&mut self, model: &Model, belief: &GridBelief) -> Vec<GridAction> {
        let mut plan = Vec::new();
        let mut recovered = belief.recovered_count;
        if recovered >= model.m {
            return plan;
        }
        let (n, k, values) = (model.n, model.k, model.values);
        let cells = model.cells();

        // Which cells need a visit: not recovered, and not resolved on `empty`.
        self.needs.clear();
        self.needs.extend(
            (0..cells)
                .map(|c| !belief.recovered[c] && resolved(belief.cell(c)).is_none_or(|v| v < k)),
        );
        if !self.needs.contains(&true) {
            return plan;
        }

        // The cheapest of the candidate sweeps (ties: the first in enumeration order).
        let mut best: Option<(usize, Sweep)> = None;
        for axis in 0..2 {
            for corner in 0..4 {
                for variant in 0..3 {
                    let sweep = Sweep {
                        axis,
                        corner,
                        variant,
                    };
                    let mut cost = 0;
                    let mut at = belief.pos;
                    for i in sweep.order(n, belief.pos) {
                        let cell = sweep.cell(n, i);
                        if self.needs[model.index(cell)] {
                            cost += manhattan(at, cell);
                            at = cell;
                        }
                    }
                    if best.is_none_or(|(c, _)| cost < c) {
                        best = Some((cost, sweep));
                    }
                }
            }
        }
        let Some((_, sweep)) = best else {
            return plan;
        };

        plan.reserve(cells * (k + 1));
        let mut at = belief.pos;
        for i in sweep.order(n, belief.pos) {
            let cell = sweep.cell(n, i);
            let c = model.index(cell);
            if !self.needs[c] {
                continue;
            }
            push_moves(&mut plan, at, cell);
            at = cell;
            self.cell.clear();
            self.cell
                .extend_from_slice(&belief.probs[c * values..(c + 1) * values]);
            self.tried.clear();
            self.tried.resize(k, false);
            if self.visit(model, &mut plan) {
                recovered += 1;
                if recovered >= model.m {
                    break;
                }
            }
        }
        plan
    }

    /// Simulates one visit under the ML determinization; true if it predicts a recovery.
    fn visit(&mut self, model: &Model, plan: &mut Vec<GridAction>) -> bool {
        let k = model.k;
        let mut positive: Option<usize> = None;
        loop {
            if let Some(v) = resolved(&self.cell) {
                if v < k {
                    plan.push(GridAction::Recover(v));
                    return true;
                }
                return false;
            }
            if let Some(t) = positive.take() {
                // A (noisy) positive detection: try to recover.
                plan.push(GridAction::Recover(t));
                if self.cell[t] > 0.5 + TIE_TOLERANCE {
                    return true;
                }
                exclude(&mut self.cell, t);
                continue;
            }
            let Some(t) = next_type(&self.cell, &self.tried) else {
                return false;
            };
            self.tried[t] = true;
            plan.push(GridAction::Detect(t));
            let hit = model.p_positive(&self.cell, t) > 0.5 + TIE_TOLERANCE;
            detect_update(&mut self.cell, t, hit, model.fp, model.fnr);
            if hit {
                positive = Some(t);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snakes_are_hamiltonian_paths_and_position_inverts_cell() {
        for n in 1..6 {
            for axis in 0..2 {
                for corner in 0..4 {
                    for variant in 0..3 {
                        let s = Sweep {
                            axis,
                            corner,
                            variant,
                        };
                        let mut seen = vec![false; n * n];
                        for i in 0..n * n {
                            let c = s.cell(n, i);
                            assert_eq!(s.position(n, c), i);
                            assert!(!std::mem::replace(&mut seen[c.0 * n + c.1], true));
                            if i > 0 {
                                assert_eq!(manhattan(s.cell(n, i - 1), c), 1);
                            }
                        }
                        // Every variant's order is a permutation of the snake's positions.
                        let agent = s.cell(n, n * n / 2);
                        let mut order: Vec<usize> = s.order(n, agent).collect();
                        assert_eq!(order[0], if variant == 2 { 0 } else { n * n / 2 });
                        order.sort_unstable();
                        assert_eq!(order, (0..n * n).collect::<Vec<_>>());
                    }
                }
            }
        }
    }
}
