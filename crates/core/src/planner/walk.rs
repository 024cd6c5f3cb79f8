//! The beam walk, the serial step of a pruned layer: it takes the layer's candidates in the
//! documented order, merges children with identical beliefs and keeps at most the beam.
//!
//! On several threads the walk assumes that a child whose hash and history bit equal a kept
//! node's merges into it, and hands the pair to [`AssumedMerges`]; another thread confirms
//! the pairs value by value while the walk goes on. A pair that differs (a 64-bit hash
//! collision) sends the layer back to a walk that confirms each merge as it is made, so the
//! result never depends on the assumption.

use super::PlanStats;
use super::dedup::SeenMap;
use super::expand::NULL_KEY;
use super::layer::{KeptFactors, Layer, NodeBuilder};
use super::order::{GroupOrder, Merger, Phase};
use super::ranking::key_of_rank;
use crate::error::{CoreError, Result};
use std::collections::hash_map::Entry;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

/// How one layer's walk keeps nodes.
#[derive(Clone, Copy)]
pub(super) struct Walk {
    pub limit: usize,
    pub exact: bool,
    /// How many nodes go by the priority key before the rest go by path score alone.
    pub by_estimate: usize,
}

/// What a walk reads: the builder of the layer's children, the rank order (rank − 1 →
/// information index), whether the score keeps a history bit, and the layer's size.
pub(super) struct WalkInput<'a> {
    pub builder: &'a NodeBuilder<'a>,
    pub rank_order: &'a [u32],
    pub history: bool,
    pub walk: Walk,
    pub candidates_total: u64,
    pub t: usize,
}

/// The walk's own buffers, reused from layer to layer.
#[derive(Default)]
pub(super) struct WalkBuffers {
    /// The candidates the walk took by priority.
    visited: Visited,
    merger: Merger,
    /// Two beliefs built to confirm a merge, and one factor's scratch for child hashes.
    compare: Vec<f64>,
    factor_buf: Vec<f64>,
    /// The merge map of a layer.
    seen: SeenMap,
    /// The kept nodes' changed factors, for merge checks.
    kept_factors: KeptFactors,
    /// Edge lists of an earlier plan's layers, for the next layers to fill: a new list per
    /// layer grew by reallocation (a quarter of a zones plan's allocations). Every layer
    /// takes one ([`WalkBuffers::spare_back`]), so the pool holds at most one plan's lists.
    spare_backs: Vec<Vec<(u32, u32)>>,
}

impl WalkBuffers {
    /// Takes back the edge lists of a finished plan's layers.
    pub(super) fn keep_backs(&mut self, backs: &mut Vec<Vec<(u32, u32)>>) {
        self.spare_backs.append(backs);
    }

    /// How many spare lists it holds (for tests).
    #[cfg(test)]
    pub(super) fn spare_lists(&self) -> usize {
        self.spare_backs.len()
    }

    /// An empty edge list for a layer, with the capacity of an earlier one when there is one.
    pub(super) fn spare_back(&mut self) -> Vec<(u32, u32)> {
        let mut back = self.spare_backs.pop().unwrap_or_default();
        back.clear();
        back
    }
}

/// A set of (node, rank) pairs of one layer, one bit each: the walk asks it about every
/// candidate of its second phase, and a hash set cost about 40 instructions a question.
#[derive(Default)]
struct Visited {
    words: Vec<u64>,
    /// The words set since the last reset.
    touched: Vec<u32>,
    ranks: usize,
}

impl Visited {
    /// Empties the set and sizes it for `nodes` nodes of `ranks` ranks each.
    fn reset(&mut self, nodes: usize, ranks: usize) {
        for &w in &self.touched {
            self.words[w as usize] = 0;
        }
        self.touched.clear();
        let words = (nodes * ranks).div_ceil(64);
        if self.words.len() < words {
            self.words.resize(words, 0);
        }
        self.ranks = ranks;
    }

    fn bit(&self, node: u32, rank: u32) -> (usize, u64) {
        let i = node as usize * self.ranks + rank as usize;
        (i / 64, 1 << (i % 64))
    }

    fn insert(&mut self, node: u32, rank: u32) {
        let (w, bit) = self.bit(node, rank);
        if self.words[w] == 0 {
            self.touched.push(w as u32);
        }
        self.words[w] |= bit;
    }

    fn contains(&self, node: u32, rank: u32) -> bool {
        let (w, bit) = self.bit(node, rank);
        self.words[w] & bit != 0
    }
}

