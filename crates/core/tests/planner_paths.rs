//! One tester runs every planning path on the same random tiny problems and compares:
//! brute force = exact = parallel exact (1, 2, 8 threads) = exact through the generic
//! (batched) score path, and pruned reaches at least 99% of exact.

use infogive_core::planner::{InfoPlan, InfoPlanner, PlanMode, PlanProblem, brute_force};
use infogive_core::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The paper's score, but hiding its closed form so the planner takes the generic path.
struct Opaque(EntropyScore);

impl Score for Opaque {
    fn score(&self, input: &ScoreInput<'_>) -> f64 {
        self.0.score(input)
    }
    fn uses_history(&self) -> bool {
        self.0.uses_history()
    }
}

struct Instance {
    start: FactoredBelief,
    trajectory: Vec<FactoredBelief>,
    infos: InfoSpace,
    score: EntropyScore,
    forward: SymmetricNoise,
}

fn random_dist(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n)
        .map(|_| {
            if rng.random_bool(0.3) {
                0.0
            } else {
                rng.random::<f64>()
            }
        })
        .collect();
    if v.iter().sum::<f64>() == 0.0 {
        v[rng.random_range(0..n)] = 1.0;
    }
    let s: f64 = v.iter().sum();
    v.iter_mut().for_each(|x| *x /= s);
    v
}

/// Like [`instance`], but shaped like both of the paper's domains: the human and the agent
/// start uniform and τ_{B_A} comes from a Bayes-filter agent: a true state is drawn, and at each step the agent may observe one factor: a negative
/// observation rules a value out, a positive one reveals the factor's true value.
fn filtered_instance(seed: u64, max_t: usize) -> Instance {
    filtered_instance_sized(seed, max_t, 3)
}

/// [`filtered_instance`] with factors of 2 to `max_size` values.
fn filtered_instance_sized(seed: u64, max_t: usize, max_size: usize) -> Instance {
    let mut i = instance_sized(seed, max_t, max_size);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let layout = i.start.layout().clone();
    // Both beliefs start uniform, as in both of the paper's domains.
    i.start = FactoredBelief::uniform(layout.clone());
    let truth: Vec<usize> = (0..layout.num_factors())
        .map(|k| rng.random_range(0..layout.size(k)))
        .collect();
    let mut current: Vec<Vec<f64>> = (0..layout.num_factors())
        .map(|k| vec![1.0 / layout.size(k) as f64; layout.size(k)])
        .collect();
    for b in i.trajectory.iter_mut() {
        if rng.random_bool(0.7) {
            let k = rng.random_range(0..layout.num_factors());
            let v = rng.random_range(0..layout.size(k));
            if v == truth[k] {
                current[k]
                    .iter_mut()
                    .enumerate()
                    .for_each(|(u, p)| *p = if u == v { 1.0 } else { 0.0 });
            } else {
                current[k][v] = 0.0;
                let s: f64 = current[k].iter().sum();
                current[k].iter_mut().for_each(|p| *p /= s);
            }
        }
        *b = FactoredBelief::from_factors(&current, "agent").unwrap();
    }
    i
}

fn instance(seed: u64, max_t: usize) -> Instance {
    instance_sized(seed, max_t, 3)
}

