//! Exhaustive enumeration of every information sequence: the oracle for tests.

use super::{InfoPlan, PlanProblem, PlanStats};
use crate::belief::FactoredBelief;
use crate::human::human_update;
use crate::score::ScoreInput;

/// The best plan by trying all (|I| + 1)^T sequences, with the same tie order as the
/// planner (null first, then informations in index order; the first best sequence wins).
/// Only for tiny problems: it is exponential by design.
pub fn brute_force(problem: &PlanProblem<'_>) -> InfoPlan {
    let mut best = (f64::NEG_INFINITY, Vec::new());
    let mut path = Vec::with_capacity(problem.trajectory.len());
    let mut stats = PlanStats::default();
    descend(
        problem,
        problem.start,
        problem.previous_given,
        0.0,
        &mut path,
        &mut best,
        &mut stats,
    );
    InfoPlan {
        infos: best.1,
        score: if problem.trajectory.is_empty() {
            0.0
        } else {
            best.0
        },
        stats,
    }
}

fn descend(
    problem: &PlanProblem<'_>,
    belief: &FactoredBelief,
    previous_given: bool,
    total: f64,
    path: &mut Vec<Option<usize>>,
    best: &mut (f64, Vec<Option<usize>>),
    stats: &mut PlanStats,
) {
    let t = path.len();
    if t == problem.trajectory.len() {
        if total > best.0 {
            *best = (total, path.clone());
        }
        return;
    }
    let agent = &problem.trajectory[t];
    for choice in std::iter::once(None).chain((0..problem.infos.len()).map(Some)) {
        let update = choice.map(|j| {
            let info = problem.infos.get(j);
            (info, info.marginal(agent))
        });
        let after = human_update(problem.forward, belief, update);
        let score = problem.score.score(&ScoreInput {
            before: belief.as_flat(),
            after: after.as_flat(),
            given: choice.is_some(),
            previous_given,
        });
        stats.edges += 1;
        path.push(choice);
        descend(
            problem,
            &after,
            choice.is_some(),
            total + score,
            path,
            best,
            stats,
        );
        path.pop();
    }
}
