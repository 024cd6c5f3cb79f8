//! Settings and data an embedder may hand the learning crate that once panicked later,
//! aborted on an allocation, or turned the network into NaN.

use infogive_core::runner::InfoAgent;
use infogive_core::score::ScoreInput;
use infogive_learn::mlp::{MAX_HIDDEN_LAYERS, MAX_HIDDEN_WIDTH, MAX_PARAMS};
use infogive_learn::prelude::*;

fn step<'a>(before: &'a [f64], after: &'a [f64]) -> ScoreInput<'a> {
    ScoreInput {
        before,
        after,
        given: true,
        previous_given: false,
    }
}

#[test]
fn networks_too_big_for_memory_are_errors_before_any_allocation() {
    let cases = [
        MlpConfig {
            hidden: vec![1 << 20],
            ..MlpConfig::default()
        },
        MlpConfig {
            hidden: vec![8; MAX_HIDDEN_LAYERS + 1],
            ..MlpConfig::default()
        },
        MlpConfig {
            hidden: vec![MAX_HIDDEN_WIDTH, MAX_HIDDEN_WIDTH],
            ..MlpConfig::default()
        },
        MlpConfig {
            hidden: vec![16],
            batch_size: 1 << 20,
            ..MlpConfig::default()
        },
    ];
    for config in &cases {
        assert!(config.check().is_err(), "{:?}", config.hidden.len());
        assert!(Mlp::new(8, config).is_err());
    }
    // The input layer counts too: one wide hidden layer on a wide input.
    let wide = MlpConfig {
        hidden: vec![MAX_HIDDEN_WIDTH],
        ..MlpConfig::default()
    };
    assert!(wide.check().is_ok());
    let err = Mlp::new(MAX_PARAMS / MAX_HIDDEN_WIDTH + 1, &wide).unwrap_err();
    assert!(err.to_string().contains("parameters"), "{err}");
    // Rates past the bound would overflow on the first steps.
    for (lr, l2) in [(1e308, 0.0), (0.1, 1e308), (0.0, 0.0), (f64::NAN, 0.0)] {
        let c = MlpConfig {
            learning_rate: lr,
            l2,
            ..MlpConfig::default()
        };
        assert!(c.check().is_err(), "lr {lr}, l2 {l2}");
    }
}

#[test]
fn a_target_scale_that_would_overflow_is_an_error_at_construction() {
    for scale in [1e-312, 1e-101, 1e101, 0.0, f64::NAN] {
        let c = AgentConfig {
            target_scale: scale,
            ..AgentConfig::default()
        };
        assert!(
            LearningAgent::new(8, &c, 1).is_err(),
            "target_scale {scale}"
        );
    }
    let c = AgentConfig {
        target_scale: 1e-100,
        ..AgentConfig::default()
    };
    let agent = LearningAgent::new(8, &c, 1).unwrap();
    let _ = agent.planning_score();
    assert!(NoisyHuman::new(1e101, 1).is_err());
    assert!(NoisyHuman::new(1e100, 1).is_ok());
}

#[test]
fn scores_that_are_not_finite_are_not_learned() {
    let small = MlpConfig {
        hidden: vec![8],
        batch_size: 4,
        ..MlpConfig::default()
    };
    let c = AgentConfig {
        mlp: small.clone(),
        ..AgentConfig::default()
    };
    let mut agent = LearningAgent::new(4, &c, 1).unwrap();
    let (before, after) = ([0.5, 0.5, 0.5, 0.5], [1.0, 0.0, 0.5, 0.5]);
    for (t, s) in [f64::NAN, f64::INFINITY, 2.0, f64::NEG_INFINITY]
        .into_iter()
        .enumerate()
    {
        agent.feedback(t, &step(&before, &after), s);
    }
    let predicted = agent.predict(&step(&before, &after));
    assert!(predicted.is_finite(), "{predicted}");

    let mut learner = OnlineLearner::new(
        FeatureSpec::new(4).unwrap(),
        &small,
        LearnedScoreConfig::default(),
        3,
        None,
    )
    .unwrap();
    assert!(!learner.record(&step(&before, &after), f64::NAN));
    assert!(!learner.record(&step(&before, &after), f64::INFINITY));
    assert!(learner.record(&step(&before, &after), 1.0));
    let loss = learner.train_step().unwrap();
    assert!(loss.is_finite());
}

#[test]
fn epsilon_before_the_first_episode_is_the_start() {
    let e = EpsilonSchedule::new(1.0, 0.01, 20.0).unwrap();
    assert_eq!(e.at(-20.0), 1.0);
}