/// [`instance`] with factors of 2 to `max_size` values.
fn instance_sized(seed: u64, max_t: usize, max_size: usize) -> Instance {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let factors = rng.random_range(1..=2);
    let sizes: Vec<usize> = (0..factors)
        .map(|_| rng.random_range(2..=max_size))
        .collect();
    let layout = Layout::new(&sizes).unwrap();
    let start = if rng.random_bool(0.5) {
        FactoredBelief::uniform(layout.clone())
    } else {
        let f: Vec<Vec<f64>> = sizes.iter().map(|&n| random_dist(&mut rng, n)).collect();
        FactoredBelief::from_factors(&f, "start").unwrap()
    };
    let t_len = rng.random_range(1..=max_t);
    // A trajectory that sharpens over time, like an agent that searches.
    let mut trajectory = Vec::new();
    let mut current: Vec<Vec<f64>> = sizes.iter().map(|&n| random_dist(&mut rng, n)).collect();
    for _ in 0..t_len {
        if rng.random_bool(0.5) {
            let k = rng.random_range(0..factors);
            current[k] = random_dist(&mut rng, sizes[k]);
        }
        trajectory.push(FactoredBelief::from_factors(&current, "agent").unwrap());
    }
    let palette = [0.5, 1.0, 5.0, 10.0];
    let w: Vec<Vec<f64>> = sizes
        .iter()
        .map(|&n| (0..n).map(|_| palette[rng.random_range(0..4)]).collect())
        .collect();
    let f = [GainFn::Identity, GainFn::Square, GainFn::Log][rng.random_range(0..3)];
    let params = ScoreParams {
        f,
        threshold: [0.1, 0.5, 1.0][rng.random_range(0..3)],
        repeat_penalty: if rng.random_bool(0.3) { 2.0 } else { 0.0 },
        ..ScoreParams::default()
    };
    let score = EntropyScore::new(Weights::new(&w, None).unwrap(), params).unwrap();
    let infos = InfoSpace::is_and_is_not(
        &layout,
        |k| (0..sizes[k]).collect(),
        |is, k, v| format!("{}({v}, {k})", if is { "Is" } else { "IsNot" }),
    )
    .unwrap();
    let forward = SymmetricNoise::new([0.0, 0.05][rng.random_range(0..2)]).unwrap();
    Instance {
        start,
        trajectory,
        infos,
        score,
        forward,
    }
}

fn problem<'a>(i: &'a Instance, score: &'a dyn Score) -> PlanProblem<'a> {
    PlanProblem {
        forward: &i.forward,
        score,
        start: &i.start,
        trajectory: &i.trajectory,
        infos: &i.infos,
        previous_given: false,
    }
}

fn with_threads<T: Send>(n: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .unwrap()
        .install(f)
}

/// Replays a plan through the human model and sums the true scores.
fn replay(i: &Instance, plan: &InfoPlan) -> f64 {
    let mut b = i.start.clone();
    let mut prev = false;
    let mut total = 0.0;
    for (t, choice) in plan.infos.iter().enumerate() {
        let upd = choice.map(|j| (i.infos.get(j), i.infos.get(j).marginal(&i.trajectory[t])));
        let after = human_update(&i.forward, &b, upd);
        total += i.score.score(&ScoreInput {
            before: b.as_flat(),
            after: after.as_flat(),
            given: choice.is_some(),
            previous_given: prev,
        });
        prev = choice.is_some();
        b = after;
    }
    total
}

const EXACT: PlanMode = PlanMode::Exact {
    max_nodes: 1_000_000,
};

#[test]
fn brute_force_equals_exact_equals_parallel_exact_equals_generic() {
    for seed in 0..120 {
        let i = instance(seed, 4);
        let brute = brute_force(&problem(&i, &i.score));
        let exact: Vec<InfoPlan> = [1, 2, 8]
            .iter()
            .map(|&n| {
                with_threads(n, || {
                    InfoPlanner::new(EXACT)
                        .plan(&problem(&i, &i.score))
                        .unwrap()
                })
            })
            .collect();
        let opaque = Opaque(i.score.clone());
        let generic = InfoPlanner::new(EXACT).plan(&problem(&i, &opaque)).unwrap();
        let tol = 1e-9 * brute.score.abs().max(1.0);
        assert!(
            (exact[0].score - brute.score).abs() < tol,
            "seed {seed}: exact {} brute {}",
            exact[0].score,
            brute.score
        );
        assert!(
            (generic.score - brute.score).abs() < tol,
            "seed {seed}: generic {} brute {}",
            generic.score,
            brute.score
        );
        // The planner's claimed score is what the plan really earns.
        assert!(
            (replay(&i, &exact[0]) - exact[0].score).abs() < tol,
            "seed {seed}: replay"
        );
        assert!(
            (replay(&i, &generic) - generic.score).abs() < tol,
            "seed {seed}: generic replay"
        );
        for e in &exact[1..] {
            assert_eq!(
                e.infos, exact[0].infos,
                "seed {seed}: plan differs with threads"
            );
            assert_eq!(
                e.score.to_bits(),
                exact[0].score.to_bits(),
                "seed {seed}: score bits differ"
            );
            assert_eq!(
                (e.stats.nodes, e.stats.edges, e.stats.merged),
                (
                    exact[0].stats.nodes,
                    exact[0].stats.edges,
                    exact[0].stats.merged
                )
            );
        }
    }
}

