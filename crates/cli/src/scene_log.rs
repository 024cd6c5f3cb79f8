//! Hooks the zones domain's 3D scene into the log (`/scene`, foxglove.SceneUpdate).
//!
//! The runner never lets observers see the domain, so a thin adapter wraps the zones
//! domain: after each real step (an `execute` followed by the agent's `update`) it keeps the
//! scene of the new belief; the recorder's step hook then turns it, with the human's zone
//! belief after the step, into one `/scene` message at the step's log time.

use crate::config::{DomainSpec, Experiment};
use crate::experiment::{TrialResult, run_in, run_trial};
use crate::records::{LogMessage, StepHook, Topic};
use crate::scene::{SCENE_SCHEMA_NAME, scene_schema_json, scene_update};
use anyhow::{Context, Result};
use infogive_core::domain::{Domain, FactorSpec, Outcome};
use infogive_core::prelude::*;
use infogive_sim::zones::{VisualState, ZonesDomain};
use std::cell::RefCell;
use std::rc::Rc;

/// The scene channel's schema (name, JSON Schema text), when this experiment logs scenes.
pub fn scene_schema(exp: &Experiment) -> Option<(&'static str, &'static str)> {
    let zones = exp
        .rows
        .iter()
        .any(|r| matches!(r.domain, DomainSpec::Zones(_)));
    (zones && exp.log.mcap && exp.log.scene).then(|| (SCENE_SCHEMA_NAME, scene_schema_json()))
}

/// The zones domain, keeping the scene after each real step.
struct SceneCapture {
    inner: ZonesDomain,
    executed: bool,
    latest: Rc<RefCell<Option<VisualState>>>,
}

impl Domain for SceneCapture {
    type Action = <ZonesDomain as Domain>::Action;
    type Observation = <ZonesDomain as Domain>::Observation;
    type Belief = <ZonesDomain as Domain>::Belief;

    fn name(&self) -> &str {
        self.inner.name()
    }
    fn factors(&self) -> Vec<FactorSpec> {
        self.inner.factors()
    }
    fn info_space(&self) -> &InfoSpace {
        self.inner.info_space()
    }
    fn initial_belief(&mut self) -> Self::Belief {
        self.inner.initial_belief()
    }
    fn human_facing(&self, belief: &Self::Belief) -> FactoredBelief {
        self.inner.human_facing(belief)
    }
    fn plan_actions(&mut self, belief: &Self::Belief) -> Vec<Self::Action> {
        self.inner.plan_actions(belief)
    }
    fn predict(&mut self, belief: &Self::Belief, action: &Self::Action) -> Self::Observation {
        self.inner.predict(belief, action)
    }
    fn update(
        &mut self,
        belief: &Self::Belief,
        action: &Self::Action,
        observation: &Self::Observation,
    ) -> Self::Belief {
        let mut next = belief.clone();
        self.update_in_place(&mut next, action, observation);
        next
    }
    fn update_in_place(
        &mut self,
        belief: &mut Self::Belief,
        action: &Self::Action,
        observation: &Self::Observation,
    ) {
        self.inner.update_in_place(belief, action, observation);
        if std::mem::take(&mut self.executed) {
            *self.latest.borrow_mut() = Some(self.inner.visual_state(belief));
        }
    }
    fn violates(&self, predicted: &Self::Observation, actual: &Self::Observation) -> bool {
        self.inner.violates(predicted, actual)
    }
    fn execute(
        &mut self,
        action: &Self::Action,
    ) -> infogive_core::Result<Outcome<Self::Observation>> {
        self.executed = true;
        self.inner.execute(action)
    }
    fn is_done(&self) -> bool {
        self.inner.is_done()
    }
}

/// Runs one trial, with `/scene` messages when the experiment logs scenes.
pub fn run_trial_logged(exp: &Experiment, row: usize, trial: usize) -> Result<TrialResult> {
    let r = &exp.rows[row];
    let DomainSpec::Zones(z) = &r.domain else {
        return run_trial(exp, row, trial);
    };
    if scene_schema(exp).is_none() {
        return run_trial(exp, row, trial);
    }
    let seed = exp.trial_seed(row, trial);
    // A later trial's world (see `experiment::run_trial`): an ordinary failure.
    let inner = ZonesDomain::new((**z).clone(), seed)
        .with_context(|| format!("row {:?}, trial {trial} (seed {seed})", r.label))?;
    let latest = Rc::new(RefCell::new(None));
    let mut domain = SceneCapture {
        inner,
        executed: false,
        latest: latest.clone(),
    };
    let hook: StepHook<'_> = Box::new(move |step| {
        let state = latest.borrow_mut().take()?;
        let slot = step.t as u64 + 1;
        let zone_belief = step.human_belief_after.to_factors();
        let msg = scene_update(&state, &zone_belief, slot * crate::records::STEP_NS);
        Some(LogMessage {
            topic: Topic::Scene,
            slot,
            json: serde_json::to_vec(&msg).expect("scene messages serialize"),
        })
    });
    run_in(&mut domain, exp, row, r, trial, seed, Some(hook))
}

/// Draws the top view of row 0, trial 0 after `steps` actions of the agent's plan.
pub fn draw_initial_scene(
    exp: &Experiment,
    steps: usize,
    dir: &std::path::Path,
) -> Result<(std::path::PathBuf, std::path::PathBuf)> {
    let row = &exp.rows[0];
    let DomainSpec::Zones(z) = &row.domain else {
        return Err(crate::error::bad_input(
            "topview needs domain.kind = \"zones\"",
        ));
    };
    let seed = crate::config::trial_seed(exp.seed, 0, 0);
    let mut d = ZonesDomain::new((**z).clone(), seed).map_err(crate::error::bad_input)?;
    let mut belief = d.initial_belief();
    let mut taken = 0;
    while taken < steps && !d.is_done() {
        let plan = d.plan_actions(&belief);
        let Some(action) = plan.first().cloned() else {
            break;
        };
        let outcome = d.execute(&action)?;
        belief = d.update(&belief, &action, &outcome.observation);
        taken += 1;
    }
    let svg = dir.join(format!("topview-step{taken}.svg"));
    let png = dir.join(format!("topview-step{taken}.png"));
    crate::topview::draw_top_view(&d.visual_state(&belief), &svg, &png)?;
    Ok((svg, png))
}
