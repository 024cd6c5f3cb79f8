//! Algorithm 3's domain-free pieces: dataset, sampler, ε schedule, noisy human, learner.

mod common;

use common::*;
use infogive_core::prelude::*;
use infogive_learn::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn step_input<'a>(b: &'a FactoredBelief, a: &'a FactoredBelief, given: bool) -> ScoreInput<'a> {
    ScoreInput {
        before: b.as_flat(),
        after: a.as_flat(),
        given,
        previous_given: false,
    }
}

#[test]
fn dataset_grows_and_rings() {
    let mut d = Dataset::new(2, None).unwrap();
    assert!(d.is_empty());
    for i in 0..5 {
        d.push(&[i as f64, -(i as f64)], i as f64 * 10.0);
    }
    assert_eq!(d.len(), 5);
    assert_eq!(d.row(3), &[3.0, -3.0]);
    let mut ring = Dataset::new(2, Some(3)).unwrap();
    for i in 0..5 {
        ring.push(&[i as f64, 0.0], i as f64);
    }
    assert_eq!(ring.len(), 3);
    let mut kept: Vec<f64> = ring.targets().to_vec();
    kept.sort_by(f64::total_cmp);
    assert_eq!(kept, vec![2.0, 3.0, 4.0]);
    for i in 0..3 {
        assert_eq!(ring.row(i)[0], ring.target(i));
    }
    assert!(Dataset::new(0, None).is_err());
    assert!(Dataset::new(2, Some(0)).is_err());
}

#[test]
fn sampler_uses_all_rows_of_a_small_dataset_and_samples_a_large_one() {
    let mut d = Dataset::new(1, None).unwrap();
    for i in 0..30 {
        d.push(&[i as f64], i as f64);
    }
    let mut s = MinibatchSampler::new(100, 5).unwrap();
    let (x, y) = s.sample(&d);
    assert_eq!(y, d.targets());
    assert_eq!(x, d.rows());
    for i in 30..1000 {
        d.push(&[i as f64], i as f64);
    }
    let (x, y) = s.sample(&d);
    assert_eq!(y.len(), 100);
    assert_eq!(x, y); // rows and targets stay paired
    let first: Vec<f64> = y.to_vec();
    // `s` drew nothing for the small dataset, so a fresh sampler of the same seed agrees.
    let mut fresh = MinibatchSampler::new(100, 5).unwrap();
    assert_eq!(fresh.sample(&d).1, &first[..], "same seed, same batch");
    let mut distinct = first.clone();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    assert!(distinct.len() > 90, "drawn across the dataset");
    let mut other = MinibatchSampler::new(100, 6).unwrap();
    assert_ne!(other.sample(&d).1, &first[..]);
    let empty = Dataset::new(1, None).unwrap();
    assert!(s.sample(&empty).1.is_empty());
    assert!(MinibatchSampler::new(0, 1).is_err());
}

#[test]
fn epsilon_decays_from_one_to_a_hundredth_over_twenty_episodes() {
    let mut e = EpsilonSchedule::default();
    assert_eq!(e.epsilon(), 1.0);
    assert!((e.at(10.0) - 0.1).abs() < 1e-12);
    assert!((e.at(20.0) - 0.01).abs() < 1e-12);
    assert_eq!(e.at(100.0), 0.01);
    for _ in 0..5 {
        e.next_episode();
    }
    assert_eq!(e.episode(), 5);
    assert!((e.epsilon() - 0.01f64.powf(0.25)).abs() < 1e-12);
    e.reset(0.5).unwrap();
    assert_eq!(e.episode(), 0);
    assert_eq!(e.epsilon(), 0.5);
    assert!((e.at(20.0) - 0.01).abs() < 1e-12);
    assert!(e.at(7.0) < 0.5 && e.at(7.0) > 0.01);
    e.reset(0.005).unwrap();
    assert_eq!(e.at(3.0), 0.005, "a start below the end stays constant");
    assert!(e.reset(1.5).is_err());
    let err = EpsilonSchedule::new(1.0, 0.0, 20.0).unwrap_err();
    assert!(err.to_string().starts_with("epsilon.end"), "{err}");
    assert!(EpsilonSchedule::new(1.0, 0.01, 0.0).is_err());
    assert!(EpsilonSchedule::new(-0.1, 0.01, 20.0).is_err());

    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let always = EpsilonSchedule::new(1.0, 1.0, 1.0).unwrap();
    assert!((0..100).all(|_| always.explore(&mut rng)));
    let mut rare = EpsilonSchedule::default();
    (0..40).for_each(|_| rare.next_episode());
    let explored = (0..10_000).filter(|_| rare.explore(&mut rng)).count();
    assert!((50..150).contains(&explored), "{explored}");
}

