//! Determinize-and-replan (Algorithm 2) over any [`Domain`], with the information planner.

use crate::belief::FactoredBelief;
use crate::domain::Domain;
use crate::domain::FactorSpec;
use crate::entropy::weighted_entropy_of;
use crate::error::{CoreError, Result};
use crate::human::{ForwardModel, jeffrey_update, try_human_update};
use crate::info::InfoSpace;
use crate::observer::{
    EpisodeStart, EpisodeSummary, Observer, PlanRecord, StepRecord, TrainRecord,
};
use crate::planner::{InfoPlan, InfoPlanner, PlanMode, PlanProblem, PlanStats};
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

    /// Called after every step with the step and the score the human reported (s̃, from
    /// the episode's [`ScoreReport`]); a learning agent stores it and trains.
    fn feedback(&mut self, _t: usize, _step: &ScoreInput<'_>, _heard: f64) -> Feedback {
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
    /// Informations the human would score below the threshold are not planned (see
    /// [`InfoPlanner::with_penalized_skip`]); on by default.
    pub skip_penalized: bool,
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
            skip_penalized: true,
        }
    }
}

/// How the human's score of a step reaches the agent: Algorithm 3's s̃. The agent hears
/// only this report ([`InfoAgent::feedback`]), never R_H itself.
pub trait ScoreReport {
    /// The score the agent hears for a step whose true score is `true_score`.
    fn report(&mut self, true_score: f64) -> f64;
}

/// A human who reports R_H itself, without noise.
#[derive(Debug, Clone, Copy, Default)]
pub struct ExactReport;

impl ScoreReport for ExactReport {
    fn report(&mut self, true_score: f64) -> f64 {
        true_score
    }
}

/// Runs one episode: the agent acts by determinize-and-replan, gives information by the
/// information plan (or its agent's exploration), and the simulated human updates and scores,
/// reporting its score exactly ([`ExactReport`]; see [`run_episode_reported`]).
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
    run_episode_reported(domain, human, &mut ExactReport, agent, config, observer)
}

