//! A fully connected regressor: hidden layers with one activation, a scalar linear output,
//! mean squared error with ℓ2 on the weights, plain gradient descent (§6).
//!
//! # Layout
//! Samples are columns. A batch of `n` inputs of width `d`, stored flat row after row
//! (`inputs[i * d + j]` is feature `j` of sample `i`), is read as the column-major `d × n`
//! matrix X without copying. Layer `l` maps `A_{l−1}` (`d_{l−1} × n`) to
//! `A_l = act(W_l A_{l−1} + b_l 1ᵀ)` with `W_l` of shape `d_l × d_{l−1}`; the last layer
//! (`d_L = 1`) is linear. Every product is written out in this crate (`crate::product`, fused multiply-add chains
//! in a fixed order, no buffer of its own) into a preallocated buffer; `δ Aᵀ` reads A
//! through strides, `Wᵀ δ` uses a transposed copy of W refreshed each step. The
//! element-wise loops are compiled per SIMD level and chosen at run time, with the same
//! results on every level (see `crate::activation`).
//!
//! # Sparse inputs
//! The first layer is the exception (`crate::first_layer`). A row with at most
//! [`SPARSE_DENSITY`] of its features non-zero (an edge of the planner changes one factor of
//! the belief, so its features are zero elsewhere) is multiplied by visiting its non-zero
//! features only; the other rows of a chunk go through one product together. A batch that
//! is sparse as a whole gets its first weight gradient the same way.
//!
//! # Objective
//! For a batch of targets y and predictions ŷ,
//! `L = (1/n) Σ_i (ŷ_i − y_i)² + l2 · Σ_l ‖W_l‖²_F` (biases are not regularized). The
//! paper's TensorFlow code most likely used `l2_regularizer(scale)`, which is
//! `scale · ‖W‖² / 2`; at the paper's scale 1e−7 the factor 2 makes no practical
//! difference, and this crate states its own. A step is `θ ← θ − learning_rate · ∇L`.
//!
//! # Buffers
//! [`Mlp`] owns its training buffers, sized for `batch_size` at construction, so
//! [`Mlp::train_step`] allocates nothing of its own for batches of at most `batch_size` rows
//! (a larger batch grows them once; a test counts the allocations). Prediction takes
//! `&self` and a caller-owned [`Scratch`], so one
//! network can predict from many threads, each with its own scratch; it runs in chunks of
//! [`PREDICT_CHUNK`] rows so the scratch stays small and in cache.

use crate::activation::Activation;
use crate::error::{LearnError, Result};
pub use crate::first_layer::SPARSE_DENSITY;
use crate::first_layer::{FirstLayerScratch, first_layer, sparse_weight_gradient};
use crate::product::{Strides, multiply};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Rows per chunk in [`Mlp::predict_batch`].
pub const PREDICT_CHUNK: usize = 256;

/// The widest hidden layer a config may ask for.
pub const MAX_HIDDEN_WIDTH: usize = 4096;
/// The most hidden layers a config may ask for.
pub const MAX_HIDDEN_LAYERS: usize = 16;
/// The most rows a training batch may ask for.
pub const MAX_BATCH: usize = 65_536;
/// The most trainable parameters (weights and biases, the input layer included): 2^22, 32
/// MiB of f64 a copy (a learning agent holds about six copies).
pub const MAX_PARAMS: usize = 1 << 22;
/// The most values a batch's buffers may hold: `batch × (sum of hidden widths + 1)`
/// (activations) and `batch × input width` (the rows): 2^22, 32 MiB of f64 each.
pub const MAX_BATCH_VALUES: usize = 1 << 22;
/// The largest step size and ℓ2 scale: beyond them every step overflows.
pub const MAX_RATE: f64 = 1e3;

