//! Shared instances for the infogive benchmarks.
//!
//! [`grid_sweep`] builds planning problems shaped like the paper's grid rows: τ_{B_A} from
//! a scripted sweep of an N×N grid (move to the next cell in snake order, then Detect each
//! type until found, then Recover), K = 4 types + empty, objects at M random cells, and
//! |I| = 2·4·N² (+ null).
#![warn(missing_docs)]

use infogive_core::planner::PlanProblem;
use infogive_core::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Number of object types.
pub const K: usize = 4;

/// A planning problem and everything it borrows.
pub struct SweepInstance {
    /// B_H⁰ (uniform).
    pub start: FactoredBelief,
    /// τ_{B_A}.
    pub trajectory: Vec<FactoredBelief>,
    /// At/NotAt for every type and cell.
    pub infos: InfoSpace,
    /// The weights used by the paper-like human: {T1: 10, T2: 5, T3: 1, T4: 1, empty: 1}.
    pub weights: Weights,
}

impl SweepInstance {
    /// The human's score with f.
    pub fn score(&self, f: GainFn) -> EntropyScore {
        EntropyScore::new(
            self.weights.clone(),
            ScoreParams {
                f,
                ..ScoreParams::default()
            },
        )
        .expect("valid score")
    }

    /// The planning problem over the first `steps` steps of the sweep (all: `usize::MAX`).
    pub fn problem<'a>(
        &'a self,
        forward: &'a dyn ForwardModel,
        score: &'a dyn Score,
        steps: usize,
    ) -> PlanProblem<'a> {
        PlanProblem {
            forward,
            score,
            start: &self.start,
            trajectory: &self.trajectory[..steps.min(self.trajectory.len())],
            infos: &self.infos,
            previous_given: false,
        }
    }
}

/// The scripted sweep of an `n`×`n` grid with `m` objects (seeded).
pub fn grid_sweep(n: usize, m: usize, seed: u64) -> SweepInstance {
    let cells = n * n;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut contents = vec![K; cells];
    let mut placed = 0;
    while placed < m.min(cells) {
        let c = rng.random_range(0..cells);
        if contents[c] == K {
            contents[c] = rng.random_range(0..K);
            placed += 1;
        }
    }
    let layout = Layout::uniform(cells, K + 1).expect("layout");
    let mut belief = FactoredBelief::uniform(layout.clone()).to_factors();
    let mut trajectory = Vec::new();
    let mut push = |b: &Vec<Vec<f64>>| {
        trajectory.push(FactoredBelief::from_factors(b, "sweep").expect("belief"))
    };
    for row in 0..n {
        for i in 0..n {
            let col = if row % 2 == 0 { i } else { n - 1 - i };
            let cell = row * n + col;
            if cell != 0 {
                push(&belief); // Move
            }
            for t in 0..K {
                if contents[cell] == t {
                    belief[cell] = (0..=K).map(|v| if v == t { 1.0 } else { 0.0 }).collect();
                    push(&belief); // Detect, positive
                    belief[cell] = (0..=K).map(|v| if v == K { 1.0 } else { 0.0 }).collect();
                    push(&belief); // Recover
                    break;
                }
                belief[cell][t] = 0.0;
                let s: f64 = belief[cell].iter().sum();
                belief[cell].iter_mut().for_each(|p| *p /= s);
                push(&belief); // Detect, negative
            }
        }
    }
    let infos = InfoSpace::is_and_is_not(
        &layout,
        |_| (0..K).collect(),
        |is, k, v| {
            format!(
                "{}(T{}, ({}, {}))",
                if is { "At" } else { "NotAt" },
                v + 1,
                k / n,
                k % n
            )
        },
    )
    .expect("info space");
    let weights = Weights::repeated(&[10.0, 5.0, 1.0, 1.0, 1.0], cells).expect("weights");
    SweepInstance {
        start: FactoredBelief::uniform(layout),
        trajectory,
        infos,
        weights,
    }
}
