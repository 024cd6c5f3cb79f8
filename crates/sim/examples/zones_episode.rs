//! One zones episode (N zones, M objects) under the determinize-and-replan loop, timed.
//!
//! `cargo run --release -p infogive-sim --example zones_episode [N] [M] [SEED] [REPEATS]`
//! (defaults: N = 10, M = 10, seed 1, 10 repeats). The same seed gives the same episode every
//! repeat; the minimum and median wall-clock times are printed (the machine may be shared).

use infogive_core::domain::Domain;
use infogive_sim::zones::{ZonesAction, ZonesConfig, ZonesDomain};
use std::time::{Duration, Instant};

struct Stats {
    done: bool,
    steps: usize,
    replans: usize,
    env_return: f64,
    detects: usize,
    recovers: usize,
    failures: usize,
    settle_steps: usize,
    build: Duration,
    planning: Duration,
    total: Duration,
}

fn episode(config: &ZonesConfig, seed: u64, step_cap: usize) -> Stats {
    let t0 = Instant::now();
    let mut domain = ZonesDomain::new(config.clone(), seed).expect("valid config");
    let build = t0.elapsed();
    let mut belief = domain.initial_belief();
    let mut s = Stats {
        done: false,
        steps: 0,
        replans: 0,
        env_return: 0.0,
        detects: 0,
        recovers: 0,
        failures: 0,
        settle_steps: domain.world().settle_report().steps,
        build,
        planning: Duration::ZERO,
        total: Duration::ZERO,
    };
    while !domain.is_done() && s.steps < step_cap {
        let tp = Instant::now();
        let plan = domain.plan_actions(&belief);
        s.planning += tp.elapsed();
        s.replans += 1;
        for action in plan {
            let predicted = domain.predict(&belief, &action);
            let outcome = domain.execute(&action).expect("planned actions are valid");
            s.env_return += outcome.reward;
            match action {
                ZonesAction::Detect => s.detects += 1,
                ZonesAction::Recover => {
                    s.recovers += 1;
                    if outcome.reward < -50.0 {
                        s.failures += 1;
                    }
                }
                ZonesAction::Move(_) => {}
            }
            belief = domain.update(&belief, &action, &outcome.observation);
            s.steps += 1;
            if domain.violates(&predicted, &outcome.observation) || s.steps >= step_cap {
                break;
            }
        }
    }
    s.done = domain.is_done();
    s.total = t0.elapsed();
    s
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("arguments are numbers: N M SEED REPEATS"))
        .collect();
    let n_zones = args.first().copied().unwrap_or(10) as usize;
    let n_objects = args.get(1).copied().unwrap_or(10) as usize;
    let seed = args.get(2).copied().unwrap_or(1);
    let repeats = args.get(3).copied().unwrap_or(10).max(1) as usize;
    let config = ZonesConfig {
        n_zones,
        n_objects,
        ..ZonesConfig::default()
    };
    let runs: Vec<Stats> = (0..repeats).map(|_| episode(&config, seed, 2000)).collect();
    let s = &runs[0];
    println!(
        "zones N={n_zones} M={n_objects} seed={seed}: done={} steps={} replans={} return={} \
         detects={} recovers={} (failed {}), settled in {} physics steps",
        s.done, s.steps, s.replans, s.env_return, s.detects, s.recovers, s.failures, s.settle_steps
    );
    let mut totals: Vec<Duration> = runs.iter().map(|r| r.total).collect();
    totals.sort();
    let best = runs.iter().min_by_key(|r| r.total).expect("one run");
    println!(
        "whole episode (build, place, settle, plan, act, filter) over {repeats} runs: \
         min {:.2} ms, median {:.2} ms; fastest run: build {:.2} ms, planning {:.2} ms",
        ms(totals[0]),
        ms(totals[totals.len() / 2]),
        ms(best.build),
        ms(best.planning)
    );
}
