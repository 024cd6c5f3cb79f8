//! The network's matrix products, `C = A B`, written out here rather than handed to
//! `matrixmultiply` (through nalgebra), for two reasons:
//!
//! - `matrixmultiply` allocates and frees a packing buffer inside every product, so a
//!   training step could not be free of allocation; this code needs no buffer at all.
//! - The network's matrices are small (at most a few hundred on a side): A's rows are
//!   read in place, in blocks of [`BLOCK_ROWS`] that stay in the L1 cache while the block
//!   sweeps every column of B, so packing would cost more than it saves.
//!
//! Every entry is one fused multiply-add chain from 0 over the inner index in order,
//! `c_ij = fma(a_i(k−1), b_(k−1)j, … fma(a_i0, b_0j, 0))`, whatever block it falls in, so an
//! entry does not depend on the matrix sizes (a row's prediction does not depend on its
//! batch) and a fused multiply-add is exact on every SIMD level (the software fallback too),
//! so results are the same on every CPU.

/// Rows of A (and C) per block: two AVX-512 registers of f64.
const BLOCK_ROWS: usize = 16;
/// Columns of B (and C) per block.
const BLOCK_COLS: usize = 4;

/// Where B's entries are: entry (p, j) at `b[p * row_stride + j * col_stride]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Strides {
    pub row_stride: usize,
    pub col_stride: usize,
}

impl Strides {
    /// A column-major matrix with `rows` rows.
    pub(crate) fn column_major(rows: usize) -> Self {
        Self {
            row_stride: 1,
            col_stride: rows,
        }
    }

    /// The transpose of a column-major matrix with `rows` rows (whose columns are then B's
    /// rows).
    pub(crate) fn transposed(rows: usize) -> Self {
        Self {
            row_stride: rows,
            col_stride: 1,
        }
    }
}

/// The operands of `C = A B`: A is `m × k` column-major in `a`, B is `k × n` laid out as
/// `strides` says.
#[derive(Clone, Copy)]
struct Operands<'a> {
    a: &'a [f64],
    m: usize,
    k: usize,
    b: &'a [f64],
    strides: Strides,
    n: usize,
}

/// `C = A B`, overwriting C: A is `m × k` column-major in `a`, B is `k × n` laid out as
/// `strides` says, C is `m × n` column-major in `c`.
///
/// # Panics
/// When a slice is too short for its matrix.
pub(crate) fn multiply(
    a: &[f64],
    (m, k): (usize, usize),
    b: &[f64],
    strides: Strides,
    n: usize,
    c: &mut [f64],
) {
    assert!(a.len() >= m * k, "product: A is too short");
    assert!(c.len() >= m * n, "product: C is too short");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        c[..m * n].fill(0.0);
        return;
    }
    let last = (k - 1) * strides.row_stride + (n - 1) * strides.col_stride;
    assert!(b.len() > last, "product: B is too short");
    let ops = Operands {
        a,
        m,
        k,
        b,
        strides,
        n,
    };
    multiply_blocks(ops, c);
}

#[multiversion::multiversion(targets("x86_64+avx512f+avx2+fma", "x86_64+avx2+fma"))]
fn multiply_blocks<'a>(ops: Operands<'a>, c: &mut [f64]) {
    let mut i = 0;
    while i + BLOCK_ROWS <= ops.m {
        sweep::<BLOCK_ROWS>(ops, i, c);
        i += BLOCK_ROWS;
    }
    // The last rows in blocks of 8, 4, 2 and 1.
    if ops.m - i >= 8 {
        sweep::<8>(ops, i, c);
        i += 8;
    }
    if ops.m - i >= 4 {
        sweep::<4>(ops, i, c);
        i += 4;
    }
    if ops.m - i >= 2 {
        sweep::<2>(ops, i, c);
        i += 2;
    }
    if ops.m - i >= 1 {
        sweep::<1>(ops, i, c);
    }
}

/// Rows `i..i + ROWS` of C, every column: blocks of [`BLOCK_COLS`] columns, then one at a
/// time.
#[inline(always)]
fn sweep<const ROWS: usize>(ops: Operands<'_>, i: usize, c: &mut [f64]) {
    let mut j = 0;
    while j + BLOCK_COLS <= ops.n {
        block::<ROWS, BLOCK_COLS>(ops, (i, j), c);
        j += BLOCK_COLS;
    }
    while j < ops.n {
        block::<ROWS, 1>(ops, (i, j), c);
        j += 1;
    }
}

