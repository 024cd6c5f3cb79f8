//! The network's contract: shapes, determinism, batching, buffer reuse, config errors.

use infogive_learn::mlp::PREDICT_CHUNK;
use infogive_learn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random(seed: u64, len: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..len).map(|_| rng.random_range(-0.4..0.4)).collect()
}

fn small() -> MlpConfig {
    MlpConfig {
        hidden: vec![12, 6],
        batch_size: 10,
        seed: 3,
        ..MlpConfig::default()
    }
}

#[test]
fn defaults_are_the_papers() {
    let c = MlpConfig::default();
    assert_eq!(c.hidden, vec![100, 50]);
    assert_eq!(c.activation, Activation::Sigmoid);
    assert_eq!(c.learning_rate, 0.1);
    assert_eq!(c.l2, 1e-7);
    assert_eq!(c.batch_size, 100);
    let mlp = Mlp::new(180, &c).unwrap();
    assert_eq!(mlp.num_params(), 180 * 100 + 100 + 100 * 50 + 50 + 50 + 1);
    let shapes: Vec<_> = mlp.layers().iter().map(|l| l.weights().shape()).collect();
    assert_eq!(shapes, vec![(100, 180), (50, 100), (1, 50)]);
    // Glorot uniform bounds, zero biases.
    let a = (6.0f64 / 280.0).sqrt();
    assert!(mlp.layers()[0].weights().iter().all(|w| w.abs() < a));
    assert!(
        mlp.layers()
            .iter()
            .all(|l| l.bias().iter().all(|&b| b == 0.0))
    );
}

#[test]
fn a_training_step_keeps_shapes() {
    let mut mlp = Mlp::new(7, &small()).unwrap();
    let shapes = |m: &Mlp| -> Vec<_> {
        m.layers()
            .iter()
            .map(|l| (l.weights().shape(), l.bias().len()))
            .collect()
    };
    let before = shapes(&mlp);
    let x = random(1, 7 * 10);
    let y = random(2, 10);
    let mut out = vec![0.0; 10];
    for _ in 0..3 {
        let mse = mlp.train_step(&x, &y);
        assert!(mse.is_finite());
        mlp.predict_batch(&x, &mut out, &mut Scratch::default());
        assert_eq!(shapes(&mlp), before);
        assert_eq!(out.len(), 10);
        assert!(out.iter().all(|p| p.is_finite()));
    }
    // Smaller and larger batches than batch_size work too.
    assert!(mlp.train_step(&x[..14], &y[..2]).is_finite());
    let (x3, y3) = (random(3, 7 * 25), random(4, 25));
    assert!(mlp.train_step(&x3, &y3).is_finite());
    assert_eq!(shapes(&mlp), before);
}

#[test]
fn same_seed_same_network_and_training() {
    let x = random(5, 7 * 10);
    let y = random(6, 10);
    let run = |seed: u64| {
        let mut mlp = Mlp::new(7, &MlpConfig { seed, ..small() }).unwrap();
        let losses: Vec<f64> = (0..20).map(|_| mlp.train_step(&x, &y)).collect();
        (mlp.params_flat(), losses)
    };
    let (a, la) = run(9);
    let (b, lb) = run(9);
    assert_eq!(a, b);
    assert_eq!(la, lb);
    let (c, _) = run(10);
    assert_ne!(a, c);
    assert_eq!(
        Mlp::new(7, &small()).unwrap(),
        Mlp::new(7, &small()).unwrap()
    );
}

#[test]
fn training_lowers_the_loss() {
    let mut mlp = Mlp::new(7, &small()).unwrap();
    let x = random(7, 7 * 10);
    let y: Vec<f64> = x.chunks(7).map(|r| r.iter().sum::<f64>()).collect();
    let first = mlp.train_step(&x, &y);
    let mut last = first;
    for _ in 0..3000 {
        last = mlp.train_step(&x, &y);
    }
    assert!(last < 0.2 * first, "{first} -> {last}");
}

