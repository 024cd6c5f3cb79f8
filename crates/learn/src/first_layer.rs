//! The network's first layer, where the inputs are often sparse: an edge of the planner
//! changes one factor of the belief, so its features are zero elsewhere. A row with at most
//! [`SPARSE_DENSITY`] of its features non-zero is multiplied by visiting those features
//! only; the other rows of a chunk go through one dense product together, so a row's result
//! never depends on its batch. A batch that is sparse as a whole gets its first weight
//! gradient the same way.

use crate::mlp::product;
use nalgebra::DMatrix;

/// The first layer's buffers: every sparse row's non-zero features (found in one pass,
/// reused by the weight gradient), and the dense rows of a chunk packed together for one
/// product.
#[derive(Debug, Clone, Default)]
pub(crate) struct FirstLayerScratch {
    /// Row i's non-zero feature indices are `nonzero[starts[i]..starts[i + 1]]` when it is
    /// sparse; a dense row lists none (`sparse[i]` is false).
    nonzero: Vec<u32>,
    starts: Vec<usize>,
    sparse: Vec<bool>,
    /// Non-zero features in all rows, dense ones included.
    total_nonzero: usize,
    dense_rows: Vec<usize>,
    inputs: Vec<f64>,
    outputs: Vec<f64>,
}

impl FirstLayerScratch {
    /// Counts the non-zero features of the `n` rows of `x` (`cols` features each) and lists
    /// those of the sparse rows.
    fn index(&mut self, x: &[f64], n: usize, cols: usize) {
        self.nonzero.clear();
        self.starts.clear();
        self.sparse.clear();
        self.starts.push(0);
        self.total_nonzero = 0;
        for row in x[..n * cols].chunks_exact(cols) {
            let count = count_nonzero(row);
            self.total_nonzero += count;
            let sparse = is_sparse(count, cols);
            if sparse {
                push_nonzero_features(row, &mut self.nonzero);
            }
            self.sparse.push(sparse);
            self.starts.push(self.nonzero.len());
        }
    }

    /// Whether the batch last indexed, `len` values in all, is sparse as a whole.
    pub(crate) fn batch_is_sparse(&self, len: usize) -> bool {
        is_sparse(self.total_nonzero, len)
    }

    /// Row i's non-zero features, ascending, if it is sparse.
    pub(crate) fn row(&self, i: usize) -> Option<&[u32]> {
        self.sparse[i].then(|| &self.nonzero[self.starts[i]..self.starts[i + 1]])
    }
}

/// Inputs with at most this fraction of non-zero features take the sparse first layer.
/// With a noise-free T_H an edge changes one factor of the belief, so its features are zero
/// outside that factor (5 of 180 entries for the N = 6 grid).
pub const SPARSE_DENSITY: f64 = 0.25;

fn is_sparse(nonzeros: usize, len: usize) -> bool {
    nonzeros as f64 <= SPARSE_DENSITY * len as f64
}

/// `z = W x` for one input row, visiting only its non-zero features `nonzero` (ascending).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn sparse_row_product(w: &DMatrix<f64>, x: &[f64], nonzero: &[u32], z: &mut [f64]) {
    // Blocks of outputs stay in registers across the features; each output is still
    // 0 + x_j1 w_j1 + x_j2 w_j2 + …, in feature order.
    const BLOCK: usize = 32;
    let rows = w.nrows();
    let w = w.as_slice();
    let mut blocks = z.chunks_exact_mut(BLOCK);
    for (b, out) in blocks.by_ref().enumerate() {
        let start = b * BLOCK;
        let mut acc = [0.0; BLOCK];
        for &j in nonzero {
            let j = j as usize;
            let column: &[f64; BLOCK] = w[j * rows + start..j * rows + start + BLOCK]
                .try_into()
                .expect("a block of the column");
            for (a, &wi) in acc.iter_mut().zip(column) {
                *a += x[j] * wi;
            }
        }
        out.copy_from_slice(&acc);
    }
    let tail = blocks.into_remainder();
    let start = rows - tail.len();
    tail.fill(0.0);
    for &j in nonzero {
        let j = j as usize;
        for (a, &wi) in tail.iter_mut().zip(&w[j * rows + start..(j + 1) * rows]) {
            *a += x[j] * wi;
        }
    }
}

