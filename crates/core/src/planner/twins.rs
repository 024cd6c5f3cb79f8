//! Twin informations: fluents on one factor that hold on the same set of values or on
//! complementary sets (`At(T, L)` and `NotAt(T, L)`, `In(o, z)` and `NotIn(o, z)`).
//!
//! Jeffrey's rule sees only the partition of the factor's values and the mass each side gets,
//! so twins with marginals q and 1 − q give the same child and, through it, the same score.
//! In floating point the two children differ in their last bits (1 − Σ_{v ∉ S} B_A(v) is not
//! Σ_{v ∈ S} B_A(v) bit for bit), so the bit-exact merge kept both: every given information
//! doubled the nodes that follow it, and a beam of 16 held a handful of distinct beliefs.
//! The planner expands one twin per class and layer: the one first in the documented tie
//! order (higher marginal, then lower index), the one the merge keeps when the children are
//! equal. Exact search expands a class whole where a member's marginal is near 0 or 1 but
//! not at it ([`EXACT_EDGE`]), since there the children differ by more than rounding.

/// In exact search a class is expanded whole in a layer where a member's marginal lies
/// within this of 0 or 1 without being 0 or 1: there the two sides' separate sums (Σ_S B_A
/// and Σ_{S^c} B_A) leave residues that are large relative to the small side, or snap on
/// one side only, and a later update can scale them up, so the children are not the same.
pub(crate) const EXACT_EDGE: f64 = 1e-6;

/// Above this many informations on one factor, twins are found through a hash map rather
/// than by comparing every pair (a space of every subset of 16 values took seconds a plan).
const PAIRWISE_MAX: usize = 64;

/// Each information's twin class, and per layer the informations expanded.
#[derive(Debug, Default)]
pub(crate) struct Twins {
    /// Per information, its class: the index of the lowest-indexed information in it.
    class_of: Vec<u32>,
    /// Whether some class has more than one member.
    any: bool,
    /// Per factor, the informations expanded in this layer, in index order.
    active: Vec<Vec<u32>>,
    /// Per class (by its lowest index), the best rank seen so far in the current factor.
    best_rank: Vec<u32>,
    /// Per class, whether it is expanded whole in this layer ([`EXACT_EDGE`]).
    whole: Vec<bool>,
}

