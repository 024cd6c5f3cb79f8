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

/// The Table 1 human for `config` (the zone weights of docs/RESULTS.md, f, the default
/// threshold), and one episode of seed `seed` played against it by the planning agent.
struct TableHuman {
    start: FactoredBelief,
    forward: SymmetricNoise,
    score: EntropyScore,
}

impl TableHuman {
    fn new(config: &ZonesConfig, f: GainFn) -> Self {
        let w: Vec<f64> = (0..config.n_zones)
            .map(|z| [100.0, 50.0, 10.0, 10.0, 1.0][z % 5])
            .collect();
        Self {
            start: FactoredBelief::uniform(
                Layout::uniform(config.n_objects, config.n_zones).unwrap(),
            ),
            forward: SymmetricNoise::new(0.0).unwrap(),
            score: EntropyScore::new(
                Weights::repeated(&w, config.n_objects).unwrap(),
                ScoreParams {
                    f,
                    ..ScoreParams::default()
                },
            )
            .unwrap(),
        }
    }

    fn play(
        &self,
        config: &ZonesConfig,
        seed: u64,
        episode: &EpisodeConfig,
        observer: &mut dyn Observer,
    ) -> EpisodeSummary {
        let human = Human {
            forward: &self.forward,
            score: &self.score,
            start: &self.start,
        };
        let mut d = ZonesDomain::new(config.clone(), seed).unwrap();
        run_episode(
            &mut d,
            &human,
            &mut KnownScore(&self.score),
            episode,
            observer,
        )
        .unwrap()
    }
}

/// One episode through core's runner, as `infogive run` plays it (f = identity, the
/// Table 1 weights): true when every object was recovered within `step_cap` steps.
fn runner_episode_terminates(config: &ZonesConfig, seed: u64, step_cap: usize) -> bool {
    let episode = EpisodeConfig {
        step_cap,
        mode: PlanMode::Pruned { beam_width: 16 },
        ..EpisodeConfig::default()
    };
    TableHuman::new(config, GainFn::Identity)
        .play(config, seed, &episode, &mut NoObserver)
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
    for seed in [33, 44, 101, 114] {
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
        !runner_episode_terminates(&without, 33, 600),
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
    for f in [GainFn::Identity, GainFn::Square, GainFn::Log] {
        let human = TableHuman::new(&config, f);
        let mut observer = InfoBeforeDetect::default();
        for seed in 0..12 {
            observer.detected = false;
            human.play(&config, seed, &EpisodeConfig::default(), &mut observer);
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

/// Plan records and steps in order: (t, searched, planned informations) and (t, info).
#[derive(Default)]
struct Windows {
    events: Vec<Event>,
}

enum Event {
    Plan {
        t: usize,
        reason: String,
        searched: bool,
        window: usize,
    },
    Step {
        t: usize,
        action: String,
        told: bool,
    },
}

impl Observer for Windows {
    fn plan(&mut self, r: &infogive_core::observer::PlanRecord<'_>) {
        self.events.push(Event::Plan {
            t: r.t,
            reason: r.reason.to_owned(),
            searched: r.stats.nodes > 0,
            window: r.planned_info.len(),
        });
    }
    fn step(&mut self, r: &infogive_core::observer::StepRecord<'_>) {
        self.events.push(Event::Step {
            t: r.t,
            action: r.action.to_owned(),
            told: r.info.is_some(),
        });
    }
}

/// A step at which nothing can be told (every information under the threshold) is given null
/// without a search, and the window is planned at a later step: the start plan of every
/// episode that begins with a `Move` (the agent's belief is still the human's), and every
/// information given comes from a searched plan.
#[test]
fn a_step_with_nothing_to_tell_defers_its_window() {
    let config = ZonesConfig::default();
    let human = TableHuman::new(&config, GainFn::Identity);
    let (mut deferred_starts, mut horizons_after_deferral) = (0, 0);
    for seed in 0..12 {
        let mut w = Windows::default();
        human.play(&config, seed, &EpisodeConfig::default(), &mut w);
        let first_action = w.events.iter().find_map(|e| match e {
            Event::Step { action, .. } => Some(action.clone()),
            Event::Plan { .. } => None,
        });
        // (searched, the step it was made at) of the plan in force.
        let mut in_force: Option<(bool, usize)> = None;
        for e in &w.events {
            match e {
                Event::Plan {
                    t,
                    reason,
                    searched,
                    window,
                } => {
                    if reason == "start" && !first_action.as_deref().unwrap().starts_with("Detect")
                    {
                        assert!(!searched, "seed {seed}: the start plan searched");
                        deferred_starts += 1;
                    }
                    if !searched {
                        assert_eq!(*window, 1, "seed {seed}: a deferred window of {window}");
                    }
                    if reason == "horizon" && in_force.is_some_and(|(s, _)| !s) {
                        horizons_after_deferral += 1;
                    }
                    in_force = Some((*searched, *t));
                }
                Event::Step { t, told, .. } => {
                    let (searched, at) = in_force.expect("a plan before the first step");
                    if !searched {
                        assert_eq!(at, *t, "seed {seed}: a deferred window outlived its step");
                        assert!(!told, "seed {seed}: told at {t} without a search");
                    }
                }
            }
        }
    }
    assert!(
        deferred_starts >= 6,
        "{deferred_starts} deferred starts in 12"
    );
    assert!(
        horizons_after_deferral > 0,
        "no deferred window was planned at its next step"
    );
}

/// What an episode does in the world, step by step: (action, R_E, the agent's human-facing
/// belief), and what it told.
#[derive(Default)]
struct Played {
    world: Vec<(String, f64, Vec<f64>)>,
    told: Vec<Option<usize>>,
}

impl Observer for Played {
    fn step(&mut self, r: &infogive_core::observer::StepRecord<'_>) {
        self.world.push((
            r.action.to_owned(),
            r.env_reward,
            r.agent_belief.as_flat().to_vec(),
        ));
        self.told.push(r.info);
    }
}

/// The agent plans its actions before its information, so the human's f changes what it
/// tells, never what it does: the same seed plays the same episode, action for action and
/// belief for belief, under every f (the planner's predictions along τ, which some f defer,
/// must not shift the filter's random draws). So rows of an experiment that differ only in
/// f compare the same episodes.
#[test]
fn the_human_score_changes_what_is_told_not_what_is_done() {
    let config = ZonesConfig::default();
    let mut told_differs = false;
    for seed in 0..8 {
        let played: Vec<Played> = [GainFn::Identity, GainFn::Square, GainFn::Log]
            .into_iter()
            .map(|f| {
                let mut p = Played::default();
                TableHuman::new(&config, f).play(&config, seed, &EpisodeConfig::default(), &mut p);
                p
            })
            .collect();
        for (f, p) in ["square", "log"].iter().zip(&played[1..]) {
            assert_eq!(
                p.world.len(),
                played[0].world.len(),
                "seed {seed}: {f} played another number of steps than identity"
            );
            assert!(
                p.world == played[0].world,
                "seed {seed}: {f} acted or believed otherwise than identity"
            );
            told_differs |= p.told != played[0].told;
        }
    }
    assert!(
        told_differs,
        "every f told the same: the test compares nothing"
    );
}
