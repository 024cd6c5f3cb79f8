//! Whole episodes: determinism and termination under the determinize-and-replan loop.

use infogive_core::domain::Domain;
use infogive_core::planner::PlanMode;
use infogive_core::prelude::*;
use infogive_sim::zones::{ZonesAction, ZonesConfig, ZonesDomain, ZonesObservation};

struct Trace {
    actions: Vec<ZonesAction>,
    observations: Vec<ZonesObservation>,
    rewards: Vec<f64>,
    human_facing: Vec<Vec<f64>>,
    done: bool,
}

/// The simple policy: plan, execute the plan while the predictions hold, replan.
fn run(config: &ZonesConfig, seed: u64, step_cap: usize) -> Trace {
    let mut d = ZonesDomain::new(config.clone(), seed).unwrap();
    let mut b = d.initial_belief();
    let mut tr = Trace {
        actions: Vec::new(),
        observations: Vec::new(),
        rewards: Vec::new(),
        human_facing: Vec::new(),
        done: false,
    };
    while !d.is_done() && tr.actions.len() < step_cap {
        let plan = d.plan_actions(&b);
        assert!(!plan.is_empty(), "an empty plan before the end");
        for a in plan {
            let predicted = d.predict(&b, &a);
            let out = d.execute(&a).unwrap();
            b = d.update(&b, &a, &out.observation);
            assert!(b.is_normalized());
            tr.human_facing.push(d.human_facing(&b).as_flat().to_vec());
            tr.actions.push(a);
            tr.rewards.push(out.reward);
            let violated = d.violates(&predicted, &out.observation);
            tr.observations.push(out.observation);
            if violated || tr.actions.len() >= step_cap {
                break;
            }
        }
    }
    tr.done = d.is_done();
    assert_eq!(d.plan_actions(&b).is_empty(), tr.done);
    tr
}

#[test]
fn same_seed_same_episode() {
    let c = ZonesConfig {
        n_zones: 5,
        n_objects: 5,
        ..ZonesConfig::default()
    };
    let a = run(&c, 9, 400);
    let b = run(&c, 9, 400);
    assert_eq!(a.actions, b.actions);
    assert_eq!(a.observations, b.observations);
    assert_eq!(a.rewards, b.rewards);
    assert_eq!(a.human_facing, b.human_facing);
    let other = run(&c, 10, 400);
    assert_ne!(a.observations, other.observations);
}

#[test]
fn full_episodes_recover_every_object_n5_m5() {
    let c = ZonesConfig {
        n_zones: 5,
        n_objects: 5,
        ..ZonesConfig::default()
    };
    for seed in 0..10 {
        let tr = run(&c, seed, 300);
        assert!(
            tr.done,
            "seed {seed}: not done after {} steps",
            tr.actions.len()
        );
        let recovered = tr
            .observations
            .iter()
            .filter(|o| matches!(o, ZonesObservation::Recover { recovered: Some(_) }))
            .count();
        assert_eq!(recovered, 5);
        // Rewards are the paper's.
        for (a, r) in tr.actions.iter().zip(&tr.rewards) {
            let ok = match a {
                ZonesAction::Move(_) => *r == -1.0,
                ZonesAction::Detect => *r == -5.0,
                ZonesAction::Recover => *r == -20.0 || *r == -100.0,
            };
            assert!(ok, "{a} gave {r}");
        }
        // At the end the human-facing belief of every object is certain of its zone.
        let last = tr.human_facing.last().unwrap();
        for f in last.chunks(5) {
            assert!(f.iter().any(|&p| p > 0.999), "{f:?}");
        }
    }
}

#[test]
fn full_episodes_recover_every_object_n10_m10() {
    let c = ZonesConfig {
        n_zones: 10,
        n_objects: 10,
        ..ZonesConfig::default()
    };
    for seed in 0..4 {
        let tr = run(&c, seed, 600);
        eprintln!(
            "N=10 M=10 seed {seed}: {} steps, return {}",
            tr.actions.len(),
            tr.rewards.iter().sum::<f64>()
        );
        assert!(
            tr.done,
            "seed {seed}: not done after {} steps",
            tr.actions.len()
        );
    }
}