/// `∇W = δ Xᵀ` for sparse inputs: per row, one scaled copy of δ per non-zero feature (as
/// listed by the forward pass in `first`).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(crate) fn sparse_weight_gradient(
    gw: &mut DMatrix<f64>,
    delta: &[f64],
    x: &[f64],
    first: &FirstLayerScratch,
) {
    let (rows, cols) = gw.shape();
    let g = gw.as_mut_slice();
    g.fill(0.0);
    let mut add = |j: usize, v: f64, d: &[f64]| {
        for (gk, &dk) in g[j * rows..(j + 1) * rows].iter_mut().zip(d) {
            *gk += v * dk;
        }
    };
    for (i, d) in delta.chunks_exact(rows).enumerate() {
        let row = &x[i * cols..(i + 1) * cols];
        match first.row(i) {
            Some(nonzero) => {
                for &j in nonzero {
                    add(j as usize, row[j as usize], d);
                }
            }
            None => {
                for (j, &v) in row.iter().enumerate() {
                    if v != 0.0 {
                        add(j, v, d);
                    }
                }
            }
        }
    }
}

/// How many entries of `row` are not zero.
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn count_nonzero(row: &[f64]) -> usize {
    let mut count = 0;
    for v in row {
        count += usize::from(*v != 0.0);
    }
    count
}

/// Appends the indices of `row`'s non-zero entries, ascending. Blocks of eight entries are
/// tested together first (a vectorized test): an edge row is zero but for one factor.
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn push_nonzero_features(row: &[f64], out: &mut Vec<u32>) {
    const BLOCK: usize = 8;
    let mut blocks = row.chunks_exact(BLOCK);
    for (b, block) in blocks.by_ref().enumerate() {
        let mut any = false;
        for v in block {
            any |= *v != 0.0;
        }
        if any {
            for (k, v) in block.iter().enumerate() {
                if *v != 0.0 {
                    out.push((b * BLOCK + k) as u32);
                }
            }
        }
    }
    let tail = row.len() - row.len() % BLOCK;
    for (k, v) in blocks.remainder().iter().enumerate() {
        if *v != 0.0 {
            out.push((tail + k) as u32);
        }
    }
}

/// The first layer's `Z = W X` (without the bias). Each row takes its own path: a sparse
/// row ([`SPARSE_DENSITY`]) the sparse product, the others one product over them packed
/// together, so a row's result never depends on its batch. Leaves every sparse row's non-zero features listed in `scratch`.
pub(crate) fn first_layer(
    w: &DMatrix<f64>,
    x: &[f64],
    n: usize,
    z: &mut [f64],
    scratch: &mut FirstLayerScratch,
) {
    let (rows, cols) = w.shape();
    scratch.index(x, n, cols);
    scratch.dense_rows.clear();
    for i in 0..n {
        if let Some(nonzero) = scratch.row(i) {
            let row = &x[i * cols..(i + 1) * cols];
            sparse_row_product(w, row, nonzero, &mut z[i * rows..(i + 1) * rows]);
        } else {
            scratch.dense_rows.push(i);
        }
    }
    let dense = scratch.dense_rows.len();
    if dense == n {
        product(w, &x[..cols * n], n, z);
    } else if dense > 0 {
        scratch.inputs.clear();
        for &i in &scratch.dense_rows {
            scratch
                .inputs
                .extend_from_slice(&x[i * cols..(i + 1) * cols]);
        }
        scratch.outputs.resize(dense * rows, 0.0);
        product(w, &scratch.inputs, dense, &mut scratch.outputs);
        for (k, &i) in scratch.dense_rows.iter().enumerate() {
            z[i * rows..(i + 1) * rows].copy_from_slice(&scratch.outputs[k * rows..(k + 1) * rows]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn values(seed: u64, len: usize) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..len).map(|_| rng.random_range(-1.0..1.0)).collect()
    }

    #[test]
    fn sparse_row_products_add_the_features_in_order() {
        // 100 outputs: three blocks of 32 and a tail of 4.
        let (rows, cols) = (100, 30);
        let w = DMatrix::from_vec(rows, cols, values(3, rows * cols));
        let mut x = vec![0.0; cols];
        let nonzero = [2u32, 3, 17, 29];
        for (&j, v) in nonzero.iter().zip(values(4, 4)) {
            x[j as usize] = v;
        }
        let mut z = vec![f64::NAN; rows];
        sparse_row_product(&w, &x, &nonzero, &mut z);
        for (i, &zi) in z.iter().enumerate() {
            let mut expected = 0.0;
            for &j in &nonzero {
                expected += x[j as usize] * w[(i, j as usize)];
            }
            assert_eq!(zi, expected, "output {i}");
        }
        let mut listed = Vec::new();
        push_nonzero_features(&x, &mut listed);
        assert_eq!(listed, nonzero);
        assert_eq!(count_nonzero(&x), 4);
    }
}
