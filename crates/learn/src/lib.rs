//! # infogive-learn
//!
//! Learning the human's score online (§5.2, Algorithm 3 of Chitnis, Kaelbling &
//! Lozano-Pérez, CoRL 2018) with a hand-written fully connected regressor on nalgebra:
//!
//! - [`mlp`]: the network (§6: hidden layers [100, 50], sigmoid, gradient descent with
//!   learning rate 0.1, ℓ2 scale 1e−7, batch 100), forward and backward as whole-batch
//!   matrix products into reused buffers.
//! - [`features`]: its input, the change in p ln p of every entry of the human's belief.
//! - [`learned_score`]: the trained network as core's [`infogive_core::score::Score`],
//!   so the planner maximizes it in place of the true score.
//! - [`train`]: the domain-free parts of Algorithm 3: the dataset D, minibatch sampling,
//!   the ε schedule, a noisy simulated human.
//!
//! ```
//! use infogive_core::prelude::*;
//! use infogive_learn::prelude::*;
//!
//! // A human with one location of four types, weights {10, 5, 1, 1}, the paper's score.
//! let layout = Layout::uniform(1, 4).unwrap();
//! let weights = Weights::repeated(&[10.0, 5.0, 1.0, 1.0], 1).unwrap();
//! let truth = EntropyScore::new(weights, ScoreParams::default()).unwrap();
//! let forward = SymmetricNoise::new(0.0).unwrap();
//! let before = FactoredBelief::uniform(layout);
//! let mut human = NoisyHuman::new(0.1, 7).unwrap();
//!
//! // Record the noisy scores of telling the human "the object is of type v".
//! let features = FeatureSpec::new(4).unwrap();
//! let config = MlpConfig { hidden: vec![8], ..MlpConfig::default() };
//! let mut learner =
//!     OnlineLearner::new(features, &config, LearnedScoreConfig::default(), 1, None).unwrap();
//! for v in 0..4 {
//!     let info = Information::is_value(0, v, "At");
//!     let after = human_update(&forward, &before, Some((&info, 1.0)));
//!     let step = ScoreInput { before: before.as_flat(), after: after.as_flat(),
//!                             given: true, previous_given: false };
//!     let (_, noisy) = human.observe(&truth, &step);
//!     learner.record(&step, noisy);
//! }
//! let first = learner.train_step().unwrap();
//! for _ in 0..2000 {
//!     learner.train_step();
//! }
//! assert!(learner.train_step().unwrap() < first);
//!
//! // The learned score plugs into the planner; null information scores 1e-3.
//! let learned = learner.score();
//! let null = ScoreInput { before: before.as_flat(), after: before.as_flat(),
//!                         given: false, previous_given: false };
//! assert_eq!(learned.score(&null), 1e-3);
//! ```
#![warn(missing_docs)]

pub mod activation;
pub mod agent;
mod cache;
mod error;
pub mod features;
mod first_layer;
pub mod learned_score;
pub mod mlp;
mod product;
pub mod train;

pub use error::{LearnError, Result};

/// The names most users need.
pub mod prelude {
    pub use crate::activation::Activation;
    pub use crate::agent::{AgentConfig, LearningAgent, human_noise_seed};
    pub use crate::error::{LearnError, Result};
    pub use crate::features::FeatureSpec;
    pub use crate::learned_score::{LearnedScore, LearnedScoreConfig};
    pub use crate::mlp::{Mlp, MlpConfig, Scratch};
    pub use crate::train::{Dataset, EpsilonSchedule, MinibatchSampler, NoisyHuman, OnlineLearner};
}
