//! Experiment configs: TOML deserialized into raw types, then checked once into valid ones.
//!
//! Every key is documented in `docs/CONFIG.md` with its default and unit. Unknown keys are
//! rejected; every range is checked with a message naming the key.

use crate::error::bad_input;
use anyhow::Result;
use infogive_core::planner::PlanMode;
use infogive_core::score::{GainFn, MAX_SCORE_MAGNITUDE, ScoreParams};
use infogive_sim::gridworld::GridConfig;
use infogive_sim::zones::ZonesConfig;
use serde::Deserialize;

/// The most trials a config may ask for.
pub const MAX_TRIALS: usize = 100_000;
/// The largest step cap.
pub const MAX_STEP_CAP: usize = 1_000_000;
/// The most candidate edges a layer may hold, the core's bound: a config's beam or node limit
/// × (informations + null) stays within it, so no layer can fail on it.
pub use infogive_core::planner::MAX_LAYER_CANDIDATES;
/// The longest experiment name; names are folder names under `results/`.
pub const MAX_NAME_LEN: usize = 100;

/// A config file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    /// A name for the experiment (default: the file stem).
    #[serde(default)]
    pub name: Option<String>,
    /// Base seed (default 0). Trial i of row r uses a seed derived from (seed, r, i).
    #[serde(default)]
    pub seed: u64,
    /// Trials per row (default [`DEFAULT_TRIALS`]); `None` when the file does not say.
    #[serde(default)]
    pub trials: Option<usize>,
    /// Episodes stop after this many timesteps (default 5000).
    #[serde(default = "default_step_cap")]
    pub step_cap: usize,
    /// The domain.
    pub domain: RawDomain,
    /// The gridworld's settings (when `domain.kind = "gridworld"`).
    #[serde(default)]
    pub gridworld: Option<GridConfig>,
    /// The zones' settings (when `domain.kind = "zones"`).
    #[serde(default)]
    pub zones: Option<ZonesConfig>,
    /// The simulated human.
    pub human: RawHuman,
    /// The information planner.
    #[serde(default)]
    pub planner: RawPlanner,
    /// Logging.
    #[serde(default)]
    pub log: LogConfig,
    /// Rows of a sweep: each overrides some keys of the base config. None: one row.
    #[serde(default)]
    pub rows: Vec<RawRow>,
    /// Online learning (Algorithm 3), read by `infogive learn` (see `learn_cmd`).
    #[serde(default)]
    pub learn: Option<toml::Table>,
}

/// Trials per row of a config without `trials`.
pub const DEFAULT_TRIALS: usize = 10;

fn default_step_cap() -> usize {
    5000
}

/// `[domain]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDomain {
    /// `gridworld` or `zones`.
    pub kind: String,
}

/// `[human]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHuman {
    /// Per value of a factor: the types then `empty` (gridworld), or per zone (zones).
    pub weights: Vec<f64>,
    /// `identity`, `square` or `log` (default identity).
    #[serde(default)]
    pub f: Option<String>,
    /// Gain threshold t (default 1).
    #[serde(default)]
    pub threshold: Option<f64>,
    /// Score below the threshold (default −10).
    #[serde(default)]
    pub below_threshold: Option<f64>,
    /// Score of null information (default 1e-3).
    #[serde(default)]
    pub null: Option<f64>,
    /// Penalty for information on two consecutive steps (default 0: none).
    #[serde(default)]
    pub repeat_penalty: Option<f64>,
    /// ε of T_H, in [0, 1) (default 0).
    #[serde(default)]
    pub forward_epsilon: f64,
}

/// `[planner]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPlanner {
    /// `pruned` (default) or `exact`.
    #[serde(default = "default_mode")]
    pub mode: String,
    /// Nodes kept per layer in pruned mode (default 16), 1..=100000.
    #[serde(default = "default_beam")]
    pub beam_width: usize,
    /// Node limit per layer in exact mode (default 1,000,000).
    /// Unset: the default, lowered to what the domain's layers can hold in memory.
    #[serde(default)]
    pub max_nodes: Option<usize>,
    /// Timesteps the information planner looks ahead at once (default 32; 0: the whole
    /// acting plan).
    #[serde(default = "default_horizon")]
    pub horizon: usize,
    /// Never plan informations the human would score below the threshold (default true;
    /// both modes).
    #[serde(default = "default_skip_penalized")]
    pub skip_penalized: bool,
}

fn default_skip_penalized() -> bool {
    true
}

fn default_horizon() -> usize {
    infogive_core::runner::EpisodeConfig::DEFAULT_INFO_HORIZON
}

