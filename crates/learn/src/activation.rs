//! Hidden-layer activations, applied in place to whole activation matrices.
//!
//! The sigmoid is the paper's choice (§6) and the default. It is evaluated with [`exp_fast`],
//! a branch-free exponential that the compiler vectorizes, accurate to a few units in the
//! last place; `f64::exp` calls libm once per element, which made the sigmoid cost as much
//! as the matrix products in a forward pass.

use serde::{Deserialize, Serialize};

/// The activation of every hidden layer. The output layer is always linear.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// σ(z) = 1 / (1 + e^(−z)), the paper's choice. Default.
    #[default]
    Sigmoid,
    /// tanh(z).
    Tanh,
    /// max(0, z); its derivative at 0 is taken as 0.
    Relu,
}

impl Activation {
    /// The name used in configs.
    pub fn name(self) -> &'static str {
        match self {
            Activation::Sigmoid => "sigmoid",
            Activation::Tanh => "tanh",
            Activation::Relu => "relu",
        }
    }

    /// The activation of one pre-activation value.
    #[inline]
    pub fn apply(self, z: f64) -> f64 {
        match self {
            Activation::Sigmoid => 1.0 / (1.0 + exp_fast(-z)),
            Activation::Tanh => z.tanh(),
            Activation::Relu => {
                if z > 0.0 {
                    z
                } else {
                    0.0
                }
            }
        }
    }

    /// Replaces every pre-activation in `zs` by its activation.
    pub fn apply_in_place(self, zs: &mut [f64]) {
        match self {
            Activation::Sigmoid => {
                for z in zs {
                    *z = 1.0 / (1.0 + exp_fast(-*z));
                }
            }
            Activation::Tanh => {
                for z in zs {
                    *z = z.tanh();
                }
            }
            Activation::Relu => {
                for z in zs {
                    *z = if *z > 0.0 { *z } else { 0.0 };
                }
            }
        }
    }

    /// Multiplies each back-propagated `delta` by the activation's derivative, written in
    /// terms of the activation's output `a` (σ' = a(1 − a), tanh' = 1 − a², relu' = [a > 0]),
    /// so the forward pass need not keep the pre-activations.
    pub fn backprop_in_place(self, delta: &mut [f64], a: &[f64]) {
        debug_assert_eq!(delta.len(), a.len());
        match self {
            Activation::Sigmoid => {
                for (d, &a) in delta.iter_mut().zip(a) {
                    *d *= a * (1.0 - a);
                }
            }
            Activation::Tanh => {
                for (d, &a) in delta.iter_mut().zip(a) {
                    *d *= 1.0 - a * a;
                }
            }
            Activation::Relu => {
                for (d, &a) in delta.iter_mut().zip(a) {
                    *d = if a > 0.0 { *d } else { 0.0 };
                }
            }
        }
    }
}

/// e^x without branches or calls, so loops over it vectorize.
///
/// Cody–Waite range reduction x = n ln 2 + r with |r| ≤ ln 2 / 2, a degree-13 Taylor
/// polynomial for e^r (truncation error below 1e-17), and 2^n built from its bits. The
/// argument is clamped to [−708, 709], so the result is always a finite normal number:
/// e^x for x below −708 is returned as e^−708 ≈ 3.3e−308 instead of a subnormal or 0, and
/// e^x above 709 as e^709 ≈ 8.2e307 instead of ∞. Relative error: a few units in the last
/// place (checked against `f64::exp` in this module's tests). NaN in gives NaN out.
#[inline(always)]
pub fn exp_fast(x: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    // fdlibm's split of ln 2: n * LN2_HI is exact for |n| < 2^11.
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    // Adding 1.5 * 2^52 rounds to an integer and leaves it in the low mantissa bits.
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    const MAGIC_BITS: u64 = 0x4338_0000_0000_0000;
    let x = if x < -708.0 { -708.0 } else { x };
    let x = if x > 709.0 { 709.0 } else { x };
    let t = x * LOG2E + MAGIC;
    let n = t - MAGIC;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // Horner form of Σ_{k=0}^{13} r^k / k!.
    let mut p = 1.0 / 6_227_020_800.0;
    p = p * r + 1.0 / 479_001_600.0;
    p = p * r + 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // n is in [−1022, 1023] after the clamp, so n + 1023 is a valid biased exponent.
    let biased = t.to_bits().wrapping_sub(MAGIC_BITS).wrapping_add(1023);
    p * f64::from_bits(biased << 52)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn rel_err(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn exp_fast_matches_std_on_a_grid() {
        let mut worst = 0.0f64;
        let mut x = -708.0;
        while x <= 709.0 {
            worst = worst.max(rel_err(exp_fast(x), x.exp()));
            x += 0.0137;
        }
        assert!(worst < 1e-15, "worst relative error {worst}");
    }

    #[test]
    fn exp_fast_edges() {
        assert_eq!(exp_fast(0.0), 1.0);
        assert!(exp_fast(f64::NAN).is_nan());
        assert!(exp_fast(-1e6) > 0.0 && exp_fast(-1e6).is_normal());
        assert!(exp_fast(1e6).is_finite());
        assert!(rel_err(exp_fast(-745.0), (-708f64).exp()) < 1e-15);
    }

    #[test]
    fn activations_and_derivatives() {
        let zs = [-40.0, -3.0, -0.5, 0.0, 1e-9, 0.7, 5.0, 40.0];
        for &z in &zs {
            let s = Activation::Sigmoid.apply(z);
            assert!((s - 1.0 / (1.0 + (-z).exp())).abs() < 1e-16, "sigmoid({z})");
            assert_eq!(Activation::Relu.apply(z), z.max(0.0));
            assert_eq!(Activation::Tanh.apply(z), z.tanh());
        }
        for act in [Activation::Sigmoid, Activation::Tanh, Activation::Relu] {
            let mut a: Vec<f64> = zs.to_vec();
            act.apply_in_place(&mut a);
            for (&z, &ai) in zs.iter().zip(&a) {
                assert_eq!(ai, act.apply(z));
            }
            // Derivative against a central difference, away from relu's kink.
            for &z in &[-1.3, 0.4, 2.2] {
                let h = 1e-6;
                let numeric = (act.apply(z + h) - act.apply(z - h)) / (2.0 * h);
                let mut d = [1.0];
                act.backprop_in_place(&mut d, &[act.apply(z)]);
                assert!((d[0] - numeric).abs() < 1e-8, "{} at {z}", act.name());
            }
        }
    }

    proptest! {
        #[test]
        fn exp_fast_relative_error(x in -708.0f64..709.0) {
            prop_assert!(rel_err(exp_fast(x), x.exp()) < 1e-15);
        }
    }
}