/// Trainable parameters (weights and biases) of a network with these layer widths, input
/// side first (saturating: only compared with [`MAX_PARAMS`]).
pub fn param_count(dims: &[usize]) -> usize {
    dims.windows(2)
        .map(|io| io[0].saturating_mul(io[1]).saturating_add(io[1]))
        .fold(0, usize::saturating_add)
}

/// The network's configuration, as configs spell it; checked by [`MlpConfig::check`]
/// (and by [`Mlp::new`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MlpConfig {
    /// Hidden layer widths, input side first. Default `[100, 50]` (the paper's). At most
    /// [`MAX_HIDDEN_LAYERS`], each in 1..=[`MAX_HIDDEN_WIDTH`]; an empty list gives a linear
    /// model.
    pub hidden: Vec<usize>,
    /// Activation of every hidden layer. Default sigmoid (the paper's).
    pub activation: Activation,
    /// Gradient-descent step size, in (0, [`MAX_RATE`]]. Default 0.1 (the paper's).
    pub learning_rate: f64,
    /// ℓ2 scale on the weights (biases excluded): the loss gains `l2 · Σ w²`; in
    /// [0, [`MAX_RATE`]].
    /// Default 1e−7 (the paper's).
    pub l2: f64,
    /// Rows per training step, 1..=[`MAX_BATCH`]. Default 100 (the paper's).
    pub batch_size: usize,
    /// Seed of the weight initialization. Default 0.
    pub seed: u64,
}

impl Default for MlpConfig {
    fn default() -> Self {
        Self {
            hidden: vec![100, 50],
            activation: Activation::Sigmoid,
            learning_rate: 0.1,
            l2: 1e-7,
            batch_size: 100,
            seed: 0,
        }
    }
}

impl MlpConfig {
    /// Checks every field's range, and that the network behind its input layer and a
    /// batch's activations fit the memory bounds; the error names the field (`mlp.<field>`).
    pub fn check(&self) -> Result<()> {
        if self.hidden.len() > MAX_HIDDEN_LAYERS {
            return Err(LearnError::out_of_range(
                "mlp.hidden (layers)",
                self.hidden.len(),
                format!("at most {MAX_HIDDEN_LAYERS} layers"),
            ));
        }
        for (i, &h) in self.hidden.iter().enumerate() {
            if !(1..=MAX_HIDDEN_WIDTH).contains(&h) {
                return Err(LearnError::out_of_range(
                    &format!("mlp.hidden[{i}]"),
                    h,
                    format!("1..={MAX_HIDDEN_WIDTH}"),
                ));
            }
        }
        if !(self.learning_rate > 0.0 && self.learning_rate <= MAX_RATE) {
            return Err(LearnError::out_of_range(
                "mlp.learning_rate",
                self.learning_rate,
                format!("(0, {MAX_RATE}]"),
            ));
        }
        if !(self.l2 >= 0.0 && self.l2 <= MAX_RATE) {
            return Err(LearnError::out_of_range(
                "mlp.l2",
                self.l2,
                format!("[0, {MAX_RATE}]"),
            ));
        }
        if !(1..=MAX_BATCH).contains(&self.batch_size) {
            return Err(LearnError::out_of_range(
                "mlp.batch_size",
                self.batch_size,
                format!("1..={MAX_BATCH}"),
            ));
        }
        let mut dims = self.hidden.clone();
        dims.push(1);
        let params = param_count(&dims);
        if params > MAX_PARAMS {
            return Err(LearnError::out_of_range(
                "mlp.hidden (parameters after the input layer)",
                params,
                format!("at most {MAX_PARAMS}"),
            ));
        }
        let activations = self
            .batch_size
            .saturating_mul(self.hidden.iter().sum::<usize>() + 1);
        if activations > MAX_BATCH_VALUES {
            return Err(LearnError::out_of_range(
                "mlp.batch_size × (sum of hidden widths + 1)",
                activations,
                format!("at most {MAX_BATCH_VALUES}"),
            ));
        }
        Ok(())
    }