#[test]
fn batched_prediction_equals_row_by_row() {
    let mlp = Mlp::new(7, &small()).unwrap();
    let rows = 2 * PREDICT_CHUNK + 17;
    let x = random(8, 7 * rows);
    let mut batch = vec![0.0; rows];
    let mut scratch = Scratch::default();
    mlp.predict_batch(&x, &mut batch, &mut scratch);
    // To the bit, whatever the batch: one row, a few, a chunk boundary.
    for (r, &p) in batch.iter().enumerate() {
        assert_eq!(p, mlp.predict(&x[7 * r..7 * (r + 1)]), "row {r}");
    }
    for len in [2, 5, 6, 7, 40, PREDICT_CHUNK + 1] {
        let start = 3;
        let mut part = vec![0.0; len];
        mlp.predict_batch(&x[7 * start..7 * (start + len)], &mut part, &mut scratch);
        assert_eq!(&part[..], &batch[start..start + len], "batch of {len}");
    }
    mlp.predict_batch(&[], &mut [], &mut scratch);
}

#[test]
fn prediction_equals_the_training_forward_pass() {
    let mut mlp = Mlp::new(7, &small()).unwrap();
    let x = random(9, 7 * 10);
    let zeros = vec![0.0; 10];
    // With targets 0 the gradient's MSE is the mean square of the predictions.
    let mse = mlp.gradient(&x, &zeros);
    let mut p = vec![0.0; 10];
    mlp.predict_batch(&x, &mut p, &mut Scratch::default());
    let direct = p.iter().map(|v| v * v).sum::<f64>() / 10.0;
    assert!((mse - direct).abs() <= 1e-12 * direct);
}

#[test]
fn predicts_from_many_threads() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Mlp>();
    let mut mlp = Mlp::new(7, &small()).unwrap();
    let x = random(10, 7 * 300);
    let y = random(11, 300);
    for _ in 0..10 {
        mlp.train_step(&x[..70], &y[..10]);
    }
    let mut expected = vec![0.0; 300];
    mlp.predict_batch(&x, &mut expected, &mut Scratch::default());
    std::thread::scope(|s| {
        for _ in 0..4 {
            s.spawn(|| {
                let mut scratch = Scratch::default();
                let mut out = vec![0.0; 300];
                for _ in 0..20 {
                    mlp.predict_batch(&x, &mut out, &mut scratch);
                    assert_eq!(out, expected);
                }
            });
        }
    });
}

#[test]
fn bad_configs_name_the_field() {
    let cases: Vec<(MlpConfig, &str)> = vec![
        (
            MlpConfig {
                hidden: vec![100, 0],
                ..MlpConfig::default()
            },
            "mlp.hidden[1]",
        ),
        (
            MlpConfig {
                learning_rate: 0.0,
                ..MlpConfig::default()
            },
            "mlp.learning_rate",
        ),
        (
            MlpConfig {
                learning_rate: f64::NAN,
                ..MlpConfig::default()
            },
            "mlp.learning_rate",
        ),
        (
            MlpConfig {
                l2: -1e-7,
                ..MlpConfig::default()
            },
            "mlp.l2",
        ),
        (
            MlpConfig {
                l2: f64::INFINITY,
                ..MlpConfig::default()
            },
            "mlp.l2",
        ),
        (
            MlpConfig {
                batch_size: 0,
                ..MlpConfig::default()
            },
            "mlp.batch_size",
        ),
    ];
    for (config, field) in cases {
        let err = Mlp::new(10, &config).unwrap_err();
        match &err {
            LearnError::OutOfRange { name, allowed, .. } => {
                assert_eq!(name, field);
                assert!(!allowed.is_empty());
            }
            other => panic!("{other:?}"),
        }
        assert!(err.to_string().starts_with(field), "{err}");
    }
    assert!(Mlp::new(0, &MlpConfig::default()).is_err());
    assert!(
        MlpConfig {
            hidden: vec![],
            ..MlpConfig::default()
        }
        .check()
        .is_ok()
    );
}

