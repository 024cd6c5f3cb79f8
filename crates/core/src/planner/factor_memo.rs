//! What every information on a factor does to a node whose factor holds given values, kept
//! for as long as the factor's informations keep their marginals.
//!
//! With the weighted-entropy score an edge's outcome on its factor (does the information
//! change the belief, and if so the factor's entropy afterwards and its optimistic
//! estimate) depends only on the factor's values, the information and, from the layer, the
//! marginals of the factor's informations and the factor's target. The nodes of a layer
//! descend from few ancestors and share most factors' values: in a beam of 256 over the
//! N = 6 grid sweep a (node, factor) pair finds its values already seen in the layer 44
//! times out of 45, in zones episodes 3 out of 4. From one layer to the next most factors
//! keep their marginals and target (the agent observed only some), so their entries stay
//! good: the planner gives each factor a *version*, renewed in a layer where any of those
//! changes, and entries are keyed by factor, version and values. Each worker keeps one
//! memo; a hit skips the factor's sums and every information's arithmetic, and the node's
//! own terms (its entropy, path score, history bit) are applied per edge as before, in the
//! same order, so scores are bit for bit those computed afresh.

use std::sync::atomic::{AtomicU64, Ordering};

/// An identity unique in the process, for memo epochs and factor versions: an entry made
/// under one is never read under another.
pub(crate) fn next_memo_id() -> u64 {
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// The memo's slot hash of a factor's values (hashed as `hash`) under `version`.
#[inline]
fn keyed(hash: u64, version: u64) -> u64 {
    hash ^ version.wrapping_mul(0x9e37_79b9_7f4a_7c15).rotate_left(32)
}

/// One information's outcome on its factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum InfoOutcome {
    /// Its marginal equals the human's: the belief does not change.
    Silent,
    /// The factor's weighted entropy after the update, and the optimistic estimate's term
    /// for it (0 without targets).
    Changes {
        factor_entropy: f64,
        potential_after: f64,
    },
}

/// Past this many words the memo starts afresh (it is a cache: a miss only costs the
/// arithmetic), so that a worker's memo stays a few megabytes at most.
const MAX_WORDS: usize = 1 << 19;

/// A memo this large starts the next layer afresh: carried over, it would grow past the
/// cores' second-level caches, and the entries of renewed factors in it are dead.
const CARRY_WORDS: usize = 1 << 16;

/// The stored form of [`InfoOutcome::Silent`]: a signalling NaN, which no arithmetic
/// produces (x86 arithmetic returns quiet NaNs), so no computed entropy reads as it.
const SILENT: u64 = 0x7FF0_0000_0000_0001;

/// Open addressing over (factor, version, value bits). An entry is one run of words in
/// `arena`, so a lookup reads a slot and then consecutive cache lines: `[keyed hash,
/// factor | len << 32, version, the
/// values' bits..., (entropy bits, estimate bits) per information..., and, when the layer
/// asks for them, the factor's hash after each information]`. Slots carry a
/// generation, so that starting a layer does not clear them.
#[derive(Debug, Default)]
pub(crate) struct FactorMemo {
    epoch: u64,
    layer: u64,
    generation: u32,
    /// (generation, start of the entry in `arena`); a slot of another generation is empty.
    slots: Vec<(u32, u32)>,
    entries: usize,
    arena: Vec<u64>,
}

/// Where a missing key goes, from [`FactorMemo::find`].
#[derive(Debug)]
pub(crate) struct Vacancy {
    slot: usize,
    hash: u64,
}

impl FactorMemo {
    /// Readies the memo for `layer` of `epoch` (one plan's): entries of any other epoch are
    /// dropped, and at a new layer so is a memo past [`CARRY_WORDS`].
    pub(crate) fn begin(&mut self, epoch: u64, layer: u64) {
        if self.epoch != epoch {
            self.epoch = epoch;
            self.layer = layer;
            self.forget();
        } else if self.layer != layer {
            self.layer = layer;
            if self.arena.len() > CARRY_WORDS {
                self.forget();
            }
        }
    }