#[test]
fn pruned_reaches_99_percent_of_exact() {
    let mut worst: f64 = 1.0;
    for seed in 1000..1300 {
        let i = filtered_instance(seed, 8);
        let exact = InfoPlanner::new(EXACT)
            .plan(&problem(&i, &i.score))
            .unwrap();
        let pruned = InfoPlanner::new(PlanMode::default())
            .plan(&problem(&i, &i.score))
            .unwrap();
        assert!((replay(&i, &pruned) - pruned.score).abs() < 1e-9 * pruned.score.abs().max(1.0));
        assert!(
            pruned.score <= exact.score + 1e-9 * exact.score.abs().max(1.0),
            "seed {seed}: pruned beats exact"
        );
        worst = worst.min(assert_within_1_percent(seed, pruned.score, exact.score));
    }
    eprintln!("worst pruned/exact ratio: {worst}");
}

/// Asserts that the pruned score is within 1% of the exact one and returns the ratio on the
/// problem's scale. Scores can be negative or near zero, so the gap is taken relative to the
/// exact score or, near zero, one below-threshold penalty; where the exact score is positive
/// the plain ratio must reach 0.99 too.
fn assert_within_1_percent(seed: u64, pruned: f64, exact: f64) -> f64 {
    let scale = exact.abs().max(10.0);
    let ratio = 1.0 - (exact - pruned) / scale;
    assert!(
        ratio >= 0.99,
        "seed {seed}: pruned {pruned} exact {exact} ({ratio})"
    );
    if exact > 0.0 {
        assert!(
            pruned >= 0.99 * exact,
            "seed {seed}: pruned {pruned} exact {exact}"
        );
    }
    ratio
}

/// The paper's settings (threshold 1, no history penalty; T_H noise 0 or 0.05) on factors of
/// 2 to 5 values (the grid's cells have 5): at least 99% of exact on every instance. With
/// thresholds below 1 and factors of 4 or 5 values the beam can fall short (ARCHITECTURE.md).
#[test]
fn pruned_reaches_99_percent_of_exact_at_the_papers_settings_on_larger_factors() {
    let (mut checked, mut too_large) = (0, 0);
    for seed in 5000..6200 {
        let i = filtered_instance_sized(seed, 8, 5);
        let params = i.score.params();
        if params.threshold != 1.0 || params.repeat_penalty != 0.0 {
            continue;
        }
        // The few whose exact DAG outgrows this are left out (and counted below).
        let Ok(exact) =
            InfoPlanner::new(PlanMode::Exact { max_nodes: 100_000 }).plan(&problem(&i, &i.score))
        else {
            too_large += 1;
            continue;
        };
        let pruned = InfoPlanner::new(PlanMode::default())
            .plan(&problem(&i, &i.score))
            .unwrap();
        assert_within_1_percent(seed, pruned.score, exact.score);
        checked += 1;
    }
    assert!(
        checked >= 200,
        "only {checked} instances at the paper's settings"
    );
    assert!(
        too_large * 10 <= checked,
        "{too_large} too large for exact search"
    );
    eprintln!("{checked} instances at the paper's settings ({too_large} too large for exact)");
}

