//! The gridworld's configuration ([`GridConfig`]) and its validation ([`GridError`]).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Default number of object types K (`T1..T4`).
pub const DEFAULT_K_TYPES: usize = 4;
/// Largest grid side accepted by [`GridConfig::validate`].
pub const MAX_N: usize = 64;
/// Largest number of object types accepted by [`GridConfig::validate`].
pub const MAX_K_TYPES: usize = 255;
/// The most values the human's belief may hold (n² cells × values per cell): a run's
/// memory grows with the square of it (about 260 MB at 5,120 values, 1.3 GB at 11,520, with
/// the default beam), so larger grids would exhaust the machine.
pub const MAX_BELIEF_VALUES: usize = 8192;

/// Configuration of Domain 1 (§6.1), as read from a TOML `[domain]` table.
///
/// Coordinates are cells `(x, y)` with `x` growing east (`Move(E)`) and `y` growing north
/// (`Move(N)`), both in `0..n`. Only `n` and `m` are required.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridConfig {
    /// Grid side N, in cells (the grid has N² cells). Required; allowed `1..=64`, and
    /// n² × values per cell at most [`MAX_BELIEF_VALUES`].
    pub n: usize,
    /// Number of objects M. Required; allowed `1..=n²`, and exactly `n²` when
    /// `empty_value = false`.
    pub m: usize,
    /// Number of object types K, named `T1..TK`. Default 4; allowed `1..=255`
    /// (`2..=255` when `empty_value = false`, so that a cell has two values).
    #[serde(default = "default_k_types")]
    pub k_types: usize,
    /// The agent's start cell `[x, y]`. Default `[0, 0]` (the south-west corner); each
    /// coordinate in `0..n`.
    #[serde(default, deserialize_with = "two_coordinates")]
    pub start: [usize; 2],
    /// Probability that a Detect(t) reports "present" when no object of type t is at the cell.
    /// Default 0; allowed `[0, 1)`, and `detect_false_positive + detect_false_negative < 1`.
    #[serde(default)]
    pub detect_false_positive: f64,
    /// Probability that a Detect(t) reports "absent" when an object of type t is at the cell.
    /// Default 0; allowed `[0, 1)`.
    #[serde(default)]
    pub detect_false_negative: f64,
    /// Whether a cell's factor has the value `empty` after `T1..TK`. Default true (§6.1).
    /// With false every cell holds an object (so `m = n²`) and a cell's values are the types
    /// only: the Figure 2 scenario (one cell, one object).
    #[serde(default = "default_true")]
    pub empty_value: bool,
}

fn default_k_types() -> usize {
    DEFAULT_K_TYPES
}

fn default_true() -> bool {
    true
}

/// What is wrong with a gridworld configuration or object list.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GridError {
    /// A configuration key outside its allowed range.
    #[error("{name} = {found} is out of range, allowed: {allowed}")]
    OutOfRange {
        /// The key (`n`, `m`, `k_types`, `start`, ...).
        name: &'static str,
        /// The value found, as text.
        found: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// An explicit object list ([`GridDomain::with_objects`](super::GridDomain::with_objects))
    /// that does not fit the configuration.
    #[error("objects: {0}")]
    Objects(String),
}

fn out_of_range(name: &'static str, found: impl ToString, allowed: impl Into<String>) -> GridError {
    GridError::OutOfRange {
        name,
        found: found.to_string(),
        allowed: allowed.into(),
    }
}

impl GridConfig {
    /// A configuration with grid side `n`, `m` objects and every other key at its default.
    pub fn new(n: usize, m: usize) -> Self {
        Self {
            n,
            m,
            k_types: DEFAULT_K_TYPES,
            start: [0, 0],
            detect_false_positive: 0.0,
            detect_false_negative: 0.0,
            empty_value: true,
        }
    }

    /// Number of cells, N².
    pub fn cells(&self) -> usize {
        self.n * self.n
    }

    /// Number of values of a cell's factor: K + 1 with `empty`, else K.
    pub fn values_per_cell(&self) -> usize {
        self.k_types + usize::from(self.empty_value)
    }

    /// Checks every key; the error names the key and its allowed range.
    pub fn validate(&self) -> Result<(), GridError> {
        if !(1..=MAX_N).contains(&self.n) {
            return Err(out_of_range("n", self.n, format!("1..={MAX_N}")));
        }
        let min_k = if self.empty_value { 1 } else { 2 };
        if !(min_k..=MAX_K_TYPES).contains(&self.k_types) {
            let why = if self.empty_value {
                String::new()
            } else {
                " (with empty_value = false a cell needs at least two values)".into()
            };
            return Err(out_of_range(
                "k_types",
                self.k_types,
                format!("{min_k}..={MAX_K_TYPES}{why}"),
            ));
        }
        let cells = self.cells();
        let values = cells * self.values_per_cell();
        if values > MAX_BELIEF_VALUES {
            return Err(out_of_range(
                "n",
                self.n,
                format!(
                    "at most {} with k_types = {} (n² × {} values per cell must be at most \
                     {MAX_BELIEF_VALUES}, else the human's belief exhausts memory)",
                    (MAX_BELIEF_VALUES / self.values_per_cell()).isqrt(),
                    self.k_types,
                    self.values_per_cell()
                ),
            ));
        }
        if self.empty_value {
            if !(1..=cells).contains(&self.m) {
                return Err(out_of_range("m", self.m, format!("1..={cells} (n²)")));
            }
        } else if self.m != cells {
            return Err(out_of_range(
                "m",
                self.m,
                format!(
                    "exactly {cells} (n²: with empty_value = false every cell holds an object)"
                ),
            ));
        }
        if self.start.iter().any(|&c| c >= self.n) {
            return Err(out_of_range(
                "start",
                format!("[{}, {}]", self.start[0], self.start[1]),
                format!("each coordinate in 0..={} (n − 1)", self.n - 1),
            ));
        }
        for (name, rate) in [
            ("detect_false_positive", self.detect_false_positive),
            ("detect_false_negative", self.detect_false_negative),
        ] {
            if !(0.0..1.0).contains(&rate) {
                return Err(out_of_range(name, rate, "[0, 1)"));
            }
        }
        let sum = self.detect_false_positive + self.detect_false_negative;
        if sum >= 1.0 {
            return Err(out_of_range(
                "detect_false_positive + detect_false_negative",
                sum,
                "less than 1 (else a positive detection is no evidence for the type)",
            ));
        }
        Ok(())
    }
}

/// `start` as exactly two coordinates: serde's fixed-size arrays ignore extra elements.
fn two_coordinates<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[usize; 2], D::Error> {
    let v = Vec::<usize>::deserialize(d)?;
    <[usize; 2]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!(
            "start has {} coordinates, allowed: exactly 2 ([x, y])",
            v.len()
        ))
    })
}