/// The edge the walk takes: its parent, information key, history bit and path score.
#[derive(Clone, Copy)]
struct Taken {
    node: u32,
    key: u32,
    given: bool,
    total: f64,
}

/// One walk over a layer's candidates into `next` (its path scores and history bits), which
/// returns each kept node's edge. With `assumed` given, a candidate whose hash and history
/// bit equal a kept node's is taken as merged into it and the pair handed over; otherwise
/// (and when `assumed` is full) every merge is confirmed as it is made.
pub(super) fn walk_layer(
    buffers: &mut WalkBuffers,
    groups: &mut [GroupOrder],
    next: &mut Layer,
    input: &WalkInput<'_>,
    stats: &mut PlanStats,
    assumed: Option<&AssumedMerges>,
) -> Result<Vec<(u32, u32)>> {
    let Walk {
        limit,
        exact,
        by_estimate,
    } = input.walk;
    let (history, t) = (input.history, input.t);
    let builder = input.builder;
    let width = builder.layout.len();
    next.clear_nodes();
    let mut back = buffers.spare_back();
    if !exact {
        // The spare lists come from any layer of the last plan, its first (small) ones too.
        // The layer's candidates bound it (checked against `MAX_LAYER_CANDIDATES`), where
        // the beam's width may be anything up to `usize::MAX`.
        let candidates = usize::try_from(input.candidates_total).unwrap_or(usize::MAX);
        back.reserve(limit.min(candidates));
    }
    let WalkBuffers {
        visited,
        merger,
        compare,
        factor_buf,
        seen,
        kept_factors,
        spare_backs: _,
    } = buffers;
    seen.clear();
    kept_factors.clear();
    // With a history-based score, half the beam is reserved for each history bit, so
    // nodes that may give information next step without the repeat penalty survive.
    let per_bit = if exact || !history {
        limit
    } else {
        limit.div_ceil(2)
    };
    let mut kept_by_bit = [0usize; 2];
    let mut switched = by_estimate == limit;
    let two_phase = !switched;
    if two_phase {
        // Ranks run from 0 (null) to the number of informations. One phase (exact mode
        // among them, whose layers may hold millions of nodes) asks nothing of the set.
        visited.reset(builder.parents.len(), builder.infos.len() + 1);
    }
    merger.start(groups, Phase::Priority);
    let mut taken = 0u64;
    let mut handed = 0usize;
    compare.resize(2 * width, 0.0);
    let (child, other) = compare.split_at_mut(width);
    loop {
        if !switched && next.len() == by_estimate {
            merger.start(groups, Phase::Total);
            switched = true;
        }
        // The next candidate the walk has not taken yet (by path score alone, the walk
        // meets again those it took by priority).
        let picked = loop {
            match merger.pop(groups) {
                Some(p) if switched && two_phase && visited.contains(p.node, p.rank) => {
                    continue;
                }
                Some(p) => break Some(p),
                None => break None,
            }
        };
        let Some(picked) = picked else { break };
        if !switched {
            visited.insert(picked.node, picked.rank);
        }
        let key = key_of_rank(input.rank_order, picked.rank);
        let c = Taken {
            total: picked.total,
            node: picked.node,
            key,
            given: history && key != NULL_KEY,
        };
        if kept_by_bit[c.given as usize] == per_bit && next.len() < limit {
            taken += 1;
            stats.pruned += 1;
            continue;
        }
        if next.len() == limit {
            if exact {
                return Err(CoreError::NodeLimit { limit, t });
            }
            stats.pruned += input.candidates_total - taken;
            break;
        }
        taken += 1;
        let hash = picked
            .hash
            .unwrap_or_else(|| builder.child_hash(c.node, c.key, factor_buf));
        debug_assert_eq!(hash, builder.child_hash(c.node, c.key, factor_buf));
        // A child whose hash is new is kept under it; one that meets a kept node's hash but
        // differs (a collision) is kept without it.
        let duplicate = match seen.entry((hash, c.given)) {
            Entry::Vacant(slot) => {
                slot.insert(next.len() as u32);
                false
            }
            Entry::Occupied(kept) => {
                let n = *kept.get() as usize;
                if assumed.is_some_and(|a| a.put(handed, (c.node, c.key), back[n])) {
                    handed += 1;
                    true
                } else {
                    builder.merges(
                        (c.node, c.key),
                        (back[n], kept_factors.get(n, back[n], builder)),
                        back.iter().copied().zip(next.given.iter().copied()),
                        c.given,
                        (&mut *child, &mut *other),
                    )
                }
            }
        };
        if duplicate {
            stats.merged += 1;
            continue;
        }
        next.g.push(c.total);
        next.given.push(c.given);
        back.push((c.node, c.key));
        kept_factors.push();
        kept_by_bit[c.given as usize] += 1;
        stats.nodes += 1;
    }
    if let Some(a) = assumed {
        a.publish(handed);
    }
    Ok(back)
}