    /// [`MlpConfig::check`], and the bounds that need the input width: all parameters, and
    /// a batch's rows.
    pub fn check_for_input(&self, input_width: usize) -> Result<()> {
        self.check()?;
        if input_width == 0 {
            return Err(LearnError::out_of_range("mlp input width", 0, ">= 1"));
        }
        let mut dims = vec![input_width];
        dims.extend_from_slice(&self.hidden);
        dims.push(1);
        let params = param_count(&dims);
        if params > MAX_PARAMS {
            return Err(LearnError::out_of_range(
                "mlp parameters (the input layer included)",
                params,
                format!("at most {MAX_PARAMS}"),
            ));
        }
        let rows = self.batch_size.saturating_mul(input_width);
        if rows > MAX_BATCH_VALUES {
            return Err(LearnError::out_of_range(
                "mlp.batch_size × input width",
                rows,
                format!("at most {MAX_BATCH_VALUES}"),
            ));
        }
        Ok(())
    }
}

/// One affine layer: `weights` is `outputs × inputs`, `bias` has `outputs` entries.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    weights: DMatrix<f64>,
    bias: DVector<f64>,
}

impl Layer {
    /// The weight matrix, `outputs × inputs`.
    pub fn weights(&self) -> &DMatrix<f64> {
        &self.weights
    }

    /// The bias vector.
    pub fn bias(&self) -> &DVector<f64> {
        &self.bias
    }
}

/// Per-thread buffers for [`Mlp::predict_batch`]; start with `Scratch::default()` and reuse.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    acts: Vec<Vec<f64>>,
    first: FirstLayerScratch,
}

#[derive(Debug, Clone, Default)]
struct TrainBuffers {
    /// Output of each layer, `d_l × n` (the last is the predictions).
    acts: Vec<Vec<f64>>,
    /// ∂L/∂(pre-activation) of each layer, same shapes.
    deltas: Vec<Vec<f64>>,
    grad_w: Vec<DMatrix<f64>>,
    grad_b: Vec<DVector<f64>>,
    /// Wᵀ of each layer, refreshed every step for δ_{l−1} = Wᵀ δ_l.
    w_t: Vec<DMatrix<f64>>,
    first: FirstLayerScratch,
}

/// The regressor. Cloning it copies the parameters (and its training buffers).
#[derive(Debug, Clone)]
pub struct Mlp {
    config: MlpConfig,
    input_width: usize,
    /// Widths input first: `[input_width, hidden..., 1]`.
    dims: Vec<usize>,
    layers: Vec<Layer>,
    train: TrainBuffers,
}

impl PartialEq for Mlp {
    /// Same config, input width and parameters (buffers are not compared).
    fn eq(&self, other: &Self) -> bool {
        self.config == other.config
            && self.input_width == other.input_width
            && self.layers == other.layers
    }
}

impl Mlp {
    /// A network for inputs of `input_width` features, initialized from `config.seed`.
    ///
    /// Weights are Glorot/Xavier uniform, U(−a, a) with a = √(6 / (fan_in + fan_out))
    /// (TensorFlow's default for dense layers), or He uniform, a = √(6 / fan_in), for relu;
    /// biases start at 0. The RNG is ChaCha8 seeded with `config.seed`, drawn layer by
    /// layer in column-major order, so a seed fixes the network on every platform.
    pub fn new(input_width: usize, config: &MlpConfig) -> Result<Self> {
        config.check_for_input(input_width)?;
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut dims = vec![input_width];
        dims.extend_from_slice(&config.hidden);
        dims.push(1);
        let layers = dims
            .windows(2)
            .map(|io| {
                let (fan_in, fan_out) = (io[0], io[1]);
                let a = match config.activation {
                    Activation::Relu => (6.0 / fan_in as f64).sqrt(),
                    _ => (6.0 / (fan_in + fan_out) as f64).sqrt(),
                };
                Layer {
                    weights: DMatrix::from_fn(fan_out, fan_in, |_, _| rng.random_range(-a..a)),
                    bias: DVector::zeros(fan_out),
                }
            })
            .collect();
        let mut mlp = Self {
            config: config.clone(),
            input_width,
            dims,
            layers,
            train: TrainBuffers::default(),
        };
        mlp.reserve_training(config.batch_size);
        Ok(mlp)
    }

