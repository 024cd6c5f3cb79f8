//! Per layer, the agent's marginal of every information and the informations' ranks in the
//! documented tie order (null first, then marginal descending, then index ascending).
//!
//! From one step of τ_{B_A} to the next only the factors the agent observed change, so both
//! are updated, not recomputed: the marginals of the changed factors' informations, and the
//! order by taking those out and merging them back in. The result is the same as a full
//! recomputation (the order is total), which the tests check.

use super::expand::NULL_KEY;
use crate::belief::FactoredBelief;
use crate::info::InfoSpace;
use std::cmp::Ordering;

/// The information key of `rank` (null for rank 0, j + 1 for information j), given the rank
/// order (rank − 1 → information index).
#[inline]
pub(crate) fn key_of_rank(rank_order: &[u32], rank: u32) -> u32 {
    match rank {
        0 => NULL_KEY,
        r => rank_order[r as usize - 1] + 1,
    }
}

/// The marginals and ranks of the layer being expanded, and the marginals of the one before.
#[derive(Default)]
pub(crate) struct Ranking {
    pub marginals: Vec<f64>,
    pub parent_marginals: Vec<f64>,
    /// Informations by rank: `rank_order[r - 1]` has rank r.
    pub rank_order: Vec<u32>,
    /// Rank by key: 0 for null (key 0), `ranks[j + 1]` for information j.
    pub ranks: Vec<u32>,
    /// Whether the last [`Ranking::advance`] changed any marginal (always, on a fresh start).
    pub changed_any: bool,
    changed: Vec<u32>,
    is_changed: Vec<bool>,
    merged: Vec<u32>,
}

impl Ranking {
    /// Moves to layer `t`, whose agent belief is `agent` (`previous` is layer t − 1's);
    /// `factor_infos` lists each factor's informations.
    pub(crate) fn advance(
        &mut self,
        t: usize,
        agent: &FactoredBelief,
        previous: Option<&FactoredBelief>,
        infos: &InfoSpace,
        factor_infos: &[Vec<u32>],
    ) {
        std::mem::swap(&mut self.marginals, &mut self.parent_marginals);
        let n = infos.len();
        let incremental = t > 0 && self.parent_marginals.len() == n && self.rank_order.len() == n;
        let Some(previous) = previous.filter(|_| incremental) else {
            self.marginals.clear();
            self.marginals
                .extend(infos.iter().map(|i| i.marginal(agent)));
            self.rank_order.clear();
            self.rank_order.extend(0..n as u32);
            let m = &self.marginals;
            self.rank_order.sort_unstable_by(|&a, &b| by_rank(m, a, b));
            self.fill_ranks();
            self.changed_any = true;
            return;
        };
        self.marginals.clear();
        self.marginals.extend_from_slice(&self.parent_marginals);
        self.changed.clear();
        for (k, of_factor) in factor_infos.iter().enumerate() {
            // Bit for bit, so that even a 0.0 turned −0.0 is recomputed as a fresh
            // computation would.
            let same = agent
                .factor(k)
                .iter()
                .zip(previous.factor(k))
                .all(|(a, b)| a.to_bits() == b.to_bits());
            if same {
                continue;
            }
            for &j in of_factor {
                let q = infos.get(j as usize).marginal(agent);
                if q.to_bits() != self.marginals[j as usize].to_bits() {
                    self.marginals[j as usize] = q;
                    self.changed.push(j);
                }
            }
        }
        self.changed_any = !self.changed.is_empty();
        if !self.changed_any {
            return;
        }
        let m = &self.marginals;
        self.changed.sort_unstable_by(|&a, &b| by_rank(m, a, b));
        self.is_changed.resize(n, false);
        for &j in &self.changed {
            self.is_changed[j as usize] = true;
        }
        // The unchanged informations keep their relative order; merge the changed ones in.
        self.merged.clear();
        let mut moved = self.changed.iter().copied().peekable();
        for &j in &self.rank_order {
            if self.is_changed[j as usize] {
                continue;
            }
            while let Some(&c) = moved.peek() {
                if by_rank(m, c, j) == Ordering::Less {
                    self.merged.push(c);
                    moved.next();
                } else {
                    break;
                }
            }
            self.merged.push(j);
        }
        self.merged.extend(moved);
        for &j in &self.changed {
            self.is_changed[j as usize] = false;
        }
        std::mem::swap(&mut self.rank_order, &mut self.merged);
        self.fill_ranks();
    }

    fn fill_ranks(&mut self) {
        self.ranks.resize(self.rank_order.len() + 1, 0);
        self.ranks[0] = 0;
        for (r, &j) in self.rank_order.iter().enumerate() {
            self.ranks[j as usize + 1] = r as u32 + 1;
        }
    }
}

/// The documented order between informations: marginal descending, then index ascending.
#[inline]
fn by_rank(marginals: &[f64], a: u32, b: u32) -> Ordering {
    marginals[b as usize]
        .total_cmp(&marginals[a as usize])
        .then(a.cmp(&b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::Layout;

    /// Along a trajectory where a few factors change per step (and sometimes none), the
    /// updated marginals and ranks equal those computed from scratch.
    #[test]
    fn updated_ranks_equal_recomputed_ones() {
        let layout = Layout::uniform(6, 4).unwrap();
        let infos = InfoSpace::is_and_is_not(
            &layout,
            |_| (0..4).collect(),
            |is, k, v| format!("{is}{k}{v}"),
        )
        .unwrap();
        let mut factor_infos = vec![Vec::new(); 6];
        for (j, info) in infos.iter().enumerate() {
            factor_infos[info.factor].push(j as u32);
        }
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as usize
        };
        let mut factors: Vec<Vec<f64>> = vec![vec![0.25; 4]; 6];
        let mut trajectory = Vec::new();
        for step in 0..60 {
            for _ in 0..(step % 3) {
                let k = next() % 6;
                // Values from a small set, so that marginals tie and the index order counts.
                let mut p: Vec<f64> = (0..4).map(|_| [0.0, 1.0, 2.0, 2.0][next() % 4]).collect();
                if p.iter().sum::<f64>() == 0.0 {
                    p[0] = 1.0;
                }
                let s: f64 = p.iter().sum();
                factors[k] = p.iter().map(|x| x / s).collect();
            }
            trajectory.push(FactoredBelief::from_factors(&factors, "agent").unwrap());
        }
        let mut updated = Ranking::default();
        for t in 0..trajectory.len() {
            let previous = t.checked_sub(1).map(|s| &trajectory[s]);
            updated.advance(t, &trajectory[t], previous, &infos, &factor_infos);
            let mut fresh = Ranking::default();
            fresh.advance(0, &trajectory[t], None, &infos, &factor_infos);
            assert_eq!(updated.rank_order, fresh.rank_order, "t = {t}");
            assert_eq!(updated.ranks, fresh.ranks, "t = {t}");
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&updated.marginals), bits(&fresh.marginals), "t = {t}");
            if t > 0 {
                let mut before = Ranking::default();
                before.advance(0, &trajectory[t - 1], None, &infos, &factor_infos);
                assert_eq!(bits(&updated.parent_marginals), bits(&before.marginals));
            }
        }
    }
}