/// Assumed merges are published to the confirming thread this many at a time: publishing
/// each would move the counter's cache line between the two threads at every merge.
const PUBLISH_EVERY: usize = 16;

/// A confirming thread takes this many published merges at a time.
const CONFIRM_CHUNK: usize = 16;

/// At most this many merges of one walk are assumed; the walk confirms any after them itself.
const MAX_ASSUMED: usize = 1 << 16;

/// The merges one walk assumed from equal hashes, handed from the walk to the thread that
/// confirms them as they come: each is the candidate's edge and the kept node's.
#[derive(Default)]
pub(super) struct AssumedMerges {
    /// Two words a merge: each edge packed as parent << 32 | key.
    pairs: Vec<AtomicU64>,
    published: AtomicUsize,
    /// How many merges the confirming threads have taken between them, [`CONFIRM_CHUNK`]
    /// at a time (the walking thread joins once its walk is over).
    claimed: AtomicUsize,
    closed: AtomicBool,
    differ: AtomicBool,
}

/// Closes the merges when dropped, so that the confirming thread stops even if the walk
/// returns early or panics.
pub(super) struct Closer<'a>(&'a AssumedMerges);

impl Drop for Closer<'_> {
    fn drop(&mut self) {
        self.0.closed.store(true, Ordering::Release);
    }
}

/// A (node, key) or (node, rank) pair as one word.
fn pack((node, key): (u32, u32)) -> u64 {
    ((node as u64) << 32) | key as u64
}

fn unpack(word: u64) -> (u32, u32) {
    ((word >> 32) as u32, word as u32)
}

impl AssumedMerges {
    /// Empties the merges for a walk over `candidates` candidates.
    pub(super) fn open(&mut self, candidates: u64) {
        let room = 2 * (candidates as usize).min(MAX_ASSUMED);
        if self.pairs.len() < room {
            self.pairs.resize_with(room, || AtomicU64::new(0));
        }
        *self.published.get_mut() = 0;
        *self.claimed.get_mut() = 0;
        *self.closed.get_mut() = false;
        *self.differ.get_mut() = false;
    }

