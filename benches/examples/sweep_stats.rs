//! Prints the planner's statistics on the grid-sweep instances (a quick look, not a bench).
use infogive_benches::grid_sweep;
use infogive_core::planner::{InfoPlanner, PlanMode};
use infogive_core::prelude::*;

fn main() {
    let forward = SymmetricNoise::new(0.0).unwrap();
    for (n, m) in [(4, 1), (4, 5), (6, 5), (10, 5), (20, 20)] {
        let inst = grid_sweep(n, m, 7);
        for f in [GainFn::Identity, GainFn::Square, GainFn::Log] {
            let score = inst.score(f);
            let problem = inst.problem(&forward, &score, usize::MAX);
            let plan = InfoPlanner::new(PlanMode::default())
                .plan(&problem)
                .unwrap();
            let given = plan.infos.iter().filter(|i| i.is_some()).count();
            println!(
                "N={n} M={m} f={:?}: T={} score={:.1} given={given} nodes={} edges={} {:.2} ms, {:.1} M edges/s",
                f,
                inst.trajectory.len(),
                plan.score,
                plan.stats.nodes,
                plan.stats.edges,
                plan.stats.runtime_s * 1e3,
                plan.stats.edges as f64 / plan.stats.runtime_s / 1e6
            );
        }
    }
    let inst = grid_sweep(4, 1, 7);
    let score = inst.score(GainFn::Square);
    for len in [8, 10, 12, 14] {
        let problem = inst.problem(&forward, &score, len);
        match InfoPlanner::new(PlanMode::Exact {
            max_nodes: 2_000_000,
        })
        .plan(&problem)
        {
            Ok(plan) => println!(
                "exact first {len}: nodes={} edges={} merged={} {:.1} ms",
                plan.stats.nodes,
                plan.stats.edges,
                plan.stats.merged,
                plan.stats.runtime_s * 1e3
            ),
            Err(e) => println!("exact first {len}: {e}"),
        }
    }
}