/// [`run_episode`] with the human reporting each step's score through `report` (a noisy
/// human for Algorithm 3): the agent's feedback gets the report, the observers both.
pub fn run_episode_reported<D: Domain>(
    domain: &mut D,
    human: &Human<'_>,
    report: &mut dyn ScoreReport,
    agent: &mut dyn InfoAgent,
    config: &EpisodeConfig,
    observer: &mut dyn Observer,
) -> Result<EpisodeSummary> {
    let factors = domain.factors();
    let infos = domain.info_space().clone();
    check_human(human, agent, &factors, &infos)?;
    observer.episode_start(&EpisodeStart {
        domain: domain.name(),
        factors: &factors,
        info_space: &infos,
        human_belief: human.start,
    });
    let mut plans = Plans {
        planner: InfoPlanner::new(config.mode).with_penalized_skip(config.skip_penalized),
        config,
        human,
        infos: &infos,
        actions: VecDeque::new(),
        ahead: VecDeque::new(),
        pending: VecDeque::new(),
        deferred: false,
    };
    let mut belief = domain.initial_belief();
    let mut human_belief = human.start.clone();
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
    let mut stale = false;
    let true_entropy = human.score.entropy_form();
    let repeat_penalty = true_entropy.map_or(0.0, |e| e.params().repeat_penalty);

    let at_start = Moment {
        human_belief: &human_belief,
        previous_given: false,
        t: 0,
    };
    plans.replan(
        domain,
        &belief,
        at_start,
        Reason::Start,
        agent,
        &mut summary,
        observer,
    )?;
    let mut t = 0;
    while t < config.step_cap && !domain.is_done() {
        let now = |human_belief| Moment {
            human_belief,
            previous_given,
            t,
        };
        if plans.actions.is_empty() {
            plans.replan(
                domain,
                &belief,
                now(&human_belief),
                Reason::Exhausted,
                agent,
                &mut summary,
                observer,
            )?;
            stale = false;
        }
        let Some(action) = plans.actions.pop_front() else {
            break;
        };
        let predicted = domain.predict(&belief, &action);
        let outcome = domain.execute(&action)?;
        domain.update_in_place(&mut belief, &action, &outcome.observation);
        // A violated determinization redoes everything, so the window running out (or an
        // explored information) on the same step needs no plan of its own. On the episode's
        // last step it still redoes the information: the step's own is told from what the
        // agent saw, not from what it predicted.
        let reason = if domain.violates(&predicted, &outcome.observation) {
            Some(Reason::Observation)
        } else if plans.ahead.is_empty() && (!plans.pending.is_empty() || plans.deferred) {
            // The information window is used up: plan the next one from B_H now.
            Some(Reason::Horizon)
        } else if stale && !plans.ahead.is_empty() {
            Some(Reason::Explored)
        } else {
            None
        };
        if let Some(reason) = reason {
            plans.replan(
                domain,
                &belief,
                now(&human_belief),
                reason,
                agent,
                &mut summary,
                observer,
            )?;
        }
        let planned = plans.next_info();
        let choice = agent.choose(planned, &infos);
        // The rest of the window was planned from the belief the planned information would
        // have left: an explored one leaves another, so the policy plans again from it.
        stale = choice.info != planned;
        if let Some(j) = choice.info.filter(|&j| j >= infos.len()) {
            return Err(CoreError::OutOfRange {
                name: format!("the agent's choice at step {t}"),
                found: j.to_string(),
                allowed: format!("an information index in 0..{} or null", infos.len()),
            });
        }
        let agent_view = domain.human_facing(&belief);
        if agent_view.layout() != human_belief.layout() {
            return Err(CoreError::Shape {
                what: format!("the domain's human-facing belief at step {t}"),
                detail: format!(
                    "factor sizes {:?} do not match the human's {:?}",
                    agent_view.layout().sizes(),
                    human_belief.layout().sizes()
                ),
            });
        }
        let marginal = choice.info.map(|j| infos.get(j).marginal(&agent_view));
        let update = choice.info.map(|j| infos.get(j)).zip(marginal);
        let after = try_human_update(human.forward, &human_belief, update)?;
        let input = ScoreInput {
            before: human_belief.as_flat(),
            after: after.as_flat(),
            given: choice.info.is_some(),
            previous_given,
        };
        let score = human.score.score(&input);
        let feedback = agent.feedback(t, &input, report.report(score));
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

/// Checks the human against the domain before the episode: B_H⁰ on the domain's factors,
/// the true score's weights, the agent's entropy-form planning score and the information
/// space (values and masks) on B_H⁰'s layout.
fn check_human(
    human: &Human<'_>,
    agent: &dyn InfoAgent,
    factors: &[FactorSpec],
    infos: &InfoSpace,
) -> Result<()> {
    let layout = human.start.layout();
    let sizes: Vec<usize> = factors.iter().map(|f| f.values.len()).collect();
    if layout.sizes() != sizes {
        return Err(CoreError::Shape {
            what: "the human's start belief".into(),
            detail: format!(
                "factor sizes {:?} do not match the domain's {sizes:?}",
                layout.sizes()
            ),
        });
    }
    if let Some(es) = human.score.entropy_form() {
        es.weights()
            .check_layout(layout, "the human's start belief (true score)")?;
    }
    if let Some(es) = agent.planning_score().entropy_form() {
        es.weights().check_layout(
            layout,
            "the human's start belief (the agent's planning score)",
        )?;
    }
    for (j, info) in infos.iter().enumerate() {
        let what = format!("the domain's info_space[{j}]");
        info.check(layout, &what)?;
        if infos.mask(j).len() != layout.size(info.factor) {
            return Err(CoreError::BadInformation {
                what,
                detail: format!(
                    "its mask has {} values, its factor {}",
                    infos.mask(j).len(),
                    layout.size(info.factor)
                ),
            });
        }
    }
    Ok(())
}

/// Why the agent (re)plans.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reason {
    /// The episode starts.
    Start,
    /// An observation violated the determinization: the acting plan is redone from the
    /// updated belief, and τ starts with the current step.
    Observation,
    /// The acting plan ran out before the episode ended.
    Exhausted,
    /// The information window ran out: only the information plan is redone. After a
    /// deferred window, τ is predicted afresh from the belief now over the rest of the
    /// acting plan.
    Horizon,
    /// The agent gave another information than the plan's (ε-greedy exploration): the
    /// rest of the window assumed the plan's, so the information plan is redone from the
    /// human's belief now, over the same predicted τ.
    Explored,
}

/// Every `reason` a plan record can give, as the log writes it (the `/infogive/plan`
/// schema's enum is built from it, so a reason missing here fails the log-schema tests).
pub const PLAN_REASONS: [&str; 5] = [
    Reason::Start.name(),
    Reason::Observation.name(),
    Reason::Exhausted.name(),
    Reason::Horizon.name(),
    Reason::Explored.name(),
];

impl Reason {
    const fn name(self) -> &'static str {
        match self {
            Reason::Start => "start",
            Reason::Observation => "observation",
            Reason::Exhausted => "exhausted",
            Reason::Horizon => "horizon",
            Reason::Explored => "explored",
        }
    }
}

