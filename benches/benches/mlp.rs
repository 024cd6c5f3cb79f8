//! The hand-written MLP: one training step at batch 100, input width 180 (the N = 6 grid
//! belief), hidden [100, 50], and a batched forward pass over 10,000 rows; on dense rows and
//! on edge rows (the real input with a noise-free T_H: one factor of 5 features changes).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use infogive_learn::mlp::{Mlp, MlpConfig};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

fn mlp(c: &mut Criterion) {
    let width = 180;
    let cfg = MlpConfig::default();
    let mut net = Mlp::new(width, &cfg).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let x: Vec<f64> = (0..100 * width)
        .map(|_| rng.random::<f64>() - 0.5)
        .collect();
    let y: Vec<f64> = (0..100).map(|_| rng.random::<f64>()).collect();
    let mut g = c.benchmark_group("mlp");
    g.bench_function("train_step_b100_w180", |b| {
        b.iter(|| net.train_step(black_box(&x), &y))
    });
    let rows = 10_000;
    let big: Vec<f64> = (0..rows * width)
        .map(|_| rng.random::<f64>() - 0.5)
        .collect();
    let mut out = vec![0.0; rows];
    let mut scratch = infogive_learn::mlp::Scratch::default();
    g.throughput(Throughput::Elements(rows as u64));
    g.bench_function("forward_10000_w180", |b| {
        b.iter(|| net.predict_batch(black_box(&big), &mut out, &mut scratch))
    });
    let edge = |dense: &[f64], rows: usize| {
        let mut x = vec![0.0; rows * width];
        for r in 0..rows {
            let at = r * width + 5 * ((7 * r) % 36);
            x[at..at + 5].copy_from_slice(&dense[at..at + 5]);
        }
        x
    };
    let (edge_x, edge_big) = (edge(&x, 100), edge(&big, rows));
    g.throughput(Throughput::Elements(100));
    g.bench_function("train_step_b100_w180_edge_rows", |b| {
        b.iter(|| net.train_step(black_box(&edge_x), &y))
    });
    g.throughput(Throughput::Elements(rows as u64));
    g.bench_function("forward_10000_w180_edge_rows", |b| {
        b.iter(|| net.predict_batch(black_box(&edge_big), &mut out, &mut scratch))
    });
    g.finish();
}

criterion_group!(benches, mlp);
criterion_main!(benches);
