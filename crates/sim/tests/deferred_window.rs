//! The deferred window (docs/ARCHITECTURE.md): the runner gives null without a search only
//! at a step where every information would gain less than the threshold. Each unsearched plan
//! record is audited here against gains computed independently, from the record's own human
//! belief and agent belief, in both domains, with T_H noise and a human who does not start
//! where the agent does.

use infogive_core::domain::Domain;
use infogive_core::observer::{Observer, PlanRecord};
use infogive_core::prelude::*;
use infogive_sim::gridworld::{GridConfig, GridDomain};
use infogive_sim::zones::{ZonesConfig, ZonesDomain};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Checks every unsearched plan record: each information's gain S_w(B_H) − S_w(B_H'), with
/// B_H' = Jeffrey(T_H(B_H), i, B_A(i)), is below the threshold.
struct Audit<'a> {
    forward: &'a dyn ForwardModel,
    score: &'a EntropyScore,
    infos: &'a InfoSpace,
    deferred: usize,
    searched: usize,
    /// The largest gain of any information at a deferred step.
    worst: f64,
}

impl Observer for Audit<'_> {
    fn plan(&mut self, r: &PlanRecord<'_>) {
        if r.stats.nodes > 0 {
            self.searched += 1;
            return;
        }
        self.deferred += 1;
        assert_eq!(r.planned_info, [None]);
        let before = self.score.entropy_flat(r.start_belief.as_flat());
        let agent = &r.agent_belief_trajectory[0];
        for info in self.infos.iter() {
            let after = human_update(
                self.forward,
                r.start_belief,
                Some((info, info.marginal(agent))),
            );
            let gain = before - self.score.entropy_flat(after.as_flat());
            self.worst = self.worst.max(gain);
        }
    }
}

/// A random B_H⁰ on `layout`: every value possible, none certain.
fn random_start(layout: &Layout, seed: u64) -> FactoredBelief {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let factors: Vec<Vec<f64>> = (0..layout.num_factors())
        .map(|k| {
            let raw: Vec<f64> = (0..layout.size(k))
                .map(|_| rng.random_range(0.2..1.0))
                .collect();
            let total: f64 = raw.iter().sum();
            raw.iter().map(|x| x / total).collect()
        })
        .collect();
    FactoredBelief::from_factors(&factors, "start").unwrap()
}

/// Plays `domain` against a human with weights `w` per value (repeated over factors), T_H
/// noise `epsilon` and start `start`, and returns (deferred, searched, largest gain at a
/// deferred step).
fn audit<D: Domain>(
    domain: &mut D,
    w: &[f64],
    epsilon: f64,
    start: &FactoredBelief,
    f: GainFn,
) -> (usize, usize, f64) {
    let layout = start.layout();
    let score = EntropyScore::new(
        Weights::repeated(w, layout.num_factors()).unwrap(),
        ScoreParams {
            f,
            ..ScoreParams::default()
        },
    )
    .unwrap();
    let forward = SymmetricNoise::new(epsilon).unwrap();
    let infos = domain.info_space().clone();
    let human = Human {
        forward: &forward,
        score: &score,
        start,
    };
    let mut observer = Audit {
        forward: &forward,
        score: &score,
        infos: &infos,
        deferred: 0,
        searched: 0,
        worst: f64::NEG_INFINITY,
    };
    run_episode(
        domain,
        &human,
        &mut KnownScore(&score),
        &EpisodeConfig::default(),
        &mut observer,
    )
    .unwrap();
    (observer.deferred, observer.searched, observer.worst)
}

fn assert_audited(what: &str, (deferred, searched, worst): (usize, usize, f64), least: usize) {
    assert!(
        deferred >= least,
        "{what}: only {deferred} deferred windows"
    );
    assert!(searched > 0, "{what}: nothing searched");
    assert!(
        worst < ScoreParams::default().threshold,
        "{what}: deferred at a step where an information gains {worst}"
    );
}

#[test]
fn the_gridworld_defers_only_where_nothing_reaches_the_threshold() {
    let w = [100.0, 10.0, 1.0, 1.0, 0.0];
    let mut totals = (0, 0, f64::NEG_INFINITY);
    for (seed, epsilon, random) in
        (0..24).map(|s| (s, [0.0, 0.05, 0.1][s as usize % 3], s % 2 == 1))
    {
        for f in [GainFn::Identity, GainFn::Square, GainFn::Log] {
            let mut d = GridDomain::new(GridConfig::new(4, 2), seed).unwrap();
            let layout = Layout::new(
                &d.factors()
                    .iter()
                    .map(|s| s.values.len())
                    .collect::<Vec<_>>(),
            )
            .unwrap();
            let start = if random {
                random_start(&layout, seed)
            } else {
                FactoredBelief::uniform(layout)
            };
            let r = audit(&mut d, &w, epsilon, &start, f);
            assert!(
                r.2 < 1.0,
                "seed {seed}, ε {epsilon}, {f:?}: a deferral at gain {}",
                r.2
            );
            totals = (totals.0 + r.0, totals.1 + r.1, totals.2.max(r.2));
        }
    }
    assert_audited("gridworld", totals, 10);
}

#[test]
fn the_zones_defer_only_where_nothing_reaches_the_threshold() {
    let config = ZonesConfig {
        n_objects: 3,
        ..ZonesConfig::default()
    };
    let w = [100.0, 50.0, 10.0, 10.0, 1.0];
    let mut totals = (0, 0, f64::NEG_INFINITY);
    for (seed, epsilon, random) in [
        (0, 0.0, false),
        (1, 0.05, false),
        (2, 0.05, true),
        (3, 0.0, true),
    ] {
        for f in [GainFn::Identity, GainFn::Log] {
            let mut d = ZonesDomain::new(config.clone(), seed).unwrap();
            let layout = Layout::uniform(config.n_objects, config.n_zones).unwrap();
            let start = if random {
                random_start(&layout, seed)
            } else {
                FactoredBelief::uniform(layout)
            };
            let r = audit(&mut d, &w, epsilon, &start, f);
            assert!(
                r.2 < 1.0,
                "seed {seed}, ε {epsilon}, {f:?}: a deferral at gain {}",
                r.2
            );
            totals = (totals.0 + r.0, totals.1 + r.1, totals.2.max(r.2));
        }
    }
    assert_audited("zones", totals, 8);
}