    /// The checked configuration.
    pub fn config(&self) -> &MlpConfig {
        &self.config
    }

    /// Features per input row.
    pub fn input_width(&self) -> usize {
        self.input_width
    }

    /// The layers, input side first; the last has one output.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// Number of trainable parameters (weights and biases).
    pub fn num_params(&self) -> usize {
        self.layers
            .iter()
            .map(|l| l.weights.len() + l.bias.len())
            .sum()
    }

    /// All parameters, flat: per layer, the weights in column-major order, then the bias.
    pub fn params_flat(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.num_params());
        for l in &self.layers {
            out.extend_from_slice(l.weights.as_slice());
            out.extend_from_slice(l.bias.as_slice());
        }
        out
    }

    /// Replaces all parameters from the order of [`Mlp::params_flat`].
    ///
    /// # Panics
    /// When `params` has not exactly [`Mlp::num_params`] entries.
    pub fn set_params_flat(&mut self, params: &[f64]) {
        assert_eq!(params.len(), self.num_params(), "set_params_flat: length");
        let mut rest = params;
        for l in &mut self.layers {
            let (w, tail) = rest.split_at(l.weights.len());
            l.weights.as_mut_slice().copy_from_slice(w);
            let (b, tail) = tail.split_at(l.bias.len());
            l.bias.as_mut_slice().copy_from_slice(b);
            rest = tail;
        }
    }

    /// The gradient computed by the last [`Mlp::gradient`] or [`Mlp::train_step`], in the
    /// order of [`Mlp::params_flat`].
    pub fn gradient_flat(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.num_params());
        for (w, b) in self.train.grad_w.iter().zip(&self.train.grad_b) {
            out.extend_from_slice(w.as_slice());
            out.extend_from_slice(b.as_slice());
        }
        out
    }

    /// Grows the training buffers to hold batches of `rows` rows (never shrinks them).
    pub fn reserve_training(&mut self, rows: usize) {
        let t = &mut self.train;
        reserve(&mut t.acts, &self.dims, rows);
        reserve(&mut t.deltas, &self.dims, rows);
        if t.grad_w.len() != self.layers.len() {
            t.grad_w = self.layers.iter().map(|l| l.weights.clone()).collect();
            t.grad_b = self.layers.iter().map(|l| l.bias.clone()).collect();
            t.w_t = self.layers.iter().map(|l| l.weights.transpose()).collect();
        }
    }

    /// Predicts one row (allocates a scratch; prefer [`Mlp::predict_batch`] for many).
    pub fn predict(&self, input: &[f64]) -> f64 {
        let mut out = [0.0];
        self.predict_batch(input, &mut out, &mut Scratch::default());
        out[0]
    }

    /// Predicts `out.len()` rows stored flat in `inputs` (row `i` at
    /// `inputs[i * input_width..]`), reusing `scratch`; allocates only when `scratch` is
    /// smaller than one chunk.
    ///
    /// A row's prediction does not depend on the other rows of the batch or on the batch
    /// size, to the bit (so callers may batch however they like without changing results).
    ///
    /// # Panics
    /// When `inputs.len() != out.len() * input_width`.
    pub fn predict_batch(&self, inputs: &[f64], out: &mut [f64], scratch: &mut Scratch) {
        let d = self.input_width;
        assert_eq!(
            inputs.len(),
            out.len() * d,
            "predict_batch: inputs must hold out.len() rows of {d} features"
        );
        if out.is_empty() {
            return;
        }
        let Scratch { acts, first } = scratch;
        let rows = out.len().min(PREDICT_CHUNK);
        reserve(acts, &self.dims, rows);
        let last = self.layers.len() - 1;
        let act = self.config.activation;
        for (x, y) in inputs
            .chunks(PREDICT_CHUNK * d)
            .zip(out.chunks_mut(PREDICT_CHUNK))
        {
            let n = y.len();
            forward(&self.layers, act, x, n, acts, first);
            y.copy_from_slice(&acts[last][..n]);
        }
    }

    /// The objective L (MSE plus the ℓ2 term) of the current parameters on a batch.
    pub fn objective(&self, inputs: &[f64], targets: &[f64], scratch: &mut Scratch) -> f64 {
        let mut pred = vec![0.0; targets.len()];
        self.predict_batch(inputs, &mut pred, scratch);
        let mse = pred
            .iter()
            .zip(targets)
            .map(|(p, y)| (p - y) * (p - y))
            .sum::<f64>()
            / targets.len() as f64;
        mse + self.l2_penalty()
    }

    /// `l2 · Σ_l ‖W_l‖²`, the regularization term of the objective.
    pub fn l2_penalty(&self) -> f64 {
        self.config.l2
            * self
                .layers
                .iter()
                .map(|l| l.weights.norm_squared())
                .sum::<f64>()
    }

    /// Computes ∇L on a batch into the training buffers (read it with
    /// [`Mlp::gradient_flat`]) and returns the batch's mean squared error (without the ℓ2
    /// term), both at the current parameters.
    ///
    /// # Panics
    /// When `targets` is empty or `inputs.len() != targets.len() * input_width`.
    pub fn gradient(&mut self, inputs: &[f64], targets: &[f64]) -> f64 {
        let n = targets.len();
        let d = self.input_width;
        assert!(n > 0, "gradient: empty batch");
        assert_eq!(
            inputs.len(),
            n * d,
            "gradient: inputs must hold targets.len() rows of {d} features"
        );
        self.reserve_training(n);
        let act = self.config.activation;
        let l2 = self.config.l2;
        let last = self.layers.len() - 1;
        let TrainBuffers {
            acts,
            deltas,
            grad_w,
            grad_b,
            w_t,
            first,
        } = &mut self.train;
        forward(&self.layers, act, inputs, n, acts, first);

        // ∂L/∂ŷ_i = 2 (ŷ_i − y_i) / n.
        let mut sse = 0.0;
        let scale = 2.0 / n as f64;
        for ((dl, &p), &y) in deltas[last][..n]
            .iter_mut()
            .zip(&acts[last][..n])
            .zip(targets)
        {
            let e = p - y;
            sse += e * e;
            *dl = scale * e;
        }

        for l in (0..=last).rev() {
            let w = &self.layers[l].weights;
            let (rows, cols) = w.shape();
            let (below, here) = deltas.split_at_mut(l);
            let prev: &[f64] = if l == 0 {
                inputs
            } else {
                &acts[l - 1][..cols * n]
            };
            // ∇W = δ Aᵀ_{l−1} + 2 l2 W.
            let gw = &mut grad_w[l];
            if l == 0 && first.batch_is_sparse(prev.len()) {
                sparse_weight_gradient(gw, &here[0][..rows * n], prev, first);
            } else {
                weight_gradient(gw, &here[0][..rows * n], prev, n);
            }
            if l2 > 0.0 {
                add_scaled(gw.as_mut_slice(), 2.0 * l2, w.as_slice());
            }
            // ∇b = δ 1.
            sum_columns(&here[0][..rows * n], grad_b[l].as_mut_slice());
            // δ_{l−1} = (Wᵀ δ) ⊙ act'(A_{l−1}), with Wᵀ copied out (A's rows contiguous).
            if l > 0 {
                let below = &mut below[l - 1][..cols * n];
                w.transpose_to(&mut w_t[l]);
                product(&w_t[l], &here[0][..rows * n], n, below);
                act.backprop_in_place(below, prev);
            }
        }
        sse / n as f64
    }

    /// One gradient-descent step on a batch; returns the batch's mean squared error before
    /// the step (without the ℓ2 term). No allocation for batches of at most
    /// `batch_size` rows.
    ///
    /// # Panics
    /// As [`Mlp::gradient`].
    pub fn train_step(&mut self, inputs: &[f64], targets: &[f64]) -> f64 {
        let mse = self.gradient(inputs, targets);
        let lr = self.config.learning_rate;
        for ((layer, gw), gb) in self
            .layers
            .iter_mut()
            .zip(&self.train.grad_w)
            .zip(&self.train.grad_b)
        {
            descend(layer.weights.as_mut_slice(), lr, gw.as_slice());
            descend(layer.bias.as_mut_slice(), lr, gb.as_slice());
        }
        mse
    }
}

