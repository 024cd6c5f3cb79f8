//! Hidden-layer activations, applied in place to whole activation matrices.
//!
//! The sigmoid is the paper's choice (§6) and the default. It is evaluated with [`exp_fast`],
//! a branch-free exponential that the compiler vectorizes, accurate to a few units in the
//! last place, where `f64::exp` is one libm call per element. Even so the sigmoid is about
//! a third of the paper's network's forward pass (the matrix products are the rest).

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
            Activation::Sigmoid => sigmoid_in_place(zs),
            Activation::Tanh => {
                for z in zs {
                    *z = z.tanh();
                }
            }
            Activation::Relu => relu_in_place(zs),
        }
    }

    /// Multiplies each back-propagated `delta` by the activation's derivative, written in
    /// terms of the activation's output `a` (σ' = a(1 − a), tanh' = 1 − a², relu' = 1
    /// where a > 0, else 0), so the forward pass need not keep the pre-activations.
    pub fn backprop_in_place(self, delta: &mut [f64], a: &[f64]) {
        debug_assert_eq!(delta.len(), a.len());
        match self {
            Activation::Sigmoid => sigmoid_backprop(delta, a),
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

// The loops below are compiled once per SIMD level and picked at run time (multiversion):
// the same IEEE operations element by element on every level (Rust never fuses a multiply
// and an add), so results are identical to the bit whichever level runs; only the lane
// count changes. `exp_fast` is inlined into each version.

#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn sigmoid_in_place(zs: &mut [f64]) {
    for z in zs {
        *z = 1.0 / (1.0 + exp_fast(-*z));
    }
}

#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn relu_in_place(zs: &mut [f64]) {
    for z in zs {
        *z = if *z > 0.0 { *z } else { 0.0 };
    }
}

#[multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2"))]
fn sigmoid_backprop(delta: &mut [f64], a: &[f64]) {
    for (d, &a) in delta.iter_mut().zip(a) {
        *d *= a * (1.0 - a);
    }
}

/// e^x without branches or calls, so loops over it vectorize.
///
/// Cody–Waite range reduction x = n ln 2 + r with |r| ≤ ln 2 / 2, a degree-13 Taylor
/// polynomial for e^r (truncation error below 1e-17), and 2^n built from its bits.
/// The activation loops inline it into versions for AVX-512 (8 lanes), AVX2 (4) and plain
/// x86-64 (SSE2, 2 lanes: 1.2–1.4× the speed of `f64::exp`), chosen at run time. The
/// argument is clamped to [−708, 709], so the result is always a finite normal number:
/// e^x for x below −708 is returned as e^−708 ≈ 3.3e−308 instead of a subnormal or 0, and
/// e^x above 709 as e^709 ≈ 8.2e307 instead of ∞. Relative error: a few units in the last
/// place (checked against `f64::exp` in this module's tests). NaN in gives NaN out.
#[inline(always)]
pub fn exp_fast(x: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    // fdlibm's split of ln 2 (6.93147180369123816490e-01 + 1.90821492927058770002e-10):
    // n * LN2_HI is exact for |n| < 2^11.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    // Adding 1.5 * 2^52 rounds to an integer and leaves it in the low mantissa bits.
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    const MAGIC_BITS: u64 = 0x4338_0000_0000_0000;
    let x = if x < -708.0 { -708.0 } else { x };
    let x = if x > 709.0 { 709.0 } else { x };
    let t = x * LOG2E + MAGIC;
    let n = t - MAGIC;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // Σ_{k=0}^{13} r^k / k! in Estrin's scheme: pairs, then powers r², r⁴, r⁸, which
    // shortens the dependency chain of Horner's rule (about 15% faster here).
    const C: [f64; 14] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let q0 = (C[0] + C[1] * r) + (C[2] + C[3] * r) * r2;
    let q1 = (C[4] + C[5] * r) + (C[6] + C[7] * r) * r2;
    let q2 = (C[8] + C[9] * r) + (C[10] + C[11] * r) * r2;
    let q3 = C[12] + C[13] * r;
    let p = (q0 + q1 * r4) + (q2 + q3 * r4) * r8;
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

    #[test]
    fn whole_slices_activate_as_single_values_do() {
        // 1003 values: whole vectors of every width and a tail.
        let zs: Vec<f64> = (0..1003)
            .map(|k| ((k * 37) % 201) as f64 * 0.1 - 10.0)
            .collect();
        let bias: Vec<f64> = (0..17).map(|k| k as f64 * 0.05 - 0.4).collect();
        let n = zs.len() / bias.len() * bias.len();
        for act in [Activation::Sigmoid, Activation::Tanh, Activation::Relu] {
            let mut a = zs.clone();
            act.apply_in_place(&mut a);
            for (&z, &ai) in zs.iter().zip(&a) {
                assert_eq!(
                    ai.to_bits(),
                    act.apply(z).to_bits(),
                    "{} at {z}",
                    act.name()
                );
            }
            let mut b = zs[..n].to_vec();
            crate::mlp::add_bias(&mut b, &bias);
            act.apply_in_place(&mut b);
            for (k, (&z, &bi)) in zs.iter().zip(&b).enumerate() {
                let expected = act.apply(z + bias[k % bias.len()]);
                assert_eq!(
                    bi.to_bits(),
                    expected.to_bits(),
                    "{} biased at {k}",
                    act.name()
                );
            }
            let mut d = vec![1.5; zs.len()];
            act.backprop_in_place(&mut d, &a);
            let mut one = [1.5];
            for (k, &dk) in d.iter().enumerate() {
                one[0] = 1.5;
                act.backprop_in_place(&mut one, &a[k..k + 1]);
                assert_eq!(
                    dk.to_bits(),
                    one[0].to_bits(),
                    "{} derivative at {k}",
                    act.name()
                );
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