#[test]
fn noisy_human_adds_seeded_gaussian_noise() {
    let mut h = NoisyHuman::new(2.0, 3).unwrap();
    assert_eq!(h.sigma(), 2.0);
    let draws: Vec<f64> = (0..20_000).map(|_| h.noisy(5.0)).collect();
    let (m, s) = mean_std(&draws);
    assert!((m - 5.0).abs() < 0.05, "mean {m}");
    assert!((s - 2.0).abs() < 0.05, "std {s}");
    let mut again = NoisyHuman::new(2.0, 3).unwrap();
    assert_eq!(again.noisy(5.0), draws[0]);
    let mut exact = NoisyHuman::new(0.0, 3).unwrap();
    assert_eq!(exact.noisy(1.25), 1.25);
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let err = NoisyHuman::new(bad, 0).unwrap_err();
        assert!(err.to_string().starts_with("noise.sigma"), "{err}");
    }
    assert_eq!(infogive_learn::train::DEFAULT_NOISE_SIGMA, 1.0);
}

#[test]
fn online_learner_learns_the_gain_from_noisy_scores() {
    let (factors, values) = (4, 4);
    let weights = Weights::repeated(&[10.0, 5.0, 1.0, 1.0], factors).unwrap();
    let params = ScoreParams {
        threshold: -1e9,
        ..ScoreParams::default()
    };
    let truth = EntropyScore::new(weights, params).unwrap();
    let spec = FeatureSpec::new(factors * values).unwrap();
    let mut learner = OnlineLearner::new(
        spec,
        &MlpConfig::default(),
        LearnedScoreConfig::default(),
        7,
        None,
    )
    .unwrap();
    assert_eq!(learner.train_step(), None);
    let mut human = NoisyHuman::new(1.0, 8).unwrap();
    // Null steps are not recorded: their score is the known constant.
    let (b0, a0) = &random_steps(9, 1, factors, values)[0];
    assert!(!learner.record(&step_input(b0, a0, false), 1e-3));
    assert!(learner.dataset().is_empty());
    // One recorded step and one training step at a time, as in Algorithm 3.
    for (b, a) in random_steps(10, 4000, factors, values) {
        let input = step_input(&b, &a, true);
        let (_, noisy) = human.observe(&truth, &input);
        assert!(learner.record(&input, noisy));
        learner.train_step().unwrap();
    }
    for _ in 0..6000 {
        learner.train_step();
    }
    assert_eq!(learner.dataset().len(), 4000);
    let score = learner.score();
    let test = random_steps(11, 1000, factors, values);
    let pred: Vec<f64> = test
        .iter()
        .map(|(b, a)| score.score(&step_input(b, a, true)))
        .collect();
    let want: Vec<f64> = test
        .iter()
        .map(|(b, a)| truth.score(&step_input(b, a, true)))
        .collect();
    let (_, std) = mean_std(&want);
    let err = rmse(&pred, &want);
    eprintln!("noisy (σ = 1) training: RMSE against the true score {err:.4}, target std {std:.4}");
    // Well under the noise: the network averages it out.
    assert!(err < 0.3, "{err}");
}
