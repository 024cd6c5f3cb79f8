//! The mode estimate's histogram: an object's particles by `mode_cell_m` grid cell, counted
//! on a dense grid over the cloud's bounding box (or, for a cloud too wide for one, in a
//! small open-addressing table) instead of sorted.
//!
//! It answers what the estimate asks of a sorted list of (cell x, cell y, particle), in the
//! same order, so the estimate's sums run in the same order and come out bit for bit the
//! same: each cell's mass sums its particles by index; the heaviest cell is the first of the
//! heaviest in (x, y) order; a cell's particles come in index order.

/// `(x / cell_m).floor() as i64`, without a call: the portable x86-64 target has no
/// rounding instruction, so `floor` is a library call. Exact for every input, NaN and the
/// saturating ends included.
#[inline]
fn cell_index(x: f64, cell_m: f64) -> i64 {
    let t = x / cell_m;
    let i = t as i64;
    if (i as f64) > t {
        i.saturating_sub(1)
    } else {
        i
    }
}

/// Below this magnitude [`floor_small`] is exact.
const FLOOR_SMALL_LIMIT: f64 = 2_251_799_813_685_248.0; // 2^51

/// `t.floor()` for |t| < 2^51, in arithmetic alone (no conversion to an integer, so a loop of
/// them has no saturating fix-ups): adding 1.5 · 2^52 rounds t to an integer, since the sum's
/// spacing is 1, and subtracting it back is exact.
#[inline]
fn floor_small(t: f64) -> f64 {
    const ROUND: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52
    let r = (t + ROUND) - ROUND;
    if r > t { r - 1.0 } else { r }
}

/// End of a cell's particle list.
const NONE: u32 = u32::MAX;

/// The most cells a dense grid may span. A cloud on one table spans a few hundred 5 cm
/// cells, one spread over every table of a ten-zone ring a few thousand; a cloud wider than
/// this (a particle far off the tables) is counted in the hashed table instead.
const MAX_DENSE_CELLS: f64 = 16_384.0;

/// The cells a dense grid covers, as floats (exact integers): x in `x0..x0 + width`, y in
/// `y0..y0 + height`, cell (x, y) at `(x − x0) · height + (y − y0)`.
#[derive(Debug, Clone, Copy)]
struct DenseBox {
    x0: f64,
    y0: f64,
    width: f64,
    height: f64,
}

impl DenseBox {
    /// The grid index of a particle's cell (inside the box by construction).
    #[inline]
    fn index_of_floor(&self, (fx, fy): (f64, f64)) -> usize {
        // Below MAX_DENSE_CELLS, so a u32 holds it (a cheaper conversion than to usize).
        ((fx - self.x0) * self.height + (fy - self.y0)) as u32 as usize
    }

    /// The grid index of `cell`, if the box holds it.
    #[inline]
    fn index(&self, (x, y): (i64, i64)) -> Option<usize> {
        let (dx, dy) = (x as f64 - self.x0, y as f64 - self.y0);
        ((0.0..self.width).contains(&dx) && (0.0..self.height).contains(&dy))
            .then_some((dx * self.height + dy) as usize)
    }
}

/// Reusable buffers; [`CellHistogram::build`] refills them.
///
/// A cell's id is the order in which the build first met it, whichever way cells are
/// looked up: a dense grid over the cloud's bounding box when it is small (every cloud the
/// filters make), else open addressing. Both give the same ids, so the same answers.
#[derive(Debug, Clone, Default)]
pub(crate) struct CellHistogram {
    /// Per particle, its cell (for the hashed table).
    cell_of: Vec<(i64, i64)>,
    /// Per particle, its cell as floats (for the dense grid).
    floors: Vec<(f64, f64)>,
    /// The dense grid of the last build, if it used one.
    dense: Option<DenseBox>,
    /// Dense grid: per cell, the build that last met it (`generation`), and its id then.
    dense_seen: Vec<u32>,
    dense_id: Vec<u32>,
    generation: u32,
    /// Open addressing: cell id + 1, or 0 for an empty slot. Length a power of two.
    slots: Vec<u32>,
    cells: Cells,
    /// Per particle, the next particle of its cell.
    next: Vec<u32>,
}

/// The cells met so far, by id.
#[derive(Debug, Clone, Default)]
struct Cells {
    cell: Vec<(i64, i64)>,
    mass: Vec<f64>,
    first: Vec<u32>,
    last: Vec<u32>,
}

impl Cells {
    fn clear(&mut self) {
        self.cell.clear();
        self.mass.clear();
        self.first.clear();
        self.last.clear();
    }

