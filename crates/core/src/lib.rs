//! # infogive-core
//!
//! What information should an agent give a human teammate who cannot see what it sees?
//! This crate implements the model and planner of Chitnis, Kaelbling & Lozano-Pérez,
//! *Learning What Information to Give in Partially Observed Domains* (CoRL 2018):
//! factored beliefs, weighted entropy (§3.2), the human model with Jeffrey's rule (§4),
//! the score R_H (§5.1), the information planner (Algorithm 2: a longest path through a
//! DAG of human beliefs) and the determinize-and-replan runner over a domain trait.
//!
//! ## Start here: your own domain
//!
//! `examples/own_domain.rs` is the place to start: a small domain (three rooms, a gas leak,
//! a human who cares most about room A) written against this crate's public traits alone —
//! [`domain::Domain`] for the world and the agent's belief, [`runner::run_episode`] for
//! determinize-and-replan, [`observer::Observer`] for what happens. Run it with
//! `cargo run -p infogive-core --example own_domain`.
//!
//! ## The model in a few lines
//!
//! ```
//! use infogive_core::prelude::*;
//!
//! // Figure 2's human: one location, four types, uniform belief, weights {10, 5, 1, 1}.
//! let layout = Layout::uniform(1, 4).unwrap();
//! let human = FactoredBelief::uniform(layout.clone());
//! let weights = Weights::repeated(&[10.0, 5.0, 1.0, 1.0], 1).unwrap();
//! let score = EntropyScore::new(weights.clone(), ScoreParams::default()).unwrap();
//! let forward = SymmetricNoise::new(0.0).unwrap();
//!
//! // The agent has ruled out T1, T2 and T3: it knows the object is T4.
//! let agent = FactoredBelief::from_factors(&[vec![0.0, 0.0, 0.0, 1.0]], "agent").unwrap();
//! let at_t4 = Information::is_value(0, 3, "At(T4, L)");
//! let after = human_update(&forward, &human, Some((&at_t4, at_t4.marginal(&agent))));
//! let gain = weighted_gain(&human, &after, &weights);
//! assert!((gain - (10.0 + 5.0 + 1.0 + 1.0) * 0.25 * 4f64.ln()).abs() < 1e-12);
//! assert!(score.score(&ScoreInput { before: human.as_flat(), after: after.as_flat(),
//!                                   given: true, previous_given: false }) > 5.0);
//! ```
#![warn(missing_docs)]

pub mod belief;
pub mod domain;
pub mod entropy;
mod error;
pub mod human;
pub mod info;
pub mod observer;
pub mod planner;
pub mod runner;
pub mod score;

pub use error::{CoreError, Result};

/// The names most users need.
pub mod prelude {
    pub use crate::belief::{FactoredBelief, Layout};
    pub use crate::domain::{Domain, FactorSpec, Outcome};
    pub use crate::entropy::{Weights, weighted_entropy, weighted_gain};
    pub use crate::error::{CoreError, Result};
    pub use crate::human::{
        ForwardModel, SymmetricNoise, human_update, jeffrey_update, try_human_update,
    };
    pub use crate::info::{InfoSpace, Information};
    pub use crate::observer::{EpisodeSummary, NoObserver, Observer};
    pub use crate::planner::{InfoPlan, InfoPlanner, PlanMode, PlanProblem};
    pub use crate::runner::{
        EpisodeConfig, ExactReport, Human, InfoAgent, KnownScore, ScoreReport, run_episode,
        run_episode_reported,
    };
    pub use crate::score::{EntropyScore, GainFn, Score, ScoreInput, ScoreParams};
}
