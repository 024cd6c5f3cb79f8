//! Planner benchmarks: weighted entropy and the human update by factor size, and the
//! information planner on grid-sweep instances (N ∈ {4, 6, 10}), pruned and exact, on 1 and
//! 2 threads. Criterion reports edges scored per second as the throughput.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use infogive_benches::grid_sweep;
use infogive_core::planner::{InfoPlanner, PlanMode, PlanProblem};
use infogive_core::prelude::*;
use std::hint::black_box;

fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
}

fn math(c: &mut Criterion) {
    let mut g = c.benchmark_group("math");
    for size in [2usize, 5, 20, 100] {
        let p: Vec<f64> = (0..size).map(|i| (i + 1) as f64).collect();
        let s: f64 = p.iter().sum();
        let b = FactoredBelief::from_factors(&[p.iter().map(|x| x / s).collect()], "b").unwrap();
        let w = Weights::new(&[vec![2.0; size]], None).unwrap();
        g.throughput(Throughput::Elements(size as u64));
        g.bench_with_input(
            BenchmarkId::new("weighted_entropy", size),
            &size,
            |bch, _| bch.iter(|| weighted_entropy(black_box(&b), &w)),
        );
        let t = SymmetricNoise::new(0.01).unwrap();
        let info = Information::is_not_value(0, 0, size, "NotAt");
        g.bench_with_input(BenchmarkId::new("human_update", size), &size, |bch, _| {
            bch.iter(|| human_update(&t, black_box(&b), Some((&info, 0.9))))
        });
    }
    g.finish();
}

/// Benchmarks one problem in one mode on 1 and 2 threads; the throughput is edges scored.
fn on_threads(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    problem: &PlanProblem<'_>,
    mode: PlanMode,
) {
    let edges = InfoPlanner::new(mode).plan(problem).unwrap().stats.edges;
    g.throughput(Throughput::Elements(edges));
    for threads in [1, 2] {
        let p = pool(threads);
        let mut planner = InfoPlanner::new(mode);
        g.bench_function(BenchmarkId::new(name, format!("{threads}t")), |b| {
            b.iter(|| p.install(|| planner.plan(black_box(problem)).unwrap()))
        });
    }
}

fn planner(c: &mut Criterion) {
    let mut g = c.benchmark_group("planner");
    g.sample_size(10);
    let forward = SymmetricNoise::new(0.0).unwrap();
    for (n, m) in [(4, 1), (6, 5), (10, 5)] {
        let inst = grid_sweep(n, m, 7);
        let score = inst.score(GainFn::Identity);
        let problem = inst.problem(&forward, &score, usize::MAX);
        on_threads(
            &mut g,
            &format!("pruned_N{n}_M{m}"),
            &problem,
            PlanMode::default(),
        );
    }
    // Wide layers: a wide beam on the N = 6 and N = 10 sweeps (the layers grow as the sweep
    // goes on: 4k edges at step 20, 19k at step 120 and 26k at step 170 for N = 6; 46k at
    // step 300 and 74k at step 480 for N = 10), and exact search on the first cells of the
    // N = 4 sweep.
    for n in [6, 10] {
        let inst = grid_sweep(n, 5, 7);
        let score = inst.score(GainFn::Identity);
        let problem = inst.problem(&forward, &score, usize::MAX);
        on_threads(
            &mut g,
            &format!("beam256_N{n}_M5"),
            &problem,
            PlanMode::Pruned { beam_width: 256 },
        );
    }
    // The layers the two-core target is about (≥ 10k edges) alone: the N = 6 sweep's τ from
    // step 100 on, planned from the uniform human belief. Its first layer scores 86 edges and
    // its second 7.6k; the other 73 score 22k–29k each.
    let inst = grid_sweep(6, 5, 7);
    let score = inst.score(GainFn::Identity);
    let mut problem = inst.problem(&forward, &score, usize::MAX);
    problem.trajectory = &problem.trajectory[100..];
    on_threads(
        &mut g,
        "beam256_N6_M5_from100",
        &problem,
        PlanMode::Pruned { beam_width: 256 },
    );
    let inst = grid_sweep(4, 1, 7);
    let score = inst.score(GainFn::Square);
    let problem = inst.problem(&forward, &score, 9);
    on_threads(
        &mut g,
        "exact_N4_first9",
        &problem,
        PlanMode::Exact {
            max_nodes: 2_000_000,
        },
    );
    g.finish();
}

criterion_group!(benches, math, planner);
criterion_main!(benches);