/// Adds `bias` to every column of the column-major `zs` (`bias.len()` rows).
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
pub(crate) fn add_bias(zs: &mut [f64], bias: &[f64]) {
    for col in zs.chunks_exact_mut(bias.len()) {
        for (z, &b) in col.iter_mut().zip(bias) {
            *z += b;
        }
    }
}

/// `y += c x`, element by element.
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn add_scaled(y: &mut [f64], c: f64, x: &[f64]) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y += c * x;
    }
}

/// `θ ← θ − lr g`, element by element.
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn descend(theta: &mut [f64], lr: f64, g: &[f64]) {
    for (t, &g) in theta.iter_mut().zip(g) {
        *t -= lr * g;
    }
}

/// `sums = M 1` for the column-major `M` with `sums.len()` rows, columns added in order.
#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn sum_columns(m: &[f64], sums: &mut [f64]) {
    sums.fill(0.0);
    for col in m.chunks_exact(sums.len()) {
        for (s, &x) in sums.iter_mut().zip(col) {
            *s += x;
        }
    }
}

/// Makes `bufs[l]` hold at least `dims[l + 1] × rows` values for every layer.
fn reserve(bufs: &mut Vec<Vec<f64>>, dims: &[usize], rows: usize) {
    bufs.resize_with(dims.len() - 1, Vec::new);
    for (b, &d) in bufs.iter_mut().zip(&dims[1..]) {
        if b.len() < d * rows {
            b.resize(d * rows, 0.0);
        }
    }
}

