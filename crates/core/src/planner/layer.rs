//! One layer of the DAG: its nodes stored flat, how a node's belief is built from its parent
//! and the information on the edge, and the hash that lets identical beliefs merge without
//! building them.

use super::expand::{NULL_KEY, forward_into};
use super::order::GroupOrder;
use crate::belief::Layout;
use crate::entropy::weighted_entropy_of;
use crate::human::{ForwardModel, jeffrey_into, jeffrey_update};
use crate::info::InfoSpace;
use crate::score::EntropyScore;

/// The nodes of one layer, flat: beliefs back to back, and per node its path score,
/// weighted entropy, history bit and the hash of its belief after T_H.
#[derive(Default)]
pub(crate) struct Layer {
    pub beliefs: Vec<f64>,
    pub g: Vec<f64>,
    pub entropy: Vec<f64>,
    /// Per node, per factor weighted entropy (entropy-form scores only).
    pub factor_entropy: Vec<f64>,
    pub given: Vec<bool>,
    pub forwarded_hash: Vec<u64>,
}

impl Layer {
    /// Forgets the nodes but keeps the rows: the next layer's expansion overwrites them, and
    /// zeroing tens of megabytes of rows per layer would be serial work.
    pub fn clear_nodes(&mut self) {
        self.g.clear();
        self.given.clear();
    }

    pub fn len(&self) -> usize {
        self.g.len()
    }

    /// Sizes the per-node rows that the layer's expansion fills in (at least `nodes` rows;
    /// rows past them are stale and never read).
    pub fn size_for(&mut self, nodes: usize, width: usize, entropy_rows: usize) {
        grow(&mut self.beliefs, nodes * width, 0.0);
        grow(&mut self.entropy, nodes, 0.0);
        grow(&mut self.factor_entropy, nodes * entropy_rows, 0.0);
        grow(&mut self.forwarded_hash, nodes, 0);
    }
}

fn grow<T: Clone>(v: &mut Vec<T>, len: usize, fill: T) {
    if v.len() < len {
        v.resize(len, fill);
    }
}

/// Builds a node of the next layer from its parent in this one.
pub(crate) struct NodeBuilder<'a> {
    pub layout: &'a Layout,
    pub forward: &'a dyn ForwardModel,
    pub infos: &'a InfoSpace,
    /// Set when the node's factor entropies are wanted.
    pub entropy_form: Option<&'a EntropyScore>,
    pub parents: &'a Layer,
    /// τ_{B_A} marginals of the parents' layer.
    pub parent_marginals: &'a [f64],
}

