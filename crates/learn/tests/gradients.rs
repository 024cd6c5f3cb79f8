//! Back-propagation against central finite differences of the objective, in f64.

use infogive_learn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Largest |analytic − numeric| / max(|analytic| + |numeric|, 1e−6) over all parameters.
///
/// Widths and batch sizes are chosen on both sides of 5: nalgebra multiplies matrices
/// with a side of at most 5 by its own loops and larger ones with `matrixmultiply`.
fn worst_relative_error(
    act: Activation,
    (width, n): (usize, usize),
    hidden: Vec<usize>,
    l2: f64,
    seed: u64,
) -> f64 {
    worst_relative_error_with(act, (width, n), hidden, l2, seed, |_, _| true)
}

/// As [`worst_relative_error`], keeping input feature j of row i only where `keep(i, j)`
/// (the others are 0), so that sparse rows take the sparse first layer.
fn worst_relative_error_with(
    act: Activation,
    (width, n): (usize, usize),
    hidden: Vec<usize>,
    l2: f64,
    seed: u64,
    keep: impl Fn(usize, usize) -> bool,
) -> f64 {
    let config = MlpConfig {
        hidden,
        activation: act,
        l2,
        seed,
        ..MlpConfig::default()
    };
    let mut mlp = Mlp::new(width, &config).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 100);
    // Random biases too, so every parameter matters and relu units sit away from 0.
    let mut p = mlp.params_flat();
    p.iter_mut().for_each(|x| *x += rng.random_range(-0.5..0.5));
    mlp.set_params_flat(&p);
    let x: Vec<f64> = (0..width * n)
        .map(|k| {
            let v = rng.random_range(-1.0..1.0);
            if keep(k / width, k % width) { v } else { 0.0 }
        })
        .collect();
    let y: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();

    mlp.gradient(&x, &y);
    let analytic = mlp.gradient_flat();
    let mut scratch = Scratch::default();
    let h = 1e-5;
    let mut probe = mlp.clone();
    let mut worst = 0.0f64;
    for (i, &a) in analytic.iter().enumerate() {
        let mut q = p.clone();
        q[i] = p[i] + h;
        probe.set_params_flat(&q);
        let up = probe.objective(&x, &y, &mut scratch);
        q[i] = p[i] - h;
        probe.set_params_flat(&q);
        let down = probe.objective(&x, &y, &mut scratch);
        let numeric = (up - down) / (2.0 * h);
        let err = (a - numeric).abs() / (a.abs() + numeric.abs()).max(1e-6);
        worst = worst.max(err);
    }
    eprintln!(
        "{} {hidden:?}, width {width}, batch {n}: {worst:e}",
        act.name(),
        hidden = config.hidden
    );
    worst
}

#[test]
fn sigmoid_gradients_match_finite_differences() {
    let e = worst_relative_error(Activation::Sigmoid, (5, 7), vec![4, 3], 0.01, 1);
    assert!(e < 1e-5, "worst relative error {e:e}");
}

#[test]
fn tanh_gradients_match_finite_differences() {
    let e = worst_relative_error(Activation::Tanh, (5, 7), vec![4, 3], 0.01, 2);
    assert!(e < 1e-5, "worst relative error {e:e}");
}

#[test]
fn relu_gradients_match_finite_differences() {
    // A kink within h of a pre-activation would break the comparison; with these random
    // inputs none is (the seed is fixed).
    let e = worst_relative_error(Activation::Relu, (5, 7), vec![4, 3], 0.01, 3);
    assert!(e < 1e-5, "worst relative error {e:e}");
}

#[test]
fn deeper_and_linear_networks() {
    let e = worst_relative_error(Activation::Sigmoid, (5, 7), vec![6, 5, 4], 0.0, 4);
    assert!(e < 1e-5, "three hidden layers: {e:e}");
    let e = worst_relative_error(Activation::Sigmoid, (5, 3), vec![], 0.01, 5);
    assert!(e < 1e-5, "no hidden layer: {e:e}");
}

#[test]
fn gradients_of_wider_layers() {
    // Every product large enough for matrixmultiply (except the 1-wide output layer).
    let e = worst_relative_error(Activation::Sigmoid, (9, 12), vec![8, 7], 0.01, 6);
    assert!(e < 1e-5, "sigmoid: {e:e}");
    let e = worst_relative_error(Activation::Tanh, (9, 12), vec![8, 7], 0.01, 7);
    assert!(e < 1e-5, "tanh: {e:e}");
}

#[test]
fn a_step_moves_against_the_gradient() {
    let config = MlpConfig {
        hidden: vec![4, 3],
        learning_rate: 0.05,
        l2: 0.01,
        ..MlpConfig::default()
    };
    let mut mlp = Mlp::new(3, &config).unwrap();
    let x = [0.1, -0.2, 0.3, 0.5, 0.0, -0.4];
    let y = [1.0, -1.0];
    let before = mlp.params_flat();
    let mse_grad = mlp.gradient(&x, &y);
    let grad = mlp.gradient_flat();
    let mse_step = mlp.train_step(&x, &y);
    assert_eq!(mse_grad, mse_step);
    for ((a, b), g) in mlp.params_flat().iter().zip(&before).zip(&grad) {
        assert_eq!(*a, b - 0.05 * g);
    }
    let mut s = Scratch::default();
    let mut again = mlp.clone();
    again.set_params_flat(&before);
    assert!(mlp.objective(&x, &y, &mut s) < again.objective(&x, &y, &mut s));
}

#[test]
fn gradients_through_the_sparse_first_layer() {
    // Two features of 12 per row, as an edge that changes one factor: every row and the
    // batch take the sparse paths.
    let one_factor = |i: usize, j: usize| j / 2 == i % 6;
    let e = worst_relative_error_with(
        Activation::Sigmoid,
        (12, 9),
        vec![8, 7],
        0.01,
        8,
        one_factor,
    );
    assert!(e < 1e-5, "sparse: {e:e}");
    // Dense and sparse rows mixed, the batch dense enough for the dense gradient.
    let mixed = |i: usize, j: usize| i.is_multiple_of(3) || j == i % 12;
    let e = worst_relative_error_with(Activation::Tanh, (12, 9), vec![8, 7], 0.01, 9, mixed);
    assert!(e < 1e-5, "mixed: {e:e}");
    // One dense row among sparse ones, the batch sparse as a whole (59 of 800 features):
    // the sparse weight gradient visits the dense row's features itself.
    let one_dense = |i: usize, j: usize| i == 4 || j == (3 * i) % 40;
    let e = worst_relative_error_with(
        Activation::Sigmoid,
        (40, 20),
        vec![8, 7],
        0.01,
        10,
        one_dense,
    );
    assert!(e < 1e-5, "one dense row: {e:e}");
}