/// One episode through core's runner, as `infogive run` plays it (f = identity, the
/// Table 1 weights): true when every object was recovered within `step_cap` steps.
fn runner_episode_terminates(config: &ZonesConfig, seed: u64, step_cap: usize) -> bool {
    let mut d = ZonesDomain::new(config.clone(), seed).unwrap();
    let n = config.n_zones;
    let w: Vec<f64> = (0..n)
        .map(|z| [100.0, 50.0, 10.0, 10.0, 1.0][z % 5])
        .collect();
    let start = FactoredBelief::uniform(Layout::uniform(config.n_objects, n).unwrap());
    let forward = SymmetricNoise::new(0.0).unwrap();
    let score = EntropyScore::new(
        Weights::repeated(&w, config.n_objects).unwrap(),
        ScoreParams::default(),
    )
    .unwrap();
    let human = Human {
        forward: &forward,
        score: &score,
        start: &start,
    };
    let episode = EpisodeConfig {
        step_cap,
        mode: PlanMode::Pruned { beam_width: 16 },
        ..EpisodeConfig::default()
    };
    run_episode(
        &mut d,
        &human,
        &mut KnownScore(&score),
        &episode,
        &mut NoObserver,
    )
    .unwrap()
    .terminated
}

/// Seeds whose episodes search forever without exploration (N = 10, M = 10, found by
/// scanning seeds 0..300 with `inject_fraction = 0`; the first Table 1 run met the same
/// failure): an object sits where few poses see it and no particle covers that spot, so
/// the greedy search never looks there. Re-seeding a few particles on every resample after
/// negative evidence (`inject_fraction`) makes the agent look.
#[test]
fn an_object_no_particle_covers_is_still_found() {
    let c = ZonesConfig {
        n_zones: 10,
        n_objects: 10,
        ..ZonesConfig::default()
    };
    for seed in [14, 44, 55, 67] {
        assert!(
            runner_episode_terminates(&c, seed, 600),
            "seed {seed}: not done after 600 steps"
        );
    }
    let without = ZonesConfig {
        inject_fraction: 0.0,
        ..c
    };
    assert!(
        !runner_episode_terminates(&without, 14, 600),
        "the case no longer needs exploration: pick another seed"
    );
}

/// Records, per episode, whether information was given before the agent's first `Detect`.
#[derive(Default)]
struct InfoBeforeDetect {
    detected: bool,
    told_before: Vec<usize>,
    steps_before: usize,
}

impl Observer for InfoBeforeDetect {
    fn step(&mut self, r: &infogive_core::observer::StepRecord<'_>) {
        // The information of a Detect step is chosen after its observation.
        self.detected |= r.action.starts_with("Detect");
        if !self.detected {
            self.steps_before += 1;
            if r.info.is_some() {
                self.told_before.push(r.t);
            }
        }
    }
}

/// Until its first `Detect` the agent has observed nothing, so its belief is the human's
/// (both uniform over the zones) and it has nothing to tell, whatever f: with particles
/// drawn without stratification, the zones' sampling noise (about ±0.03 at 200 particles)
/// scored above the threshold and the agent told it in 67 of 100 episodes (f = identity).
#[test]
fn nothing_is_told_before_the_first_detect() {
    let config = ZonesConfig::default();
    let n = config.n_zones;
    let w: Vec<f64> = (0..n)
        .map(|z| [100.0, 50.0, 10.0, 10.0, 1.0][z % 5])
        .collect();
    let start = FactoredBelief::uniform(Layout::uniform(config.n_objects, n).unwrap());
    let forward = SymmetricNoise::new(0.0).unwrap();
    for f in [GainFn::Identity, GainFn::Square, GainFn::Log] {
        let score = EntropyScore::new(
            Weights::repeated(&w, config.n_objects).unwrap(),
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
        let mut observer = InfoBeforeDetect::default();
        for seed in 0..12 {
            let mut d = ZonesDomain::new(config.clone(), seed).unwrap();
            observer.detected = false;
            run_episode(
                &mut d,
                &human,
                &mut KnownScore(&score),
                &EpisodeConfig::default(),
                &mut observer,
            )
            .unwrap();
        }
        assert!(
            observer.steps_before >= 12,
            "{f:?}: no step before a Detect"
        );
        assert!(
            observer.told_before.is_empty(),
            "{f:?}: information given before any Detect at steps {:?}",
            observer.told_before
        );
    }
}