/// Rows `i..i + ROWS` of C in columns `j..j + COLS`, in registers across the inner index.
#[inline(always)]
fn block<const ROWS: usize, const COLS: usize>(
    Operands {
        a,
        m,
        k,
        b,
        strides,
        ..
    }: Operands<'_>,
    (i, j): (usize, usize),
    c: &mut [f64],
) {
    let mut acc = [[0.0f64; ROWS]; COLS];
    // A's block, column after column: whole columns in exact chunks (the block's bounds
    // do not change along the inner index).
    let a_columns = a[..k * m].chunks_exact(m).map(|column| {
        let column: &[f64; ROWS] = column[i..i + ROWS].try_into().expect("ROWS entries");
        column
    });
    if strides.row_stride == 1 {
        // B column-major: COLS contiguous columns of length k.
        let b_columns: [&[f64]; COLS] = std::array::from_fn(|q| {
            let at = (j + q) * strides.col_stride;
            &b[at..at + k]
        });
        for (p, column) in a_columns.enumerate() {
            accumulate(&mut acc, column, |q| b_columns[q][p]);
        }
    } else if strides.col_stride == 1 {
        // B's rows contiguous (B is a column-major matrix's transpose).
        for (p, column) in a_columns.enumerate() {
            let at = p * strides.row_stride + j;
            let b_row: &[f64; COLS] = b[at..at + COLS].try_into().expect("COLS entries");
            accumulate(&mut acc, column, |q| b_row[q]);
        }
    } else {
        // B's rows spread out: COLS entries of row p, `col_stride` apart.
        for (p, column) in a_columns.enumerate() {
            let at = p * strides.row_stride + j * strides.col_stride;
            let b_row = &b[at..=at + (COLS - 1) * strides.col_stride];
            accumulate(&mut acc, column, |q| b_row[q * strides.col_stride]);
        }
    }
    for (q, acc) in acc.iter().enumerate() {
        let at = (j + q) * m + i;
        c[at..at + ROWS].copy_from_slice(acc);
    }
}

/// One step of the inner index: `acc[q] += column · B(p, j + q)` for each of the block's
/// columns, with `b_entry(q)` giving B(p, j + q).
#[inline(always)]
fn accumulate<const ROWS: usize, const COLS: usize>(
    acc: &mut [[f64; ROWS]; COLS],
    column: &[f64; ROWS],
    b_entry: impl Fn(usize) -> f64,
) {
    for (q, acc) in acc.iter_mut().enumerate() {
        let bv = b_entry(q);
        for (x, &av) in acc.iter_mut().zip(column) {
            *x = av.mul_add(bv, *x);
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

    /// The documented chain, entry by entry.
    fn reference(a: &[f64], (m, k): (usize, usize), b: &[f64], s: Strides, n: usize) -> Vec<f64> {
        let mut c = vec![0.0; m * n];
        for j in 0..n {
            for r in 0..m {
                let mut acc = 0.0f64;
                for p in 0..k {
                    acc = a[p * m + r].mul_add(b[p * s.row_stride + j * s.col_stride], acc);
                }
                c[j * m + r] = acc;
            }
        }
        c
    }

    #[test]
    fn every_entry_is_the_documented_chain() {
        // Sizes on both sides of the blocks, B column-major and transposed.
        for (m, k, n) in [
            (100, 180, 100),
            (50, 100, 7),
            (1, 50, 9),
            (31, 3, 5),
            (16, 1, 4),
            (3, 2, 1),
            (15, 4, 6),
        ] {
            let a = values(1, m * k);
            // Neither stride 1: the general path.
            let spread = Strides {
                row_stride: 2,
                col_stride: 2 * k + 1,
            };
            for (b, s) in [
                (values(2, k * n), Strides::column_major(k)),
                (values(3, k * n), Strides::transposed(n)),
                (values(7, (2 * k + 1) * n), spread),
            ] {
                let mut c = vec![f64::NAN; m * n];
                multiply(&a, (m, k), &b, s, n, &mut c);
                assert_eq!(c, reference(&a, (m, k), &b, s, n), "{m}×{k}·{k}×{n}");
            }
        }
    }

    #[test]
    fn an_entry_does_not_depend_on_the_other_columns() {
        let (m, k, n) = (50, 30, 11);
        let a = values(4, m * k);
        let b = values(5, k * n);
        let mut all = vec![0.0; m * n];
        multiply(&a, (m, k), &b, Strides::column_major(k), n, &mut all);
        for j in 0..n {
            let mut one = vec![0.0; m];
            multiply(
                &a,
                (m, k),
                &b[j * k..],
                Strides::column_major(k),
                1,
                &mut one,
            );
            assert_eq!(one, all[j * m..(j + 1) * m], "column {j}");
        }
        let mut none = vec![1.0; m];
        multiply(&a, (m, 0), &[], Strides::column_major(0), 1, &mut none);
        assert_eq!(none, vec![0.0; m]);
    }
}