/// On adversarial trajectories (beliefs that jump at random, which no Bayes filter makes,
/// from random human beliefs) the beam's estimate can mislead; the beam alone (without the
/// settled-factor and penalized-information heuristics, which give up plans such instances
/// reward by design) must still reach 99% of exact on average and 90% on every instance.
#[test]
fn pruned_is_robust_on_adversarial_trajectories() {
    let mut sum = 0.0;
    let n = 300;
    for seed in 1000..1000 + n {
        let i = instance(seed, 6);
        let exact = InfoPlanner::new(EXACT)
            .plan(&problem(&i, &i.score))
            .unwrap();
        let pruned = InfoPlanner::new(PlanMode::default())
            .with_settled_skip(false)
            .with_penalized_skip(false)
            .plan(&problem(&i, &i.score))
            .unwrap();
        let ratio = 1.0 - (exact.score - pruned.score) / exact.score.abs().max(10.0);
        assert!(
            ratio >= 0.9,
            "seed {seed}: pruned {} exact {}",
            pruned.score,
            exact.score
        );
        sum += ratio;
    }
    let mean = sum / n as f64;
    assert!(mean >= 0.99, "mean ratio {mean}");
}

#[test]
fn pruned_is_deterministic_across_thread_counts() {
    for seed in 0..30 {
        let i = instance(seed, 8);
        let plans: Vec<InfoPlan> = [1, 2, 8]
            .iter()
            .map(|&n| {
                with_threads(n, || {
                    InfoPlanner::new(PlanMode::Pruned { beam_width: 4 })
                        .plan(&problem(&i, &i.score))
                        .unwrap()
                })
            })
            .collect();
        for p in &plans[1..] {
            assert_eq!(p.infos, plans[0].infos);
            assert_eq!(p.score.to_bits(), plans[0].score.to_bits());
        }
    }
}

#[test]
fn exact_node_limit_is_an_error_not_a_panic() {
    let i = instance(7, 6);
    let r = InfoPlanner::new(PlanMode::Exact { max_nodes: 1 }).plan(&problem(&i, &i.score));
    match r {
        Err(CoreError::NodeLimit { limit: 1, .. }) | Ok(_) => {}
        Err(e) => panic!("unexpected {e}"),
    }
}

#[test]
fn mismatched_trajectory_is_rejected() {
    let i = instance(3, 3);
    let wrong = vec![FactoredBelief::uniform(Layout::uniform(5, 7).unwrap())];
    let p = PlanProblem {
        trajectory: &wrong,
        ..problem(&i, &i.score)
    };
    let err = InfoPlanner::new(EXACT).plan(&p).unwrap_err();
    assert!(
        err.to_string().contains("agent_belief_trajectory[0]"),
        "{err}"
    );
}

