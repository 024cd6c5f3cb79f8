//! The information planner: Algorithm 2, lines 4–10.
//!
//! Nodes are (human belief, timestep); an edge from (B_H, t) to (B_H', t + 1) exists for every
//! information i (null included) with B_H' the result of T_H and Jeffrey's rule with the
//! marginal τ_{B_A}\[t\](i); its weight is R_H(B_H, B_H'). The plan is the longest weighted path
//! from the root (B_H⁰, 0) to the last layer. The search runs layer by layer: groups of a
//! layer's nodes are built and expanded in parallel (rayon), candidates are walked in a total
//! order (a merge of the groups' ordered lists), and
//! children with bit-identical beliefs merge (the merge is exact: a node's future depends
//! only on its belief, and on the previous step's information when the score uses history).
//!
//! Two reductions are exact and used in every mode:
//! - an information whose marginal equals the human's B̃_H(i) leaves the belief unchanged
//!   (Jeffrey's rule is the identity), so all such informations lead to one child with one
//!   score; the planner scores one representative, the lowest-indexed one;
//! - with the weighted-entropy score, an edge's score needs only the changed factor's
//!   entropy, found in closed form from per-node sums (two logarithms per edge).
//!
//! Ties break by a documented order: higher path score first, then the lower parent node
//! index (parents are themselves in this order), then null before informations, then the
//! information with the higher marginal (so the agent says `NotAt(T3, L)` with probability 1
//! rather than the equivalent `At(T3, L)` with probability 0), then information-space order. The order does not depend on the thread count,
//! so plans are bit-for-bit the same with any number of threads.

mod brute;
mod dedup;
mod estimate;
mod expand;
mod factor_memo;
mod layer;
mod order;
mod pool;
mod ranking;
mod search;
mod twins;
mod walk;

pub use brute::brute_force;
pub use search::InfoPlanner;

use crate::belief::FactoredBelief;
use crate::error::{CoreError, Result};
use crate::human::ForwardModel;
use crate::info::InfoSpace;
use crate::score::Score;
use serde::Serialize;

/// The most candidate edges one layer may hold: its nodes × (informations + null). About 70
/// bytes each in pruned mode (2.4 GB at this bound) and up to 240 in exact mode; a layer past
/// it is [`CoreError::LayerTooLarge`], not an allocation the machine cannot make.
pub const MAX_LAYER_CANDIDATES: usize = 1 << 25;

/// The most belief values one layer's nodes may hold together (each node keeps its whole
/// belief): 2^28, 2 GiB of f64; a layer past it is [`CoreError::LayerBeliefsTooLarge`].
pub const MAX_LAYER_BELIEF_VALUES: usize = 1 << 28;

/// How the planner searches the DAG.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum PlanMode {
    /// Every node is kept (identical beliefs still merge). Fails with
    /// [`CoreError::NodeLimit`] if a layer would exceed `max_nodes`.
    Exact {
        /// The most nodes one layer may hold.
        max_nodes: usize,
    },
    /// A beam: each layer keeps the `beam_width` best distinct nodes by path score plus an
    /// optimistic estimate of the score still to come (see `docs/ARCHITECTURE.md`).
    Pruned {
        /// Nodes kept per layer.
        beam_width: usize,
    },
}

impl PlanMode {
    /// Default exact limit: one million nodes per layer.
    pub const DEFAULT_MAX_NODES: usize = 1_000_000;
    /// Default beam width.
    pub const DEFAULT_BEAM_WIDTH: usize = 16;

    /// The short name used in configs and logs.
    pub fn name(&self) -> &'static str {
        match self {
            PlanMode::Exact { .. } => "exact",
            PlanMode::Pruned { .. } => "pruned",
        }
    }
}

impl Default for PlanMode {
    fn default() -> Self {
        PlanMode::Pruned {
            beam_width: Self::DEFAULT_BEAM_WIDTH,
        }
    }
}

/// One planning problem: everything the DAG search needs.
#[derive(Clone, Copy)]
pub struct PlanProblem<'a> {
    /// The human's forward model T_H.
    pub forward: &'a dyn ForwardModel,
    /// The score to maximize (the true R_H, or a learned one).
    pub score: &'a dyn Score,
    /// The human's belief now, B_H.
    pub start: &'a FactoredBelief,
    /// τ_{B_A}: the agent's belief over the human-facing factors at each planned timestep.
    pub trajectory: &'a [FactoredBelief],
    /// The information space (null is always available).
    pub infos: &'a InfoSpace,
    /// Whether information was given on the step before the plan starts.
    pub previous_given: bool,
}

/// What the search did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct PlanStats {
    /// Nodes created, the root included.
    pub nodes: u64,
    /// Edge scores computed.
    pub edges: u64,
    /// Children dropped because an identical node already existed in their layer.
    pub merged: u64,
    /// Children dropped by the beam, plus edges not scored on settled factors and, with the
    /// penalized-information rule on, penalized edges not scored (those in exact mode too).
    pub pruned: u64,
    /// Wall-clock planning time.
    pub runtime_s: f64,
}

/// The information plan: one information (its index in the space) or null per timestep.
#[derive(Debug, Clone, PartialEq)]
pub struct InfoPlan {
    /// `None` is null information.
    pub infos: Vec<Option<usize>>,
    /// The total score of the plan under the problem's score.
    pub score: f64,
    /// Search statistics.
    pub stats: PlanStats,
}

impl PlanProblem<'_> {
    /// Checks the problem against the mode: a positive limit, every belief of τ on the start
    /// belief's layout, the weights and informations on it too.
    pub(crate) fn check(&self, mode: PlanMode) -> Result<()> {
        let layout = self.start.layout();
        match mode {
            PlanMode::Exact { max_nodes: 0 } => {
                return Err(CoreError::OutOfRange {
                    name: "max_nodes".into(),
                    found: "0".into(),
                    allowed: ">= 1".into(),
                });
            }
            PlanMode::Pruned { beam_width: 0 } => {
                return Err(CoreError::OutOfRange {
                    name: "beam_width".into(),
                    found: "0".into(),
                    allowed: ">= 1".into(),
                });
            }
            _ => {}
        }
        for (t, b) in self.trajectory.iter().enumerate() {
            if b.layout() != layout {
                return Err(CoreError::Shape {
                    what: format!("agent_belief_trajectory[{t}]"),
                    detail: format!(
                        "factor sizes {:?} do not match start_belief's {:?}",
                        b.layout().sizes(),
                        layout.sizes()
                    ),
                });
            }
        }
        if let Some(es) = self.score.entropy_form() {
            es.weights().check_layout(layout, "start_belief")?;
        }
        for (j, info) in self.infos.iter().enumerate() {
            info.check_named(layout, || format!("info_space[{j}]"))?;
            let built_for = self.infos.mask(j).len();
            if built_for != layout.size(info.factor) {
                return Err(CoreError::Shape {
                    what: format!("info_space[{j}]"),
                    detail: format!(
                        "the space was built for a layout whose factor {} has {built_for} \
                         values, start_belief's has {}",
                        info.factor,
                        layout.size(info.factor)
                    ),
                });
            }
        }
        Ok(())
    }
}
