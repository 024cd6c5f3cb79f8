//! Determinize-and-replan (Algorithm 2) over any [`Domain`], with the information planner.

use crate::belief::FactoredBelief;
use crate::domain::Domain;
use crate::error::Result;
use crate::human::{ForwardModel, human_update};
use crate::info::InfoSpace;
use crate::observer::{
    EpisodeStart, EpisodeSummary, Observer, PlanRecord, StepRecord, TrainRecord,
};
use crate::planner::{InfoPlanner, PlanMode, PlanProblem};
use crate::score::{Score, ScoreInput};
use std::collections::VecDeque;
use std::time::Instant;

/// The simulated human: their forward model, true score R_H and initial belief B_H⁰.
#[derive(Clone, Copy)]
pub struct Human<'a> {
    /// T_H.
    pub forward: &'a dyn ForwardModel,
    /// The true R_H.
    pub score: &'a dyn Score,
    /// B_H⁰.
    pub start: &'a FactoredBelief,
}

/// The information a step gives, and whether it was an exploratory pick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Choice {
    /// The information index, or null.
    pub info: Option<usize>,
    /// True for an ε-greedy exploration pick.
    pub explored: bool,
}

/// What the agent reports after seeing a step's score.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Feedback {
    /// The noisy score s̃ the agent saw (learning only).
    pub noisy_score: Option<f64>,
    /// The agent's own prediction for the step (learning only).
    pub predicted_score: Option<f64>,
    /// A training step, if one was taken.
    pub train: Option<TrainRecord>,
}

/// The information-giving side of the agent: the score it plans with, and the hooks a
/// learning agent (Algorithm 3) needs. An agent that knows R_H is [`KnownScore`].
pub trait InfoAgent {
    /// The score the agent plans with.
    fn planning_score(&self) -> &dyn Score;

    /// The information to give, given the planned one (default: the plan).
    fn choose(&mut self, planned: Option<usize>, _infos: &InfoSpace) -> Choice {
        Choice {
            info: planned,
            explored: false,
        }
    }

    /// Called after every step with the step and the human's true score; a learning agent
    /// receives s̃ here, stores it and trains.
    fn feedback(&mut self, _t: usize, _step: &ScoreInput<'_>, _true_score: f64) -> Feedback {
        Feedback::default()
    }
}

/// An agent that plans with a known score (no learning).
pub struct KnownScore<'a>(pub &'a dyn Score);

impl InfoAgent for KnownScore<'_> {
    fn planning_score(&self) -> &dyn Score {
        self.0
    }
}

/// Episode settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeConfig {
    /// The most timesteps an episode may take before it is cut (reported as not terminated).
    pub step_cap: usize,
    /// The planner's mode.
    pub mode: PlanMode,
    /// Timesteps of τ_{B_A} the information planner looks at once (0: the whole acting
    /// plan). When a window is used up the next one is planned from the human's belief then
    /// (a `horizon` plan); the acting plan is unaffected.
    pub info_horizon: usize,
}

impl EpisodeConfig {
    /// The default information horizon.
    pub const DEFAULT_INFO_HORIZON: usize = 32;
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            step_cap: 10_000,
            mode: PlanMode::default(),
            info_horizon: Self::DEFAULT_INFO_HORIZON,
        }
    }
}

