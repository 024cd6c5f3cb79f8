//! After warm-up, a training step and a batched prediction allocate nothing (counted by
//! dhat's heap profiler, which this test binary installs as its global allocator).

use infogive_learn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[global_allocator]
static ALLOC: dhat::Alloc = dhat::Alloc;

fn blocks() -> u64 {
    dhat::HeapStats::get().total_blocks
}

#[test]
fn training_steps_and_predictions_allocate_nothing_after_warm_up() {
    let _profiler = dhat::Profiler::builder().testing().build();
    let (width, batch) = (180, 100);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let dense: Vec<f64> = (0..width * batch)
        .map(|_| rng.random_range(-0.3..0.3))
        .collect();
    // Edge rows: one factor of 5 features changes, as the planner's and learner's rows do.
    let mut edges = vec![0.0; width * batch];
    for r in 0..batch {
        let at = r * width + 5 * (r % 36);
        edges[at..at + 5].copy_from_slice(&dense[at..at + 5]);
    }
    let targets: Vec<f64> = (0..batch).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut mlp = Mlp::new(width, &MlpConfig::default()).unwrap();
    let mut scratch = Scratch::default();
    let mut out = vec![0.0; batch];
    // Warm-up: every path once.
    mlp.train_step(&dense, &targets);
    mlp.train_step(&edges, &targets);
    mlp.predict_batch(&dense, &mut out, &mut scratch);
    mlp.predict_batch(&edges, &mut out, &mut scratch);

    let before = blocks();
    for _ in 0..3 {
        mlp.train_step(&dense, &targets);
        mlp.train_step(&edges, &targets);
        // A smaller batch fits the buffers too.
        mlp.train_step(&edges[..width * 7], &targets[..7]);
    }
    assert_eq!(blocks() - before, 0, "training steps allocated");

    let before = blocks();
    for _ in 0..3 {
        mlp.predict_batch(&dense, &mut out, &mut scratch);
        mlp.predict_batch(&edges, &mut out, &mut scratch);
        mlp.predict_batch(&edges[..width * 3], &mut out[..3], &mut scratch);
    }
    assert_eq!(blocks() - before, 0, "predictions allocated");
}