    /// Opens `cell`, whose first particle is `i`; its id.
    #[inline]
    fn open(&mut self, cell: (i64, i64), i: usize) -> usize {
        self.cell.push(cell);
        self.mass.push(0.0);
        self.first.push(i as u32);
        self.last.push(i as u32);
        self.cell.len() - 1
    }

    /// Particle `i` joins cell `id` after the cell's last particle.
    #[inline]
    fn append(&mut self, next: &mut [u32], id: usize, i: usize) {
        next[self.last[id] as usize] = i as u32;
        self.last[id] = i as u32;
    }
}

impl CellHistogram {
    /// Particle i lies at `(xs[i], ys[i])` and weighs `weights[i]`; cells are `cell_m` wide.
    pub(crate) fn build(&mut self, xs: &[f64], ys: &[f64], cell_m: f64, weights: &[f64]) {
        let n = weights.len().min(xs.len()).min(ys.len());
        self.cells.clear();
        self.next.clear();
        self.next.resize(n, NONE);
        self.dense = self.floor_cells(&xs[..n], &ys[..n], cell_m);
        match self.dense {
            Some(grid) => self.count_dense(grid, &weights[..n]),
            None => {
                self.cell_of.clear();
                self.cell_of.extend(
                    xs[..n]
                        .iter()
                        .zip(&ys[..n])
                        .map(|(&x, &y)| (cell_index(x, cell_m), cell_index(y, cell_m))),
                );
                self.count_hashed(&weights[..n]);
            }
        }
    }

    /// Fills `floors` with each particle's cell as floats, and returns their bounding box if
    /// every cell is one [`floor_small`] computes exactly and the box is small enough for a
    /// dense grid.
    fn floor_cells(&mut self, xs: &[f64], ys: &[f64], cell_m: f64) -> Option<DenseBox> {
        if self.floors.len() < xs.len() {
            self.floors.resize(xs.len(), (0.0, 0.0));
        }
        let (mut lo_x, mut hi_x, mut lo_y, mut hi_y) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        let mut exact = true;
        for (f, (&x, &y)) in self.floors.iter_mut().zip(xs.iter().zip(ys)) {
            let (tx, ty) = (x / cell_m, y / cell_m);
            // NaN fails this test too.
            exact &= tx.abs() < FLOOR_SMALL_LIMIT && ty.abs() < FLOOR_SMALL_LIMIT;
            *f = (floor_small(tx), floor_small(ty));
            // Plain comparisons: `f64::min` pays for NaN rules, and a NaN fails `exact`.
            (lo_x, hi_x) = (
                if f.0 < lo_x { f.0 } else { lo_x },
                if f.0 > hi_x { f.0 } else { hi_x },
            );
            (lo_y, hi_y) = (
                if f.1 < lo_y { f.1 } else { lo_y },
                if f.1 > hi_y { f.1 } else { hi_y },
            );
        }
        let (width, height) = (hi_x - lo_x + 1.0, hi_y - lo_y + 1.0);
        (exact && !xs.is_empty() && width * height <= MAX_DENSE_CELLS).then_some(DenseBox {
            x0: lo_x,
            y0: lo_y,
            width,
            height,
        })
    }

    fn count_dense(&mut self, grid: DenseBox, weights: &[f64]) {
        let size = (grid.width * grid.height) as usize;
        if self.dense_seen.len() < size {
            self.dense_seen.resize(size, 0);
            self.dense_id.resize(size, 0);
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.dense_seen.fill(0);
            self.generation = 1;
        }
        for (i, (&floor, &w)) in self.floors.iter().zip(weights).enumerate() {
            let k = grid.index_of_floor(floor);
            let id = if self.dense_seen[k] == self.generation {
                let id = self.dense_id[k] as usize;
                self.cells.append(&mut self.next, id, i);
                id
            } else {
                self.dense_seen[k] = self.generation;
                self.dense_id[k] = self.cells.cell.len() as u32;
                self.cells.open((floor.0 as i64, floor.1 as i64), i)
            };
            self.cells.mass[id] += w;
        }
    }

    fn count_hashed(&mut self, weights: &[f64]) {
        let size = (2 * weights.len()).next_power_of_two().max(16);
        self.slots.clear();
        self.slots.resize(size, 0);
        for (i, &w) in weights.iter().enumerate().take(self.cell_of.len()) {
            let cell = self.cell_of[i];
            let id = match self.probe(cell) {
                Ok(id) => {
                    self.cells.append(&mut self.next, id, i);
                    id
                }
                Err(slot) => {
                    self.slots[slot] = self.cells.cell.len() as u32 + 1;
                    self.cells.open(cell, i)
                }
            };
            self.cells.mass[id] += w;
        }
    }

