//! Means and 95% intervals for summaries.

use serde::Serialize;

/// Mean, standard deviation and a 95% confidence interval of the mean (Student's t).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanCi {
    /// Sample mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1); 0 for one sample.
    pub std: f64,
    /// Lower end of the 95% interval.
    pub ci95_low: f64,
    /// Upper end of the 95% interval.
    pub ci95_high: f64,
    /// Number of samples.
    pub n: usize,
}

/// Two-sided 97.5% quantiles of Student's t for 1..=30 degrees of freedom.
const T975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

impl MeanCi {
    /// Statistics of `xs` (all zeros for an empty slice).
    pub fn of(xs: &[f64]) -> Self {
        let n = xs.len();
        if n == 0 {
            return Self {
                mean: 0.0,
                std: 0.0,
                ci95_low: 0.0,
                ci95_high: 0.0,
                n,
            };
        }
        let mean = xs.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return Self {
                mean,
                std: 0.0,
                ci95_low: mean,
                ci95_high: mean,
                n,
            };
        }
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let std = var.sqrt();
        let t = if n - 1 <= 30 { T975[n - 2] } else { 1.96 };
        let half = t * std / (n as f64).sqrt();
        Self {
            mean,
            std,
            ci95_low: mean - half,
            ci95_high: mean + half,
            n,
        }
    }
}
