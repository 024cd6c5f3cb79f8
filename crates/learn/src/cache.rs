//! Predictions of one network remembered by the bits of their input row.
//!
//! The planner scores every edge of every node it expands, and most edges repeat rows
//! already scored: nodes of a beam share most of their belief, so the same information on
//! the same factor gives the same features (in the `learn-grid` run about three rows in four
//! had been predicted before by the same network). A row's prediction does not depend on
//! the batch it is in, so a remembered value is exactly what the network would return: plans
//! are bit for bit the same with and without the cache, on any thread count.

use crate::mlp::{Mlp, Scratch};
use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::atomic::{AtomicU64, Ordering};

/// A fresh identity for a network whose predictions may be remembered: a score that
/// holds a network takes one when it is built (its clones share it, and hold the same
/// network), so a cache never serves one network's predictions for another.
pub(crate) fn next_network_id() -> u64 {
    static NEXT: AtomicU64 = AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// At most this many remembered input values (16 MiB) per cache; a full cache is emptied
/// before the next batch.
const MAX_REMEMBERED_VALUES: usize = 1 << 21;

/// One thread's remembered predictions of one network.
#[derive(Default)]
pub(crate) struct PredictionCache {
    network: u64,
    width: usize,
    /// Row hash → slot, for the first row seen with that hash.
    index: HashMap<u64, u32, BuildHasherDefault<IdentityHasher>>,
    /// Slot s's row bits at `s * width`.
    rows: Vec<u64>,
    values: Vec<f64>,
    /// Per row of the batch being predicted, its slot.
    slots: Vec<u32>,
    /// The slots the batch has to predict, and their rows and predictions.
    missing: Vec<u32>,
    missing_rows: Vec<f64>,
    predicted: Vec<f64>,
}

/// The index's keys are hashes already: its hasher passes them through. (A fixed hasher,
/// where `HashMap`'s default is seeded at random: the contents never affect results, and a
/// fixed one keeps the speed the same from run to run.)
#[derive(Default)]
struct IdentityHasher(u64);

impl Hasher for IdentityHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 << 8) | u64::from(b);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = x;
    }
}

/// The hash of a row's bits (a multiply-xorshift mix per value).
fn row_hash(row: &[f64]) -> u64 {
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for x in row {
        h = (h ^ x.to_bits()).wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^= h >> 32;
    }
    h
}

impl PredictionCache {
    /// `out[i]` = `mlp`'s prediction for row i of `rows` (`width` values each), predicting
    /// only rows this cache has not seen for network `network`.
    pub(crate) fn predict(
        &mut self,
        (mlp, network): (&Mlp, u64),
        rows: &[f64],
        width: usize,
        out: &mut [f64],
        scratch: &mut Scratch,
    ) {
        if self.network != network
            || self.width != width
            || self.rows.len() + rows.len() > MAX_REMEMBERED_VALUES
        {
            self.forget(network, width);
        }
        self.slots.clear();
        self.missing.clear();
        for row in rows.chunks_exact(width) {
            let slot = self.slot(row_hash(row), row);
            self.slots.push(slot);
        }
        if !self.missing.is_empty() {
            self.missing_rows.clear();
            for &s in &self.missing {
                let at = s as usize * width;
                self.missing_rows
                    .extend(self.rows[at..at + width].iter().map(|&b| f64::from_bits(b)));
            }
            self.predicted.resize(self.missing.len(), 0.0);
            mlp.predict_batch(&self.missing_rows, &mut self.predicted, scratch);
            for (&s, &p) in self.missing.iter().zip(&self.predicted) {
                self.values[s as usize] = p;
            }
        }
        for (o, &s) in out.iter_mut().zip(&self.slots) {
            *o = self.values[s as usize];
        }
    }

    /// The slot of `row` (hash `hash`): the remembered one if its bits are equal, else a
    /// new slot, listed as missing. A row whose hash another row took gets a slot that is
    /// not indexed (predicted, never found again).
    fn slot(&mut self, hash: u64, row: &[f64]) -> u32 {
        let width = self.width;
        let fresh = self.values.len() as u32;
        match self.index.entry(hash) {
            Entry::Occupied(e) => {
                let s = *e.get();
                let at = s as usize * width;
                if self.rows[at..at + width]
                    .iter()
                    .zip(row)
                    .all(|(&b, x)| b == x.to_bits())
                {
                    return s;
                }
            }
            Entry::Vacant(e) => {
                e.insert(fresh);
            }
        }
        self.rows.extend(row.iter().map(|x| x.to_bits()));
        self.values.push(f64::NAN);
        self.missing.push(fresh);
        fresh
    }

    fn forget(&mut self, network: u64, width: usize) {
        self.network = network;
        self.width = width;
        self.index.clear();
        self.rows.clear();
        self.values.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mlp::MlpConfig;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn remembered_predictions_equal_the_networks_bit_for_bit() {
        let width = 7;
        let mlp = Mlp::new(width, &MlpConfig::default()).unwrap();
        let other = Mlp::new(
            width,
            &MlpConfig {
                seed: 9,
                ..MlpConfig::default()
            },
        )
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // Eight distinct rows, drawn with repeats into batches.
        let distinct: Vec<f64> = (0..8 * width)
            .map(|_| rng.random_range(-0.5..0.5))
            .collect();
        let mut cache = PredictionCache::default();
        let mut scratch = Scratch::default();
        let (id, other_id) = (next_network_id(), next_network_id());
        for batch in 0..20 {
            let n = 1 + batch % 9;
            let rows: Vec<f64> = (0..n)
                .flat_map(|_| {
                    let r = rng.random_range(0..8usize);
                    distinct[r * width..(r + 1) * width].to_vec()
                })
                .collect();
            // The other network in between: the cache must not serve its values.
            let net = if batch % 5 == 4 {
                (&other, other_id)
            } else {
                (&mlp, id)
            };
            let mut cached = vec![0.0; n];
            cache.predict(net, &rows, width, &mut cached, &mut scratch);
            let mut direct = vec![0.0; n];
            net.0
                .predict_batch(&rows, &mut direct, &mut Scratch::default());
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&cached), bits(&direct), "batch {batch}");
        }
        assert!(cache.values.len() <= 8, "{} slots", cache.values.len());
    }

    #[test]
    fn a_row_whose_hash_is_taken_is_predicted_not_confused() {
        let width = 3;
        let mut cache = PredictionCache::default();
        cache.forget(1, width);
        let (a, b) = ([0.1, 0.2, 0.3], [0.4, 0.5, 0.6]);
        let sa = cache.slot(42, &a);
        // `b` arrives with the same hash (a collision): a new slot, missing.
        let sb = cache.slot(42, &b);
        assert_ne!(sa, sb);
        assert_eq!(cache.missing, vec![sa, sb]);
        assert_eq!(cache.slot(42, &a), sa);
        assert_eq!(cache.missing.len(), 2);
    }
}