    /// The cell of greatest mass, the lowest in (x, y) order among equals; `None` when no
    /// mass is comparable (no particles, or NaN weights).
    pub(crate) fn heaviest_cell(&self) -> Option<(i64, i64)> {
        let mut best: Option<((i64, i64), f64)> = None;
        for (&cell, &m) in self.cells.cell.iter().zip(&self.cells.mass) {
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
        let head = self.id_of(cell).map(|id| self.cells.first[id]);
        std::iter::successors(head, |&i| {
            let n = self.next[i as usize];
            (n != NONE).then_some(n)
        })
        .map(|i| i as usize)
    }

    /// The id of `cell` in the last build, if it holds a particle.
    fn id_of(&self, cell: (i64, i64)) -> Option<usize> {
        match self.dense {
            Some(grid) => grid
                .index(cell)
                .filter(|&k| self.dense_seen[k] == self.generation)
                .map(|k| self.dense_id[k] as usize),
            None => self.probe(cell).ok(),
        }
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
                k if self.cells.cell[k as usize - 1] == cell => return Ok(k as usize - 1),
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

    #[test]
    fn floor_small_is_floor_below_its_limit() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let special = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            1.0 - f64::EPSILON,
            -1.0 + f64::EPSILON,
            1e-300,
            -1e-300,
            FLOOR_SMALL_LIMIT - 0.5,
            -FLOOR_SMALL_LIMIT + 0.5,
            FLOOR_SMALL_LIMIT - 1.0,
        ];
        let random = (0..100_000).map(|i| {
            let scale = [1.0, 1e3, 1e9, 1e15][i % 4];
            rng.random_range(-scale..scale)
        });
        for t in special.into_iter().chain(random) {
            assert_eq!(floor_small(t), t.floor(), "t = {t:e}");
        }
    }

    /// Against a sorted (x, y, index) list of the particles' cells (`floor` of x / cell_m):
    /// the same cells with the same masses bit for bit, the same heaviest cell (ties
    /// included), the same particles in the same order; on the dense grid and in the hashed
    /// table (clouds too wide for a grid, and points no grid cell holds exactly).
    #[test]
    fn the_histogram_answers_as_a_sorted_list() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut h = CellHistogram::default();
        let (mut dense, mut hashed) = (0, 0);
        for round in 0..300 {
            let n = rng.random_range(1..300);
            let cell_m = [0.05, 0.1, 1.0][round % 3];
            let spread = match round % 6 {
                4 => rng.random_range(100.0..1e6),
                _ => rng.random_range(1.0..12.0),
            } * cell_m;
            let centre = rng.random_range(-50.0..50.0);
            let mut xs: Vec<f64> = (0..n)
                .map(|_| centre + rng.random_range(-spread..spread))
                .collect();
            let ys: Vec<f64> = (0..n).map(|_| rng.random_range(-spread..spread)).collect();
            // Points on cell edges, and now and then one no dense grid can hold.
            xs[0] = (xs[0] / cell_m).round() * cell_m;
            if round % 10 == 9 {
                xs[n / 2] = [f64::NAN, f64::INFINITY, -1e300, 1e17][round / 10 % 4];
            }
            let cells: Vec<(i64, i64)> = xs
                .iter()
                .zip(&ys)
                .map(|(&x, &y)| ((x / cell_m).floor() as i64, (y / cell_m).floor() as i64))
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
            h.build(&xs, &ys, cell_m, &weights);
            if h.dense.is_some() {
                dense += 1;
            } else {
                hashed += 1;
            }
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
                let id = h.cells.cell.iter().position(|&c| c == cell).unwrap();
                assert_eq!(h.cells.mass[id].to_bits(), m.to_bits(), "round {round}");
            }
            assert_eq!(h.heaviest_cell(), Some(best.0), "round {round}");
            // Every empty neighbour of an occupied cell (the 3 × 3 the estimate reads) is
            // empty, on the grid's edges too.
            let occupied: std::collections::HashSet<(i64, i64)> = cells.iter().copied().collect();
            for &(x, y) in &occupied {
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        let c = (x.saturating_add(dx), y.saturating_add(dy));
                        if !occupied.contains(&c) {
                            assert_eq!(h.particles_in(c).count(), 0, "round {round}, {c:?}");
                        }
                    }
                }
            }
        }
        assert!(dense > 100 && hashed > 40, "dense {dense}, hashed {hashed}");
    }
}
