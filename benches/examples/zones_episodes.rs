//! Runs zones episodes as a Table 1 (right) row does (for profilers and for checking that an
//! agent change keeps episodes the same): `zones_episodes N M TRIALS [f] [BEAM]`.
//! Prints the mean and median planning time per episode, steps and plans, and a digest of
//! every episode's summary. SEED=s runs one seed, TRACE=1 prints the episode, INFO_HORIZON=h
//! sets the information window, STEP_CAP=k stops each episode after k steps (`STEP_CAP=1`
//! leaves only the start plan, for profiling it).
use infogive_core::observer::{PlanRecord, StepRecord};
use infogive_core::planner::PlanMode;
use infogive_core::prelude::*;
use infogive_sim::zones::{ZonesConfig, ZonesDomain};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, default: usize| {
        args.get(i)
            .map(|a| a.parse().expect("number"))
            .unwrap_or(default)
    };
    let (n, m, trials) = (num(0, 5), num(1, 5), num(2, 40));
    let f = match args.get(3).map(String::as_str) {
        Some("square") => GainFn::Square,
        Some("log") => GainFn::Log,
        _ => GainFn::Identity,
    };
    let beam = num(4, 16);
    let w: Vec<f64> = (0..n)
        .map(|z| [100.0, 50.0, 10.0, 10.0, 1.0][z % 5])
        .collect();
    let start = FactoredBelief::uniform(Layout::uniform(m, n).unwrap());
    let forward = SymmetricNoise::new(0.0).unwrap();
    let score = EntropyScore::new(
        Weights::repeated(&w, m).unwrap(),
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
    let config = EpisodeConfig {
        step_cap: std::env::var("STEP_CAP")
            .map_or(3000, |k| k.parse().expect("STEP_CAP is a number")),
        mode: PlanMode::Pruned { beam_width: beam },
        info_horizon: std::env::var("INFO_HORIZON")
            .map_or(EpisodeConfig::DEFAULT_INFO_HORIZON, |h| {
                h.parse().expect("INFO_HORIZON is a number")
            }),
        ..EpisodeConfig::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (mut times, mut steps, mut plans, mut capped) = (Vec::new(), 0, 0, 0);
    let (mut digest, mut total_score) = (0u64, 0.0);
    // SEED=s runs that one seed (as `infogive run` names it in episodes.csv); TRACE=1 prints
    // every step's action and every replan.
    let seeds: Vec<u64> = match std::env::var("SEED") {
        Ok(s) => vec![s.parse().expect("SEED is a u64")],
        Err(_) => (0..trials as u64).map(|t| 1000 + t).collect(),
    };
    let trace = std::env::var("TRACE").is_ok();
    let trials = seeds.len();
    let mut observer = Trace {
        print: trace,
        ..Trace::default()
    };
    for seed in seeds {
        let cfg = ZonesConfig {
            n_zones: n,
            n_objects: m,
            ..ZonesConfig::default()
        };
        let mut d = ZonesDomain::new(cfg, seed).unwrap();
        let s = pool
            .install(|| {
                let observer = &mut observer;
                run_episode(&mut d, &human, &mut KnownScore(&score), &config, observer)
            })
            .unwrap();
        if !s.terminated && trace {
            let scene = d.scene();
            for o in 0..m {
                if let Some(pos) = d.world().object_position(o) {
                    let seen_from: Vec<usize> = (0..scene.n_poses())
                        .filter(|&p| d.world().visible_objects(scene, p).contains(&o))
                        .collect();
                    for p in 0..scene.n_poses() {
                        if scene.view.contains(&scene.poses[p], pos) {
                            let depth = std::sync::Arc::new(d.world().depth_image(scene, p));
                            let obs = infogive_sim::zones::DetectObservation {
                                seen: Vec::new(),
                                depth: Some(depth),
                            };
                            println!(
                                "  pose {p}: in view cone; agent's test says seen empty: {}",
                                d.seen_empty(p, &obs, pos)
                            );
                        }
                    }
                    println!(
                        "unrecovered O{}: at {pos:?}, zone {:?}, visible from poses {seen_from:?}",
                        o + 1,
                        scene.zone_of(pos[0], pos[1], 0.0),
                    );
                }
            }
        }
        times.push(s.plan_runtime_s);
        steps += s.steps;
        plans += s.plans;
        capped += usize::from(!s.terminated);
        total_score += s.human_score;
        digest = digest.rotate_left(9)
            ^ s.human_score.to_bits()
            ^ (s.steps as u64) << 32
            ^ s.infos_given as u64;
    }
    let k = trials as f64;
    let mean = times.iter().sum::<f64>() / k;
    times.sort_by(f64::total_cmp);
    let plans_f = plans as f64;
    println!(
        "per replan: {:.3} ms, of which DAG search {:.3} ms ({:.0} edges)",
        observer.replan_s / plans_f * 1e3,
        observer.search_s / plans_f * 1e3,
        observer.edges as f64 / plans_f
    );
    println!(
        "N={n} M={m} {f:?}: planning mean {:.3} ms median {:.3} ms per episode; {:.1} steps, \
         {:.2} plans, score {:.1}, {capped} capped; digest {digest:016x}",
        mean * 1e3,
        times[times.len() / 2] * 1e3,
        steps as f64 / k,
        plans as f64 / k,
        total_score / k,
    );
}

/// Prints steps and replans when on; sums the replans' time and their DAG search's.
#[derive(Default)]
struct Trace {
    print: bool,
    replan_s: f64,
    search_s: f64,
    edges: u64,
}

impl Observer for Trace {
    fn plan(&mut self, r: &PlanRecord<'_>) {
        self.replan_s += r.runtime_s;
        self.search_s += r.stats.runtime_s;
        self.edges += r.stats.edges;
        if self.print {
            println!(
                "  t={} replan ({}): {} steps of τ, {:?}, plan {:.3} ms",
                r.t,
                r.reason,
                r.agent_belief_trajectory.len(),
                r.stats,
                r.runtime_s * 1e3
            );
        }
    }
    fn step(&mut self, r: &StepRecord<'_>) {
        if self.print {
            println!("t={} {} reward {}", r.t, r.action, r.env_reward);
            if std::env::var("TRACE_FACTOR").is_ok() {
                let k: usize = std::env::var("TRACE_FACTOR").unwrap().parse().unwrap();
                println!("    B_A factor {k}: {:.3?}", r.agent_belief.factor(k));
            }
        }
    }
}