fn default_mode() -> String {
    "pruned".into()
}
fn default_beam() -> usize {
    PlanMode::DEFAULT_BEAM_WIDTH
}

impl Default for RawPlanner {
    fn default() -> Self {
        Self {
            mode: default_mode(),
            beam_width: default_beam(),
            max_nodes: None,
            horizon: default_horizon(),
            skip_penalized: default_skip_penalized(),
        }
    }
}

/// `[log]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogConfig {
    /// Write `log.mcap` (default true).
    pub mcap: bool,
    /// Put full beliefs in step and plan messages (default false; on for small runs).
    pub beliefs: bool,
    /// Write `/scene` messages for Foxglove (zones only; default true).
    pub scene: bool,
}

impl Default for LogConfig {
    fn default() -> Self {
        Self {
            mcap: true,
            beliefs: false,
            scene: true,
        }
    }
}

/// `[[rows]]`: one row of a sweep.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRow {
    /// Row label (default built from the overrides, e.g. `N=4 M=1 f=identity`).
    #[serde(default)]
    pub label: Option<String>,
    /// Grid side N (gridworld) or number of zones N (zones).
    #[serde(default)]
    pub n: Option<usize>,
    /// Number of objects M.
    #[serde(default)]
    pub m: Option<usize>,
    /// f.
    #[serde(default)]
    pub f: Option<String>,
    /// The human's weights.
    #[serde(default)]
    pub weights: Option<Vec<f64>>,
}

/// The domain of one row, checked.
#[derive(Debug, Clone, PartialEq)]
pub enum DomainSpec {
    /// Domain 1.
    Grid(GridConfig),
    /// Domain 2.
    Zones(Box<ZonesConfig>),
}

impl DomainSpec {
    /// `gridworld` or `zones`.
    pub fn kind(&self) -> &'static str {
        match self {
            DomainSpec::Grid(_) => "gridworld",
            DomainSpec::Zones(_) => "zones",
        }
    }
    /// (N, M) as Table 1 names them.
    pub fn n_m(&self) -> (usize, usize) {
        match self {
            DomainSpec::Grid(g) => (g.n, g.m),
            DomainSpec::Zones(z) => (z.n_zones, z.n_objects),
        }
    }

    /// Candidate edges per node of a layer: every information (At and NotAt of each type
    /// and cell, or In and NotIn of each object and zone) and null.
    pub fn edges_per_node(&self) -> usize {
        match self {
            DomainSpec::Grid(g) => 2 * g.k_types * g.cells() + 1,
            DomainSpec::Zones(z) => 2 * z.n_objects * z.n_zones + 1,
        }
    }
}

/// The human of one row, checked.
#[derive(Debug, Clone)]
pub struct HumanSpec {
    /// Weights per value (the same for every factor, as in the paper).
    pub weights: Vec<f64>,
    /// Score parameters.
    pub score: ScoreParams,
    /// ε of T_H.
    pub forward_epsilon: f64,
}

/// One row of an experiment, valid by construction.
#[derive(Debug, Clone)]
pub struct Row {
    /// Its label.
    pub label: String,
    /// The domain.
    pub domain: DomainSpec,
    /// The planner mode of this row: the experiment's, with exact mode's default node limit
    /// lowered to what this row's layers can hold.
    pub mode: PlanMode,
    /// The human.
    pub human: HumanSpec,
}

/// A whole experiment, valid by construction.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// Name.
    pub name: String,
    /// Base seed.
    pub seed: u64,
    /// Trials per row.
    pub trials: usize,
    /// Step cap per episode.
    pub step_cap: usize,
    /// Planner mode as configured (each row's, fitted to its domain, is [`Row::mode`]).
    pub mode: PlanMode,
    /// Information planning horizon in timesteps (0: unlimited).
    pub info_horizon: usize,
    /// Never plan informations scored below the threshold.
    pub skip_penalized: bool,
    /// Logging.
    pub log: LogConfig,
    /// The rows.
    pub rows: Vec<Row>,
    /// The config file's text as read (before flags such as `--trials` override it), for
    /// the log's metadata; empty when the experiment was built otherwise.
    pub source_toml: String,
}

fn parse_f(key: &str, s: &str) -> Result<GainFn> {
    match s {
        "identity" | "id" => Ok(GainFn::Identity),
        "square" | "sq" => Ok(GainFn::Square),
        "log" => Ok(GainFn::Log),
        other => Err(bad_input(format!(
            "{key} = {other:?} is not allowed, allowed: \"identity\", \"square\" or \"log\""
        ))),
    }
}

