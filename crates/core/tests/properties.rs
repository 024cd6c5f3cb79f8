//! Property tests of the core math (§3.2, §4).

use infogive_core::prelude::*;
use proptest::prelude::*;

/// A random distribution with some exact zeros, normalized.
fn dist(max_len: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(prop_oneof![1 => Just(0.0), 4 => 0.0f64..1.0], 2..=max_len)
        .prop_filter_map("all zero", |mut v| {
            let s: f64 = v.iter().sum();
            (s > 1e-6).then(|| {
                v.iter_mut().for_each(|x| *x /= s);
                v
            })
        })
}

fn belief() -> impl Strategy<Value = FactoredBelief> {
    prop::collection::vec(dist(6), 1..4)
        .prop_map(|f| FactoredBelief::from_factors(&f, "belief").unwrap())
}

fn weights_for(b: &FactoredBelief) -> impl Strategy<Value = Weights> + use<> {
    let sizes = b.layout().sizes();
    sizes
        .into_iter()
        .map(|n| prop::collection::vec(0.0f64..10.0, n))
        .collect::<Vec<_>>()
        .prop_map(|w| Weights::new(&w, None).unwrap())
}

fn shannon(b: &FactoredBelief) -> f64 {
    b.as_flat()
        .iter()
        .filter(|&&p| p > 0.0)
        .map(|&p| -p * p.ln())
        .sum()
}