/// `Z = W A` for the column-major `A` of `n` columns.
pub(crate) fn product(w: &DMatrix<f64>, a: &[f64], n: usize, z: &mut [f64]) {
    let (rows, cols) = w.shape();
    multiply(
        w.as_slice(),
        (rows, cols),
        a,
        Strides::column_major(cols),
        n,
        z,
    );
}

/// `∇W = δ Aᵀ` for `δ` (`rows × n`) and `A` (`cols × n`), both column-major.
fn weight_gradient(gw: &mut DMatrix<f64>, delta: &[f64], a: &[f64], n: usize) {
    let (rows, cols) = gw.shape();
    multiply(
        delta,
        (rows, n),
        a,
        Strides::transposed(cols),
        cols,
        gw.as_mut_slice(),
    );
}

/// The forward pass of `n` columns of `x` (`d_0 × n`, flat), each layer's output into `acts`.
fn forward(
    layers: &[Layer],
    act: Activation,
    x: &[f64],
    n: usize,
    acts: &mut [Vec<f64>],
    first: &mut FirstLayerScratch,
) {
    let last = layers.len() - 1;
    for (l, layer) in layers.iter().enumerate() {
        let (rows, cols) = layer.weights.shape();
        let (done, here) = acts.split_at_mut(l);
        let z = &mut here[0][..rows * n];
        if l == 0 {
            first_layer(&layer.weights, &x[..cols * n], n, z, first);
        } else {
            product(&layer.weights, &done[l - 1][..cols * n], n, z);
        }
        add_bias(z, layer.bias.as_slice());
        if l < last {
            act.apply_in_place(z);
        }
    }
}
