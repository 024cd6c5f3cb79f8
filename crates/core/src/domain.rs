//! The domain trait the determinize-and-replan runner drives (Algorithm 2).

use crate::belief::FactoredBelief;
use crate::error::Result;
use crate::info::InfoSpace;
use serde::Serialize;
use std::fmt;

/// A human-facing factor: its name and the names of its values (for logs and display).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FactorSpec {
    /// E.g. `(2, 3)` for a grid cell or `O1` for an object.
    pub name: String,
    /// E.g. `["T1", "T2", "T3", "T4", "empty"]` or the zone names.
    pub values: Vec<String>,
}

/// What executing an action in the real environment returned.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome<O> {
    /// The observation the agent receives.
    pub observation: O,
    /// The environment reward R_E.
    pub reward: f64,
}

/// A partially observed domain with its agent-side model, as the runner needs it.
///
/// The real world (`execute`, `is_done`) and the agent's model of it (belief, Bayes filter,
/// acting plan under maximum-likelihood determinization) live behind one trait so that a
/// domain is one value; the runner never lets the agent peek at the world: it only sees
/// observations. Information never reaches these methods, so the acting plan cannot depend
/// on it (Theorem 1).
pub trait Domain {
    /// An environment action.
    type Action: Clone + fmt::Display;
    /// An observation.
    type Observation: Clone + fmt::Debug;
    /// The agent's belief B_A.
    type Belief: Clone;

    /// A short name for logs (`gridworld`, `zones`).
    fn name(&self) -> &str;

    /// The human-facing factors, in the order of the human's belief.
    fn factors(&self) -> Vec<FactorSpec>;

    /// The information space I over the human-facing factors.
    fn info_space(&self) -> &InfoSpace;

    /// The agent's initial belief.
    fn initial_belief(&mut self) -> Self::Belief;

    /// B_A projected onto the human-facing factors, from which marginals B_A(i) come.
    fn human_facing(&self, belief: &Self::Belief) -> FactoredBelief;

    /// The acting plan from `belief` under the maximum-likelihood determinization.
    /// An empty plan means the agent has nothing left to do.
    fn plan_actions(&mut self, belief: &Self::Belief) -> Vec<Self::Action>;

    /// The maximum-likelihood observation of `action` from `belief` (the determinization).
    fn predict(&mut self, belief: &Self::Belief, action: &Self::Action) -> Self::Observation;

    /// The agent's Bayes filter: the belief after `action` and `observation`.
    fn update(
        &mut self,
        belief: &Self::Belief,
        action: &Self::Action,
        observation: &Self::Observation,
    ) -> Self::Belief;

    /// [`Domain::update`] in place, for when the belief before is not needed again (the
    /// runner's filter along the predicted trajectory and after each real step). The
    /// default clones; a domain with a large belief can update it where it is.
    fn update_in_place(
        &mut self,
        belief: &mut Self::Belief,
        action: &Self::Action,
        observation: &Self::Observation,
    ) {
        *belief = self.update(belief, action, observation);
    }

    /// True when `actual` violates the determinization that predicted `predicted`.
    fn violates(&self, predicted: &Self::Observation, actual: &Self::Observation) -> bool;

    /// Execute `action` in the real environment. An invalid action is an error.
    fn execute(&mut self, action: &Self::Action) -> Result<Outcome<Self::Observation>>;

    /// True when the episode has ended (every object recovered).
    fn is_done(&self) -> bool;
}
