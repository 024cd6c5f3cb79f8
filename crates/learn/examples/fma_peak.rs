//! This machine's ceiling for f64 arithmetic: independent chains of fused multiply-adds that
//! never touch memory, on one thread and then on two. No matrix product, sigmoid or network
//! can run faster; `docs/PERFORMANCE.md` compares the MLP targets with these figures.
//!
//! ```sh
//! cargo run --release -p infogive-learn --example fma_peak
//! ```

use std::hint::black_box;
use std::time::Instant;

/// Independent accumulators of 8 lanes: enough to cover the FMA latency on both FMA ports.
const CHAINS: usize = 16;
const LANES: usize = 8;
const ITERATIONS: u64 = 100_000_000;

#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2+fma"))]
fn fma_chains(iterations: u64, a: f64, b: f64) -> f64 {
    let mut acc = [0.0f64; CHAINS * LANES];
    for _ in 0..iterations {
        for x in acc.iter_mut() {
            *x = x.mul_add(a, b);
        }
    }
    acc.iter().sum()
}

/// GFLOP/s of `threads` threads each running the chains.
fn measure(threads: usize) -> f64 {
    let started = Instant::now();
    let checksum: f64 = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|_| s.spawn(|| fma_chains(ITERATIONS, black_box(0.999_999), black_box(1e-7))))
            .collect();
        handles.into_iter().map(|h| h.join().expect("worker")).sum()
    });
    black_box(checksum);
    let flops = (threads as u64 * ITERATIONS * (CHAINS * LANES) as u64 * 2) as f64;
    flops / started.elapsed().as_secs_f64() / 1e9
}

fn main() {
    for threads in [1, 2] {
        let mut runs: Vec<f64> = (0..5).map(|_| measure(threads)).collect();
        runs.sort_by(f64::total_cmp);
        println!(
            "f64 FMA peak, {threads} thread(s): median {:.1} GFLOP/s (min {:.1}, max {:.1})",
            runs[2], runs[0], runs[4]
        );
    }
}