/// Runs one episode: the agent acts by determinize-and-replan, gives information by the
/// information plan (or its agent's exploration), and the simulated human updates and scores.
///
/// Timing: information at step t is chosen after the action of step t and its observation,
/// with the marginal under the agent's updated belief (Figure 2: detect, then tell).
pub fn run_episode<D: Domain>(
    domain: &mut D,
    human: &Human<'_>,
    agent: &mut dyn InfoAgent,
    config: &EpisodeConfig,
    observer: &mut dyn Observer,
) -> Result<EpisodeSummary> {
    let factors = domain.factors();
    let infos = domain.info_space().clone();
    observer.episode_start(&EpisodeStart {
        domain: domain.name(),
        factors: &factors,
        info_space: &infos,
        human_belief: human.start,
    });
    let mut planner = InfoPlanner::new(config.mode);
    let mut belief = domain.initial_belief();
    let mut human_belief = human.start.clone();
    let mut actions: VecDeque<D::Action> = VecDeque::new();
    let mut planned_infos: VecDeque<Option<usize>> = VecDeque::new();
    let mut pending: VecDeque<FactoredBelief> = VecDeque::new();
    let mut summary = EpisodeSummary {
        env_return: 0.0,
        human_score: 0.0,
        infos_given: 0,
        steps: 0,
        info_per_step: 0.0,
        plan_runtime_s: 0.0,
        plans: 0,
        terminated: false,
    };
    let mut previous_given = false;
    let true_entropy = human.score.entropy_form();
    let repeat_penalty = true_entropy.map_or(0.0, |e| e.params().repeat_penalty);

    let mut replan = |domain: &mut D,
                      belief: &D::Belief,
                      human_belief: &FactoredBelief,
                      previous_given: bool,
                      include_current: bool,
                      t: usize,
                      reason: &'static str,
                      agent: &dyn InfoAgent,
                      actions: &mut VecDeque<D::Action>,
                      planned_infos: &mut VecDeque<Option<usize>>,
                      pending: &mut VecDeque<FactoredBelief>,
                      summary: &mut EpisodeSummary,
                      observer: &mut dyn Observer|
     -> Result<()> {
        let started = Instant::now();
        if reason != "horizon" {
            let plan = domain.plan_actions(belief);
            pending.clear();
            if include_current {
                pending.push_back(domain.human_facing(belief));
            }
            let mut b = belief.clone();
            for a in &plan {
                let o = domain.predict(&b, a);
                b = domain.update(&b, a, &o);
                pending.push_back(domain.human_facing(&b));
            }
            *actions = plan.into();
        }
        let window = if config.info_horizon == 0 {
            pending.len()
        } else {
            config.info_horizon.min(pending.len())
        };
        let trajectory: Vec<FactoredBelief> = pending.drain(..window).collect();
        let problem = PlanProblem {
            forward: human.forward,
            score: agent.planning_score(),
            start: human_belief,
            trajectory: &trajectory,
            infos: &infos,
            previous_given,
        };
        let info_plan = planner.plan(&problem)?;
        let runtime_s = started.elapsed().as_secs_f64();
        summary.plan_runtime_s += runtime_s;
        summary.plans += 1;
        observer.plan(&PlanRecord {
            t,
            reason,
            mode: config.mode.name(),
            start_belief: human_belief,
            agent_belief_trajectory: &trajectory,
            planned_info: &info_plan.infos,
            planned_score: info_plan.score,
            stats: info_plan.stats,
            runtime_s,
        });
        *planned_infos = info_plan.infos.into();
        Ok(())
    };

    replan(
        domain,
        &belief,
        &human_belief,
        false,
        false,
        0,
        "start",
        agent,
        &mut actions,
        &mut planned_infos,
        &mut pending,
        &mut summary,
        observer,
    )?;
    let mut t = 0;
    while t < config.step_cap && !domain.is_done() {
        if actions.is_empty() {
            replan(
                domain,
                &belief,
                &human_belief,
                previous_given,
                false,
                t,
                "exhausted",
                agent,
                &mut actions,
                &mut planned_infos,
                &mut pending,
                &mut summary,
                observer,
            )?;
            if actions.is_empty() {
                break;
            }
        }
        let Some(action) = actions.pop_front() else {
            break;
        };
        let predicted = domain.predict(&belief, &action);
        let outcome = domain.execute(&action)?;
        belief = domain.update(&belief, &action, &outcome.observation);
        if planned_infos.is_empty() && !pending.is_empty() {
            // The information window is used up: plan the next one from B_H now.
            replan(
                domain,
                &belief,
                &human_belief,
                previous_given,
                false,
                t,
                "horizon",
                agent,
                &mut actions,
                &mut planned_infos,
                &mut pending,
                &mut summary,
                observer,
            )?;
        }
        let mut planned = planned_infos.pop_front().flatten();
        if domain.violates(&predicted, &outcome.observation) && !domain.is_done() {
            replan(
                domain,
                &belief,
                &human_belief,
                previous_given,
                true,
                t,
                "observation",
                agent,
                &mut actions,
                &mut planned_infos,
                &mut pending,
                &mut summary,
                observer,
            )?;
            planned = planned_infos.pop_front().flatten();
        }
        let choice = agent.choose(planned, &infos);
        let agent_view = domain.human_facing(&belief);
        let marginal = choice.info.map(|j| infos.get(j).marginal(&agent_view));
        let update = choice.info.map(|j| infos.get(j)).zip(marginal);
        let after = human_update(human.forward, &human_belief, update);
        let input = ScoreInput {
            before: human_belief.as_flat(),
            after: after.as_flat(),
            given: choice.info.is_some(),
            previous_given,
        };
        let score = human.score.score(&input);
        let feedback = agent.feedback(t, &input, score);
        let gain = true_entropy.map(|e| e.entropy_flat(input.before) - e.entropy_flat(input.after));
        let action_text = action.to_string();
        observer.step(&StepRecord {
            t,
            action: &action_text,
            env_reward: outcome.reward,
            info: choice.info,
            marginal,
            agent_belief: &agent_view,
            human_belief_before: &human_belief,
            human_belief_after: &after,
            gain,
            score,
            noisy_score: feedback.noisy_score,
            predicted_score: feedback.predicted_score,
            explored: choice.explored,
            history_penalty: if choice.info.is_some() && previous_given {
                repeat_penalty
            } else {
                0.0
            },
        });
        if let Some(train) = &feedback.train {
            observer.train(train);
        }
        summary.env_return += outcome.reward;
        summary.human_score += score;
        summary.infos_given += usize::from(choice.info.is_some());
        summary.steps += 1;
        previous_given = choice.info.is_some();
        human_belief = after;
        t += 1;
    }
    summary.terminated = domain.is_done();
    summary.info_per_step = if summary.steps == 0 {
        0.0
    } else {
        summary.infos_given as f64 / summary.steps as f64
    };
    observer.episode_end(&summary);
    Ok(summary)
}
