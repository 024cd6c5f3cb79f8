//! The network learns the paper's true score R_H = f(S_w(B_H) − S_w(B_H')) from the
//! features of random belief pairs, with the paper's hyperparameters (hidden [100, 50],
//! sigmoid, learning rate 0.1, ℓ2 1e−7, batch 100), 15,000 steps on 4,000 noise-free
//! training pairs, scored on 1,000 held-out pairs (4 factors × 4 values, weights
//! {10, 5, 1, 1}, T_H with ε = 0.02, random At/NotAt informations).
//!
//! Bounds, as fractions of the held-out targets' standard deviation σ:
//! - smooth scores (no threshold): RMSE < 0.05 σ for f = identity (R² > 0.997; the gain
//!   is linear in the features) and < 0.1 σ for f = square (R² > 0.99);
//! - the paper's score with the threshold (gain < 1 scores −10): RMSE < 0.25 σ, and the
//!   prediction falls on the right side of the step (above or below −4.5, midway between
//!   −10 and the smallest allowed score 1) for at least 97% of pairs. The step is a
//!   discontinuity of size 11 that a smooth network must blur: mispredicting half of it on
//!   the ~1–2% of pairs whose gain lies near 1 alone costs ~0.1–0.15 σ.
//!
//! Measured when written (deterministic): 0.011 σ, 0.040 σ, 0.12 σ and 99.6%. Plain
//! gradient descent at rate 0.1 is not monotone on the square's larger targets (between
//! 0.005 σ and 0.05 σ at 8,000 to 20,000 steps), hence its looser bound.

mod common;

use common::*;
use infogive_core::prelude::*;
use infogive_learn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Fit {
    test_rmse: f64,
    test_std: f64,
    test_pred: Vec<f64>,
    test_y: Vec<f64>,
}

fn fit(params: ScoreParams, steps: usize, seed: u64) -> Fit {
    let (factors, values) = (4, 4);
    let weights = Weights::repeated(&[10.0, 5.0, 1.0, 1.0], factors).unwrap();
    let truth = EntropyScore::new(weights, params).unwrap();
    let spec = FeatureSpec::new(factors * values).unwrap();
    let (x, y) = dataset(&random_steps(seed, 4000, factors, values), &spec, &truth);
    let (tx, ty) = dataset(
        &random_steps(seed + 1, 1000, factors, values),
        &spec,
        &truth,
    );
    let mut mlp = Mlp::new(spec.width(), &MlpConfig::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 2);
    let w = spec.width();
    let (mut bx, mut by) = (vec![0.0; 100 * w], vec![0.0; 100]);
    for _ in 0..steps {
        for r in 0..100 {
            let i = rng.random_range(0..y.len());
            bx[r * w..(r + 1) * w].copy_from_slice(&x[i * w..(i + 1) * w]);
            by[r] = y[i];
        }
        mlp.train_step(&bx, &by);
    }
    let mut pred = vec![0.0; ty.len()];
    mlp.predict_batch(&tx, &mut pred, &mut Scratch::default());
    let (_, test_std) = mean_std(&ty);
    Fit {
        test_rmse: rmse(&pred, &ty),
        test_std,
        test_pred: pred,
        test_y: ty,
    }
}

#[test]
fn fits_the_unthresholded_gain() {
    // f = identity with the threshold out of reach: R_H is the weighted gain itself.
    let params = ScoreParams {
        threshold: -1e9,
        ..ScoreParams::default()
    };
    let r = fit(params, 15_000, 11);
    eprintln!(
        "identity, no threshold: held-out RMSE {:.4}, target std {:.4}",
        r.test_rmse, r.test_std
    );
    assert!(r.test_rmse < 0.05 * r.test_std);
}

#[test]
fn fits_the_papers_thresholded_score() {
    let r = fit(ScoreParams::default(), 15_000, 21);
    let agree = r
        .test_pred
        .iter()
        .zip(&r.test_y)
        .filter(|&(p, y)| (*p > -4.5) == (*y > -4.5))
        .count() as f64
        / r.test_y.len() as f64;
    eprintln!(
        "paper's score: held-out RMSE {:.4}, target std {:.4}, side agreement {agree:.4}",
        r.test_rmse, r.test_std
    );
    assert!(r.test_rmse < 0.25 * r.test_std);
    assert!(agree >= 0.97);
}

#[test]
fn fits_the_square() {
    let params = ScoreParams {
        f: GainFn::Square,
        threshold: -1e9,
        ..ScoreParams::default()
    };
    let r = fit(params, 15_000, 31);
    eprintln!(
        "square, no threshold: held-out RMSE {:.4}, target std {:.4}",
        r.test_rmse, r.test_std
    );
    assert!(r.test_rmse < 0.1 * r.test_std);
}