/// The plan the penalized-information heuristic gives up, on one cell with the Table 1
/// weights {T1: 100, T2: 10, T3: 1, T4: 1, empty: 0} and f = square: telling the human the
/// truth NotAt(T3) and NotAt(T4) raises the weighted entropy (mass moves to T1), each scores
/// −10, and the final At(T1) then scores 40.28² instead of 36.05². Exact search finds such
/// plans (here an even better one of the same kind), and so does the beam; with the
/// penalized-information rule on, both send At(T1) alone.
#[test]
fn penalized_informations_are_not_planned_under_the_rule() {
    let layout = Layout::uniform(1, 5).unwrap();
    let start = FactoredBelief::uniform(layout.clone());
    let weights = Weights::repeated(&[100.0, 10.0, 1.0, 1.0, 0.0], 1).unwrap();
    let params = ScoreParams {
        f: GainFn::Square,
        ..ScoreParams::default()
    };
    let score = EntropyScore::new(weights, params).unwrap();
    let forward = SymmetricNoise::new(0.0).unwrap();
    let infos = InfoSpace::is_and_is_not(
        &layout,
        |_| (0..5).collect(),
        |is, _, v| format!("{}({v})", if is { "At" } else { "NotAt" }),
    )
    .unwrap();
    let agent = |p: [f64; 5]| FactoredBelief::from_factors(&[p.to_vec()], "agent").unwrap();
    let trajectory = [
        agent([0.25, 0.25, 0.0, 0.25, 0.25]),
        agent([1.0 / 3.0, 1.0 / 3.0, 0.0, 0.0, 1.0 / 3.0]),
        agent([1.0, 0.0, 0.0, 0.0, 0.0]),
    ];
    let problem = PlanProblem {
        forward: &forward,
        score: &score,
        start: &start,
        trajectory: &trajectory,
        infos: &infos,
        previous_given: false,
    };
    let exact = InfoPlanner::new(EXACT).plan(&problem).unwrap();
    let pruned = InfoPlanner::new(PlanMode::default())
        .with_penalized_skip(true)
        .plan(&problem)
        .unwrap();
    let constrained = InfoPlanner::new(EXACT)
        .with_penalized_skip(true)
        .plan(&problem)
        .unwrap();
    assert_eq!(constrained.infos, pruned.infos);
    let text = |plan: &InfoPlan| -> Vec<String> {
        plan.infos
            .iter()
            .map(|i| i.map_or("null".to_string(), |j| infos.get(j).text.clone()))
            .collect()
    };
    assert_eq!(text(&pruned), ["null", "null", "At(0)"]);
    assert_eq!(
        exact.infos.iter().flatten().count(),
        3,
        "{:?}",
        text(&exact)
    );
    let uniform_entropy = 0.2 * 5f64.ln() * 112.0;
    assert!((pruned.score - (2e-3 + uniform_entropy.powi(2))).abs() < 1e-9);
    assert!(exact.score > pruned.score + 100.0);
    let unpruned = InfoPlanner::new(PlanMode::default())
        .plan(&problem)
        .unwrap();
    assert!(unpruned.score > pruned.score + 100.0);
}

/// A problem whose layers are wide enough for the pool (hundreds of nodes, thousands of
/// candidates): four factors, three steps of τ changing three factors each, the paper's
/// kind of weights; with T_H noise `eps` and the history penalty `repeat_penalty`.
fn wide_instance(seed: u64, eps: f64, repeat_penalty: f64, steps: usize) -> Instance {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sizes = [3usize, 3, 4, 3];
    let layout = Layout::new(&sizes).unwrap();
    let start = FactoredBelief::uniform(layout.clone());
    let mut current: Vec<Vec<f64>> = sizes.iter().map(|&n| vec![1.0 / n as f64; n]).collect();
    let mut trajectory = Vec::new();
    for _ in 0..steps {
        for _ in 0..3 {
            let k = rng.random_range(0..sizes.len());
            current[k] = random_dist(&mut rng, sizes[k]);
        }
        trajectory.push(FactoredBelief::from_factors(&current, "agent").unwrap());
    }
    let w: Vec<Vec<f64>> = sizes
        .iter()
        .map(|&n| (0..n).map(|v| [1.0, 5.0, 10.0][v % 3]).collect())
        .collect();
    let params = ScoreParams {
        threshold: 0.1,
        repeat_penalty,
        ..ScoreParams::default()
    };
    Instance {
        start,
        trajectory,
        infos: InfoSpace::is_and_is_not(
            &layout,
            |k| (0..sizes[k]).collect(),
            |is, k, v| format!("{}({v}, {k})", if is { "Is" } else { "IsNot" }),
        )
        .unwrap(),
        score: EntropyScore::new(Weights::new(&w, None).unwrap(), params).unwrap(),
        forward: SymmetricNoise::new(eps).unwrap(),
    }
}

/// Plans `i` in `mode` on 1, 2 and 8 threads and checks that plans, score bits and every
/// statistic agree; returns the one-thread plan.
fn same_on_every_thread_count(i: &Instance, mode: PlanMode, what: &str) -> InfoPlan {
    let plans: Vec<InfoPlan> = [1, 2, 8]
        .iter()
        .map(|&n| {
            with_threads(n, || {
                InfoPlanner::new(mode).plan(&problem(i, &i.score)).unwrap()
            })
        })
        .collect();
    let serial = &plans[0];
    let counts = |p: &InfoPlan| (p.stats.nodes, p.stats.edges, p.stats.merged, p.stats.pruned);
    for p in &plans[1..] {
        assert_eq!(p.infos, serial.infos, "{what}");
        assert_eq!(p.score.to_bits(), serial.score.to_bits(), "{what}");
        assert_eq!(counts(p), counts(serial), "{what}");
    }
    assert!((replay(i, serial) - serial.score).abs() < 1e-9 * serial.score.abs().max(1.0));
    plans[0].clone()
}

