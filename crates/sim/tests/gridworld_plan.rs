//! The acting plan under the ML determinization, driven by a determinize-and-replan loop.

use infogive_core::domain::Domain;
use infogive_sim::gridworld::{Dir, GridAction, GridConfig, GridDomain, GridObservation};
use std::collections::VecDeque;

#[derive(Debug, Default, PartialEq)]
struct Episode {
    actions: Vec<GridAction>,
    observations: Vec<GridObservation>,
    env_return: f64,
    moves: usize,
    detects: usize,
    failed_recovers: usize,
    replans: usize,
    done: bool,
}

/// Algorithm 2's outer loop without information: plan, execute, filter, replan on violation
/// (and when a plan runs out before the episode is done).
fn run(d: &mut GridDomain, step_cap: usize) -> Episode {
    let mut ep = Episode::default();
    let mut belief = d.initial_belief();
    let mut plan: VecDeque<GridAction> = d.plan_actions(&belief).into();
    while !d.is_done() && ep.actions.len() < step_cap {
        let Some(action) = plan.pop_front() else {
            plan = d.plan_actions(&belief).into();
            ep.replans += 1;
            if plan.is_empty() {
                break;
            }
            continue;
        };
        let predicted = d.predict(&belief, &action);
        let outcome = d
            .execute(&action)
            .expect("the plan only takes valid actions");
        belief = d.update(&belief, &action, &outcome.observation);
        ep.env_return += outcome.reward;
        match action {
            GridAction::Move(_) => ep.moves += 1,
            GridAction::Detect(_) => ep.detects += 1,
            GridAction::Recover(_) => ep.failed_recovers += usize::from(outcome.reward == -100.0),
        }
        ep.actions.push(action);
        ep.observations.push(outcome.observation);
        assert_eq!(belief.pos(), d.agent());
        if d.violates(&predicted, &outcome.observation) {
            plan = d.plan_actions(&belief).into();
            ep.replans += 1;
        }
    }
    ep.done = d.is_done();
    ep
}

fn count_moves(plan: &[GridAction]) -> usize {
    plan.iter()
        .filter(|a| matches!(a, GridAction::Move(_)))
        .count()
}

#[test]
fn noise_free_episodes_recover_everything_without_waste() {
    for n in [4, 6] {
        for m in [1, 3, 5] {
            for seed in 0..8 {
                let mut d = GridDomain::new(GridConfig::new(n, m), seed).unwrap();
                let cap = 10 * n * n * 5;
                let ep = run(&mut d, cap);
                assert!(ep.done, "n={n} m={m} seed={seed}: {ep:?}");
                assert_eq!(ep.failed_recovers, 0, "n={n} m={m} seed={seed}");
                // Never more than one snake sweep of moves, at most 4 detects per cell.
                assert!(
                    ep.moves < n * n,
                    "n={n} m={m} seed={seed}: {} moves",
                    ep.moves
                );
                assert!(ep.detects <= 4 * n * n);
                // Replans happen only on positive detections: one per object.
                assert_eq!(ep.replans, m, "n={n} m={m} seed={seed}");
                let recovers = ep.actions.len() - ep.moves - ep.detects;
                assert_eq!(recovers, m);
                let expected = -(ep.moves as f64) - 5.0 * ep.detects as f64 - 20.0 * m as f64;
                assert_eq!(ep.env_return, expected);
            }
        }
    }
}

#[test]
fn a_full_sweep_takes_n_squared_minus_one_moves() {
    for n in 1..=7 {
        let mut d = GridDomain::new(GridConfig::new(n, 1), 0).unwrap();
        let belief = d.initial_belief();
        let plan = d.plan_actions(&belief);
        assert_eq!(count_moves(&plan), n * n - 1, "n = {n}");
        // Under ML every cell is predicted empty after four detects: a full sweep.
        assert_eq!(plan.len() - count_moves(&plan), 4 * n * n);
        assert!(!plan.iter().any(|a| matches!(a, GridAction::Recover(_))));
        // Walking the plan along its predictions is valid and ends every cell resolved.
        let mut b = belief;
        let mut at = (0usize, 0usize);
        let mut visited = vec![false; n * n];
        visited[0] = true;
        for a in &plan {
            if let GridAction::Move(dir) = a {
                at = dir.step(at, n).expect("the plan stays on the grid");
                assert!(!visited[d.cell_index(at)], "cell {at:?} visited twice");
                visited[d.cell_index(at)] = true;
            }
            let o = d.predict(&b, a);
            b = d.update(&b, a, &o);
        }
        assert!(visited.iter().all(|&v| v));
        assert!(d.plan_actions(&b).is_empty());
    }
}

