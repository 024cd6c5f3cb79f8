//! Embedding infogive-core in your own agent: a small domain written against the core's
//! public traits alone, run through the determinize-and-replan runner and the planner.
//!
//! The world: three rooms, one of which has a gas leak. The agent walks from room to room
//! and sniffs (a perfect sensor); the human, who cannot see, cares most about room A. The
//! human-facing factor is "where is the leak" over {A, B, C}.
//!
//! Run with `cargo run -p infogive-core --example own_domain`.

use infogive_core::domain::{Domain, FactorSpec, Outcome};
use infogive_core::prelude::*;
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
enum Act {
    Sniff(usize),
}

impl fmt::Display for Act {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Act::Sniff(r) = self;
        write!(f, "Sniff({})", ROOMS[*r])
    }
}

const ROOMS: [&str; 3] = ["A", "B", "C"];

struct Leak {
    leak_room: usize,
    found: bool,
    infos: InfoSpace,
}

impl Domain for Leak {
    type Action = Act;
    type Observation = bool;
    /// The agent's belief: probability of the leak in each room.
    type Belief = Vec<f64>;

    fn name(&self) -> &str {
        "leak"
    }
    fn factors(&self) -> Vec<FactorSpec> {
        vec![FactorSpec {
            name: "leak".into(),
            values: ROOMS.iter().map(|r| r.to_string()).collect(),
        }]
    }
    fn info_space(&self) -> &InfoSpace {
        &self.infos
    }
    fn initial_belief(&mut self) -> Vec<f64> {
        vec![1.0 / 3.0; 3]
    }
    fn human_facing(&self, belief: &Vec<f64>) -> FactoredBelief {
        FactoredBelief::from_factors(std::slice::from_ref(belief), "leak belief")
            .expect("normalized")
    }
    fn plan_actions(&mut self, belief: &Vec<f64>) -> Vec<Act> {
        // Sniff every room that may still hold the leak, most likely first.
        let mut rooms: Vec<usize> = (0..3)
            .filter(|&r| belief[r] > 0.0 && belief[r] < 1.0)
            .collect();
        rooms.sort_by(|&a, &b| belief[b].total_cmp(&belief[a]).then(a.cmp(&b)));
        rooms.into_iter().map(Act::Sniff).collect()
    }
    fn predict(&mut self, belief: &Vec<f64>, action: &Act) -> bool {
        let Act::Sniff(r) = action;
        belief[*r] > 0.5 // the maximum-likelihood observation
    }
    fn update(&mut self, belief: &Vec<f64>, action: &Act, smelled: &bool) -> Vec<f64> {
        let Act::Sniff(r) = action;
        let mut b: Vec<f64> = (0..3)
            .map(|i| {
                if (i == *r) == *smelled {
                    belief[i]
                } else {
                    0.0
                }
            })
            .collect();
        let s: f64 = b.iter().sum();
        b.iter_mut().for_each(|p| *p /= s);
        b
    }
    fn violates(&self, predicted: &bool, actual: &bool) -> bool {
        predicted != actual
    }
    fn execute(&mut self, action: &Act) -> infogive_core::Result<Outcome<bool>> {
        let Act::Sniff(r) = action;
        let smelled = *r == self.leak_room;
        self.found |= smelled;
        Ok(Outcome {
            observation: smelled,
            reward: -1.0,
        })
    }
    fn is_done(&self) -> bool {
        self.found
    }
}

fn main() -> infogive_core::Result<()> {
    let layout = Layout::new(&[3])?;
    let infos = InfoSpace::is_and_is_not(
        &layout,
        |_| (0..3).collect(),
        |is, _, v| format!("{}(leak, {})", if is { "In" } else { "NotIn" }, ROOMS[v]),
    )?;
    let mut domain = Leak {
        leak_room: 2,
        found: false,
        infos,
    };
    let start = FactoredBelief::uniform(layout);
    let score = EntropyScore::new(
        Weights::repeated(&[10.0, 2.0, 1.0], 1)?,
        ScoreParams::default(),
    )?;
    let forward = SymmetricNoise::new(0.0)?;
    let human = Human {
        forward: &forward,
        score: &score,
        start: &start,
    };

    struct Print;
    impl Observer for Print {
        fn step(&mut self, r: &infogive_core::observer::StepRecord<'_>) {
            println!(
                "t={} {:<9} info={:?} score={:.3}",
                r.t, r.action, r.info, r.score
            );
        }
    }
    let summary = run_episode(
        &mut domain,
        &human,
        &mut KnownScore(&score),
        &EpisodeConfig::default(),
        &mut Print,
    )?;
    println!(
        "human score {:.3}, information on {} of {} steps",
        summary.human_score, summary.infos_given, summary.steps
    );
    assert!(summary.terminated);
    Ok(())
}