/// Exact search on layers wide enough for the pool: on several threads the identical
/// children merge by shard, in parallel, and plans, scores and every statistic must equal
/// the one-thread serial walk's, with and without T_H noise and the history penalty (whose
/// bit is part of what merges).
#[test]
fn wide_exact_layers_merge_by_shard_as_the_serial_walk_does() {
    for (seed, eps, repeat_penalty) in [
        (4u64, 0.0, 0.0),
        (3, 0.0, 2.0),
        (5, 0.05, 2.0),
        (8, 0.05, 0.0),
    ] {
        let i = wide_instance(seed, eps, repeat_penalty, 5);
        let serial = same_on_every_thread_count(&i, EXACT, &format!("exact, seed {seed}"));
        // Later layers have thousands of nodes, so their candidates (27 a node) reach the
        // pool; and many children merge.
        assert!(
            serial.stats.edges > 20_000,
            "seed {seed}: {:?}",
            serial.stats
        );
        assert!(
            serial.stats.merged > 1000,
            "seed {seed}: {:?}",
            serial.stats
        );
    }
}

/// Pruned search with beams wide enough for the pool: on several threads the walk assumes
/// merges from equal hashes and confirms them in parallel afterwards; the plan, its score
/// and every statistic must equal the one-thread walk's, which confirms each merge as it goes.
#[test]
fn wide_beams_plan_the_same_on_every_thread_count() {
    for (seed, eps, repeat_penalty) in [
        (4u64, 0.0, 0.0),
        (3, 0.0, 2.0),
        (5, 0.05, 2.0),
        (8, 0.05, 0.0),
    ] {
        let i = wide_instance(seed, eps, repeat_penalty, 10);
        for beam_width in [200, 600] {
            let mode = PlanMode::Pruned { beam_width };
            let what = format!("beam {beam_width}, seed {seed}");
            let serial = same_on_every_thread_count(&i, mode, &what);
            assert!(serial.stats.merged > 100, "{what}: {:?}", serial.stats);
            assert!(serial.stats.pruned > 0, "{what}: {:?}", serial.stats);
        }
    }
}

/// A planner keeps its buffers from plan to plan (and a layer's groups beyond the current
/// layer's, with their stale lists): planning wide, narrow and wide problems in turn with
/// one planner must give what fresh planners give, in both modes and on 1 and 2 threads.
#[test]
fn a_reused_planner_plans_as_a_fresh_one() {
    let wide = wide_instance(4, 0.05, 2.0, 4);
    let narrow = wide_instance(9, 0.0, 0.0, 2);
    let longer = wide_instance(3, 0.0, 2.0, 5);
    for mode in [EXACT, PlanMode::Pruned { beam_width: 300 }] {
        for threads in [1, 2] {
            with_threads(threads, || {
                let mut reused = InfoPlanner::new(mode);
                for (k, i) in [&wide, &narrow, &longer, &narrow, &wide].iter().enumerate() {
                    let again = reused.plan(&problem(i, &i.score)).unwrap();
                    let fresh = InfoPlanner::new(mode).plan(&problem(i, &i.score)).unwrap();
                    let what = format!("{mode:?}, {threads} threads, problem {k}");
                    assert_eq!(again.infos, fresh.infos, "{what}");
                    assert_eq!(again.score.to_bits(), fresh.score.to_bits(), "{what}");
                    assert_eq!(again.stats.nodes, fresh.stats.nodes, "{what}");
                    assert_eq!(again.stats.merged, fresh.stats.merged, "{what}");
                }
            });
        }
    }
}

