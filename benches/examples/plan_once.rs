//! Plans one grid-sweep instance many times (for profilers and for checking that a planner
//! change keeps plans bit for bit): `plan_once N M REPS [BEAM] [exact_steps] [f]`.
//! BEAM 0 means exact search over the first `exact_steps` steps; f is identity, square or log.
use infogive_benches::grid_sweep;
use infogive_core::planner::{InfoPlanner, PlanMode};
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
    let problem = inst.problem(&forward, &score, steps);
    let mode = if beam == 0 {
        PlanMode::Exact {
            max_nodes: 4_000_000,
        }
    } else {
        PlanMode::Pruned { beam_width: beam }
    };
    let mut planner = InfoPlanner::new(mode);
    let mut times = Vec::new();
    let mut digest = 0u64;
    // Plan from inside the pool, as the CLI and the benches do.
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    for _ in 0..reps {
        let plan = pool.install(|| planner.plan(&problem)).unwrap();
        times.push(plan.stats.runtime_s);
        if std::env::var("STATS").is_ok() {
            eprintln!("{:?}", plan.stats);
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