#[test]
fn config_parses_with_defaults_and_rejects_unknown_fields() {
    let c: MlpConfig = serde_json::from_str(r#"{"hidden": [10], "activation": "tanh"}"#).unwrap();
    assert_eq!(c.hidden, vec![10]);
    assert_eq!(c.activation, Activation::Tanh);
    assert_eq!(c.learning_rate, 0.1);
    assert!(serde_json::from_str::<MlpConfig>(r#"{"hiden": [10]}"#).is_err());
}

#[test]
fn params_round_trip() {
    let mut a = Mlp::new(7, &small()).unwrap();
    let b = Mlp::new(
        7,
        &MlpConfig {
            seed: 99,
            ..small()
        },
    )
    .unwrap();
    a.set_params_flat(&b.params_flat());
    assert_eq!(a.params_flat(), b.params_flat());
    let x = random(12, 7);
    assert_eq!(a.predict(&x), b.predict(&x));
}

#[test]
fn the_papers_network_predicts_the_same_in_any_batch() {
    let mlp = Mlp::new(180, &MlpConfig::default()).unwrap();
    let rows = 600;
    let x = random(13, 180 * rows);
    let mut all = vec![0.0; rows];
    let mut scratch = Scratch::default();
    mlp.predict_batch(&x, &mut all, &mut scratch);
    for (start, len) in [(0, 1), (7, 3), (10, 6), (100, 33), (257, 300)] {
        let mut part = vec![0.0; len];
        mlp.predict_batch(
            &x[180 * start..180 * (start + len)],
            &mut part,
            &mut scratch,
        );
        assert_eq!(&part[..], &all[start..start + len], "rows {start}..+{len}");
    }
}

/// Rows of the paper's network's input that change one factor of 5 entries, and dense ones.
fn sparse_and_dense_rows(rows: usize) -> Vec<f64> {
    let dense = random(14, 180 * rows);
    let mut x = vec![0.0; 180 * rows];
    for r in 0..rows {
        let row = &mut x[180 * r..180 * (r + 1)];
        if r % 5 == 2 {
            row.copy_from_slice(&dense[180 * r..180 * (r + 1)]);
        } else {
            let factor = (r * 7) % 36;
            row[5 * factor..5 * factor + 5].copy_from_slice(&dense[180 * r..180 * r + 5]);
        }
    }
    x
}

#[test]
fn sparse_rows_predict_the_same_in_any_batch() {
    let mlp = Mlp::new(180, &MlpConfig::default()).unwrap();
    let rows = 300;
    let x = sparse_and_dense_rows(rows);
    let mut all = vec![0.0; rows];
    let mut scratch = Scratch::default();
    mlp.predict_batch(&x, &mut all, &mut scratch);
    for (start, len) in [(0, 1), (2, 1), (7, 3), (10, 6), (100, 33), (3, 297)] {
        let mut part = vec![0.0; len];
        mlp.predict_batch(
            &x[180 * start..180 * (start + len)],
            &mut part,
            &mut scratch,
        );
        assert_eq!(&part[..], &all[start..start + len], "rows {start}..+{len}");
    }
}

#[test]
fn the_sparse_first_layer_agrees_with_the_dense_one() {
    // A sparse row's prediction against the same row computed densely: the row with a
    // tiny value in every other entry is dense, and differs from it by less than 1e-12.
    let mlp = Mlp::new(180, &MlpConfig::default()).unwrap();
    let x = sparse_and_dense_rows(10);
    let mut scratch = Scratch::default();
    for r in (0..10).filter(|r| r % 5 != 2) {
        let row = &x[180 * r..180 * (r + 1)];
        let filled: Vec<f64> = row
            .iter()
            .map(|&v| if v == 0.0 { 1e-300 } else { v })
            .collect();
        let (mut a, mut b) = ([0.0], [0.0]);
        mlp.predict_batch(row, &mut a, &mut scratch);
        mlp.predict_batch(&filled, &mut b, &mut scratch);
        assert!(
            (a[0] - b[0]).abs() <= 1e-12 * a[0].abs().max(1.0),
            "row {r}: {a:?} {b:?}"
        );
    }
}
