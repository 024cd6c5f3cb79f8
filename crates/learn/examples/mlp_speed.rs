//! Times the paper's network (input width 180, hidden [100, 50], sigmoid, f64):
//! (a) one training step on a batch of 100 rows, (b) a forward pass over 10,000 rows,
//! and prints the median of many repetitions, on two kinds of input: dense rows (every
//! feature random) and edge rows, the planner's and the learner's real input with a
//! noise-free T_H, where one factor (5 consecutive features of 180) changes and the rest
//! are 0. The same measurements in PyTorch are in `mlp_speed_pytorch.py` beside this file.
//!
//! ```sh
//! cargo run --release -p infogive-learn --example mlp_speed
//! ```

use infogive_learn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

const WIDTH: usize = 180;
const BATCH: usize = 100;
const ROWS: usize = 10_000;

/// Median wall time of `reps` calls of `f`, after `warmup` untimed calls, in seconds.
fn median_s(warmup: usize, reps: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..warmup {
        f();
    }
    let mut times: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[reps / 2]
}

fn main() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    // Inputs shaped like the features: small changes in p ln p.
    let mut uniform =
        |n: usize| -> Vec<f64> { (0..n).map(|_| rng.random_range(-0.3..0.3)).collect() };
    let x_train = uniform(BATCH * WIDTH);
    let y_train = uniform(BATCH);
    let x_pred = uniform(ROWS * WIDTH);
    let edge_train = edge_rows(&x_train, BATCH);
    let edge_pred = edge_rows(&x_pred, ROWS);

    let mut mlp = Mlp::new(WIDTH, &MlpConfig::default()).unwrap();
    let train = median_s(200, 2000, || {
        black_box(mlp.train_step(black_box(&x_train), black_box(&y_train)));
    });

    let mut out = vec![0.0; ROWS];
    let mut scratch = Scratch::default();
    let forward = median_s(5, 100, || {
        mlp.predict_batch(black_box(&x_pred), &mut out, &mut scratch);
        black_box(&out);
    });

    // The same forward pass on two threads (PyTorch's setting in the twin script): halves
    // of the rows, each thread with its own scratch. Predictions do not depend on how rows
    // are batched, so the output is identical.
    let mut scratches = [Scratch::default(), Scratch::default()];
    let mut out2 = vec![0.0; ROWS];
    let forward2 = median_s(5, 100, || {
        std::thread::scope(|s| {
            let half = ROWS / 2;
            let (o1, o2) = out2.split_at_mut(half);
            let (x1, x2) = x_pred.split_at(half * WIDTH);
            let [s1, s2] = &mut scratches;
            let mlp = &mlp;
            s.spawn(move || mlp.predict_batch(x1, o1, s1));
            s.spawn(move || mlp.predict_batch(x2, o2, s2));
        });
        black_box(&out2);
    });
    assert_eq!(out, out2);

    let edge_step = median_s(200, 2000, || {
        black_box(mlp.train_step(black_box(&edge_train), black_box(&y_train)));
    });
    let edge_forward = median_s(5, 100, || {
        mlp.predict_batch(black_box(&edge_pred), &mut out, &mut scratch);
        black_box(&out);
    });

    // The predictions themselves, so a speed change can be checked to keep them bit for bit.
    let mut dense_out = vec![0.0; ROWS];
    mlp.predict_batch(&x_pred, &mut dense_out, &mut scratch);
    let mut trained = Mlp::new(WIDTH, &MlpConfig::default()).unwrap();
    for _ in 0..20 {
        trained.train_step(&x_train, &y_train);
        trained.train_step(&edge_train, &y_train);
    }
    let mut trained_out = vec![0.0; ROWS];
    trained.predict_batch(&edge_pred, &mut trained_out, &mut scratch);

    println!("infogive-learn MLP, f64, width {WIDTH}, hidden [100, 50], sigmoid");
    println!(
        "prediction digest {:016x}",
        digest(dense_out.iter().chain(&out).chain(&trained_out))
    );
    println!(
        "train step, batch {BATCH}, 1 thread:   median {:>9.1} µs",
        train * 1e6
    );
    println!(
        "forward, {ROWS} rows, 1 thread:  median {:>9.1} µs",
        forward * 1e6
    );
    println!(
        "forward, {ROWS} rows, 2 threads: median {:>9.1} µs",
        forward2 * 1e6
    );
    println!(
        "edge rows: train step, batch {BATCH}, 1 thread: median {:>9.1} µs",
        edge_step * 1e6
    );
    println!(
        "edge rows: forward, {ROWS} rows, 1 thread:  median {:>9.1} µs",
        edge_forward * 1e6
    );
}

/// Edge rows: row r keeps the 5 features of factor (7 r mod 36) from `dense`, the rest 0.
fn edge_rows(dense: &[f64], rows: usize) -> Vec<f64> {
    let mut x = vec![0.0; rows * WIDTH];
    for r in 0..rows {
        let f = 5 * ((7 * r) % 36);
        let at = r * WIDTH + f;
        x[at..at + 5].copy_from_slice(&dense[at..at + 5]);
    }
    x
}

/// FNV-1a over the bits of the values.
fn digest<'a>(values: impl Iterator<Item = &'a f64>) -> u64 {
    values.fold(0xcbf2_9ce4_8422_2325, |h, v| {
        (h ^ v.to_bits()).wrapping_mul(0x0000_0100_0000_01b3)
    })
}