#[test]
fn the_first_row_is_a_snake_from_the_start() {
    let mut d = GridDomain::new(GridConfig::new(3, 1), 0).unwrap();
    let b = d.initial_belief();
    let moves: Vec<String> = d
        .plan_actions(&b)
        .iter()
        .filter(|a| matches!(a, GridAction::Move(_)))
        .map(ToString::to_string)
        .collect();
    assert_eq!(
        moves,
        [
            "Move(E)", "Move(E)", "Move(N)", "Move(W)", "Move(W)", "Move(N)", "Move(E)", "Move(E)"
        ]
    );
}

#[test]
fn replanning_along_the_prediction_continues_the_plan() {
    for (n, start) in [(4, [0, 0]), (5, [4, 4]), (4, [3, 0])] {
        let mut c = GridConfig::new(n, 2);
        c.start = start;
        let mut d = GridDomain::new(c, 1).unwrap();
        let mut b = d.initial_belief();
        let plan = d.plan_actions(&b);
        assert_eq!(count_moves(&plan), n * n - 1, "corner start {start:?}");
        for i in 0..plan.len() {
            assert_eq!(
                d.plan_actions(&b),
                plan[i..],
                "n = {n}, start {start:?}, step {i}"
            );
            let o = d.predict(&b, &plan[i]);
            b = d.update(&b, &plan[i], &o);
        }
    }
}

#[test]
fn interior_starts_still_cover_the_grid() {
    let mut c = GridConfig::new(5, 3);
    c.start = [2, 2];
    for seed in 0..5 {
        let mut d = GridDomain::new(c.clone(), seed).unwrap();
        let b = d.initial_belief();
        let plan = d.plan_actions(&b);
        assert_eq!(
            plan[0],
            GridAction::Detect(0),
            "the sweep starts at the agent's cell"
        );
        assert!(count_moves(&plan) <= 2 * 25);
        let ep = run(&mut d, 2000);
        assert!(ep.done && ep.failed_recovers == 0);
    }
}

#[test]
fn detects_go_by_decreasing_probability() {
    // Noise-free: types already ruled out are skipped, ties go to the lowest index.
    let mut d = GridDomain::new(GridConfig::new(2, 1), 0).unwrap();
    let b = d.initial_belief();
    let b = d.update(&b, &GridAction::Detect(1), &GridObservation::Detect(false));
    let plan = d.plan_actions(&b);
    assert_eq!(
        plan[..4],
        [
            GridAction::Detect(0),
            GridAction::Detect(2),
            GridAction::Detect(3),
            GridAction::Move(Dir::E)
        ]
    );

    // Noisy negatives lower a type's probability: fn = 0.5, fp = 0.
    let mut c = GridConfig::new(1, 1);
    c.detect_false_negative = 0.5;
    let mut d = GridDomain::new(c, 0).unwrap();
    let mut b = d.initial_belief();
    for t in [0, 1, 1] {
        b = d.update(&b, &GridAction::Detect(t), &GridObservation::Detect(false));
    }
    assert!(b.cell(0)[2] > b.cell(0)[0] && b.cell(0)[0] > b.cell(0)[1]);
    assert_eq!(
        d.plan_actions(&b),
        [
            GridAction::Detect(2),
            GridAction::Detect(3),
            GridAction::Detect(0),
            GridAction::Detect(1)
        ]
    );
}

#[test]
fn a_noisy_positive_triggers_recover() {
    let mut c = GridConfig::new(1, 1);
    c.detect_false_positive = 0.1;
    c.detect_false_negative = 0.1;
    let mut d = GridDomain::new(c, 0).unwrap();
    let b = d.initial_belief();
    let b = d.update(&b, &GridAction::Detect(2), &GridObservation::Detect(true));
    // T3 is now the most likely; detecting it again is predicted positive, then Recover.
    assert_eq!(
        d.plan_actions(&b),
        [GridAction::Detect(2), GridAction::Recover(2)]
    );
}