/// The human's side of the state when planning.
#[derive(Clone, Copy)]
struct Moment<'a> {
    human_belief: &'a FactoredBelief,
    previous_given: bool,
    t: usize,
}

/// The episode's plans: the acting plan, the information plan of the current window, and
/// the predicted beliefs of the steps after the window.
struct Plans<'a, D: Domain> {
    planner: InfoPlanner,
    config: &'a EpisodeConfig,
    human: &'a Human<'a>,
    infos: &'a InfoSpace,
    actions: VecDeque<D::Action>,
    /// The window's steps still ahead: each one's planned information and τ_{B_A} belief.
    ahead: VecDeque<(Option<usize>, FactoredBelief)>,
    pending: VecDeque<FactoredBelief>,
    /// The window was deferred: τ is predicted when it is next planned, from the belief
    /// then, over what is left of the acting plan.
    deferred: bool,
}

impl<D: Domain> Plans<'_, D> {
    #[allow(clippy::too_many_arguments)] // the runner's state, borrowed separately
    fn replan(
        &mut self,
        domain: &mut D,
        belief: &D::Belief,
        now: Moment<'_>,
        reason: Reason,
        agent: &dyn InfoAgent,
        summary: &mut EpisodeSummary,
        observer: &mut dyn Observer,
    ) -> Result<()> {
        let started = Instant::now();
        let deferred = std::mem::take(&mut self.deferred);
        if reason == Reason::Explored {
            // The window's remaining steps go back in front of the beliefs after it.
            while let Some((_, b)) = self.ahead.pop_back() {
                self.pending.push_front(b);
            }
        } else if reason != Reason::Horizon || deferred {
            if reason != Reason::Horizon {
                self.actions = if domain.is_done() {
                    VecDeque::new()
                } else {
                    domain.plan_actions(belief).into()
                };
            }
            // τ starts with the step now when the belief already holds its observation.
            let now_observed = matches!(reason, Reason::Observation | Reason::Horizon);
            self.pending.clear();
            let mut b = belief.clone();
            let mut actions = self.actions.iter();
            let first = if now_observed {
                Some(domain.human_facing(belief))
            } else {
                actions.next().map(|a| {
                    let o = domain.predict(&b, a);
                    domain.update_in_place(&mut b, a, &o);
                    domain.human_facing(&b)
                })
            };
            if let Some(first) = first {
                // Nothing can be told at this step: the window waits for the next one.
                if actions.len() > 0 && self.forced_null(agent, now.human_belief, &first) {
                    self.deferred = true;
                }
                self.pending.push_back(first);
            }
            if !self.deferred {
                for a in actions {
                    let o = domain.predict(&b, a);
                    domain.update_in_place(&mut b, a, &o);
                    self.pending.push_back(domain.human_facing(&b));
                }
            }
        }
        let window = match self.config.info_horizon {
            0 => self.pending.len(),
            h => h.min(self.pending.len()),
        };
        let trajectory: Vec<FactoredBelief> = self.pending.drain(..window).collect();
        let problem = PlanProblem {
            forward: self.human.forward,
            score: agent.planning_score(),
            start: now.human_belief,
            trajectory: &trajectory,
            infos: self.infos,
            previous_given: now.previous_given,
        };
        let info_plan = if self.deferred {
            // Null is the step's only candidate: the plan of a one-step window, unsearched.
            let null = ScoreInput {
                before: now.human_belief.as_flat(),
                after: now.human_belief.as_flat(),
                given: false,
                previous_given: now.previous_given,
            };
            InfoPlan {
                infos: vec![None],
                score: agent.planning_score().score(&null),
                stats: PlanStats::default(),
            }
        } else {
            self.planner.plan(&problem)?
        };
        let runtime_s = started.elapsed().as_secs_f64();
        summary.plan_runtime_s += runtime_s;
        summary.plans += 1;
        observer.plan(&PlanRecord {
            t: now.t,
            reason: reason.name(),
            mode: self.config.mode.name(),
            start_belief: now.human_belief,
            agent_belief_trajectory: &trajectory,
            planned_info: &info_plan.infos,
            planned_score: info_plan.score,
            stats: info_plan.stats,
            runtime_s,
        });
        self.ahead = info_plan.infos.into_iter().zip(trajectory).collect();
        Ok(())
    }

    /// True when, with the penalized-information rule on, every information at the step
    /// whose agent belief is `now` would gain less than the threshold from `human`, so that
    /// null is the step's only candidate.
    fn forced_null(
        &self,
        agent: &dyn InfoAgent,
        human: &FactoredBelief,
        now: &FactoredBelief,
    ) -> bool {
        let Some(es) = agent.planning_score().entropy_form() else {
            return false;
        };
        if !self.config.skip_penalized {
            return false;
        }
        let layout = human.layout();
        let weights = es.weights();
        // The score and the information space were checked against B_H at the start; a
        // domain belief that does not fit is the step's error, reported after the plan.
        if now.layout() != layout {
            return false;
        }
        let mut forwarded = human.clone();
        self.human.forward.forward(&mut forwarded);
        // gain = S(B_H) − S(T_H B_H) + S_k(T_H B_H) − S_k(after), on the informed factor k.
        let base = es.entropy_flat(human.as_flat()) - es.entropy_flat(forwarded.as_flat());
        let factor_entropy = |k: usize, p: &[f64]| {
            weights.factor_weight(k) * weighted_entropy_of(p, weights.factor(k))
        };
        // A margin, so that a gain the search would round to the threshold is searched.
        let below = es.params().threshold - 1e-9;
        let mut after = Vec::new();
        self.infos.iter().enumerate().all(|(j, info)| {
            let q = info.marginal(now);
            if !q.is_finite() {
                return false;
            }
            let k = info.factor;
            let before_k = &forwarded.as_flat()[layout.range(k)];
            after.clear();
            after.extend_from_slice(before_k);
            jeffrey_update(&mut after, self.infos.mask(j), q);
            base + factor_entropy(k, before_k) - factor_entropy(k, &after) < below
        })
    }

    /// The planned information of the step now, leaving the rest of the window.
    fn next_info(&mut self) -> Option<usize> {
        self.ahead.pop_front().and_then(|(info, _)| info)
    }
}
