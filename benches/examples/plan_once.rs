//! Plans one grid-sweep instance many times (for profilers): `plan_once N M REPS`.
use infogive_benches::grid_sweep;
use infogive_core::planner::{InfoPlanner, PlanMode};
use infogive_core::prelude::*;

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("number"))
        .collect();
    let (n, m, reps) = (
        args.first().copied().unwrap_or(6),
        args.get(1).copied().unwrap_or(5),
        args.get(2).copied().unwrap_or(20),
    );
    let inst = grid_sweep(n, m, 7);
    let score = inst.score(GainFn::Identity);
    let forward = SymmetricNoise::new(0.0).unwrap();
    let problem = inst.problem(&forward, &score, usize::MAX);
    let beam = args.get(3).copied().unwrap_or(PlanMode::DEFAULT_BEAM_WIDTH);
    let mut planner = InfoPlanner::new(PlanMode::Pruned { beam_width: beam });
    let mut times = Vec::new();
    // Plan from inside the pool, as the CLI and the benches do.
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    for _ in 0..reps {
        let plan = pool.install(|| planner.plan(&problem)).unwrap();
        times.push(plan.stats.runtime_s);
    }
    times.sort_by(f64::total_cmp);
    println!("median {:.2} ms", times[times.len() / 2] * 1e3);
}