fn out_of_range(key: &str, found: impl std::fmt::Display, allowed: &str) -> anyhow::Error {
    bad_input(format!(
        "{key} = {found} is out of range, allowed: {allowed}"
    ))
}

impl Experiment {
    /// The seed of trial `trial` of row `row`. Rows with the same domain share their worlds:
    /// each takes the seeds of the first such row, so rows that differ only in the human
    /// (f, weights, threshold) or the planner play the same episodes, and what differs
    /// between them is what the agent told (common random numbers).
    pub fn trial_seed(&self, row: usize, trial: usize) -> u64 {
        let world = self.rows[..row]
            .iter()
            .position(|r| r.domain == self.rows[row].domain)
            .unwrap_or(row);
        trial_seed(self.seed, world, trial)
    }

    /// Parses TOML text; `default_name` names the experiment when the file does not.
    pub fn from_toml(text: &str, default_name: &str) -> Result<Self> {
        let raw: RawConfig = toml::from_str(text).map_err(|e| bad_input(format!("config: {e}")))?;
        Ok(Self {
            source_toml: text.to_string(),
            ..Self::from_raw(raw, default_name)?
        })
    }

    /// Checks a raw config once into a valid experiment.
    pub fn from_raw(raw: RawConfig, default_name: &str) -> Result<Self> {
        let trials = raw.trials.unwrap_or(DEFAULT_TRIALS);
        if trials == 0 || trials > MAX_TRIALS {
            return Err(out_of_range("trials", trials, &format!("1..={MAX_TRIALS}")));
        }
        if let Some(name) = &raw.name {
            check_name(name)?;
        }
        if raw.step_cap == 0 || raw.step_cap > MAX_STEP_CAP {
            return Err(out_of_range(
                "step_cap",
                raw.step_cap,
                &format!("1..={MAX_STEP_CAP}"),
            ));
        }
        // Both are checked whichever mode uses them, so a bad value is never silently ignored.
        if raw.planner.beam_width == 0 || raw.planner.beam_width > 100_000 {
            return Err(out_of_range(
                "planner.beam_width",
                raw.planner.beam_width,
                "1..=100000",
            ));
        }
        if raw.planner.max_nodes == Some(0) {
            return Err(out_of_range("planner.max_nodes", 0, ">= 1"));
        }
        let mode = match raw.planner.mode.as_str() {
            "pruned" => PlanMode::Pruned {
                beam_width: raw.planner.beam_width,
            },
            "exact" => PlanMode::Exact {
                max_nodes: raw.planner.max_nodes.unwrap_or(PlanMode::DEFAULT_MAX_NODES),
            },
            other => {
                return Err(bad_input(format!(
                    "planner.mode = {other:?} is not allowed, allowed: \"pruned\" or \"exact\""
                )));
            }
        };
        let kind = raw.domain.kind.as_str();
        match kind {
            "gridworld" if raw.zones.is_some() => {
                return Err(bad_input("[zones] is set but domain.kind = \"gridworld\""));
            }
            "zones" if raw.gridworld.is_some() => {
                return Err(bad_input("[gridworld] is set but domain.kind = \"zones\""));
            }
            "gridworld" | "zones" => {}
            other => {
                return Err(bad_input(format!(
                    "domain.kind = {other:?} is not allowed, allowed: \"gridworld\" or \"zones\""
                )));
            }
        }
        let rows_raw = if raw.rows.is_empty() {
            vec![RawRow::default()]
        } else {
            raw.rows.clone()
        };
        let mut rows = Vec::with_capacity(rows_raw.len());
        for (r, row) in rows_raw.iter().enumerate() {
            let key = |k: &str| {
                if raw.rows.is_empty() {
                    k.to_string()
                } else {
                    format!("rows[{r}].{k}")
                }
            };
            let domain = match kind {
                "gridworld" => {
                    let mut g = raw.gridworld.clone().ok_or_else(|| {
                        bad_input("[gridworld] is missing (domain.kind = \"gridworld\")")
                    })?;
                    if let Some(n) = row.n {
                        g.n = n;
                    }
                    if let Some(m) = row.m {
                        g.m = m;
                    }
                    g.validate().map_err(|e| {
                        bad_input(format!("{}{e}", row_prefix(&raw, r, "gridworld.")))
                    })?;
                    DomainSpec::Grid(g)
                }
                _ => {
                    let mut z = raw.zones.clone().unwrap_or_default();
                    if let Some(n) = row.n {
                        z.n_zones = n;
                    }
                    if let Some(m) = row.m {
                        z.n_objects = m;
                    }
                    z.validate()
                        .map_err(|e| bad_input(format!("{}{e}", row_prefix(&raw, r, ""))))?;
                    DomainSpec::Zones(Box::new(z))
                }
            };
            let edges = domain.edges_per_node();
            let row_mode = match mode {
                // The default node limit, lowered to what this row's layers can hold (each
                // row its own: a larger domain's limit must not cut a smaller one's).
                PlanMode::Exact { max_nodes } if raw.planner.max_nodes.is_none() => {
                    PlanMode::Exact {
                        max_nodes: max_nodes.min(MAX_LAYER_CANDIDATES / edges).max(1),
                    }
                }
                configured => configured,
            };
            let (nodes_key, nodes) = match row_mode {
                PlanMode::Pruned { beam_width } => ("planner.beam_width", beam_width),
                PlanMode::Exact { max_nodes } => ("planner.max_nodes", max_nodes),
            };
            if nodes.saturating_mul(edges) > MAX_LAYER_CANDIDATES {
                let at = if raw.rows.is_empty() {
                    String::new()
                } else {
                    format!("rows[{r}]: ")
                };
                return Err(bad_input(format!(
                    "{at}{nodes_key} = {nodes} is out of range for this domain ({edges} \
                     candidate edges a node), allowed: 1..={} (nodes × edges a layer at most \
                     {MAX_LAYER_CANDIDATES}, about 2.4 GB)",
                    MAX_LAYER_CANDIDATES / edges
                )));
            }
            let f_text = row
                .f
                .clone()
                .or_else(|| raw.human.f.clone())
                .unwrap_or_else(|| "identity".into());
            let f_key = if row.f.is_some() {
                key("f")
            } else {
                "human.f".into()
            };
            let defaults = ScoreParams::default();
            let score = ScoreParams {
                f: parse_f(&f_key, &f_text)?,
                threshold: raw.human.threshold.unwrap_or(defaults.threshold),
                below_threshold: raw
                    .human
                    .below_threshold
                    .unwrap_or(defaults.below_threshold),
                null: raw.human.null.unwrap_or(defaults.null),
                repeat_penalty: raw.human.repeat_penalty.unwrap_or(defaults.repeat_penalty),
            };
            score.check_in("human").map_err(bad_input)?;
            let weights = row
                .weights
                .clone()
                .unwrap_or_else(|| raw.human.weights.clone());
            let w_key = if row.weights.is_some() {
                key("weights")
            } else {
                "human.weights".into()
            };
            let needed = match &domain {
                DomainSpec::Grid(g) => g.values_per_cell(),
                DomainSpec::Zones(z) => z.n_zones,
            };
            let what = match &domain {
                DomainSpec::Grid(g) if g.empty_value => "one per type, then one for empty",
                DomainSpec::Grid(_) => "one per type",
                DomainSpec::Zones(_) => "one per zone",
            };
            if weights.len() != needed {
                return Err(bad_input(format!(
                    "{w_key} has {} entries, allowed: exactly {needed} ({what})",
                    weights.len()
                )));
            }
            if let Some((i, w)) = weights
                .iter()
                .enumerate()
                .find(|(_, w)| !(0.0..=MAX_SCORE_MAGNITUDE).contains(*w))
            {
                return Err(out_of_range(
                    &format!("{w_key}[{i}]"),
                    infogive_core::score::compact(*w),
                    &format!("a number in [0, {MAX_SCORE_MAGNITUDE:e}]"),
                ));
            }
            let eps = raw.human.forward_epsilon;
            if !(0.0..1.0).contains(&eps) {
                return Err(out_of_range("human.forward_epsilon", eps, "[0, 1)"));
            }
            let (n, m) = domain.n_m();
            let label = row
                .label
                .clone()
                .unwrap_or_else(|| format!("N={n} M={m} f={}", score.f.name()));
            rows.push(Row {
                label,
                domain,
                mode: row_mode,
                human: HumanSpec {
                    weights,
                    score,
                    forward_epsilon: eps,
                },
            });
        }
        Ok(Self {
            name: raw.name.clone().unwrap_or_else(|| default_name.to_string()),
            seed: raw.seed,
            trials,
            step_cap: raw.step_cap,
            mode,
            info_horizon: raw.planner.horizon,
            skip_penalized: raw.planner.skip_penalized,
            log: raw.log.clone(),
            rows,
            source_toml: String::new(),
        })
    }

