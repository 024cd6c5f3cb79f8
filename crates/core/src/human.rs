//! The human model ⟨I, T_H, B_H⁰, R_H⟩ (§4): the forward model T_H and Jeffrey's rule.

use crate::belief::FactoredBelief;
use crate::error::{CoreError, Result};
use crate::info::Information;

/// When |q − B̃(i)| is at most this, Jeffrey's rule is the identity and is applied as such,
/// so an information that tells the human what they already believe leaves the belief
/// bit-for-bit unchanged (and merges with null in the planner).
pub const IDENTITY_TOLERANCE: f64 = 1e-12;

/// The human's forward model T_H, applied to every factor on every timestep.
///
/// Implementations must keep each factor normalized. The planner calls it from many threads.
pub trait ForwardModel: Send + Sync {
    /// Apply T_H to the distribution of factor `factor`, in place.
    fn forward_factor(&self, factor: usize, dist: &mut [f64]);

    /// Apply T_H to every factor of `belief`.
    fn forward(&self, belief: &mut FactoredBelief) {
        let layout = belief.layout().clone();
        let flat = belief.flat_mut();
        for k in 0..layout.num_factors() {
            self.forward_factor(k, &mut flat[layout.range(k)]);
        }
    }

    /// True when T_H is the identity, which lets callers skip it.
    fn is_identity(&self) -> bool {
        false
    }
}

/// The design notes' T_H: a value stays with probability 1 − ε and moves to each of the other
/// K − 1 values with probability ε/(K − 1): B̃(v) = (1 − ε)B(v) + ε(1 − B(v))/(K − 1).
/// A factor with one value is left alone. The uniform belief is a fixed point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SymmetricNoise {
    epsilon: f64,
}

impl SymmetricNoise {
    /// T_H with stay probability 1 − ε; ε must be in [0, 1).
    pub fn new(epsilon: f64) -> Result<Self> {
        if !(0.0..1.0).contains(&epsilon) {
            return Err(CoreError::OutOfRange {
                name: "forward_epsilon".into(),
                found: epsilon.to_string(),
                allowed: "[0, 1)".into(),
            });
        }
        Ok(Self { epsilon })
    }

    /// The ε of this model.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }
}

impl ForwardModel for SymmetricNoise {
    fn forward_factor(&self, _factor: usize, dist: &mut [f64]) {
        let k = dist.len();
        if self.epsilon == 0.0 || k < 2 {
            return;
        }
        let move_each = self.epsilon / (k - 1) as f64;
        for p in dist.iter_mut() {
            *p = (1.0 - self.epsilon) * *p + move_each * (1.0 - *p);
        }
    }

    fn is_identity(&self) -> bool {
        self.epsilon == 0.0
    }
}

/// A marginal as Jeffrey's rule takes it: NaN is 0, the rest is clamped to [0, 1], and within
/// [`IDENTITY_TOLERANCE`] of 0 or 1 it is 0 or 1. A marginal that is certain up to rounding
/// (the sum of a normalized belief's other values can be 1 − 2⁻⁵³) then leaves no residue on
/// the other side, which a later update would scale up to that side's whole mass.
pub fn snap_marginal(q: f64) -> f64 {
    if q.is_nan() || q <= IDENTITY_TOLERANCE {
        0.0
    } else if q >= 1.0 - IDENTITY_TOLERANCE {
        1.0
    } else {
        q
    }
}

/// Jeffrey's rule on one factor's distribution (already moved by T_H), in place.
///
/// Where `holds[v]`: B'(v) = B̃(v)·q/B̃(i); elsewhere B'(v) = B̃(v)(1 − q)/(1 − B̃(i)).
/// Edge rules: q is taken through [`snap_marginal`]; if |q − B̃(i)| ≤ [`IDENTITY_TOLERANCE`]
/// nothing changes; if a side has no mass (B̃(i) = 0 or 1, or a subnormal mass, whose
/// reciprocal would overflow) but q gives it some, that mass is spread uniformly over the
/// side's values; a side with no mass that q gives none is set to 0 (0/0 = 0).
///
/// # Panics
/// If `holds` and `dist` differ in length.
pub fn jeffrey_update(dist: &mut [f64], holds: &[bool], q: f64) {
    assert_eq!(
        dist.len(),
        holds.len(),
        "jeffrey_update: mask and factor lengths"
    );
    if let Some(rules) = jeffrey_rules(dist, holds, q) {
        for (p, &h) in dist.iter_mut().zip(holds) {
            *p = rules.apply(h, *p);
        }
    }
}

