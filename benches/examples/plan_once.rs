//! Plans one grid-sweep instance many times (for profilers and for checking that a planner
//! change keeps plans bit for bit): `plan_once N M REPS [BEAM] [exact_steps] [f]`.
//! BEAM 0 means exact search over the first `exact_steps` steps; f is identity, square or log.
//! With `ALTERNATE=1` it plans on a one-thread and a two-thread pool in turn, REPS times each,
//! and prints both medians and the median of the paired ratios: on a noisy machine, pairs
//! taken a few milliseconds apart see the same conditions. `FROM=k` plans τ from step k on
//! (from the uniform human belief), as the `_from100` bench does.
use infogive_benches::grid_sweep;
use infogive_core::planner::{InfoPlanner, PlanMode, PlanProblem};
use infogive_core::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, default: usize| {
        args.get(i)
            .map(|a| a.parse().expect("number"))
            .unwrap_or(default)
    };
    let (n, m, reps) = (num(0, 6), num(1, 5), num(2, 20));
    let beam = num(3, PlanMode::DEFAULT_BEAM_WIDTH);
    let steps = num(4, usize::MAX);
    let f = match args.get(5).map(String::as_str) {
        Some("square") => GainFn::Square,
        Some("log") => GainFn::Log,
        _ => GainFn::Identity,
    };
    let inst = grid_sweep(n, m, 7);
    let score = inst.score(f);
    let forward = SymmetricNoise::new(0.0).unwrap();
    let mut problem = inst.problem(&forward, &score, steps);
    if let Ok(from) = std::env::var("FROM") {
        let from: usize = from.parse().expect("FROM is a step");
        problem.trajectory = &problem.trajectory[from.min(problem.trajectory.len())..];
    }
    let mode = if beam == 0 {
        PlanMode::Exact {
            max_nodes: 4_000_000,
        }
    } else {
        PlanMode::Pruned { beam_width: beam }
    };
    if std::env::var("ALTERNATE").is_ok() {
        alternate(&problem, mode, reps);
        return;
    }
    let mut planner = InfoPlanner::new(mode);
    let mut times = Vec::new();
    let mut digest = 0u64;
    // Plan from inside the pool, as the CLI and the benches do.
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    for _ in 0..reps {
        let plan = pool.install(|| planner.plan(&problem)).unwrap();
        times.push(plan.stats.runtime_s);
        if std::env::var("STATS").is_ok() {
            eprintln!("{:?} score {}", plan.stats, plan.score);
        }
        digest = plan.score.to_bits();
        for i in &plan.infos {
            digest = digest.rotate_left(7) ^ i.map_or(u64::MAX, |j| j as u64);
        }
        digest ^= plan.stats.nodes ^ (plan.stats.merged << 20) ^ (plan.stats.pruned << 40);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "median {:.2} ms  plan digest {digest:016x}",
        times[times.len() / 2] * 1e3
    );
}

fn alternate(problem: &PlanProblem<'_>, mode: PlanMode, reps: usize) {
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap()
        })
        .collect();
    let mut planners = [InfoPlanner::new(mode), InfoPlanner::new(mode)];
    let mut times = [Vec::new(), Vec::new()];
    let mut ratios = Vec::new();
    for rep in 0..reps + 1 {
        let mut pair = [0.0; 2];
        for (k, (pool, planner)) in pools.iter().zip(&mut planners).enumerate() {
            let plan = pool.install(|| planner.plan(problem)).unwrap();
            pair[k] = plan.stats.runtime_s;
        }
        // The first pair warms the buffers.
        if rep > 0 {
            times[0].push(pair[0]);
            times[1].push(pair[1]);
            ratios.push(pair[0] / pair[1]);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (one, two) = (median(&mut times[0]) * 1e3, median(&mut times[1]) * 1e3);
    println!(
        "1 thread {one:.2} ms  2 threads {two:.2} ms  ratio of medians {:.3}  median paired ratio {:.3}",
        one / two,
        median(&mut ratios)
    );
}
