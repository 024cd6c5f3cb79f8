//! The mode estimate's histogram: an object's particles by `mode_cell_m` grid cell, built in
//! one pass with a small open-addressing table instead of a sort.
//!
//! It answers what the estimate asks of a sorted list of (cell x, cell y, particle), in the
//! same order, so the estimate's sums run in the same order and come out bit for bit the
//! same: each cell's mass sums its particles by index; the heaviest cell is the first of the
//! heaviest in (x, y) order; a cell's particles come in index order.

/// `(x / cell_m).floor() as i64`, without a call: the portable x86-64 target has no
/// rounding instruction, so `floor` is a library call. Exact for every input, NaN and the
/// saturating ends included.
#[inline]
pub(crate) fn cell_index(x: f64, cell_m: f64) -> i64 {
    let t = x / cell_m;
    let i = t as i64;
    if (i as f64) > t {
        i.saturating_sub(1)
    } else {
        i
    }
}

/// End of a cell's particle list.
const NONE: u32 = u32::MAX;

/// Reusable buffers; [`CellHistogram::build`] refills them.
#[derive(Debug, Clone, Default)]
pub(crate) struct CellHistogram {
    /// Open addressing: cell id + 1, or 0 for an empty slot. Length a power of two.
    slots: Vec<u32>,
    cells: Vec<(i64, i64)>,
    mass: Vec<f64>,
    first: Vec<u32>,
    last: Vec<u32>,
    /// Per particle, the next particle of its cell.
    next: Vec<u32>,
}

impl CellHistogram {
    /// Particle i lies in `cells[i]` and weighs `weights[i]`.
    pub(crate) fn build(&mut self, cells: impl Iterator<Item = (i64, i64)>, weights: &[f64]) {
        let n = weights.len();
        let size = (2 * n).next_power_of_two().max(16);
        self.slots.clear();
        self.slots.resize(size, 0);
        self.cells.clear();
        self.mass.clear();
        self.first.clear();
        self.last.clear();
        self.next.clear();
        self.next.resize(n, NONE);
        for (i, (cell, &w)) in cells.zip(weights).enumerate() {
            let id = match self.probe(cell) {
                Ok(id) => {
                    self.next[self.last[id] as usize] = i as u32;
                    self.last[id] = i as u32;
                    id
                }
                Err(slot) => {
                    let id = self.cells.len();
                    self.slots[slot] = id as u32 + 1;
                    self.cells.push(cell);
                    self.mass.push(0.0);
                    self.first.push(i as u32);
                    self.last.push(i as u32);
                    id
                }
            };
            self.mass[id] += w;
        }
    }

    /// The cell of greatest mass, the lowest in (x, y) order among equals; `None` when no
    /// mass is comparable (no particles, or NaN weights).
    pub(crate) fn heaviest_cell(&self) -> Option<(i64, i64)> {
        let mut best: Option<((i64, i64), f64)> = None;
        for (&cell, &m) in self.cells.iter().zip(&self.mass) {
            let better = match best {
                None => m > -1.0,
                Some((c, b)) => m > b || (m == b && cell < c),
            };
            if better {
                best = Some((cell, m));
            }
        }
        best.map(|(c, _)| c)
    }

    /// The particles of `cell`, in index order (none when the cell is empty).
    pub(crate) fn particles_in(&self, cell: (i64, i64)) -> impl Iterator<Item = usize> + '_ {
        let head = match self.probe(cell) {
            Ok(id) => Some(self.first[id]),
            Err(_) => None,
        };
        std::iter::successors(head, |&i| {
            let n = self.next[i as usize];
            (n != NONE).then_some(n)
        })
        .map(|i| i as usize)
    }

    /// `Ok(id)` of `cell`, or `Err(slot)`: the empty slot where it would go.
    fn probe(&self, cell: (i64, i64)) -> Result<usize, usize> {
        if self.slots.is_empty() {
            return Err(0);
        }
        let mask = self.slots.len() - 1;
        let h = (cell.0 as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (cell.1 as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        let mut slot = (h >> 32) as usize & mask;
        loop {
            match self.slots[slot] {
                0 => return Err(slot),
                k if self.cells[k as usize - 1] == cell => return Ok(k as usize - 1),
                _ => slot = (slot + 1) & mask,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn cell_index_is_floor() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let special = [
            0.0,
            -0.0,
            0.05,
            -0.05,
            0.1,
            -0.1,
            1e-300,
            -1e-300,
            1e30,
            -1e30,
            9.3e18,
            -9.3e18,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MAX,
            f64::MIN,
        ];
        let random = (0..100_000).map(|_| rng.random_range(-50.0..50.0));
        for x in special.into_iter().chain(random) {
            for c in [0.05, 0.1, 1.0, 3.0] {
                assert_eq!(
                    cell_index(x, c),
                    (x / c).floor() as i64,
                    "x = {x:e}, c = {c}"
                );
            }
        }
    }

    /// Against a sorted (x, y, index) list: the same cells with the same masses bit for bit,
    /// the same heaviest cell (ties included), the same particles in the same order.
    #[test]
    fn the_histogram_answers_as_a_sorted_list() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut h = CellHistogram::default();
        for round in 0..200 {
            let n = rng.random_range(1..300);
            let spread = rng.random_range(1..12i64);
            let cells: Vec<(i64, i64)> = (0..n)
                .map(|_| {
                    (
                        rng.random_range(-spread..=spread),
                        rng.random_range(-spread..=spread),
                    )
                })
                .collect();
            // Equal weights in some rounds, so that several cells tie.
            let weights: Vec<f64> = (0..n)
                .map(|_| {
                    if round % 2 == 0 {
                        0.25
                    } else {
                        rng.random_range(0.0..1.0)
                    }
                })
                .collect();
            h.build(cells.iter().copied(), &weights);
            let mut sorted: Vec<(i64, i64, usize)> = cells
                .iter()
                .enumerate()
                .map(|(i, &(x, y))| (x, y, i))
                .collect();
            sorted.sort_unstable();
            let mut best = ((0, 0), -1.0f64);
            let mut k = 0;
            while k < sorted.len() {
                let cell = (sorted[k].0, sorted[k].1);
                let (mut m, mut members) = (0.0, Vec::new());
                while k < sorted.len() && (sorted[k].0, sorted[k].1) == cell {
                    m += weights[sorted[k].2];
                    members.push(sorted[k].2);
                    k += 1;
                }
                if m > best.1 {
                    best = (cell, m);
                }
                assert_eq!(
                    h.particles_in(cell).collect::<Vec<_>>(),
                    members,
                    "round {round}"
                );
                let id = h.cells.iter().position(|&c| c == cell).unwrap();
                assert_eq!(h.mass[id].to_bits(), m.to_bits(), "round {round}");
            }
            assert_eq!(h.heaviest_cell(), Some(best.0), "round {round}");
            assert_eq!(h.particles_in((spread + 5, 0)).count(), 0);
        }
    }
}