    /// Closes the merges when the returned guard drops: no more will come.
    pub(super) fn closer(&self) -> Closer<'_> {
        Closer(self)
    }

    /// Writes assumed merge number `n` (the walk's count so far), publishing every
    /// [`PUBLISH_EVERY`]; `false` when there is no room left (the walk then confirms the
    /// merge itself). Only the walk writes.
    fn put(&self, n: usize, candidate: (u32, u32), kept: (u32, u32)) -> bool {
        if 2 * n + 1 >= self.pairs.len() {
            return false;
        }
        self.pairs[2 * n].store(pack(candidate), Ordering::Relaxed);
        self.pairs[2 * n + 1].store(pack(kept), Ordering::Relaxed);
        if (n + 1).is_multiple_of(PUBLISH_EVERY) {
            self.publish(n + 1);
        }
        true
    }

    /// Makes the first `n` merges written visible to the confirming thread.
    fn publish(&self, n: usize) {
        self.published.store(n, Ordering::Release);
    }

    /// Confirms merges as they come, until the walk closes them: each must join
    /// bit-identical children. `a` and `b` are scratch of the belief's width. Any number of
    /// threads may confirm at once (the walking thread joins once its walk is over); each
    /// merge is confirmed by one of them.
    pub(super) fn confirm(&self, builder: &NodeBuilder<'_>, (a, b): (&mut [f64], &mut [f64])) {
        let mut spins = 0u32;
        loop {
            // `closed` first: once it is seen set, `published` is final.
            let closed = self.closed.load(Ordering::Acquire);
            let published = self.published.load(Ordering::Acquire);
            loop {
                let from = self.claimed.load(Ordering::Relaxed);
                if from >= published {
                    break;
                }
                let to = (from + CONFIRM_CHUNK).min(published);
                if self
                    .claimed
                    .compare_exchange_weak(from, to, Ordering::Relaxed, Ordering::Relaxed)
                    .is_err()
                {
                    continue;
                }
                for n in from..to {
                    let x = unpack(self.pairs[2 * n].load(Ordering::Relaxed));
                    let y = unpack(self.pairs[2 * n + 1].load(Ordering::Relaxed));
                    if !builder.same_child(x, y, a, b) {
                        self.differ.store(true, Ordering::Relaxed);
                    }
                }
                spins = 0;
            }
            if closed {
                return;
            }
            super::pool::pause(&mut spins);
        }
    }

    /// Whether every merge handed over joined identical children (once confirmed).
    pub(super) fn all_same(&self) -> bool {
        !self.differ.load(Ordering::Acquire)
    }

    /// How many merges were handed over.
    pub(super) fn handed(&self) -> usize {
        self.published.load(Ordering::Acquire)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::{FactoredBelief, Layout};
    use crate::human::SymmetricNoise;
    use crate::info::InfoSpace;

    #[test]
    fn the_visited_set_holds_what_was_inserted_until_reset() {
        let mut visited = Visited::default();
        visited.reset(300, 37);
        let pairs = [(0, 0), (0, 36), (1, 0), (150, 17), (299, 36)];
        for &(node, rank) in &pairs {
            visited.insert(node, rank);
        }
        for node in 0..300 {
            for rank in 0..37 {
                assert_eq!(
                    visited.contains(node, rank),
                    pairs.contains(&(node, rank)),
                    "({node}, {rank})"
                );
            }
        }
        // A smaller layer after it starts empty, though its bits overlap the old ones.
        visited.reset(10, 5);
        assert!((0..10).all(|n| (0..5).all(|r| !visited.contains(n, r))));
        visited.insert(9, 4);
        assert!(visited.contains(9, 4) && !visited.contains(9, 3));
    }

    /// Two threads confirming while merges are still being handed over see every one of
    /// them between them: they pass a run of equal children and flag the one pair that
    /// differs, wherever it falls in the run.
    #[test]
    fn merges_confirmed_while_handed_over_flag_a_pair_that_differs() {
        let layout = Layout::uniform(2, 2).unwrap();
        let mut parents = Layer::default();
        for p in [[0.5, 0.5, 0.25, 0.75], [0.5, 0.5, 0.5, 0.5]] {
            let b = FactoredBelief::from_factors(&[p[0..2].to_vec(), p[2..4].to_vec()], "parent")
                .unwrap();
            parents.beliefs.extend_from_slice(b.as_flat());
        }
        let infos =
            InfoSpace::is_and_is_not(&layout, |_| vec![0, 1], |is, k, v| format!("{is}{k}{v}"))
                .unwrap();
        let marginals = vec![0.3; infos.len()];
        let forward = SymmetricNoise::new(0.0).unwrap();
        let builder = NodeBuilder {
            layout: &layout,
            forward: &forward,
            infos: &infos,
            entropy_form: None,
            parents: &parents,
            parent_marginals: &marginals,
        };
        // Null out of parent 0 twice: the same child. Null out of 0 and out of 1: different.
        let (same, differ) = (
            ((0, NULL_KEY), (0, NULL_KEY)),
            ((0, NULL_KEY), (1, NULL_KEY)),
        );
        let run = 2000;
        for bad_at in [None, Some(0), Some(run / 2), Some(run - 1)] {
            let mut merges = AssumedMerges::default();
            merges.open(run as u64);
            std::thread::scope(|s| {
                s.spawn(|| {
                    let _closer = merges.closer();
                    for i in 0..run {
                        let (x, y) = if bad_at == Some(i) { differ } else { same };
                        assert!(merges.put(i, x, y));
                        if i % 7 == 0 {
                            merges.publish(i + 1);
                        }
                    }
                    merges.publish(run);
                });
                // A second confirming thread, as the walking thread is once its walk ends.
                s.spawn(|| {
                    let (mut a, mut b) = (vec![0.0; 4], vec![0.0; 4]);
                    merges.confirm(&builder, (&mut a, &mut b));
                });
                let (mut a, mut b) = (vec![0.0; 4], vec![0.0; 4]);
                merges.confirm(&builder, (&mut a, &mut b));
            });
            assert_eq!(merges.handed(), run);
            assert_eq!(merges.all_same(), bad_at.is_none(), "{bad_at:?}");
        }
        // Past its room a walk is told to confirm the merge itself.
        let mut merges = AssumedMerges::default();
        merges.open(1);
        assert!(merges.put(0, same.0, same.1));
        assert!(!merges.put(1, same.0, same.1));
    }
}