/// A fluent and its complement give the same Jeffrey update, so a space of `Is` and `IsNot`
/// fluents must plan as the space of `Is` fluents alone: the same score, the same partition
/// of the factor told at every step, and nodes within 5% (children equal in exact arithmetic
/// can still differ in their last bits when reached through different fluents, so a few
/// merge in one space and not in the other). Before twins were expanded once, each given
/// information doubled the DAG's nodes after it: seed 4, exact, had 22083 nodes against
/// the `Is` space's 4489.
#[test]
fn a_fluent_and_its_complement_plan_as_one_information() {
    for (seed, eps, repeat_penalty) in [(4u64, 0.0, 0.0), (3, 0.0, 2.0), (5, 0.05, 2.0)] {
        let both = wide_instance(seed, eps, repeat_penalty, 4);
        let layout = both.start.layout().clone();
        let is_only = InfoSpace::new(
            both.infos
                .iter()
                .filter(|i| i.values.len() == 1)
                .cloned()
                .collect(),
            &layout,
        )
        .unwrap();
        let alone = Instance {
            start: both.start.clone(),
            trajectory: both.trajectory.clone(),
            infos: is_only,
            score: both.score.clone(),
            forward: both.forward,
        };
        for mode in [EXACT, PlanMode::Pruned { beam_width: 64 }] {
            let a = InfoPlanner::new(mode)
                .plan(&problem(&both, &both.score))
                .unwrap();
            let b = InfoPlanner::new(mode)
                .plan(&problem(&alone, &alone.score))
                .unwrap();
            let what = format!("seed {seed}, {mode:?}");
            let (na, nb) = (a.stats.nodes as f64, b.stats.nodes as f64);
            assert!(
                (na - nb).abs() <= 0.05 * nb,
                "{what}: {na} nodes against {nb}"
            );
            assert!(
                (a.score - b.score).abs() < 1e-9 * b.score.abs().max(1.0),
                "{what}"
            );
            // The partition told: the factor and the one value named, whichever fluent names it.
            let told = |infos: &InfoSpace, plan: &InfoPlan| -> Vec<Option<(usize, usize)>> {
                plan.infos
                    .iter()
                    .map(|j| {
                        j.map(|j| {
                            let i = infos.get(j);
                            let size = layout.size(i.factor);
                            let named = if i.values.len() == 1 {
                                i.values[0]
                            } else {
                                (0..size).find(|v| !i.values.contains(v)).unwrap()
                            };
                            (i.factor, named)
                        })
                    })
                    .collect()
            };
            assert_eq!(told(&both.infos, &a), told(&alone.infos, &b), "{what}");
        }
    }
}

/// The runner gives null without searching at a step where every information gains less
/// than the threshold, and plans the window from the next step (`runner.rs`, the deferred
/// window). That loses nothing: with the penalized-information rule on, the plan over a τ
/// whose first step has nothing to tell (the agent's belief there is the human's) is null
/// there and then the plan from the next step, in exact search and in the beam.
#[test]
fn a_first_step_with_nothing_to_tell_defers_the_rest_at_no_loss() {
    for seed in 0..200 {
        let mut i = filtered_instance(seed, 5);
        i.trajectory.insert(0, i.start.clone());
        let after_null = human_update(&i.forward, &i.start, None);
        for mode in [EXACT, PlanMode::default()] {
            let whole = InfoPlanner::new(mode)
                .with_penalized_skip(true)
                .plan(&problem(&i, &i.score))
                .unwrap();
            let rest = InfoPlanner::new(mode)
                .with_penalized_skip(true)
                .plan(&PlanProblem {
                    start: &after_null,
                    trajectory: &i.trajectory[1..],
                    ..problem(&i, &i.score)
                })
                .unwrap();
            assert_eq!(whole.infos[0], None, "seed {seed}, {mode:?}");
            let expected = i.score.params().null + rest.score;
            assert!(
                (whole.score - expected).abs() <= 1e-9 * expected.abs().max(1.0),
                "seed {seed}, {mode:?}: {} against {expected}",
                whole.score
            );
        }
    }
}
