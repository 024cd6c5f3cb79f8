//! Whole episodes: the gridworld at Table 1's largest size (N = 6, M = 5) and past the paper
//! (N = 20, M = 20), and the zones domain at N = 10, M = 10 (physics, queries, filter and
//! planning included). Planning time per episode is printed once per instance.
//!
//! The `planning` group times only what Table 1's runtime column counts: each iteration
//! runs a fixed batch of seeds (the same seeds `zones_episodes` uses) and reports the mean
//! planning time per episode of the batch (`EpisodeSummary::plan_runtime_s`, the acting
//! plan, τ_{B_A} and the information plan of every replan), so its median is the per-episode
//! figure Table 1 (right)'s speed target is stated in.

use criterion::{Criterion, criterion_group, criterion_main};
use infogive_core::prelude::*;
use infogive_sim::gridworld::{GridConfig, GridDomain};
use infogive_sim::zones::{ZonesConfig, ZonesDomain};
use std::hint::black_box;
use std::time::Duration;

/// Runs one episode of `d` with the paper's score (gain function `f`) and per-value weights
/// `w`, the planner knowing R_H.
fn known_score_episode<D: Domain>(d: &mut D, w: &[f64], f: GainFn) -> EpisodeSummary {
    let sizes: Vec<usize> = d.factors().iter().map(|f| f.values.len()).collect();
    let start = FactoredBelief::uniform(Layout::new(&sizes).unwrap());
    let forward = SymmetricNoise::new(0.0).unwrap();
    let score = EntropyScore::new(
        Weights::repeated(w, sizes.len()).unwrap(),
        ScoreParams {
            f,
            ..ScoreParams::default()
        },
    )
    .unwrap();
    let human = Human {
        forward: &forward,
        score: &score,
        start: &start,
    };
    run_episode(
        d,
        &human,
        &mut KnownScore(&score),
        &EpisodeConfig::default(),
        &mut NoObserver,
    )
    .unwrap()
}

fn grid_episode(n: usize, m: usize, seed: u64) -> EpisodeSummary {
    let mut d = GridDomain::new(GridConfig::new(n, m), seed).unwrap();
    known_score_episode(&mut d, &[100.0, 10.0, 1.0, 1.0, 0.0], GainFn::Identity)
}

fn zones_episode(n: usize, m: usize, seed: u64, f: GainFn) -> EpisodeSummary {
    let cfg = ZonesConfig {
        n_zones: n,
        n_objects: m,
        ..ZonesConfig::default()
    };
    let mut d = ZonesDomain::new(cfg, seed).unwrap();
    let w: Vec<f64> = (0..n)
        .map(|z| [100.0, 50.0, 10.0, 10.0, 1.0][z % 5])
        .collect();
    known_score_episode(&mut d, &w, f)
}

/// Episodes run inside a rayon pool, as `infogive run` runs them (a planner called from
/// outside any pool would hand every parallel layer to the pool and wait).
fn pool() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
}

fn episodes(c: &mut Criterion) {
    let pool = pool();
    let mut g = c.benchmark_group("episode");
    g.sample_size(20);
    for (n, m) in [(4, 1), (6, 5)] {
        let s = pool.install(|| grid_episode(n, m, 1));
        eprintln!(
            "grid N={n} M={m} seed 1: {} steps, {} plans, planning {:.2} ms",
            s.steps,
            s.plans,
            s.plan_runtime_s * 1e3
        );
        g.bench_function(format!("grid_N{n}_M{m}"), |b| {
            b.iter(|| pool.install(|| grid_episode(black_box(n), m, 1)))
        });
    }
    let s = pool.install(|| zones_episode(10, 10, 1, GainFn::Identity));
    eprintln!(
        "zones N=10 M=10 seed 1: {} steps, {} plans, planning {:.2} ms",
        s.steps,
        s.plans,
        s.plan_runtime_s * 1e3
    );
    g.bench_function("zones_N10_M10", |b| {
        b.iter(|| pool.install(|| zones_episode(black_box(10), 10, 1, GainFn::Identity)))
    });
    g.finish();
    let mut g = c.benchmark_group("scale");
    g.sample_size(10);
    let s = pool.install(|| grid_episode(20, 20, 1));
    eprintln!(
        "grid N=20 M=20 seed 1: {} steps, {} plans, planning {:.1} ms",
        s.steps,
        s.plans,
        s.plan_runtime_s * 1e3
    );
    g.bench_function("grid_N20_M20", |b| {
        b.iter(|| pool.install(|| grid_episode(black_box(20), 20, 1)))
    });
    g.finish();
}

/// Mean planning time per episode over the seeds 1000, 1001, … of `batch` zones episodes.
fn zones_planning_per_episode(n: usize, m: usize, batch: u64, f: GainFn) -> Duration {
    let planning: f64 = (1000..1000 + batch)
        .map(|seed| zones_episode(n, m, seed, f).plan_runtime_s)
        .sum();
    Duration::from_secs_f64(planning / batch as f64)
}

fn planning(c: &mut Criterion) {
    let pool = pool();
    let mut g = c.benchmark_group("planning");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(4));
    g.warm_up_time(Duration::from_millis(500));
    // Table 1 (right)'s rows, in its order.
    for (f, name) in [
        (GainFn::Identity, "id"),
        (GainFn::Square, "sq"),
        (GainFn::Log, "log"),
    ] {
        for (n, m, batch) in [(5, 5, 20), (5, 10, 20), (10, 10, 5)] {
            g.bench_function(format!("zones_N{n}_M{m}_{name}"), |b| {
                b.iter_custom(|iters| {
                    (0..iters)
                        .map(|_| {
                            pool.install(|| zones_planning_per_episode(black_box(n), m, batch, f))
                        })
                        .sum()
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, episodes, planning);
criterion_main!(benches);
