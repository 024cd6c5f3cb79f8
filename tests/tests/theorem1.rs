//! Theorem 1 in practice: information never changes the acting plan. The same world run
//! with humans that want very different information takes the very same actions.

use infogive_core::observer::StepRecord;
use infogive_core::prelude::*;
use infogive_sim::gridworld::{GridConfig, GridDomain};

#[derive(Default)]
struct Actions(Vec<String>, usize);

impl Observer for Actions {
    fn step(&mut self, r: &StepRecord<'_>) {
        self.0.push(r.action.to_string());
        self.1 += usize::from(r.info.is_some());
    }
}

fn run(seed: u64, weights: &[f64], f: GainFn) -> Actions {
    let mut d = GridDomain::new(GridConfig::new(4, 3), seed).unwrap();
    let sizes: Vec<usize> = d.factors().iter().map(|f| f.values.len()).collect();
    let start = FactoredBelief::uniform(Layout::new(&sizes).unwrap());
    let score = EntropyScore::new(
        Weights::repeated(weights, sizes.len()).unwrap(),
        ScoreParams {
            f,
            ..ScoreParams::default()
        },
    )
    .unwrap();
    let forward = SymmetricNoise::new(0.0).unwrap();
    let human = Human {
        forward: &forward,
        score: &score,
        start: &start,
    };
    let mut seen = Actions::default();
    let s = run_episode(
        &mut d,
        &human,
        &mut KnownScore(&score),
        &EpisodeConfig::default(),
        &mut seen,
    )
    .unwrap();
    assert!(s.terminated);
    seen
}

#[test]
fn the_acting_plan_does_not_depend_on_the_human() {
    for seed in 0..10 {
        let a = run(seed, &[100.0, 10.0, 1.0, 1.0, 0.0], GainFn::Square);
        let b = run(seed, &[0.0, 0.0, 0.0, 0.0, 0.0], GainFn::Identity);
        let c = run(seed, &[1.0, 1.0, 100.0, 100.0, 5.0], GainFn::Log);
        assert_eq!(a.0, b.0, "seed {seed}");
        assert_eq!(a.0, c.0, "seed {seed}");
        // The humans do get different information (so the comparison means something).
        assert!(a.1 > 0 && b.1 == 0, "seed {seed}: {} vs {}", a.1, b.1);
    }
}
