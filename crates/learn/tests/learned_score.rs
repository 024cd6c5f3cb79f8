//! The learned score behind core's `Score` trait.

mod common;

use common::*;
use infogive_core::prelude::*;
use infogive_learn::prelude::*;

fn trained(spec: FeatureSpec, config: LearnedScoreConfig) -> LearnedScore {
    let mlp_config = MlpConfig {
        hidden: vec![16, 8],
        ..MlpConfig::default()
    };
    let mut mlp = Mlp::new(spec.width(), &mlp_config).unwrap();
    let x: Vec<f64> = (0..spec.width() * 100)
        .map(|i| ((i * 37) % 11) as f64 / 10.0 - 0.5)
        .collect();
    let y: Vec<f64> = (0..100).map(|i| (i % 7) as f64 - 3.0).collect();
    for _ in 0..20 {
        mlp.train_step(&x, &y);
    }
    LearnedScore::new(mlp, spec, config).unwrap()
}

fn input<'a>(
    b: &'a FactoredBelief,
    a: &'a FactoredBelief,
    given: bool,
    prev: bool,
) -> ScoreInput<'a> {
    ScoreInput {
        before: b.as_flat(),
        after: a.as_flat(),
        given,
        previous_given: prev,
    }
}

#[test]
fn is_a_send_sync_score() {
    fn assert_score<T: Score + Send + Sync + 'static>() {}
    assert_score::<LearnedScore>();
}

#[test]
fn null_information_scores_the_constant() {
    let spec = FeatureSpec::new(16).unwrap();
    let score = trained(spec, LearnedScoreConfig::default());
    let steps = random_steps(1, 3, 4, 4);
    for (b, a) in &steps {
        assert_eq!(score.score(&input(b, a, false, false)), 1e-3);
        assert_ne!(score.score(&input(b, a, true, false)), 1e-3);
    }
    let custom = trained(
        spec,
        LearnedScoreConfig {
            null_score: -2.0,
            learn_null: false,
        },
    );
    assert_eq!(
        custom.score(&input(&steps[0].0, &steps[0].1, false, false)),
        -2.0
    );
}

#[test]
fn learned_null_uses_the_network_and_the_given_bit() {
    let spec = FeatureSpec::new(16).unwrap().with_given_bit(true);
    let score = trained(
        spec,
        LearnedScoreConfig {
            learn_null: true,
            ..Default::default()
        },
    );
    let (b, a) = &random_steps(2, 1, 4, 4)[0];
    let null = score.score(&input(b, a, false, false));
    let given = score.score(&input(b, a, true, false));
    assert_ne!(null, 1e-3);
    assert_ne!(null, given);
    let mut row = vec![0.0; spec.width()];
    spec.write(b.as_flat(), a.as_flat(), false, false, &mut row);
    assert_eq!(null, score.mlp().predict(&row));
}

#[test]
fn batch_equals_one_by_one_to_the_bit() {
    for (spec, learn_null) in [
        (FeatureSpec::new(16).unwrap(), false),
        (
            FeatureSpec::new(16)
                .unwrap()
                .with_given_bit(true)
                .with_history_bit(true),
            true,
        ),
    ] {
        let config = LearnedScoreConfig {
            learn_null,
            ..Default::default()
        };
        // Two copies of one network: each has its own identity in the prediction cache, so
        // the one-by-one scores are computed afresh, not served from the batch's.
        let batched = trained(spec, config);
        let single = trained(spec, config);
        let steps = random_steps(3, 40, 4, 4);
        let before = &steps[0].0;
        let mut afters = Vec::new();
        let mut given = Vec::new();
        for (i, (_, a)) in steps.iter().enumerate() {
            afters.extend_from_slice(a.as_flat());
            given.push(i % 3 != 0);
        }
        let mut row = vec![0.0; spec.width()];
        for prev in [false, true] {
            let one_by_one: Vec<f64> = steps
                .iter()
                .enumerate()
                .map(|(i, (_, a))| single.score(&input(before, a, given[i], prev)))
                .collect();
            let mut out = vec![f64::NAN; steps.len()];
            batched.score_batch(before.as_flat(), &afters, &given, prev, &mut out);
            for (i, (_, a)) in steps.iter().enumerate() {
                assert_eq!(out[i].to_bits(), one_by_one[i].to_bits(), "row {i}");
                // And both are the network's own prediction, uncached.
                if given[i] || learn_null {
                    spec.write(before.as_flat(), a.as_flat(), given[i], prev, &mut row);
                    let direct = single.mlp().predict(&row);
                    assert_eq!(one_by_one[i].to_bits(), direct.to_bits(), "row {i}");
                } else {
                    assert_eq!(one_by_one[i], config.null_score, "row {i}");
                }
            }
        }
    }
}

#[test]
fn history_bit_makes_it_history_based() {
    let plain = trained(FeatureSpec::new(16).unwrap(), LearnedScoreConfig::default());
    assert!(!plain.uses_history());
    let spec = FeatureSpec::new(16).unwrap().with_history_bit(true);
    let hist = trained(spec, LearnedScoreConfig::default());
    assert!(hist.uses_history());
    let (b, a) = &random_steps(4, 1, 4, 4)[0];
    assert_ne!(
        hist.score(&input(b, a, true, false)),
        hist.score(&input(b, a, true, true))
    );
    assert_eq!(
        plain.score(&input(b, a, true, false)),
        plain.score(&input(b, a, true, true))
    );
}

#[test]
fn scores_from_many_threads() {
    let score = trained(FeatureSpec::new(16).unwrap(), LearnedScoreConfig::default());
    let steps = random_steps(5, 50, 4, 4);
    let expected: Vec<f64> = steps
        .iter()
        .map(|(b, a)| score.score(&input(b, a, true, false)))
        .collect();
    std::thread::scope(|s| {
        for t in 0..4 {
            let (score, steps, expected) = (&score, &steps, &expected);
            s.spawn(move || {
                for round in 0..10 {
                    for (i, (b, a)) in steps.iter().enumerate().skip((t + round) % 3) {
                        assert_eq!(score.score(&input(b, a, true, false)), expected[i]);
                    }
                }
            });
        }
    });
}

#[test]
fn width_mismatch_and_bad_null_are_errors() {
    let mlp = Mlp::new(
        10,
        &MlpConfig {
            hidden: vec![4],
            ..MlpConfig::default()
        },
    )
    .unwrap();
    let err = LearnedScore::new(
        mlp.clone(),
        FeatureSpec::new(9).unwrap(),
        LearnedScoreConfig::default(),
    );
    assert!(matches!(err, Err(LearnError::Shape { .. })));
    let spec = FeatureSpec::new(9).unwrap().with_given_bit(true);
    assert!(LearnedScore::new(mlp.clone(), spec, LearnedScoreConfig::default()).is_ok());
    let bad = LearnedScoreConfig {
        null_score: f64::NAN,
        learn_null: false,
    };
    let err = LearnedScore::new(mlp, spec, bad).unwrap_err();
    assert!(
        err.to_string().starts_with("learned_score.null_score"),
        "{err}"
    );
}
