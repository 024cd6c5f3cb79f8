//! The features carry the weighted gain linearly: w · features = S_w(B_H) − S_w(B_H').

mod common;

use common::random_steps;
use infogive_core::prelude::*;
use infogive_learn::prelude::*;
use proptest::prelude::*;

proptest! {
    #[test]
    fn weighted_sum_of_features_is_the_gain(
        seed in 0u64..10_000,
        factors in 1usize..5,
        values in 2usize..6,
    ) {
        let w: Vec<f64> = (0..values).map(|v| 1.0 + v as f64 * 2.5).collect();
        let weights = Weights::repeated(&w, factors).unwrap();
        let spec = FeatureSpec::new(factors * values).unwrap();
        for (before, after) in random_steps(seed, 5, factors, values) {
            let mut row = vec![0.0; spec.width()];
            spec.write(before.as_flat(), after.as_flat(), true, false, &mut row);
            let dot: f64 = row.iter().zip(weights.as_flat()).map(|(f, w)| f * w).sum();
            let gain = weighted_gain(&before, &after, &weights);
            prop_assert!((dot - gain).abs() <= 1e-12 * (1.0 + gain.abs()), "{dot} vs {gain}");
        }
    }
}