impl NodeBuilder<'_> {
    /// The child's belief: T_H on the parent's, then Jeffrey's rule for the information.
    /// Returns the factor the information changed, if any.
    pub fn build_belief(&self, (parent, key): (u32, u32), out: &mut [f64]) -> Option<usize> {
        let width = self.layout.len();
        let p = parent as usize;
        forward_into(
            self.layout,
            self.forward,
            &self.parents.beliefs[p * width..(p + 1) * width],
            out,
        );
        (key != NULL_KEY).then(|| {
            let j = key as usize - 1;
            let k = self.infos.get(j).factor;
            jeffrey_update(
                &mut out[self.layout.range(k)],
                self.infos.mask(j),
                self.parent_marginals[j],
            );
            k
        })
    }

    /// Whether two edges lead to bit-identical children (`==` on every value), with `a` and
    /// `b` as scratch of the belief's width. With an identity T_H only the changed factors
    /// are built: the rest of each child is its parent's.
    pub fn same_child(&self, x: (u32, u32), y: (u32, u32), a: &mut [f64], b: &mut [f64]) -> bool {
        self.same_child_with(x, y, None, a, b)
    }

    /// [`NodeBuilder::same_child`], with `y`'s changed factor given when the caller built it
    /// before ([`NodeBuilder::changed_factor`]): a kept node meets many candidates, and its
    /// factor need not be rebuilt for each.
    pub fn same_child_with(
        &self,
        x: (u32, u32),
        y: (u32, u32),
        y_factor: Option<&[f64]>,
        a: &mut [f64],
        b: &mut [f64],
    ) -> bool {
        if !self.forward.is_identity() {
            self.build_belief(x, a);
            self.build_belief(y, b);
            return same_values(a, b);
        }
        let width = self.layout.len();
        let changed = |(parent, key): (u32, u32), out: &mut [f64]| {
            (key != NULL_KEY).then(|| {
                let k = self.infos.get(key as usize - 1).factor;
                self.edge_factor_into((parent, key), &mut out[self.layout.range(k)]);
                k
            })
        };
        let kx = changed(x, a);
        let ky = match y_factor {
            Some(built) => {
                let k = self.infos.get(y.1 as usize - 1).factor;
                b[self.layout.range(k)].copy_from_slice(built);
                Some(k)
            }
            None => changed(y, b),
        };
        let row = |parent: u32| {
            let p = parent as usize * width;
            &self.parents.beliefs[p..p + width]
        };
        let (px, py) = (row(x.0), row(y.0));
        fn factor<'s>(
            r: std::ops::Range<usize>,
            built: bool,
            parent: &'s [f64],
            own: &'s [f64],
        ) -> &'s [f64] {
            if built { &own[r] } else { &parent[r] }
        }
        let mut touched = [kx, ky];
        touched.sort_unstable();
        // The changed factors, built; every other factor straight from the parents.
        for &k in touched.iter().flatten() {
            let r = self.layout.range(k);
            let vx = factor(r.clone(), kx == Some(k), px, a);
            let vy = factor(r, ky == Some(k), py, b);
            if !same_values(vx, vy) {
                return false;
            }
        }
        if x.0 == y.0 {
            return true;
        }
        let mut start = 0;
        for k in touched.iter().flatten() {
            let r = self.layout.range(*k);
            if start < r.start && !same_values(&px[start..r.start], &py[start..r.start]) {
                return false;
            }
            start = start.max(r.end);
        }
        same_values(&px[start..], &py[start..])
    }

    /// Whether the child through `origin` merges into a kept node: the one its hash and
    /// history bit found (`found`), or, when that is a hash collision, any kept node with the
    /// same history bit (`kept` lists every kept node's edge and bit). The one rule both the
    /// serial walk and exact mode's shards follow, so their results agree.
    pub fn merges(
        &self,
        origin: (u32, u32),
        (found, found_factor): ((u32, u32), Option<&[f64]>),
        kept: impl IntoIterator<Item = ((u32, u32), bool)>,
        given: bool,
        (a, b): (&mut [f64], &mut [f64]),
    ) -> bool {
        self.same_child_with(origin, found, found_factor, a, b)
            || kept
                .into_iter()
                .any(|(edge, bit)| bit == given && self.same_child(origin, edge, a, b))
    }

    /// Appends to `out` the factor that the edge `origin` changes, as its child holds it,
    /// for [`NodeBuilder::same_child_with`]; `false` (nothing appended) for null
    /// information, or when T_H is not the identity.
    pub fn changed_factor(&self, origin: (u32, u32), out: &mut Vec<f64>) -> bool {
        if origin.1 == NULL_KEY || !self.forward.is_identity() {
            return false;
        }
        let size = self
            .layout
            .range(self.infos.get(origin.1 as usize - 1).factor)
            .len();
        let at = out.len();
        out.resize(at + size, 0.0);
        self.edge_factor_into(origin, &mut out[at..]);
        true
    }

    /// Jeffrey's rule for information `key` (not null) on its factor of `parent`'s belief,
    /// written into `out` (the factor's size); with an identity T_H, the child's factor.
    #[inline(always)] // the merge checks call it for every candidate
    fn edge_factor_into(&self, (parent, key): (u32, u32), out: &mut [f64]) {
        let j = key as usize - 1;
        let r = self.layout.range(self.infos.get(j).factor);
        let p = parent as usize * self.layout.len();
        jeffrey_into(
            &self.parents.beliefs[p + r.start..p + r.end],
            self.infos.mask(j),
            self.parent_marginals[j],
            out,
        );
    }

    /// The child's belief, factor entropies and weighted entropy.
    pub fn build(&self, origin: (u32, u32), belief: &mut [f64], entropies: &mut [f64]) -> f64 {
        let changed = self.build_belief(origin, belief);
        let Some(es) = self.entropy_form else {
            return 0.0;
        };
        let factors = self.layout.num_factors();
        if self.forward.is_identity() {
            let p = origin.0 as usize;
            entropies.copy_from_slice(&self.parents.factor_entropy[p * factors..(p + 1) * factors]);
            if let Some(k) = changed {
                entropies[k] = factor_entropy(es, self.layout, belief, k);
            }
        } else {
            for (k, e) in entropies.iter_mut().enumerate() {
                *e = factor_entropy(es, self.layout, belief, k);
            }
        }
        entropies.iter().sum()
    }

    /// The hash of the child's belief, from the parent's forwarded hash and the changed
    /// factor alone; `buf` is scratch.
    pub fn child_hash(&self, parent: u32, key: u32, buf: &mut Vec<f64>) -> u64 {
        let p = parent as usize;
        let width = self.layout.len();
        let hasher = ChildHasher {
            layout: self.layout,
            forward: self.forward,
            infos: self.infos,
            marginals: self.parent_marginals,
        };
        hasher.hash(
            (
                &self.parents.beliefs[p * width..(p + 1) * width],
                self.parents.forwarded_hash[p],
            ),
            key,
            buf,
        )
    }
}

