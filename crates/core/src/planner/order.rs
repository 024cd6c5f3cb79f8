//! The documented total order over a layer's candidates, computed in parallel: each group of
//! nodes orders its own candidates (in pruned mode only its best few up front), and a k-way
//! merge walks the groups' lists in the global order, ordering more of a group only when the
//! walk reaches the end of what is ordered. The merge yields exactly what a global sort
//! would, so the result depends neither on how nodes are grouped nor on the thread count.
//!
//! Entries are compact (the walk needs a candidate's node, information and path score, all
//! in or beside its key), so that little memory moves between the threads that write the
//! lists and the one that walks them.

use super::dedup::ShardedList;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::collections::binary_heap::PeekMut;

/// Ascending for `f64::total_cmp` descending.
#[inline]
fn descending_bits(x: f64) -> u64 {
    let bits = x.to_bits();
    let ascending = if bits >> 63 == 1 {
        !bits
    } else {
        bits | (1 << 63)
    };
    !ascending
}

/// The inverse of [`descending_bits`].
#[inline]
fn from_descending_bits(d: u64) -> f64 {
    let ascending = !d;
    let bits = if ascending >> 63 == 1 {
        ascending & !(1 << 63)
    } else {
        !ascending
    };
    f64::from_bits(bits)
}

/// The documented total order as one integer (ascending = better first): score descending,
/// then parent node, then rank (null first, then marginal descending, then information
/// index), so ordering is integer comparison. Keys are unique within a layer.
#[inline]
pub(crate) fn order_key(score: f64, node: u32, rank: u32) -> u128 {
    ((descending_bits(score) as u128) << 64) | ((node as u128) << 32) | rank as u128
}

/// The parts of an order key: score, node, rank.
#[inline]
pub(crate) fn key_parts(key: u128) -> (f64, u32, u32) {
    (
        from_descending_bits((key >> 64) as u64),
        (key >> 32) as u32,
        key as u32,
    )
}

/// An entry of an ordered list.
pub(crate) trait Entry: Copy {
    fn key(&self) -> u128;
    /// The candidate's path score.
    fn total(&self) -> f64;
}

/// By priority: the key holds path score plus estimate, so the path score rides along.
impl Entry for (u128, f64) {
    #[inline]
    fn key(&self) -> u128 {
        self.0
    }
    #[inline]
    fn total(&self) -> f64 {
        self.1
    }
}

/// By path score: the key holds it.
impl Entry for u128 {
    #[inline]
    fn key(&self) -> u128 {
        *self
    }
    #[inline]
    fn total(&self) -> f64 {
        key_parts(*self).0
    }
}

/// One group's candidates under one key: a prefix in order, every entry of which is better
/// than any entry after it; the rest is ordered lazily, when a walk reaches it.
pub(crate) struct GroupList<E> {
    pub list: Vec<E>,
    /// The child hashes of the entries ordered by [`GroupList::prepare`], in order, when
    /// the group's thread computed them ([`GroupList::hash_head`]); the walk then reads them
    /// here instead of the parents' rows, which another core wrote.
    hashes: Vec<u64>,
    sorted: usize,
    /// How many entries the walk has taken from the front of the list this layer.
    reached: usize,
    /// Scratch of [`move_best_to_front`].
    best: BinaryHeap<u128>,
}

impl<E> Default for GroupList<E> {
    fn default() -> Self {
        Self {
            list: Vec::new(),
            hashes: Vec::new(),
            sorted: 0,
            reached: 0,
            best: BinaryHeap::new(),
        }
    }
}

impl<E: Entry> GroupList<E> {
    /// Orders the best `head` entries (all of them when `head` is `None` or the list is short).
    pub(crate) fn prepare(&mut self, head: Option<usize>) {
        self.sorted = 0;
        self.reached = 0;
        self.hashes.clear();
        self.extend(head);
    }