proptest! {
    #[test]
    fn weighted_entropy_is_non_negative((b, w) in belief().prop_flat_map(|b| { let w = weights_for(&b); (Just(b), w) })) {
        let s = weighted_entropy(&b, &w);
        prop_assert!(s >= 0.0 && s.is_finite());
    }

    #[test]
    fn unit_weights_give_shannon_entropy(b in belief()) {
        let w = Weights::ones(b.layout());
        prop_assert!((weighted_entropy(&b, &w) - shannon(&b)).abs() < 1e-12);
    }

    #[test]
    fn point_masses_have_zero_entropy(sizes in prop::collection::vec(2usize..6, 1..4), pick in any::<u64>()) {
        let factors: Vec<Vec<f64>> = sizes.iter().enumerate().map(|(k, &n)| {
            let mut f = vec![0.0; n];
            f[(pick as usize + k) % n] = 1.0;
            f
        }).collect();
        let b = FactoredBelief::from_factors(&factors, "b").unwrap();
        let w = Weights::new(&sizes.iter().map(|&n| vec![7.0; n]).collect::<Vec<_>>(), None).unwrap();
        prop_assert_eq!(weighted_entropy(&b, &w), 0.0);
    }

    #[test]
    fn jeffrey_gives_the_marginal_and_sums_to_one(d in dist(6), mask_bits in any::<u32>(), q in 0.0f64..=1.0) {
        let n = d.len();
        let mut holds: Vec<bool> = (0..n).map(|v| mask_bits >> v & 1 == 1).collect();
        holds[0] = true;
        if holds.iter().all(|&h| h) { holds[n - 1] = false; }
        let mut post = d.clone();
        jeffrey_update(&mut post, &holds, q);
        let mass: f64 = post.iter().zip(&holds).filter(|(_, h)| **h).map(|(p, _)| p).sum();
        prop_assert!((mass - q).abs() < 1e-12, "mass {} q {}", mass, q);
        prop_assert!((post.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        prop_assert!(post.iter().all(|p| p.is_finite() && *p >= 0.0));
    }

    #[test]
    fn jeffrey_is_identity_at_the_current_marginal(d in dist(6), mask_bits in any::<u32>()) {
        let n = d.len();
        let mut holds: Vec<bool> = (0..n).map(|v| mask_bits >> v & 1 == 1).collect();
        holds[0] = true;
        if holds.iter().all(|&h| h) { holds[n - 1] = false; }
        let q: f64 = d.iter().zip(&holds).filter(|(_, h)| **h).map(|(p, _)| p).sum();
        let mut post = d.clone();
        jeffrey_update(&mut post, &holds, q);
        for (a, b) in post.iter().zip(&d) { prop_assert!((a - b).abs() < 1e-15); }
    }

    #[test]
    fn forward_model_keeps_normalization(b in belief(), eps in 0.0f64..0.99) {
        let t = SymmetricNoise::new(eps).unwrap();
        let mut moved = b.clone();
        t.forward(&mut moved);
        for k in 0..moved.num_factors() {
            prop_assert!((moved.factor(k).iter().sum::<f64>() - 1.0).abs() < 1e-12);
            prop_assert!(moved.factor(k).iter().all(|p| *p >= 0.0));
        }
    }

    #[test]
    fn uniform_is_a_fixed_point_of_the_forward_model(sizes in prop::collection::vec(1usize..8, 1..4), eps in 0.0f64..0.99) {
        let u = FactoredBelief::uniform(Layout::new(&sizes).unwrap());
        let mut moved = u.clone();
        SymmetricNoise::new(eps).unwrap().forward(&mut moved);
        for (a, b) in moved.as_flat().iter().zip(u.as_flat()) { prop_assert!((a - b).abs() < 1e-15); }
    }
}

#[test]
fn figure_2_not_at_t3_gains_about_0_03() {
    // After NotAt(T1) and NotAt(T2) the human is uniform over {T3, T4}... but Figure 2's
    // check is from a uniform belief over four types: NotAt(T3, L) gains 0.0325.
    let layout = Layout::uniform(1, 4).unwrap();
    let human = FactoredBelief::uniform(layout);
    let w = Weights::repeated(&[10.0, 5.0, 1.0, 1.0], 1).unwrap();
    let not_t3 = Information::is_not_value(0, 2, 4, "NotAt(T3, L)");
    let after = human_update(
        &SymmetricNoise::new(0.0).unwrap(),
        &human,
        Some((&not_t3, 1.0)),
    );
    let gain = weighted_gain(&human, &after, &w);
    assert!((gain - 0.0325).abs() < 5e-4, "gain {gain}");
}

#[test]
fn weights_and_score_parameters_are_bounded_so_totals_stay_finite() {
    let err = Weights::new(&[vec![1e300, 1.0]], None)
        .unwrap_err()
        .to_string();
    assert_eq!(
        err,
        "weights: factor 0, value 0 is 1e300, allowed: a finite number in [0, 1e100]"
    );
    let err = Weights::new(&[vec![1e60, 1.0]], Some(&[1e60])).unwrap_err();
    let err = err.to_string();
    assert!(
        err.starts_with("weights × factor_weights: factor 0, value 0 = 1e60 × 1e60 = 9.99")
            && err.contains("e119 is out of range, allowed: at most 1e100"),
        "{err}"
    );
    Weights::new(&[vec![1e50, 1.0]], Some(&[1e49])).unwrap();
    for (params, name) in [
        (
            ScoreParams {
                null: 1e308,
                ..ScoreParams::default()
            },
            "score.null = 1e308",
        ),
        (
            ScoreParams {
                repeat_penalty: -1.0,
                ..ScoreParams::default()
            },
            "score.repeat_penalty = -1 is out of range, allowed: a number in [0, 1e100]",
        ),
    ] {
        let err = params.check().unwrap_err().to_string();
        assert!(err.starts_with(name), "{err}");
    }
}

#[test]
fn bad_beliefs_are_typed_errors() {
    assert!(matches!(
        FactoredBelief::from_factors(&[vec![0.5, 0.6]], "b"),
        Err(CoreError::NotNormalized { factor: 0, .. })
    ));
    assert!(matches!(
        FactoredBelief::from_factors(&[vec![1.5, -0.5]], "b"),
        Err(CoreError::BadNumber { value: 1, .. })
    ));
    assert!(matches!(
        FactoredBelief::from_factors(&[vec![f64::NAN, 1.0]], "b"),
        Err(CoreError::BadNumber { .. })
    ));
    assert!(matches!(
        FactoredBelief::from_factors(&[vec![]], "b"),
        Err(CoreError::Shape { .. })
    ));
    assert!(FactoredBelief::from_factors(&[], "b").is_err());
    assert!(SymmetricNoise::new(1.0).is_err());
    assert!(SymmetricNoise::new(-0.1).is_err());
    let err = FactoredBelief::from_factors(&[vec![0.5, 0.6]], "start_belief").unwrap_err();
    assert!(err.to_string().contains("start_belief") && err.to_string().contains("factor 0"));
}

#[test]
fn jeffrey_edge_rules_never_produce_nan() {
    // B̃(i) = 0 but q = 0.4: the mass is spread over the values where i holds.
    let mut d = vec![0.0, 0.0, 1.0];
    jeffrey_update(&mut d, &[true, true, false], 0.4);
    assert_eq!(d, vec![0.2, 0.2, 0.6]);
    // B̃(i) = 1 and q = 1: unchanged.
    let mut d = vec![0.5, 0.5, 0.0];
    jeffrey_update(&mut d, &[true, true, false], 1.0);
    assert_eq!(d, vec![0.5, 0.5, 0.0]);
    // q outside [0, 1] is clamped; NaN is treated as 0.
    let mut d = vec![0.5, 0.5];
    jeffrey_update(&mut d, &[true, false], f64::NAN);
    assert_eq!(d, vec![0.0, 1.0]);
}