impl Twins {
    /// Finds the classes of `factor_infos` (per factor, its informations in index order),
    /// whose masks `mask(j)` give where each holds.
    pub(crate) fn find<'m>(&mut self, factor_infos: &[Vec<u32>], mask: impl Fn(u32) -> &'m [bool]) {
        let n = factor_infos.iter().map(Vec::len).sum();
        self.class_of.clear();
        self.class_of.resize(n, u32::MAX);
        self.any = false;
        for infos in factor_infos {
            if infos.len() > PAIRWISE_MAX {
                self.find_hashed(infos, &mask);
                continue;
            }
            for (a, &j) in infos.iter().enumerate() {
                if self.class_of[j as usize] != u32::MAX {
                    continue;
                }
                self.class_of[j as usize] = j;
                let mj = mask(j);
                for &i in &infos[a + 1..] {
                    let mi = mask(i);
                    let same = mi == mj;
                    let complement = mi.len() == mj.len() && mi.iter().zip(mj).all(|(x, y)| x != y);
                    if self.class_of[i as usize] == u32::MAX && (same || complement) {
                        self.class_of[i as usize] = j;
                        self.any = true;
                    }
                }
            }
        }
        self.best_rank.clear();
        self.best_rank.resize(n, u32::MAX);
        self.whole.clear();
        self.whole.resize(n, false);
        self.active.clear();
    }

    /// The classes of one factor's many informations, through a map from each mask taken
    /// with its first value outside the set (a mask and its complement give the same key).
    fn find_hashed<'m>(&mut self, infos: &[u32], mask: &impl Fn(u32) -> &'m [bool]) {
        let mut first_of: std::collections::HashMap<Vec<bool>, u32> =
            std::collections::HashMap::with_capacity(infos.len());
        for &j in infos {
            let m = mask(j);
            let flip = m.first().copied().unwrap_or(false);
            let key: Vec<bool> = m.iter().map(|&x| x != flip).collect();
            let class = *first_of.entry(key).or_insert(j);
            self.class_of[j as usize] = class;
            self.any |= class != j;
        }
    }

    /// Per factor, the informations to expand in a layer whose ranks are `ranks` (0 for
    /// null, `ranks[j + 1]` for information j; lower comes first): of each class, its
    /// best-ranked member. Without twins, `factor_infos` itself. With `same_ranks` (no
    /// marginal changed since the last call in this plan) the last answer stands. With
    /// `exact_marginals` (exact search), a class with a member within [`EXACT_EDGE`] of 0
    /// or 1 is expanded whole.
    pub(crate) fn active<'a>(
        &'a mut self,
        factor_infos: &'a [Vec<u32>],
        ranks: &[u32],
        same_ranks: bool,
        exact_marginals: Option<&[f64]>,
    ) -> &'a [Vec<u32>] {
        if !self.any {
            return factor_infos;
        }
        if same_ranks && self.active.len() == factor_infos.len() {
            return &self.active;
        }
        self.active.resize_with(factor_infos.len(), Vec::new);
        for (infos, active) in factor_infos.iter().zip(&mut self.active) {
            for &j in infos {
                let class = self.class_of[j as usize] as usize;
                self.best_rank[class] = self.best_rank[class].min(ranks[j as usize + 1]);
                if exact_marginals.is_some_and(|m| near_edge(m[j as usize])) {
                    self.whole[class] = true;
                }
            }
            active.clear();
            active.extend(infos.iter().copied().filter(|&j| {
                let class = self.class_of[j as usize] as usize;
                self.whole[class] || self.best_rank[class] == ranks[j as usize + 1]
            }));
            for &j in infos {
                let class = self.class_of[j as usize] as usize;
                self.best_rank[class] = u32::MAX;
                self.whole[class] = false;
            }
        }
        &self.active
    }
}

