//! The pruned beam's optimistic estimate of the score still to come (docs/ARCHITECTURE.md,
//! "Pruned mode"): per factor k, `P(S_k(B_H) − min_{t' > t} S_k(τ[t']))`, what the human
//! could still gain about k if told in one piece, where `P(x) = f(x)` if x reaches the
//! threshold and 0 otherwise.

use super::layer::factor_entropy;
use crate::belief::{FactoredBelief, Layout};
use crate::score::EntropyScore;

/// Per layer s and factor k (flat, `s * factors + k`), the lowest weighted entropy the
/// agent's belief about k reaches after s: at best, what the human's belief about k can come
/// down to. Infinite at the last layer (no bound when the plan ends).
pub(super) fn targets(
    es: &EntropyScore,
    layout: &Layout,
    trajectory: &[FactoredBelief],
) -> Vec<f64> {
    let factors = layout.num_factors();
    let steps = trajectory.len();
    // Weighted entropy of every factor of τ, layer by layer (recomputed only where the
    // factor changed), then its suffix minimum after each layer.
    let mut entropy = vec![0.0; steps * factors];
    for (s, b) in trajectory.iter().enumerate() {
        for k in 0..factors {
            entropy[s * factors + k] = if s > 0 && b.factor(k) == trajectory[s - 1].factor(k) {
                entropy[(s - 1) * factors + k]
            } else {
                factor_entropy(es, layout, b.as_flat(), k)
            };
        }
    }
    let mut t = vec![f64::INFINITY; steps * factors];
    for s in (0..steps.saturating_sub(1)).rev() {
        for k in 0..factors {
            let later = if s + 2 < steps {
                t[(s + 1) * factors + k]
            } else {
                f64::INFINITY
            };
            t[s * factors + k] = entropy[(s + 1) * factors + k].min(later);
        }
    }
    t
}

/// `P(remaining)`: the score of telling `remaining` nats of weighted entropy at once, or 0
/// below the threshold.
#[inline]
pub(super) fn potential(score: &EntropyScore, remaining: f64) -> f64 {
    let p = score.params();
    if remaining >= p.threshold {
        p.f.apply(remaining).max(0.0)
    } else {
        0.0
    }
}