/// What a child's hash needs besides its parent: [`NodeBuilder::child_hash`] from the
/// parent's row, wherever the row is.
#[derive(Clone, Copy)]
pub(crate) struct ChildHasher<'a> {
    pub layout: &'a Layout,
    pub forward: &'a dyn ForwardModel,
    pub infos: &'a InfoSpace,
    /// The marginals of the layer the parent is in.
    pub marginals: &'a [f64],
}

impl ChildHasher<'_> {
    /// The hash of the child through information `key` of the node whose belief and
    /// forwarded hash are `parent`; `buf` is scratch.
    pub(crate) fn hash(
        &self,
        (belief, forwarded): (&[f64], u64),
        key: u32,
        buf: &mut Vec<f64>,
    ) -> u64 {
        if key == NULL_KEY {
            return forwarded;
        }
        let j = key as usize - 1;
        let k = self.infos.get(j).factor;
        buf.clear();
        buf.extend_from_slice(&belief[self.layout.range(k)]);
        if !self.forward.is_identity() {
            self.forward.forward_factor(k, buf);
        }
        swap_factor_hash(forwarded, k, buf, self.infos.mask(j), self.marginals[j])
    }
}

/// `a == b` on every value (so 0.0 equals −0.0), compared eight at a time without an early
/// exit inside a block, which the compiler turns into vector compares.
fn same_values(a: &[f64], b: &[f64]) -> bool {
    debug_assert_eq!(a.len(), b.len());
    let (mut xs, mut ys) = (a.chunks_exact(8), b.chunks_exact(8));
    for (x, y) in (&mut xs).zip(&mut ys) {
        let mut differ = false;
        for i in 0..8 {
            differ |= x[i] != y[i];
        }
        if differ {
            return false;
        }
    }
    xs.remainder() == ys.remainder()
}

/// A belief hash with factor `k`'s term swapped for its value after Jeffrey's rule.
fn swap_factor_hash(hash: u64, k: usize, factor: &mut [f64], mask: &[bool], q: f64) -> u64 {
    let before = factor_hash(k, factor);
    hash.wrapping_sub(before)
        .wrapping_add(updated_factor_hash(k, factor, mask, q))
}

/// The hash of factor `k` after Jeffrey's rule with marginal `q` on `mask`, which updates
/// `factor` in place.
#[inline]
pub(crate) fn updated_factor_hash(k: usize, factor: &mut [f64], mask: &[bool], q: f64) -> u64 {
    jeffrey_update(factor, mask, q);
    factor_hash(k, factor)
}

/// The weighted entropy of factor `k` of a flat belief, with its factor weight.
pub(crate) fn factor_entropy(es: &EntropyScore, layout: &Layout, flat: &[f64], k: usize) -> f64 {
    es.weights().factor_weight(k)
        * weighted_entropy_of(&flat[layout.range(k)], es.weights().factor(k))
}