    /// Records the child hash of the first `count` entries ordered so far (all of them if
    /// fewer), `hash(node, rank)` each.
    pub(crate) fn hash_head(&mut self, count: usize, mut hash: impl FnMut(u32, u32) -> u64) {
        self.hashes.clear();
        self.hashes
            .extend(self.list[..self.sorted.min(count)].iter().map(|e| {
                let (_, node, rank) = key_parts(e.key());
                hash(node, rank)
            }));
    }

    /// How many entries the walk has taken from this list since [`GroupList::prepare`].
    pub(crate) fn reached(&self) -> usize {
        self.reached
    }

    /// Orders the next `more` entries after the ordered prefix.
    fn extend(&mut self, more: Option<usize>) {
        let rest = &mut self.list[self.sorted..];
        match more {
            Some(h) if rest.len() > h.saturating_mul(8) => {
                move_best_to_front(rest, h, &mut self.best);
                rest[..h].sort_unstable_by_key(Entry::key);
                self.sorted += h;
            }
            Some(h) if rest.len() > h.saturating_mul(2) => {
                rest.select_nth_unstable_by_key(h, Entry::key);
                rest[..h].sort_unstable_by_key(Entry::key);
                self.sorted += h;
            }
            _ => {
                rest.sort_unstable_by_key(Entry::key);
                self.sorted = self.list.len();
            }
        }
    }
}

/// Moves the `h` entries with the lowest keys (keys are unique) to the front of `list`, in
/// no particular order: one pass keeps the `h` lowest keys seen in a bounded max-heap, a
/// second moves every entry at or below the highest of them forward. For `h` far below
/// the list's length this costs about two compares an entry, a few times less than a
/// quickselect, which moves entries on every partition.
fn move_best_to_front<E: Entry>(list: &mut [E], h: usize, best: &mut BinaryHeap<u128>) {
    best.clear();
    let (first, rest) = list.split_at(h.min(list.len()));
    best.extend(first.iter().map(Entry::key));
    // The heap's highest key, kept in a local: most entries fail this one compare.
    let mut worst = best.peek().copied().unwrap_or(0);
    for e in rest {
        let key = e.key();
        if key < worst {
            if let Some(mut top) = best.peek_mut() {
                *top = key;
            }
            worst = best.peek().copied().unwrap_or(0);
        }
    }
    let Some(&cut) = best.peek() else { return };
    let mut front = 0;
    for i in 0..list.len() {
        if list[i].key() <= cut {
            list.swap(front, i);
            front += 1;
        }
    }
    debug_assert_eq!(front, h);
}

/// Which key a walk goes by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Phase {
    /// Path score plus the optimistic estimate.
    Priority,
    /// Path score alone.
    Total,
}

/// One group of a layer's nodes: its candidates ordered by both keys.
#[derive(Default)]
pub(crate) struct GroupOrder {
    pub by_priority: GroupList<(u128, f64)>,
    pub by_total: GroupList<u128>,
    /// Exact mode on several threads: every candidate with its child's hash, by shard.
    pub hashed: ShardedList,
}

/// What the walk takes next: the candidate's order key (its node and rank) and path score.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Picked {
    pub node: u32,
    pub rank: u32,
    pub total: f64,
    /// The child's hash, when the group's thread computed it.
    pub hash: Option<u64>,
}

/// A k-way merge over the groups' lists, in the global order.
#[derive(Default)]
pub(crate) struct Merger {
    heap: BinaryHeap<Reverse<(u128, u32)>>,
    positions: Vec<usize>,
    phase: Option<Phase>,
}

impl Merger {
    /// Starts a merge over `groups` by `phase`.
    pub(crate) fn start(&mut self, groups: &[GroupOrder], phase: Phase) {
        self.heap.clear();
        self.positions.clear();
        self.phase = Some(phase);
        for (g, group) in groups.iter().enumerate() {
            self.positions.push(0);
            let first = match phase {
                Phase::Priority => group.by_priority.list.first().map(Entry::key),
                Phase::Total => group.by_total.list.first().map(Entry::key),
            };
            if let Some(key) = first {
                self.heap.push(Reverse((key, g as u32)));
            }
        }
    }

