//! Exact mode's merge of identical children, in parallel.
//!
//! With no beam, every candidate of a layer is kept unless an earlier one in the documented
//! order leads to a bit-identical child. Identical children have identical hashes, so the
//! candidates can be split into [`SHARDS`] shards by child hash and each shard deduplicated
//! on its own, in the global order: the first of a set of identical children wins, exactly
//! as in one serial walk. The survivors are then numbered by one merge of the shards'
//! ordered lists. The shard count is fixed, so results depend neither on it nor on the
//! thread count (and equal the serial walk's, which the thread-count tests check).

use super::expand::NULL_KEY;
use super::layer::{KeptFactors, NodeBuilder};
use super::order::key_parts;
use super::ranking::key_of_rank;
use std::cmp::Reverse;
use std::collections::binary_heap::PeekMut;
use std::collections::{BinaryHeap, HashMap};
use std::hash::{BuildHasherDefault, Hasher};

/// How many shards a layer's candidates are split into by child hash.
pub(crate) const SHARDS: usize = 64;

const SHARD_SHIFT: u32 = 64 - SHARDS.trailing_zeros();

/// The shard of a child hash.
#[inline]
fn shard_of(hash: u64) -> usize {
    (hash >> SHARD_SHIFT) as usize
}

/// A candidate with its child's hash.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct HashedEntry {
    /// The order key ([`super::order::order_key`]).
    pub key: u128,
    pub total: f64,
    pub hash: u64,
}

/// One group's candidates ordered by shard, then by key.
#[derive(Debug, Default)]
pub(crate) struct ShardedList {
    pub list: Vec<HashedEntry>,
    /// Where each shard's run ends in `list`.
    ends: Vec<u32>,
    /// The counting sort's other buffer.
    spare: Vec<HashedEntry>,
}

impl ShardedList {
    /// Orders the list by shard, then key, and finds each shard's run: a counting sort by
    /// shard, then each run by key (keys are unique, so the order is the same as one sort
    /// by both).
    pub(crate) fn prepare(&mut self) {
        let mut starts = [0u32; SHARDS];
        for e in &self.list {
            starts[shard_of(e.hash)] += 1;
        }
        self.ends.clear();
        let mut at = 0;
        for start in &mut starts {
            let count = *start;
            *start = at;
            at += count;
            self.ends.push(at);
        }
        self.spare.clear();
        self.spare.resize(self.list.len(), HashedEntry::default());
        for e in &self.list {
            let start = &mut starts[shard_of(e.hash)];
            self.spare[*start as usize] = *e;
            *start += 1;
        }
        std::mem::swap(&mut self.list, &mut self.spare);
        let mut from = 0;
        for &end in &self.ends {
            self.list[from..end as usize].sort_unstable_by_key(|e| e.key);
            from = end as usize;
        }
    }

    fn shard(&self, s: usize) -> &[HashedEntry] {
        if self.ends.len() != SHARDS {
            return &[];
        }
        let start = if s == 0 { 0 } else { self.ends[s - 1] as usize };
        &self.list[start..self.ends[s] as usize]
    }
}

/// A kept child: its order key, path score, edge and history bit.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Survivor {
    pub key: u128,
    pub total: f64,
    pub origin: (u32, u32),
    pub given: bool,
}

/// One shard's work and results, reused from layer to layer.
#[derive(Default)]
pub(crate) struct Shard {
    entries: Vec<HashedEntry>,
    pub survivors: Vec<Survivor>,
    /// The survivors' changed factors, for merge checks.
    factors: KeptFactors,
    seen: SeenMap,
    pub merged: u64,
}

/// What every shard's dedup reads.
pub(crate) struct DedupContext<'a> {
    pub groups: &'a [&'a ShardedList],
    /// Rank r ≥ 1 to information index (rank 0 is null).
    pub rank_order: &'a [u32],
    pub history: bool,
    pub builder: &'a NodeBuilder<'a>,
}

impl Shard {
    /// Deduplicates shard `s` of every group's candidates in the global order; `compare` is
    /// two belief-wide buffers.
    pub(crate) fn dedup(
        &mut self,
        s: usize,
        ctx: &DedupContext<'_>,
        (a, b): (&mut [f64], &mut [f64]),
    ) {
        self.entries.clear();
        for group in ctx.groups {
            self.entries.extend_from_slice(group.shard(s));
        }
        // Each group's run is already in key order: the stable sort finds the runs and
        // merges them (keys are unique, so any sort gives this order).
        self.entries.sort_by_key(|e| e.key);
        self.survivors.clear();
        self.factors.clear();
        self.seen.clear();
        self.merged = 0;
        for e in &self.entries {
            let (_, node, rank) = key_parts(e.key);
            let key = key_of_rank(ctx.rank_order, rank);
            let given = ctx.history && key != NULL_KEY;
            let origin = (node, key);
            let duplicate = match self.seen.get(&(e.hash, given)) {
                Some(&n) => {
                    let found = self.survivors[n as usize].origin;
                    ctx.builder.merges(
                        origin,
                        (found, self.factors.get(n as usize, found, ctx.builder)),
                        self.survivors.iter().map(|m| (m.origin, m.given)),
                        given,
                        (&mut *a, &mut *b),
                    )
                }
                None => false,
            };
            if duplicate {
                self.merged += 1;
                continue;
            }
            self.seen
                .entry((e.hash, given))
                .or_insert(self.survivors.len() as u32);
            self.factors.push();
            self.survivors.push(Survivor {
                key: e.key,
                total: e.total,
                origin,
                given,
            });
        }
    }
}