    fn forget(&mut self) {
        self.entries = 0;
        self.arena.clear();
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.slots.fill((0, 0));
            self.generation = 1;
        }
        if self.slots.is_empty() {
            self.slots.resize(1024, (0, 0));
        }
    }

    /// The start of the outcomes stored for `factor` at `version` holding `values` (whose
    /// hash, well mixed, is `hash`: the planner's factor hash, computed for the node's
    /// belief hash anyway), or where to insert them.
    #[inline]
    pub(crate) fn find(
        &self,
        factor: usize,
        version: u64,
        values: &[f64],
        hash: u64,
    ) -> Result<usize, Vacancy> {
        let hash = keyed(hash, version);
        let mask = self.slots.len() - 1;
        let mut slot = (hash >> 32) as usize & mask;
        let tag = factor as u64 | (values.len() as u64) << 32;
        loop {
            let (generation, at) = self.slots[slot];
            if generation != self.generation {
                return Err(Vacancy { slot, hash });
            }
            let at = at as usize;
            if self.arena[at] == hash && self.arena[at + 1] == tag && self.arena[at + 2] == version
            {
                let stored = &self.arena[at + 3..at + 3 + values.len()];
                if stored.iter().zip(values).all(|(&s, v)| s == v.to_bits()) {
                    return Ok(at + 3 + values.len());
                }
            }
            slot = (slot + 1) & mask;
        }
    }

    /// Stores `factor` holding `values` with `outcomes` (one per information of the
    /// factor, in order) and `child_hashes` (per information, the factor's hash after
    /// Jeffrey's rule for it, or none when the layer does not ask for them); returns where
    /// they start.
    pub(crate) fn insert(
        &mut self,
        vacancy: Vacancy,
        factor: usize,
        version: u64,
        values: &[f64],
        outcomes: &[InfoOutcome],
        child_hashes: &[u64],
    ) -> usize {
        debug_assert!(child_hashes.is_empty() || outcomes.len() == child_hashes.len());
        let mut slot = vacancy.slot;
        if self.arena.len() >= MAX_WORDS {
            self.forget();
            slot = self.vacant_slot(vacancy.hash);
        } else if 2 * (self.entries + 1) > self.slots.len() {
            self.grow();
            slot = self.vacant_slot(vacancy.hash);
        }
        let at = self.arena.len();
        self.arena.push(vacancy.hash);
        self.arena.push(factor as u64 | (values.len() as u64) << 32);
        self.arena.push(version);
        self.arena.extend(values.iter().map(|v| v.to_bits()));
        for o in outcomes {
            match *o {
                InfoOutcome::Silent => self.arena.extend([SILENT, 0]),
                InfoOutcome::Changes {
                    factor_entropy,
                    potential_after,
                } => {
                    debug_assert_ne!(factor_entropy.to_bits(), SILENT);
                    self.arena
                        .extend([factor_entropy.to_bits(), potential_after.to_bits()]);
                }
            }
        }
        self.arena.extend_from_slice(child_hashes);
        self.slots[slot] = (self.generation, at as u32);
        self.entries += 1;
        at + 3 + values.len()
    }

    /// Outcome `i` of the outcomes stored from `at`.
    #[inline]
    pub(crate) fn outcome(&self, at: usize, i: usize) -> InfoOutcome {
        let entropy = self.arena[at + 2 * i];
        if entropy == SILENT {
            InfoOutcome::Silent
        } else {
            InfoOutcome::Changes {
                factor_entropy: f64::from_bits(entropy),
                potential_after: f64::from_bits(self.arena[at + 2 * i + 1]),
            }
        }
    }

    /// The factor's hash after information `i` of the `n` outcomes stored from `at`, when
    /// they were stored with their child hashes.
    #[inline]
    pub(crate) fn child_factor_hash(&self, at: usize, n: usize, i: usize) -> u64 {
        self.arena[at + 2 * n + i]
    }

    fn vacant_slot(&self, hash: u64) -> usize {
        let mask = self.slots.len() - 1;
        let mut slot = (hash >> 32) as usize & mask;
        while self.slots[slot].0 == self.generation {
            slot = (slot + 1) & mask;
        }
        slot
    }

    fn grow(&mut self) {
        let size = 2 * self.slots.len();
        let live: Vec<u32> = self
            .slots
            .iter()
            .filter(|s| s.0 == self.generation)
            .map(|s| s.1)
            .collect();
        self.slots.clear();
        self.slots.resize(size, (0, 0));
        for at in live {
            let slot = self.vacant_slot(self.arena[at as usize]);
            self.slots[slot] = (self.generation, at);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::layer::factor_hash;

    fn changes(x: f64) -> InfoOutcome {
        InfoOutcome::Changes {
            factor_entropy: x,
            potential_after: -x,
        }
    }

    /// Keys differ by factor, by version and by any bit of any value (-0 and 0 included);
    /// entries survive growth; a new epoch forgets them, the same epoch keeps them.
    #[test]
    fn the_memo_finds_exactly_what_it_stored() {
        let mut memo = FactorMemo::default();
        memo.begin(next_memo_id(), 0);
        let (v1, v2) = (next_memo_id(), next_memo_id());
        let keys: Vec<(usize, u64, Vec<f64>)> = (0..3000)
            .map(|i| {
                let version = if i % 3 == 0 { v2 } else { v1 };
                (i % 7, version, vec![i as f64 * 0.1, 0.5, (i / 7) as f64])
            })
            .chain([
                (0, v1, vec![0.0, 0.25, 0.0]),
                (0, v1, vec![-0.0, 0.25, 0.0]),
                (0, v2, vec![0.0, 0.25, 0.0]),
            ])
            .collect();
        let find = |memo: &FactorMemo, (k, version, v): &(usize, u64, Vec<f64>)| {
            memo.find(*k, *version, v, factor_hash(*k, v))
        };
        for (n, key) in keys.iter().enumerate() {
            let vacancy = find(&memo, key).expect_err("not stored yet");
            let hashes = [n as u64, !(n as u64)];
            let outcomes = [changes(n as f64), InfoOutcome::Silent];
            let at = memo.insert(vacancy, key.0, key.1, &key.2, &outcomes, &hashes);
            assert_eq!(memo.outcome(at, 0), changes(n as f64));
            assert_eq!(memo.outcome(at, 1), InfoOutcome::Silent);
            assert_eq!(memo.child_factor_hash(at, 2, 1), !(n as u64));
        }
        for (n, key) in keys.iter().enumerate() {
            let at = find(&memo, key).expect("stored");
            assert_eq!(memo.outcome(at, 0), changes(n as f64), "key {n}");
            assert_eq!(memo.outcome(at, 1), InfoOutcome::Silent, "key {n}");
            assert_eq!(memo.child_factor_hash(at, 2, 0), n as u64, "key {n}");
            assert_eq!(memo.child_factor_hash(at, 2, 1), !(n as u64), "key {n}");
        }
        let (k, version, v) = &keys[0];
        assert!(find(&memo, &(7, *version, v.clone())).is_err());
        assert!(find(&memo, &(*k, next_memo_id(), v.clone())).is_err());
        assert!(find(&memo, &(0, v1, vec![0.0, 0.5])).is_err());
        let epoch = memo.epoch;
        memo.begin(epoch, 0);
        assert!(find(&memo, &keys[5]).is_ok());
        // A new layer keeps a small memo, and forgets a large one.
        assert!(memo.arena.len() <= CARRY_WORDS);
        memo.begin(epoch, 1);
        assert!(find(&memo, &keys[5]).is_ok());
        memo.begin(next_memo_id(), 1);
        assert!(keys.iter().all(|key| find(&memo, key).is_err()));
        let epoch = memo.epoch;
        let mut n = 0usize;
        while memo.arena.len() <= CARRY_WORDS {
            let v = [n as f64, 1.0];
            let vacancy = memo.find(0, v1, &v, factor_hash(0, &v)).expect_err("new");
            memo.insert(vacancy, 0, v1, &v, &[InfoOutcome::Silent], &[]);
            n += 1;
        }
        memo.begin(epoch, 1);
        assert!(
            memo.find(0, v1, &[0.0, 1.0], factor_hash(0, &[0.0, 1.0]))
                .is_ok()
        );
        memo.begin(epoch, 2);
        assert!(
            memo.find(0, v1, &[0.0, 1.0], factor_hash(0, &[0.0, 1.0]))
                .is_err()
        );
    }
}
