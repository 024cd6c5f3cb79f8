//! Shared helpers: random human belief pairs scored by core's true score.
#![allow(dead_code)]

use infogive_core::prelude::*;
use infogive_learn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random distribution over `k` values: uniform, skewed, or with some values ruled out.
pub fn random_dist(rng: &mut ChaCha8Rng, k: usize) -> Vec<f64> {
    let kind = rng.random_range(0..3);
    let mut p: Vec<f64> = match kind {
        0 => vec![1.0; k],
        1 => (0..k).map(|_| rng.random::<f64>().powi(3) + 1e-3).collect(),
        _ => (0..k)
            .map(|_| {
                if rng.random_bool(0.4) {
                    0.0
                } else {
                    rng.random::<f64>() + 0.1
                }
            })
            .collect(),
    };
    if p.iter().all(|&x| x == 0.0) {
        p[rng.random_range(0..k)] = 1.0;
    }
    let s: f64 = p.iter().sum();
    p.iter_mut().for_each(|x| *x /= s);
    p
}

/// `count` steps `(before, after)` of a human with `factors × values` beliefs: a random
/// belief, T_H with ε = 0.02, and a random At/NotAt information whose marginal comes from
/// an agent that knows the true value half of the time.
pub fn random_steps(
    seed: u64,
    count: usize,
    factors: usize,
    values: usize,
) -> Vec<(FactoredBelief, FactoredBelief)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let forward = SymmetricNoise::new(0.02).unwrap();
    (0..count)
        .map(|_| {
            let before: Vec<Vec<f64>> = (0..factors)
                .map(|_| random_dist(&mut rng, values))
                .collect();
            let before = FactoredBelief::from_factors(&before, "before").unwrap();
            let f = rng.random_range(0..factors);
            let v = rng.random_range(0..values);
            let info = if rng.random_bool(0.5) {
                Information::is_value(f, v, "At")
            } else {
                Information::is_not_value(f, v, values, "NotAt")
            };
            let agent = if rng.random_bool(0.5) {
                let mut d = vec![0.0; values];
                d[rng.random_range(0..values)] = 1.0;
                d
            } else {
                random_dist(&mut rng, values)
            };
            let q: f64 = info.values.iter().map(|&x| agent[x]).sum();
            let after = human_update(&forward, &before, Some((&info, q)));
            (before, after)
        })
        .collect()
}

/// Feature rows and true scores of `steps` (all given, no history).
pub fn dataset(
    steps: &[(FactoredBelief, FactoredBelief)],
    spec: &FeatureSpec,
    score: &dyn Score,
) -> (Vec<f64>, Vec<f64>) {
    let w = spec.width();
    let mut x = vec![0.0; steps.len() * w];
    let mut y = Vec::with_capacity(steps.len());
    for ((b, a), row) in steps.iter().zip(x.chunks_exact_mut(w)) {
        spec.write(b.as_flat(), a.as_flat(), true, false, row);
        y.push(score.score(&ScoreInput {
            before: b.as_flat(),
            after: a.as_flat(),
            given: true,
            previous_given: false,
        }));
    }
    (x, y)
}

pub fn mean_std(y: &[f64]) -> (f64, f64) {
    let n = y.len() as f64;
    let m = y.iter().sum::<f64>() / n;
    let v = y.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n;
    (m, v.sqrt())
}

pub fn rmse(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / a.len() as f64).sqrt()
}