/// A belief's hash: the wrapping sum of its factors' hashes, so that changing one factor
/// changes the hash by that factor's terms alone.
pub(crate) fn belief_hash(layout: &Layout, flat: &[f64]) -> u64 {
    (0..layout.num_factors()).fold(0u64, |h, k| {
        h.wrapping_add(factor_hash(k, &flat[layout.range(k)]))
    })
}

/// One factor's hash, from its index and the bits of its values, well mixed.
pub(crate) fn factor_hash(k: usize, values: &[f64]) -> u64 {
    let mut h = (k as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    for x in values {
        h = (h ^ x.to_bits())
            .wrapping_mul(0x0000_0100_0000_01b3)
            .rotate_left(29);
    }
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^ (h >> 33)
}

/// The changed factors of a layer's kept nodes (in keeping order), each built the first
/// time a candidate is checked against its node ([`NodeBuilder::same_child_with`]): a
/// kept node meets many candidates.
#[derive(Default)]
pub(crate) struct KeptFactors {
    spans: Vec<Span>,
    values: Vec<f64>,
}

#[derive(Clone, Copy)]
enum Span {
    NotBuilt,
    Null,
    At(u32, u32),
}

impl KeptFactors {
    pub fn clear(&mut self) {
        self.spans.clear();
        self.values.clear();
    }

    /// A node is kept (its factor is built when first asked for).
    pub fn push(&mut self) {
        self.spans.push(Span::NotBuilt);
    }

    /// Kept node `n`'s changed factor, built from its edge `origin` on first use; `None`
    /// for null information or a T_H that is not the identity.
    #[inline]
    pub fn get(
        &mut self,
        n: usize,
        origin: (u32, u32),
        builder: &NodeBuilder<'_>,
    ) -> Option<&[f64]> {
        if let Span::NotBuilt = self.spans[n] {
            let from = self.values.len() as u32;
            self.spans[n] = if builder.changed_factor(origin, &mut self.values) {
                Span::At(from, self.values.len() as u32)
            } else {
                Span::Null
            };
        }
        match self.spans[n] {
            Span::At(from, to) => Some(&self.values[from as usize..to as usize]),
            _ => None,
        }
    }
}

/// One node's rows in its layer, for the group that expands it.
pub(crate) struct Row<'r> {
    pub belief: &'r mut [f64],
    pub factor_entropy: &'r mut [f64],
    pub entropy: &'r mut f64,
    pub forwarded_hash: &'r mut u64,
    pub g: f64,
    pub given: bool,
}

/// A group's share of a layer: its nodes' rows, their candidate counts, and its order lists.
pub(crate) struct GroupWork<'a> {
    pub counts: &'a mut [(usize, u64, u64)],
    pub order: &'a mut GroupOrder,
    beliefs: &'a mut [f64],
    factor_entropy: &'a mut [f64],
    entropy: &'a mut [f64],
    forwarded_hash: &'a mut [u64],
    g: &'a [f64],
    given: &'a [bool],
    width: usize,
    entropy_rows: usize,
}