/// The survivors are numbered in this many key ranges, each merged on its own.
const RANGES: usize = 16;

/// One key range of the next layer: its nodes' slots and, per shard, the run of its
/// survivors that falls in the range.
pub(crate) struct Numbering<'a> {
    g: &'a mut [f64],
    given: &'a mut [bool],
    back: &'a mut [(u32, u32)],
    runs: Vec<(usize, usize)>,
}

/// Splits the numbering of every shard's survivors (ordered within each shard) into key
/// ranges whose slots in the next layer are known up front, so the ranges can be merged in
/// parallel. The splitting keys come from the largest shard (a random sample of the keys,
/// shards being by hash); any split gives the same numbering.
pub(crate) fn split_numbering<'a>(
    shards: &[Shard],
    mut g: &'a mut [f64],
    mut given: &'a mut [bool],
    mut back: &'a mut [(u32, u32)],
) -> Vec<Numbering<'a>> {
    let Some(largest) = shards.iter().max_by_key(|s| s.survivors.len()) else {
        return Vec::new();
    };
    let n = largest.survivors.len();
    let splitters: Vec<u128> = (1..RANGES)
        .map(|r| largest.survivors[(n * r / RANGES).min(n.saturating_sub(1))].key)
        .collect();
    let cuts: Vec<Vec<usize>> = shards
        .iter()
        .map(|shard| {
            let mut cut = Vec::with_capacity(RANGES + 1);
            cut.push(0);
            cut.extend(
                splitters
                    .iter()
                    .map(|&k| shard.survivors.partition_point(|s| s.key < k)),
            );
            cut.push(shard.survivors.len());
            cut
        })
        .collect();
    let mut ranges = Vec::with_capacity(RANGES);
    for r in 0..RANGES {
        let runs: Vec<(usize, usize)> = cuts.iter().map(|c| (c[r], c[r + 1])).collect();
        let len: usize = runs.iter().map(|(a, b)| b - a).sum();
        let (g_here, g_rest) = std::mem::take(&mut g).split_at_mut(len);
        let (given_here, given_rest) = std::mem::take(&mut given).split_at_mut(len);
        let (back_here, back_rest) = std::mem::take(&mut back).split_at_mut(len);
        (g, given, back) = (g_rest, given_rest, back_rest);
        ranges.push(Numbering {
            g: g_here,
            given: given_here,
            back: back_here,
            runs,
        });
    }
    ranges
}

impl Numbering<'_> {
    /// Merges the range's runs in key order into its slots.
    pub(crate) fn run(self, shards: &[Shard]) {
        let Numbering {
            g,
            given,
            back,
            mut runs,
        } = self;
        let mut heap = BinaryHeap::with_capacity(shards.len());
        for (s, &(start, end)) in runs.iter().enumerate() {
            if start < end {
                heap.push(Reverse((shards[s].survivors[start].key, s as u32)));
            }
        }
        let mut slot = 0;
        // The top is replaced in place while its run lasts: one sift, not a pop and a push.
        while let Some(mut top) = heap.peek_mut() {
            let Reverse((_, s)) = *top;
            let s = s as usize;
            let (at, end) = &mut runs[s];
            let survivor = &shards[s].survivors[*at];
            g[slot] = survivor.total;
            given[slot] = survivor.given;
            back[slot] = survivor.origin;
            slot += 1;
            *at += 1;
            if *at < *end {
                *top = Reverse((shards[s].survivors[*at].key, s as u32));
            } else {
                PeekMut::pop(top);
            }
        }
        debug_assert_eq!(slot, g.len());
    }
}

/// The merge map: a child's belief hash and history bit to its node.
pub(crate) type SeenMap = HashMap<(u64, bool), u32, BuildHasherDefault<Folding>>;

/// A multiply-fold hasher for keys that are integers already (as rustc's FxHasher).
#[derive(Default)]
pub(crate) struct Folding(u64);

impl Hasher for Folding {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u8(b);
        }
    }
    fn write_u8(&mut self, x: u8) {
        self.write_u64(x as u64);
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sharded_list_finds_every_shards_run_in_key_order() {
        let mut list = ShardedList::default();
        // Filled and prepared again with fewer entries: the buffers are reused.
        for (n, seed) in [(1000u64, 1u64), (37, 5)] {
            list.list.clear();
            for i in 0..n {
                let hash = (i ^ seed).wrapping_mul(0x9e37_79b9_7f4a_7c15);
                list.list.push(HashedEntry {
                    key: ((n - i) as u128) << 32,
                    total: i as f64,
                    hash,
                });
            }
            list.prepare();
            let mut seen = 0;
            for s in 0..SHARDS {
                let run = list.shard(s);
                assert!(run.iter().all(|e| shard_of(e.hash) == s));
                assert!(run.windows(2).all(|w| w[0].key < w[1].key));
                assert!(
                    run.iter()
                        .all(|e| e.key == ((n - e.total as u64) as u128) << 32)
                );
                seen += run.len();
            }
            assert_eq!(seen as u64, n);
        }
        assert!(ShardedList::default().shard(3).is_empty());
    }
}
