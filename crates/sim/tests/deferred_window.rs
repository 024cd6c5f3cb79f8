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

/// Audits one episode per (seed, T_H noise, random start) and f, each domain from
/// `domain(seed)`; asserts no deferral where an information reached the threshold, at least
/// `least` deferrals in all, and some searched plans.
fn audit_all<D: Domain>(
    what: &str,
    runs: impl Iterator<Item = (u64, f64, bool)>,
    fs: &[GainFn],
    w: &[f64],
    least: usize,
    mut domain: impl FnMut(u64) -> D,
) {
    let (mut deferred, mut searched) = (0, 0);
    for (seed, epsilon, random) in runs {
        for &f in fs {
            let mut d = domain(seed);
            let sizes: Vec<usize> = d.factors().iter().map(|s| s.values.len()).collect();
            let layout = Layout::new(&sizes).unwrap();
            let start = if random {
                random_start(&layout, seed)
            } else {
                FactoredBelief::uniform(layout)
            };
            let (n, m, worst) = audit(&mut d, w, epsilon, &start, f);
            assert!(
                worst < ScoreParams::default().threshold,
                "{what}, seed {seed}, ε {epsilon}, {f:?}: deferred where an information gains {worst}"
            );
            deferred += n;
            searched += m;
        }
    }
    assert!(
        deferred >= least,
        "{what}: only {deferred} deferred windows"
    );
    assert!(searched > 0, "{what}: nothing searched");
}

#[test]
fn the_gridworld_defers_only_where_nothing_reaches_the_threshold() {
    let runs = (0..24).map(|s| (s, [0.0, 0.05, 0.1][s as usize % 3], s % 2 == 1));
    let fs = [GainFn::Identity, GainFn::Square, GainFn::Log];
    audit_all(
        "gridworld",
        runs,
        &fs,
        &[100.0, 10.0, 1.0, 1.0, 0.0],
        10,
        |seed| GridDomain::new(GridConfig::new(4, 2), seed).unwrap(),
    );
}

#[test]
fn the_zones_defer_only_where_nothing_reaches_the_threshold() {
    let config = ZonesConfig {
        n_objects: 3,
        ..ZonesConfig::default()
    };
    let runs = [
        (0, 0.0, false),
        (1, 0.05, false),
        (2, 0.05, true),
        (3, 0.0, true),
    ];
    let fs = [GainFn::Identity, GainFn::Log];
    audit_all(
        "zones",
        runs.into_iter(),
        &fs,
        &[100.0, 50.0, 10.0, 10.0, 1.0],
        8,
        |seed| ZonesDomain::new(config.clone(), seed).unwrap(),
    );
}