    /// What the MCAP log's `infogive` metadata record holds: the command, the version, the
    /// experiment's name, seed and trials (after flags), and the config as read.
    pub fn log_metadata(
        &self,
        command: &str,
        trials: usize,
    ) -> std::collections::BTreeMap<String, String> {
        [
            ("command", command.to_string()),
            ("infogive_version", env!("CARGO_PKG_VERSION").to_string()),
            ("experiment", self.name.clone()),
            ("seed", self.seed.to_string()),
            ("trials", trials.to_string()),
            ("config_toml", self.source_toml.clone()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
    }
}

/// The results folder: `--out` when given, else `results/<name>`, whose name (the config's
/// `name`, or its file name) must then be a plain folder name (see [`check_name`]).
pub fn out_dir(out: Option<std::path::PathBuf>, name: &str) -> Result<std::path::PathBuf> {
    match out {
        Some(dir) => Ok(dir),
        None => {
            check_name(name)?;
            Ok(std::path::Path::new("results").join(name))
        }
    }
}

/// An experiment name becomes a folder under `results/`: one path component of letters,
/// digits, `-`, `_` and `.`, not starting with `.`.
pub fn check_name(name: &str) -> Result<()> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.');
    if name.is_empty()
        || name.len() > MAX_NAME_LEN
        || name.starts_with('.')
        || !name.chars().all(allowed)
    {
        return Err(bad_input(format!(
            "name = {name:?} is not allowed, allowed: 1..={MAX_NAME_LEN} letters, digits, \
             '-', '_' or '.', not starting with '.' (it names the folder results/<name>; \
             without a `name` key the config's file name is used, so set `name` or --out)"
        )));
    }
    Ok(())
}

fn row_prefix(raw: &RawConfig, r: usize, section: &str) -> String {
    if raw.rows.is_empty() {
        section.to_string()
    } else {
        format!("rows[{r}] with {section}")
    }
}

/// A SplitMix64 mix of the base seed, a row index and a trial index, so that results do not
/// depend on which thread runs which trial. Experiments call it through
/// [`Experiment::trial_seed`], with the first row of the same domain as the row.
pub fn trial_seed(base: u64, row: usize, trial: usize) -> u64 {
    let mut z = base
        ^ (row as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (trial as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exact_limits(planner: &str) -> Vec<usize> {
        let text = format!(
            "[domain]\nkind = \"gridworld\"\n[gridworld]\nn = 4\nm = 1\n[human]\nweights = [100.0, 10.0, 1.0, 1.0, 0.0]\n[planner]\n{planner}\n\
             [[rows]]\nn = 4\nm = 1\n[[rows]]\nn = 6\nm = 1\n[[rows]]\nn = 4\nm = 1\n"
        );
        let exp = Experiment::from_toml(&text, "t").unwrap();
        exp.rows
            .iter()
            .map(|r| match r.mode {
                PlanMode::Exact { max_nodes } => max_nodes,
                PlanMode::Pruned { .. } => panic!("exact mode expected"),
            })
            .collect()
    }

    #[test]
    fn the_default_node_limit_is_fitted_to_each_row_not_the_largest() {
        // 4 types: 2·4·16 + 1 = 129 edges a node on the 4 × 4 grid, 2·4·36 + 1 = 289 on 6 × 6.
        let small = (MAX_LAYER_CANDIDATES / 129).min(PlanMode::DEFAULT_MAX_NODES);
        let large = (MAX_LAYER_CANDIDATES / 289).min(PlanMode::DEFAULT_MAX_NODES);
        assert!(large < small);
        assert_eq!(exact_limits("mode = \"exact\""), vec![small, large, small]);
        // A limit the config sets is every row's.
        assert_eq!(
            exact_limits("mode = \"exact\"\nmax_nodes = 1000"),
            vec![1000, 1000, 1000]
        );
    }

    #[test]
    fn planner_sizes_are_checked_in_either_mode() {
        for planner in [
            "mode = \"exact\"\nbeam_width = 0",
            "mode = \"pruned\"\nmax_nodes = 0",
        ] {
            let text = format!(
                "[domain]\nkind = \"gridworld\"\n[gridworld]\nn = 4\nm = 1\n[human]\nweights = [100.0, 10.0, 1.0, 1.0, 0.0]\n[planner]\n{planner}\n"
            );
            let err = Experiment::from_toml(&text, "t").unwrap_err().to_string();
            assert!(err.contains("planner."), "{planner}: {err}");
        }
    }
}