/// [`jeffrey_update`] of `src` written into `dst` (the same values, bit for bit), for
/// callers that would otherwise copy the factor first.
pub(crate) fn jeffrey_into(src: &[f64], holds: &[bool], q: f64, dst: &mut [f64]) {
    debug_assert_eq!(src.len(), holds.len());
    match jeffrey_rules(src, holds, q) {
        Some(rules) => {
            for ((d, &p), &h) in dst.iter_mut().zip(src).zip(holds) {
                *d = rules.apply(h, p);
            }
        }
        None => dst.copy_from_slice(src),
    }
}

/// Each side's rule for Jeffrey's rule with marginal `q`, or `None` when it is the identity.
fn jeffrey_rules(dist: &[f64], holds: &[bool], q: f64) -> Option<SideRules> {
    let q = snap_marginal(q);
    let mut m = 0.0;
    let mut rest = 0.0;
    let mut n_holds = 0usize;
    for (p, &h) in dist.iter().zip(holds) {
        if h {
            m += *p;
            n_holds += 1;
        } else {
            rest += *p;
        }
    }
    if (q - m).abs() <= IDENTITY_TOLERANCE {
        return None;
    }
    let n_rest = dist.len() - n_holds;
    Some(SideRules {
        holds: side_rule(m, q, n_holds),
        rest: side_rule(rest, 1.0 - q, n_rest),
    })
}

#[derive(Clone, Copy)]
struct SideRules {
    holds: SideRule,
    rest: SideRule,
}

impl SideRules {
    #[inline]
    fn apply(self, holds: bool, p: f64) -> f64 {
        match if holds { self.holds } else { self.rest } {
            SideRule::Scale(s) => p * s,
            SideRule::Spread(x) => x,
        }
    }
}

#[derive(Clone, Copy)]
enum SideRule {
    Scale(f64),
    Spread(f64),
}

fn side_rule(mass: f64, target: f64, count: usize) -> SideRule {
    if mass >= f64::MIN_POSITIVE {
        SideRule::Scale(target / mass)
    } else if target > 0.0 && count > 0 {
        SideRule::Spread(target / count as f64)
    } else {
        SideRule::Scale(0.0)
    }
}

/// One full human step: T_H on every factor, then Jeffrey's rule with `(info, q)` if any.
///
/// # Panics
/// If `info` is not valid for the belief's layout ([`Information::check`]) or `q` is not
/// finite; [`try_human_update`] returns those as errors.
pub fn human_update(
    forward: &dyn ForwardModel,
    before: &FactoredBelief,
    info: Option<(&Information, f64)>,
) -> FactoredBelief {
    try_human_update(forward, before, info).unwrap_or_else(|e| panic!("human_update: {e}"))
}

/// [`human_update`], with an information that does not fit the belief, or a marginal that is
/// not a finite number, as an error.
pub fn try_human_update(
    forward: &dyn ForwardModel,
    before: &FactoredBelief,
    info: Option<(&Information, f64)>,
) -> Result<FactoredBelief> {
    if let Some((info, q)) = info {
        info.check(before.layout(), "information")?;
        if !q.is_finite() {
            return Err(CoreError::OutOfRange {
                name: format!("marginal of {}", info.text),
                found: q.to_string(),
                allowed: "a finite number in [0, 1]".into(),
            });
        }
    }
    let mut after = before.clone();
    forward.forward(&mut after);
    if let Some((info, q)) = info {
        let layout = after.layout().clone();
        let mut holds = vec![false; layout.size(info.factor)];
        for &v in &info.values {
            holds[v] = true;
        }
        let range = layout.range(info.factor);
        jeffrey_update(&mut after.flat_mut()[range], &holds, q);
    }
    Ok(after)
}
