//! `infogive fig2`: the paper's Figure 2 scenario, planned with f = identity, square and log.

use anyhow::Result;
use infogive_core::planner::{InfoPlanner, PlanMode, PlanProblem};
use infogive_core::prelude::*;
use serde::Serialize;

/// Figure 2's human weights {T1: 10, T2: 5, T3: 1, T4: 1}.
pub const FIG2_WEIGHTS: [f64; 4] = [10.0, 5.0, 1.0, 1.0];

/// One timestep of the scenario as printed.
#[derive(Debug, Clone, Serialize)]
pub struct Fig2Step {
    /// Timestep.
    pub t: usize,
    /// The agent's action.
    pub action: String,
    /// B_A\[L\] after the action.
    pub agent_belief: Vec<f64>,
    /// The planned information (text) or null.
    pub info: Option<String>,
    /// Weighted gain of the step.
    pub gain: f64,
    /// Human score of the step.
    pub score: f64,
}

/// One f's plan.
#[derive(Debug, Clone, Serialize)]
pub struct Fig2Run {
    /// f.
    pub f: GainFn,
    /// Per timestep.
    pub steps: Vec<Fig2Step>,
    /// Σ score.
    pub total_score: f64,
    /// Timesteps with information.
    pub infos_given: usize,
}

/// The scenario: one location L, types T1..T4, uniform beliefs; the agent detects T1, T2
/// and T3 in turn, all negative, so the object is T4. Planned exactly for each f.
pub fn figure2() -> Result<Vec<Fig2Run>> {
    let layout = Layout::uniform(1, 4)?;
    let human = FactoredBelief::uniform(layout.clone());
    let forward = SymmetricNoise::new(0.0)?;
    let weights = Weights::repeated(&FIG2_WEIGHTS, 1)?;
    let infos = InfoSpace::is_and_is_not(
        &layout,
        |_| (0..4).collect(),
        |is, _, v| format!("{}(T{}, L)", if is { "At" } else { "NotAt" }, v + 1),
    )?;
    let agent_beliefs = [
        vec![0.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
        vec![0.0, 0.0, 0.5, 0.5],
        vec![0.0, 0.0, 0.0, 1.0],
    ];
    let trajectory = agent_beliefs
        .iter()
        .map(|b| FactoredBelief::from_factors(std::slice::from_ref(b), "agent"))
        .collect::<Result<Vec<_>, _>>()?;
    let mut runs = Vec::new();
    for f in [GainFn::Identity, GainFn::Square, GainFn::Log] {
        let score = EntropyScore::new(
            weights.clone(),
            ScoreParams {
                f,
                ..ScoreParams::default()
            },
        )?;
        let problem = PlanProblem {
            forward: &forward,
            score: &score,
            start: &human,
            trajectory: &trajectory,
            infos: &infos,
            previous_given: false,
        };
        let plan = InfoPlanner::new(PlanMode::Exact {
            max_nodes: PlanMode::DEFAULT_MAX_NODES,
        })
        .plan(&problem)?;
        let mut b = human.clone();
        let mut steps = Vec::new();
        for (t, choice) in plan.infos.iter().enumerate() {
            let update = choice.map(|j| (infos.get(j), infos.get(j).marginal(&trajectory[t])));
            let after = human_update(&forward, &b, update);
            let s = score.score(&ScoreInput {
                before: b.as_flat(),
                after: after.as_flat(),
                given: choice.is_some(),
                previous_given: false,
            });
            steps.push(Fig2Step {
                t,
                action: format!("Detect(T{})", t + 1),
                agent_belief: trajectory[t].factor(0).to_vec(),
                info: choice.map(|j| infos.get(j).text.clone()),
                gain: weighted_gain(&b, &after, &weights),
                score: s,
            });
            b = after;
        }
        runs.push(Fig2Run {
            f,
            infos_given: steps.iter().filter(|s| s.info.is_some()).count(),
            total_score: steps.iter().map(|s| s.score).sum(),
            steps,
        });
    }
    Ok(runs)
}

/// The scenario as a human-readable table.
pub fn render(runs: &[Fig2Run]) -> String {
    let mut out = String::from(
        "Figure 2: one location L, types T1..T4, weights {T1: 10, T2: 5, T3: 1, T4: 1}, threshold 1.\n\
         The agent detects T1, T2, T3 in turn (all negative), so the object is T4.\n",
    );
    for run in runs {
        out.push_str(&format!("\nf = {}\n", run.f.name()));
        out.push_str(
            "  t  action      B_A[L] (T1..T4)            information      gain      score\n",
        );
        for s in &run.steps {
            let belief = s
                .agent_belief
                .iter()
                .map(|p| format!("{p:.3}"))
                .collect::<Vec<_>>()
                .join(" ");
            out.push_str(&format!(
                "  {}  {:<10}  {:<25}  {:<15}  {:>7.4}  {:>9.4}\n",
                s.t,
                s.action,
                belief,
                s.info.as_deref().unwrap_or("null"),
                s.gain,
                s.score
            ));
        }
        out.push_str(&format!(
            "  total score {:.4}, information given on {} of {} steps\n",
            run.total_score,
            run.infos_given,
            run.steps.len()
        ));
    }
    out
}