    /// The next candidate in the global order, or `None` when all have been yielded.
    pub(crate) fn pop(&mut self, groups: &mut [GroupOrder]) -> Option<Picked> {
        let phase = self.phase?;
        let mut top = self.heap.peek_mut()?;
        let Reverse((key, g)) = *top;
        let group = &mut groups[g as usize];
        let at = self.positions[g as usize];
        self.positions[g as usize] = at + 1;
        let (total, next, hash) = match phase {
            Phase::Priority => advance(&mut group.by_priority, at),
            Phase::Total => advance(&mut group.by_total, at),
        };
        // The group's next entry replaces its last in place: one sift instead of a pop and
        // a push.
        match next {
            Some(next) => *top = Reverse((next, g)),
            None => drop(PeekMut::pop(top)),
        }
        let (_, node, rank) = key_parts(key);
        Some(Picked {
            node,
            rank,
            total,
            hash,
        })
    }
}

/// The path score of entry `at`, the key of the one after it and the child hash of `at` if
/// known, ordering more of the list when the walk reaches the end of its ordered prefix.
fn advance<E: Entry>(group: &mut GroupList<E>, at: usize) -> (f64, Option<u128>, Option<u64>) {
    let total = group.list[at].total();
    let hash = group.hashes.get(at).copied();
    group.reached = group.reached.max(at + 1);
    if at + 1 == group.list.len() {
        return (total, None, hash);
    }
    if at + 1 == group.sorted {
        // Order as many again as this group has yielded so far.
        group.extend(Some(group.sorted.max(16)));
    }
    (total, Some(group.list[at + 1].key()), hash)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_trip_their_parts() {
        for score in [0.0, -0.0, 1.5, -1.5, 1e300, -1e-300, f64::MIN / 4.0] {
            let key = order_key(score, 7, 11);
            let (s, n, r) = key_parts(key);
            assert_eq!(s.to_bits(), score.to_bits());
            assert_eq!((n, r), (7, 11));
        }
        assert!(order_key(2.0, 9, 9) < order_key(1.0, 0, 0));
        assert!(order_key(1.0, 0, 5) < order_key(1.0, 1, 0));
    }

    /// The `h` lowest keys, found by the bounded heap, are exactly a full sort's first `h`.
    #[test]
    fn the_best_entries_move_to_the_front() {
        let mut best = BinaryHeap::new();
        for (n, h) in [
            (1, 1),
            (9, 1),
            (100, 16),
            (1000, 16),
            (1000, 999),
            (513, 64),
        ] {
            let mut list: Vec<u128> = (0..n as u128)
                .map(|i| order_key(((i * 7919) % 613) as f64, i as u32, 0))
                .collect();
            let mut sorted = list.clone();
            sorted.sort_unstable();
            move_best_to_front(&mut list, h, &mut best);
            let mut front = list[..h].to_vec();
            front.sort_unstable();
            assert_eq!(front, sorted[..h], "n {n} h {h}");
            list.sort_unstable();
            assert_eq!(list, sorted, "n {n} h {h}: entries lost");
        }
    }

    #[test]
    fn heads_change_the_work_not_the_order_and_reached_counts_what_was_taken() {
        let build = |heads: [Option<usize>; 4]| {
            let mut groups: Vec<GroupOrder> = (0..4).map(|_| GroupOrder::default()).collect();
            let mut all = Vec::new();
            for (g, group) in groups.iter_mut().enumerate() {
                for i in 0..(60 + 30 * g) {
                    let score = ((i * 7919 + g * 104_729) % 997) as f64;
                    let key = order_key(score, (g * 1000 + i) as u32, 0);
                    group.by_priority.list.push((key, score));
                    group.by_total.list.push(key);
                    all.push(key);
                }
                group.by_priority.prepare(heads[g]);
                group.by_total.prepare(heads[g]);
            }
            all.sort_unstable();
            (groups, all)
        };
        for heads in [
            [Some(16); 4],
            [Some(1), Some(3), Some(40), None],
            [Some(200), Some(2), Some(16), Some(5)],
        ] {
            let (mut groups, all) = build(heads);
            let mut merger = Merger::default();
            merger.start(&groups, Phase::Priority);
            let mut walked = Vec::new();
            let mut taken = [0usize; 4];
            for _ in 0..50 {
                let p = merger.pop(&mut groups).expect("more than 50 entries");
                taken[p.node as usize / 1000] += 1;
                walked.push(order_key(p.total, p.node, p.rank));
            }
            assert_eq!(walked, all[..50], "heads {heads:?}");
            for (g, group) in groups.iter().enumerate() {
                assert_eq!(
                    group.by_priority.reached(),
                    taken[g],
                    "group {g}, heads {heads:?}"
                );
                assert_eq!(group.by_total.reached(), 0);
            }
            while let Some(p) = merger.pop(&mut groups) {
                walked.push(order_key(p.total, p.node, p.rank));
            }
            assert_eq!(walked, all, "heads {heads:?}");
        }
    }

    #[test]
    fn the_merge_yields_the_global_order() {
        let mut groups: Vec<GroupOrder> = (0..5).map(|_| GroupOrder::default()).collect();
        let mut all = Vec::new();
        for (g, group) in groups.iter_mut().enumerate() {
            // Group 0 holds most of the best entries, so its list must be extended.
            let n = if g == 0 { 200 } else { 40 };
            for i in 0..n {
                let score =
                    ((i * 7919 + g * 104_729) % 1000) as f64 - if g == 0 { 0.0 } else { 500.0 };
                let key = order_key(score, (g * 1000 + i) as u32, 0);
                group.by_priority.list.push((key, score));
                group.by_total.list.push(key);
                all.push(key);
            }
            group.by_priority.prepare(Some(16));
            group.by_total.prepare(None);
        }
        all.sort_unstable();
        let mut merger = Merger::default();
        for phase in [Phase::Priority, Phase::Total] {
            assert_eq!(merge_all(&mut merger, &mut groups, phase), all);
        }
    }

    /// Every key a merge over `groups` by `phase` yields, in order.
    fn merge_all(merger: &mut Merger, groups: &mut [GroupOrder], phase: Phase) -> Vec<u128> {
        merger.start(groups, phase);
        let mut walked = Vec::new();
        while let Some(p) = merger.pop(groups) {
            walked.push(order_key(p.total, p.node, p.rank));
        }
        walked
    }

    /// Any number of groups, empty ones among them (at the ends and between), merges to the
    /// global order, and a merge over no groups yields nothing.
    #[test]
    fn the_merge_handles_every_group_count_and_empty_groups() {
        for count in 0..=9usize {
            let mut groups: Vec<GroupOrder> = (0..count).map(|_| GroupOrder::default()).collect();
            let mut all = Vec::new();
            for (g, group) in groups.iter_mut().enumerate() {
                let n = if g % 3 == 1 { 0 } else { 5 + 7 * g };
                for i in 0..n {
                    let score = ((i * 31 + g * 17) % 23) as f64;
                    let key = order_key(score, (g * 1000 + i) as u32, (i % 3) as u32);
                    group.by_priority.list.push((key, score));
                    group.by_total.list.push(key);
                    all.push(key);
                }
                group.by_priority.prepare(Some(2));
                group.by_total.prepare(Some(1));
            }
            all.sort_unstable();
            let mut merger = Merger::default();
            for phase in [Phase::Priority, Phase::Total] {
                let walked = merge_all(&mut merger, &mut groups, phase);
                assert_eq!(walked, all, "{count} groups, {phase:?}");
                assert!(merger.pop(&mut groups).is_none());
            }
        }
    }
}