/// Within [`EXACT_EDGE`] of 0 or 1, and neither.
fn near_edge(q: f64) -> bool {
    (q > 0.0 && q < EXACT_EDGE) || (q < 1.0 && q > 1.0 - EXACT_EDGE)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ranks from a list of informations, best first.
    fn ranks(order: &[u32], n: usize) -> Vec<u32> {
        let mut r = vec![0; n + 1];
        for (k, &j) in order.iter().enumerate() {
            r[j as usize + 1] = k as u32 + 1;
        }
        r
    }

    #[test]
    fn many_informations_on_a_factor_get_the_pairwise_classes() {
        // Every subset of 7 values, in a scrambled order with repeats: 3 × 128 informations.
        let masks: Vec<Vec<bool>> = (0..384u32)
            .map(|i| {
                let m = (i * 37 + i / 128) % 128;
                (0..7).map(|v| m >> v & 1 == 1).collect()
            })
            .collect();
        let factor_infos = vec![(0..384).collect::<Vec<u32>>()];
        let mut hashed = Twins::default();
        hashed.find(&factor_infos, |j| &masks[j as usize]);
        // The pairwise scan, on the same informations split into factors it scans whole.
        let mut pairwise = Twins {
            class_of: vec![u32::MAX; 384],
            ..Twins::default()
        };
        for (a, mj) in masks.iter().enumerate() {
            if pairwise.class_of[a] != u32::MAX {
                continue;
            }
            pairwise.class_of[a] = a as u32;
            for (i, mi) in masks.iter().enumerate().skip(a + 1) {
                let complement = mi.iter().zip(mj).all(|(x, y)| x != y);
                if pairwise.class_of[i] == u32::MAX && (mi == mj || complement) {
                    pairwise.class_of[i] = a as u32;
                }
            }
        }
        assert_eq!(hashed.class_of, pairwise.class_of);
        assert!(hashed.any);
    }

    #[test]
    fn complements_and_duplicates_share_a_class_and_the_best_ranked_is_expanded() {
        // Factor 0 (3 values): {0}, {1, 2} (its complement), {1}, {1} (a duplicate), {0, 2}
        // (the complement of {1}). Factor 1 (2 values): {0}, {1}.
        let masks: Vec<Vec<bool>> = vec![
            vec![true, false, false],
            vec![false, true, true],
            vec![false, true, false],
            vec![false, true, false],
            vec![true, false, true],
            vec![true, false],
            vec![false, true],
        ];
        let factor_infos = vec![vec![0, 1, 2, 3, 4], vec![5, 6]];
        let mut twins = Twins::default();
        twins.find(&factor_infos, |j| &masks[j as usize]);
        assert_eq!(twins.class_of, vec![0, 0, 2, 2, 2, 5, 5]);
        let r = ranks(&[4, 1, 6, 3, 2, 5, 0], 7);
        assert_eq!(
            twins.active(&factor_infos, &r, false, None),
            &[vec![1, 4], vec![6]]
        );
        let r = ranks(&[0, 2, 5, 1, 3, 4, 6], 7);
        assert_eq!(
            twins.active(&factor_infos, &r, false, None),
            &[vec![0, 2], vec![5]]
        );
        // Told the ranks are the same, it answers as last time without looking.
        let other = ranks(&[4, 1, 6, 3, 2, 5, 0], 7);
        assert_eq!(
            twins.active(&factor_infos, &other, true, None),
            &[vec![0, 2], vec![5]]
        );
        // A new plan starts afresh even when told the ranks are the same.
        twins.find(&factor_infos, |j| &masks[j as usize]);
        assert_eq!(
            twins.active(&factor_infos, &other, true, None),
            &[vec![1, 4], vec![6]]
        );
    }

    /// In exact search a class with a member near 0 or 1 (not at it) is expanded whole; at
    /// 0 or 1, or in pruned search, one member stands for it.
    #[test]
    fn exact_search_expands_a_class_near_the_edges_whole() {
        let masks: Vec<Vec<bool>> = vec![
            vec![true, false],
            vec![false, true],
            vec![true, false],
            vec![false, true],
        ];
        let factor_infos = vec![vec![0, 1], vec![2, 3]];
        let r = ranks(&[0, 1, 2, 3], 4);
        let mut twins = Twins::default();
        for (marginals, expanded) in [
            ([1e-9, 1.0 - 1e-9, 0.5, 0.5], vec![vec![0, 1], vec![2]]),
            ([0.3, 0.7, 1.0 - 1e-7, 1e-7], vec![vec![0], vec![2, 3]]),
            ([0.0, 1.0, 1e-5, 1.0 - 1e-5], vec![vec![0], vec![2]]),
        ] {
            twins.find(&factor_infos, |j| &masks[j as usize]);
            assert_eq!(
                twins.active(&factor_infos, &r, false, Some(&marginals)),
                &expanded[..],
                "{marginals:?}"
            );
            twins.find(&factor_infos, |j| &masks[j as usize]);
            assert_eq!(
                twins.active(&factor_infos, &r, false, None),
                &[vec![0], vec![2]],
                "{marginals:?}, pruned"
            );
        }
    }

    #[test]
    fn without_twins_every_information_is_expanded() {
        let masks: Vec<Vec<bool>> = vec![
            vec![true, false, false],
            vec![false, true, false],
            vec![true, true, false],
        ];
        let factor_infos = vec![vec![0, 1, 2]];
        let mut twins = Twins::default();
        twins.find(&factor_infos, |j| &masks[j as usize]);
        let r = ranks(&[2, 1, 0], 3);
        assert_eq!(
            twins.active(&factor_infos, &r, false, None),
            &[vec![0, 1, 2]]
        );
    }
}