#[test]
fn figure_2_scenario() {
    let mut c = GridConfig::new(1, 1);
    c.empty_value = false;
    let mut d = GridDomain::with_objects(c.clone(), vec![((0, 0), 3)]).unwrap();
    let factors = d.factors();
    assert_eq!(factors.len(), 1);
    assert_eq!(factors[0].values, ["T1", "T2", "T3", "T4"]);
    assert_eq!(d.info_space().len(), 8);
    let b0 = d.initial_belief();
    assert_eq!(b0.cell(0), [0.25; 4]);
    let plan = d.plan_actions(&b0);
    // Detect(T3) is a tie (1/2 against T4), predicted negative: then T4 is certain.
    assert_eq!(
        plan,
        [
            GridAction::Detect(0),
            GridAction::Detect(1),
            GridAction::Detect(2),
            GridAction::Recover(3)
        ]
    );
    let texts: Vec<String> = plan.iter().map(ToString::to_string).collect();
    assert_eq!(
        texts,
        ["Detect(T1)", "Detect(T2)", "Detect(T3)", "Recover(T4)"]
    );
    // Executing it: no violation, and the agent's belief after three negatives is certain.
    let mut b = b0;
    for a in &plan[..3] {
        let predicted = d.predict(&b, a);
        let o = d.execute(a).unwrap();
        assert!(!d.violates(&predicted, &o.observation));
        b = d.update(&b, a, &o.observation);
    }
    assert_eq!(d.human_facing(&b).factor(0), [0.0, 0.0, 0.0, 1.0]);
    let o = d.execute(&plan[3]).unwrap();
    assert_eq!(o.reward, -20.0);
    assert!(d.is_done());

    // With the object a T2, the second detect violates the prediction; the replan recovers.
    let mut d = GridDomain::with_objects(c, vec![((0, 0), 1)]).unwrap();
    let ep = run(&mut d, 20);
    assert!(ep.done);
    assert_eq!(
        ep.actions,
        [
            GridAction::Detect(0),
            GridAction::Detect(1),
            GridAction::Recover(1)
        ]
    );
    assert_eq!(ep.replans, 1);
    assert_eq!(ep.env_return, -30.0);
}

#[test]
fn episodes_are_deterministic_per_seed() {
    for (fp, fnr) in [(0.0, 0.0), (0.1, 0.2)] {
        let mut c = GridConfig::new(4, 3);
        c.detect_false_positive = fp;
        c.detect_false_negative = fnr;
        let a = run(&mut GridDomain::new(c.clone(), 17).unwrap(), 5000);
        let b = run(&mut GridDomain::new(c.clone(), 17).unwrap(), 5000);
        assert_eq!(a, b);
        let other = run(&mut GridDomain::new(c, 18).unwrap(), 5000);
        assert_ne!(a.actions, other.actions);
    }
}

#[test]
fn noisy_episodes_terminate() {
    let mut c = GridConfig::new(4, 3);
    c.detect_false_positive = 0.1;
    c.detect_false_negative = 0.2;
    for seed in 0..10 {
        let mut d = GridDomain::new(c.clone(), seed).unwrap();
        let ep = run(&mut d, 20_000);
        assert!(ep.done, "seed {seed}: {} steps", ep.actions.len());
    }
}

/// Its speed is measured in the benches (`--bench episode`, grid N = 20), not here.
#[test]
fn a_20_by_20_sweep_from_the_uniform_belief_visits_every_cell() {
    let mut d = GridDomain::new(GridConfig::new(20, 20), 5).unwrap();
    let b = d.initial_belief();
    // 399 moves, and at each of the 400 cells a Detect of each of the 4 types.
    assert_eq!(d.plan_actions(&b).len(), 399 + 4 * 400);
}

/// Each step's action and the agent's human-facing belief the step recorded.
#[derive(Default)]
struct Steps(Vec<(String, infogive_core::belief::FactoredBelief)>);

impl infogive_core::observer::Observer for Steps {
    fn step(&mut self, r: &infogive_core::observer::StepRecord<'_>) {
        self.0.push((r.action.to_string(), r.agent_belief.clone()));
    }
}

/// Information at step t is given with the agent's belief after step t's own observation
/// (Figure 2: detect, then tell): in the noise-free gridworld the belief each step records
/// changes at every Detect step itself, and never at a Move.
#[test]
fn a_step_records_the_belief_after_its_own_observation() {
    use infogive_core::prelude::*;
    let weights = Weights::repeated(&[100.0, 10.0, 1.0, 1.0, 0.0], 16).unwrap();
    let score = EntropyScore::new(weights, ScoreParams::default()).unwrap();
    let forward = SymmetricNoise::new(0.0).unwrap();
    let start = FactoredBelief::uniform(Layout::uniform(16, 5).unwrap());
    let human = Human {
        forward: &forward,
        score: &score,
        start: &start,
    };
    let config = EpisodeConfig {
        mode: PlanMode::Pruned { beam_width: 8 },
        ..EpisodeConfig::default()
    };
    let mut detects_that_changed = 0;
    for seed in 0..5 {
        let mut d = GridDomain::new(GridConfig::new(4, 3), seed).unwrap();
        let mut steps = Steps::default();
        run_episode(&mut d, &human, &mut KnownScore(&score), &config, &mut steps).unwrap();
        let mut before = start.clone();
        for (t, (action, belief)) in steps.0.iter().enumerate() {
            let changed = belief != &before;
            if action.starts_with("Move") {
                assert!(
                    !changed,
                    "seed {seed}, step {t}: {action} changed the belief"
                );
            } else if action.starts_with("Detect") {
                // A Detect rules its type in or out at the agent's cell, at once.
                assert!(
                    changed,
                    "seed {seed}, step {t}: {action} left the belief as it was"
                );
                detects_that_changed += 1;
            }
            before = belief.clone();
        }
    }
    assert!(detects_that_changed > 0);
}