impl<'a> GroupWork<'a> {
    /// Splits a layer into groups of `group_nodes` nodes (the last may be shorter).
    pub fn split(
        counts: &'a mut [(usize, u64, u64)],
        orders: &'a mut [GroupOrder],
        layer: &'a mut Layer,
        group_nodes: usize,
        (width, entropy_rows): (usize, usize),
    ) -> Vec<GroupWork<'a>> {
        let Layer {
            beliefs,
            g,
            entropy,
            factor_entropy,
            given,
            forwarded_hash,
        } = layer;
        let fe_chunk = (group_nodes * entropy_rows).max(1);
        let mut fe_chunks = factor_entropy.chunks_mut(fe_chunk);
        counts
            .chunks_mut(group_nodes)
            .zip(orders.iter_mut())
            .zip(beliefs.chunks_mut(group_nodes * width))
            .zip(entropy.chunks_mut(group_nodes))
            .zip(forwarded_hash.chunks_mut(group_nodes))
            .zip(g.chunks(group_nodes).zip(given.chunks(group_nodes)))
            .map(
                |(((((counts, order), beliefs), entropy), forwarded_hash), (g, given))| GroupWork {
                    counts,
                    order,
                    beliefs,
                    factor_entropy: fe_chunks.next().unwrap_or_default(),
                    entropy,
                    forwarded_hash,
                    g,
                    given,
                    width,
                    entropy_rows,
                },
            )
            .collect()
    }

    /// Node `local` of the group: its rows and its candidate count.
    pub fn node(&mut self, local: usize) -> (Row<'_>, &mut (usize, u64, u64)) {
        let (w, f) = (self.width, self.entropy_rows);
        (
            Row {
                belief: &mut self.beliefs[local * w..(local + 1) * w],
                factor_entropy: &mut self.factor_entropy[local * f..(local + 1) * f],
                entropy: &mut self.entropy[local],
                forwarded_hash: &mut self.forwarded_hash[local],
                g: self.g[local],
                given: self.given[local],
            },
            &mut self.counts[local],
        )
    }

    /// The number of nodes in the group.
    pub fn len(&self) -> usize {
        self.counts.len()
    }

    /// The group's order lists beside its nodes' beliefs and forwarded hashes.
    pub fn order_and_rows(&mut self) -> (&mut GroupOrder, &[f64], &[u64]) {
        (&mut *self.order, &*self.beliefs, &*self.forwarded_hash)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::{FactoredBelief, Layout};
    use crate::human::SymmetricNoise;

    /// `same_child` agrees with building both children and comparing them, on every pair of
    /// edges out of parents that share some factors, for identity and noisy T_H.
    #[test]
    fn same_child_agrees_with_building_both() {
        let layout = Layout::uniform(3, 2).unwrap();
        let parents_flat = [
            [0.5, 0.5, 0.25, 0.75, 1.0, 0.0],
            [0.5, 0.5, 0.5, 0.5, 1.0, 0.0],
            [0.5, 0.5, 0.25, 0.75, 0.5, 0.5],
        ];
        let mut parents = Layer::default();
        for p in &parents_flat {
            let b = FactoredBelief::from_factors(
                &[p[0..2].to_vec(), p[2..4].to_vec(), p[4..6].to_vec()],
                "parent",
            )
            .unwrap();
            parents.beliefs.extend_from_slice(b.as_flat());
            parents.g.push(0.0);
        }
        let infos =
            InfoSpace::is_and_is_not(&layout, |_| vec![0, 1], |is, k, v| format!("{is}{k}{v}"))
                .unwrap();
        // At(v) and NotAt(other value) are the same fluent on a two-value factor, so pairs of
        // equal children exist.
        let marginals: Vec<f64> = (0..infos.len())
            .map(|j| if infos.get(j).values == [0] { 0.3 } else { 0.7 })
            .collect();
        let origins: Vec<(u32, u32)> = (0..3u32)
            .flat_map(|p| (0..=infos.len() as u32).map(move |key| (p, key)))
            .collect();
        for eps in [0.0, 0.1] {
            let forward = SymmetricNoise::new(eps).unwrap();
            let builder = NodeBuilder {
                layout: &layout,
                forward: &forward,
                infos: &infos,
                entropy_form: None,
                parents: &parents,
                parent_marginals: &marginals,
            };
            let (mut a, mut b) = (vec![0.0; 6], vec![0.0; 6]);
            let (mut ca, mut cb) = (vec![0.0; 6], vec![0.0; 6]);
            let mut equal_pairs = 0;
            for &x in &origins {
                for &y in &origins {
                    builder.build_belief(x, &mut ca);
                    builder.build_belief(y, &mut cb);
                    let expected = ca == cb;
                    equal_pairs += usize::from(expected && x != y);
                    assert_eq!(
                        builder.same_child(x, y, &mut a, &mut b),
                        expected,
                        "{x:?} {y:?}"
                    );
                    let mut built = Vec::new();
                    let y_factor = builder
                        .changed_factor(y, &mut built)
                        .then_some(built.as_slice());
                    assert_eq!(
                        builder.same_child_with(x, y, y_factor, &mut a, &mut b),
                        expected,
                        "{x:?} {y:?} with y's factor built"
                    );
                }
            }
            assert!(equal_pairs > 0);
        }
    }
}
