//! The layer-by-layer longest-path search over the DAG of human beliefs.

use super::expand::{Candidate, LayerContext, NULL_KEY, Scratch, expand_node, forward_into};
use super::{InfoPlan, PlanMode, PlanProblem, PlanStats};
use crate::belief::Layout;
use crate::entropy::weighted_entropy_of;
use crate::error::{CoreError, Result};
use crate::human::jeffrey_update;
use crate::score::EntropyScore;
use rayon::prelude::*;
use std::collections::HashMap;
use std::time::Instant;

/// The nodes of one layer, flat: beliefs back to back, and per node its path score,
/// weighted entropy and history bit.
#[derive(Default)]
struct Layer {
    beliefs: Vec<f64>,
    g: Vec<f64>,
    entropy: Vec<f64>,
    /// Per node, per factor weighted entropy (entropy-form scores only).
    factor_entropy: Vec<f64>,
    given: Vec<bool>,
}

impl Layer {
    fn clear(&mut self) {
        self.beliefs.clear();
        self.g.clear();
        self.entropy.clear();
        self.factor_entropy.clear();
        self.given.clear();
    }
    fn len(&self) -> usize {
        self.g.len()
    }
}

/// The information planner. It owns its buffers and reuses them from plan to plan.
///
/// ```
/// use infogive_core::prelude::*;
/// use infogive_core::planner::{InfoPlanner, PlanMode, PlanProblem};
///
/// let layout = Layout::uniform(1, 4).unwrap();
/// let human = FactoredBelief::uniform(layout.clone());
/// let weights = Weights::repeated(&[10.0, 5.0, 1.0, 1.0], 1).unwrap();
/// let score = EntropyScore::new(weights, ScoreParams::default()).unwrap();
/// let forward = SymmetricNoise::new(0.0).unwrap();
/// let infos = InfoSpace::is_and_is_not(&layout, |_| (0..4).collect(),
///     |is, _, v| format!("{}(T{}, L)", if is { "At" } else { "NotAt" }, v + 1)).unwrap();
/// let knows = |p: Vec<f64>| FactoredBelief::from_factors(&[p], "agent").unwrap();
/// let trajectory = [knows(vec![0.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0]),
///                   knows(vec![0.0, 0.0, 0.5, 0.5]), knows(vec![0.0, 0.0, 0.0, 1.0])];
/// let problem = PlanProblem { forward: &forward, score: &score, start: &human,
///     trajectory: &trajectory, infos: &infos, previous_given: false };
/// let plan = InfoPlanner::new(PlanMode::Exact { max_nodes: 10_000 }).plan(&problem).unwrap();
/// assert_eq!(plan.infos.len(), 3);
/// assert!(plan.score > 0.0);
/// ```
pub struct InfoPlanner {
    mode: PlanMode,
    layers_back: Vec<Vec<(u32, u32)>>,
    current: Layer,
    next: Layer,
    candidates: Vec<Candidate>,
    counts: Vec<(usize, u64, u64)>,
    /// The layer's candidates as (order key, index into `candidates`).
    order: Vec<(u128, u32)>,
    marginals: Vec<f64>,
    child: Vec<f64>,
    /// The merge map of a layer, reused from layer to layer.
    seen: HashMap<(u64, bool), u32>,
    rank_order: Vec<u32>,
    ranks: Vec<u32>,
    scratch: Option<Scratch>,
    settled_skip: bool,
}

impl InfoPlanner {
    /// A planner for `mode`.
    pub fn new(mode: PlanMode) -> Self {
        Self {
            mode,
            layers_back: Vec::new(),
            current: Layer::default(),
            next: Layer::default(),
            candidates: Vec::new(),
            counts: Vec::new(),
            order: Vec::new(),
            marginals: Vec::new(),
            child: Vec::new(),
            seen: HashMap::new(),
            rank_order: Vec::new(),
            ranks: Vec::new(),
            scratch: None,
            settled_skip: true,
        }
    }

    /// Turns the settled-factor heuristic of pruned mode on (the default) or off: with an
    /// identity T_H, informations on a factor whose weighted entropy is already below the
    /// threshold are not scored, since each would score below the threshold now. It gives up
    /// one kind of plan only: first raising the human's uncertainty at a penalty to then
    /// remove it at a profit, which a planner for a human teammate should not pursue anyway.
    pub fn with_settled_skip(mut self, on: bool) -> Self {
        self.settled_skip = on;
        self
    }

    /// The search mode.
    pub fn mode(&self) -> PlanMode {
        self.mode
    }

    /// Plans information for every timestep of `problem.trajectory`.
    pub fn plan(&mut self, problem: &PlanProblem<'_>) -> Result<InfoPlan> {
        let started = Instant::now();
        check_problem(problem, self.mode)?;
        let layout = problem.start.layout().clone();
        let width = layout.len();
        let stride = problem.infos.len() + 2;
        let history = problem.score.uses_history();
        let entropy_form = problem.score.entropy_form();

        // Per layer s and factor k, the lowest weighted entropy the agent's belief about k
        // reaches after s: at best, what the human can still learn about k (no bound when the
        // plan ends).
        let factors = layout.num_factors();
        // Weighted entropy of every factor of τ, layer by layer (recomputed only where the
        // factor changed), then its suffix minimum after each layer.
        let agent_entropy: Option<Vec<f64>> = match (self.mode, entropy_form) {
            (PlanMode::Pruned { .. }, Some(es)) => {
                let steps = problem.trajectory.len();
                let mut e = vec![0.0; steps * factors];
                for s in 0..steps {
                    let b = &problem.trajectory[s];
                    for k in 0..factors {
                        e[s * factors + k] =
                            if s > 0 && b.factor(k) == problem.trajectory[s - 1].factor(k) {
                                e[(s - 1) * factors + k]
                            } else {
                                es.weights().factor_weight(k)
                                    * weighted_entropy_of(b.factor(k), es.weights().factor(k))
                            };
                    }
                }
                Some(e)
            }
            _ => None,
        };
        let targets: Option<Vec<f64>> = agent_entropy.as_ref().map(|e| {
            let steps = problem.trajectory.len();
            let mut t = vec![f64::INFINITY; steps * factors];
            for s in (0..steps.saturating_sub(1)).rev() {
                for k in 0..factors {
                    let later = if s + 2 < steps {
                        t[(s + 1) * factors + k]
                    } else {
                        f64::INFINITY
                    };
                    t[s * factors + k] = e[(s + 1) * factors + k].min(later);
                }
            }
            t
        });

        let mut stats = PlanStats {
            nodes: 1,
            ..PlanStats::default()
        };
        self.layers_back.clear();
        self.current.clear();
        self.current
            .beliefs
            .extend_from_slice(problem.start.as_flat());
        self.current.g.push(0.0);
        if let Some(es) = entropy_form {
            push_factor_entropies(
                es,
                &layout,
                problem.start.as_flat(),
                &mut self.current.factor_entropy,
            );
            self.current
                .entropy
                .push(self.current.factor_entropy.iter().sum());
        } else {
            self.current.entropy.push(0.0);
        }
        self.current.given.push(history && problem.previous_given);

        let mut factor_infos: Vec<Vec<u32>> = vec![Vec::new(); factors];
        for (j, info) in problem.infos.iter().enumerate() {
            factor_infos[info.factor].push(j as u32);
        }
        let track_live = problem.forward.is_identity();
        let mut live = vec![false; factors];
        let mut live_list: Vec<usize> = Vec::new();

        for (t, agent) in problem.trajectory.iter().enumerate() {
            if track_live {
                let mut added = false;
                for (k, is_live) in live.iter_mut().enumerate() {
                    if !*is_live
                        && agent
                            .factor(k)
                            .iter()
                            .zip(problem.start.factor(k))
                            .any(|(a, b)| (a - b).abs() > crate::human::IDENTITY_TOLERANCE)
                    {
                        *is_live = true;
                        added = true;
                    }
                }
                if added {
                    live_list.clear();
                    live_list.extend((0..factors).filter(|&k| live[k]));
                }
            }
            let silent_outside = if track_live {
                (0..factors)
                    .filter(|&k| !live[k])
                    .filter_map(|k| factor_infos[k].first().copied())
                    .min()
            } else {
                None
            };
            self.marginals.clear();
            self.marginals
                .extend(problem.infos.iter().map(|i| i.marginal(agent)));
            let ctx = LayerContext {
                layout: &layout,
                forward: problem.forward,
                score: problem.score,
                infos: problem.infos,
                marginals: &self.marginals,
                targets: targets
                    .as_deref()
                    .map(|all| &all[t * factors..(t + 1) * factors]),
                live_factors: track_live.then_some(live_list.as_slice()),
                factor_infos: &factor_infos,
                silent_outside,
                skip_below_threshold: self.settled_skip && targets.is_some() && track_live,
                agent: agent.as_flat(),
            };
            let n_nodes = self.current.len();
            self.candidates
                .resize(n_nodes * stride, Candidate::default());
            self.counts.resize(n_nodes, (0, 0, 0));
            let current = &self.current;
            let expand_one = |scratch: &mut Scratch, i: usize, out: &mut [Candidate]| {
                expand_node(
                    &ctx,
                    scratch,
                    i as u32,
                    &current.beliefs[i * width..(i + 1) * width],
                    current.entropy[i],
                    current
                        .factor_entropy
                        .get(i * factors..(i + 1) * factors)
                        .unwrap_or(&[]),
                    current.g[i],
                    current.given[i],
                    out,
                )
            };
            // Small layers stay on this thread: handing them to the pool costs more than it saves.
            let parallel = n_nodes >= 2 && n_nodes * stride >= PARALLEL_MIN_CANDIDATES;
            if parallel {
                self.candidates[..n_nodes * stride]
                    .par_chunks_mut(stride)
                    .zip(self.counts[..n_nodes].par_iter_mut())
                    .enumerate()
                    .for_each_init(
                        || Scratch::new(&layout),
                        |scratch, (i, (out, count))| *count = expand_one(scratch, i, out),
                    );
            } else {
                let scratch = self.scratch.get_or_insert_with(|| Scratch::new(&layout));
                if scratch.width() != layout.len() || scratch.factors() != factors {
                    *scratch = Scratch::new(&layout);
                }
                for (i, (out, count)) in self.candidates[..n_nodes * stride]
                    .chunks_mut(stride)
                    .zip(self.counts[..n_nodes].iter_mut())
                    .enumerate()
                {
                    *count = expand_one(scratch, i, out);
                }
            }
            for &(_, edges, skipped) in &self.counts[..n_nodes] {
                stats.edges += edges;
                stats.pruned += skipped;
            }
            // Ranks: null first, then informations by marginal descending, index ascending.
            // The previous layer's order is nearly right (few marginals change from one step to
            // the next), and the stable sort is close to linear on nearly sorted input; the
            // result is the same from any start, the order being total.
            if self.rank_order.len() != problem.infos.len() || t == 0 {
                self.rank_order.clear();
                self.rank_order.extend(0..problem.infos.len() as u32);
            }
            let marginals = &self.marginals;
            self.rank_order.sort_by(|&a, &b| {
                marginals[b as usize]
                    .total_cmp(&marginals[a as usize])
                    .then(a.cmp(&b))
            });
            self.ranks.resize(problem.infos.len() + 1, 0);
            self.ranks[0] = 0;
            for (r, &j) in self.rank_order.iter().enumerate() {
                self.ranks[j as usize + 1] = r as u32 + 1;
            }
            let ranks = &self.ranks;
            let counts = &self.counts;
            let finish = |chunk: &mut [Candidate], n: usize| {
                for c in &mut chunk[..n] {
                    c.rank = ranks[c.key as usize];
                    if !history {
                        c.given = false;
                    }
                }
            };
            if parallel {
                self.candidates[..n_nodes * stride]
                    .par_chunks_mut(stride)
                    .zip(counts[..n_nodes].par_iter())
                    .for_each(|(chunk, &(n, _, _))| finish(chunk, n));
            } else {
                for (chunk, &(n, _, _)) in self.candidates[..n_nodes * stride]
                    .chunks_mut(stride)
                    .zip(counts[..n_nodes].iter())
                {
                    finish(chunk, n);
                }
            }
            let cands = &self.candidates;
            let keys_of = |i: usize| {
                (0..counts[i].0).map(move |j| {
                    let idx = i * stride + j;
                    (order_key(cands[idx].priority, &cands[idx]), idx as u32)
                })
            };
            // Into the reused buffer: a fresh vector per layer costs page faults, which on
            // two threads cost more than the parallel collect saves.
            self.order.clear();
            self.order.extend((0..n_nodes).flat_map(keys_of));
            let keep = match self.mode {
                PlanMode::Exact { max_nodes } => (max_nodes, true),
                PlanMode::Pruned { beam_width } => (beam_width, false),
            };
            let sorted = if keep.1 {
                full_order(&mut self.order);
                self.order.len()
            } else {
                partial_order(&mut self.order, keep.0.saturating_mul(4).max(64))
            };
            let estimate_on = targets.is_some();
            let back = self.select(&layout, problem, keep, sorted, estimate_on, t, &mut stats)?;
            self.layers_back.push(back);
            std::mem::swap(&mut self.current, &mut self.next);
        }

        // Best final node: highest path score, the first in layer order on ties.
        let mut best = 0usize;
        for i in 1..self.current.len() {
            if self.current.g[i] > self.current.g[best] {
                best = i;
            }
        }
        let score = if problem.trajectory.is_empty() {
            0.0
        } else {
            self.current.g[best]
        };
        let mut infos = vec![None; problem.trajectory.len()];
        let mut node = best as u32;
        for t in (0..self.layers_back.len()).rev() {
            let (parent, key) = self.layers_back[t][node as usize];
            infos[t] = (key != NULL_KEY).then(|| key as usize - 1);
            node = parent;
        }
        stats.runtime_s = started.elapsed().as_secs_f64();
        Ok(InfoPlan {
            infos,
            score,
            stats,
        })
    }

    /// Walks the ordered candidates, materializes children, merges identical ones and keeps
    /// at most `limit` (an error in exact mode, a cut in pruned mode).
    #[allow(clippy::too_many_arguments)] // one call site; the arguments are the layer's facts
    fn select(
        &mut self,
        layout: &Layout,
        problem: &PlanProblem<'_>,
        (limit, exact): (usize, bool),
        mut sorted: usize,
        estimate_on: bool,
        t: usize,
        stats: &mut PlanStats,
    ) -> Result<Vec<(u32, u32)>> {
        let width = layout.len();
        self.next.clear();
        let mut back = Vec::new();
        let mut seen = std::mem::take(&mut self.seen);
        seen.clear();
        self.child.resize(width, 0.0);
        // With a history-based score, half the beam is reserved for each history bit, so
        // nodes that may give information next step without the repeat penalty survive.
        let per_bit = if exact || !problem.score.uses_history() {
            limit
        } else {
            limit.div_ceil(2)
        };
        let mut kept_by_bit = [0usize; 2];
        // In pruned mode with the optimistic estimate on, the first part of the beam goes by
        // path score plus estimate and the rest by path score alone, so that a misleading
        // estimate cannot empty the beam of the best paths so far.
        let by_estimate = if exact || !estimate_on {
            limit
        } else {
            limit - limit / 2
        };
        let mut switched = by_estimate == limit;
        for idx in 0..self.order.len() {
            if !switched && self.next.len() == by_estimate {
                // The rest of the beam goes by path score alone: re-key what is left.
                let cands = &self.candidates;
                for e in &mut self.order[idx..] {
                    let c = &cands[e.1 as usize];
                    e.0 = order_key(c.total, c);
                }
                let head = (limit - by_estimate).saturating_mul(4).max(64);
                sorted = idx + partial_order(&mut self.order[idx..], head);
                switched = true;
            }
            if idx == sorted {
                full_order(&mut self.order[sorted..]);
                sorted = self.order.len();
            }
            let c = self.candidates[self.order[idx].1 as usize];
            if kept_by_bit[c.given as usize] == per_bit && self.next.len() < limit {
                stats.pruned += 1;
                continue;
            }
            if self.next.len() == limit {
                if exact {
                    return Err(CoreError::NodeLimit { limit, t });
                }
                stats.pruned += (self.order.len() - idx) as u64;
                break;
            }
            let parent = c.node as usize;
            forward_into(
                layout,
                problem.forward,
                &self.current.beliefs[parent * width..(parent + 1) * width],
                &mut self.child,
            );
            if c.key != NULL_KEY {
                let j = c.key as usize - 1;
                let r = layout.range(problem.infos.get(j).factor);
                jeffrey_update(&mut self.child[r], problem.infos.mask(j), self.marginals[j]);
            }
            let hash = hash_belief(&self.child);
            let child = &self.child[..];
            let duplicate = match seen.get(&(hash, c.given)) {
                Some(&n) => {
                    let n = n as usize;
                    self.next.beliefs[n * width..(n + 1) * width] == *child
                        || (0..self.next.len()).any(|m| {
                            self.next.given[m] == c.given
                                && self.next.beliefs[m * width..(m + 1) * width] == *child
                        })
                }
                None => false,
            };
            if duplicate {
                stats.merged += 1;
                continue;
            }
            seen.entry((hash, c.given))
                .or_insert(self.next.len() as u32);
            self.next.beliefs.extend_from_slice(child);
            self.next.g.push(c.total);
            if let Some(es) = problem.score.entropy_form() {
                let parent_row = parent * layout.num_factors()..(parent + 1) * layout.num_factors();
                let start = self.next.factor_entropy.len();
                if problem.forward.is_identity() {
                    self.next
                        .factor_entropy
                        .extend_from_slice(&self.current.factor_entropy[parent_row]);
                    if c.key != NULL_KEY {
                        let k = problem.infos.get(c.key as usize - 1).factor;
                        self.next.factor_entropy[start + k] = es.weights().factor_weight(k)
                            * weighted_entropy_of(&child[layout.range(k)], es.weights().factor(k));
                    }
                } else {
                    push_factor_entropies(es, layout, child, &mut self.next.factor_entropy);
                }
                let total = self.next.factor_entropy[start..].iter().sum();
                self.next.entropy.push(total);
            } else {
                // Generic scores need no entropy in the nodes.
                self.next.entropy.push(0.0);
            }
            self.next.given.push(c.given);
            back.push((c.node, c.key));
            kept_by_bit[c.given as usize] += 1;
            stats.nodes += 1;
        }
        self.seen = seen;
        Ok(back)
    }
}

/// Ascending for `f64::total_cmp` descending.
#[inline]
fn descending_bits(x: f64) -> u64 {
    let bits = x.to_bits();
    let ascending = if bits >> 63 == 1 {
        !bits
    } else {
        bits | (1 << 63)
    };
    !ascending
}

/// The documented total order as one integer (ascending = better first): score descending,
/// then parent node, then rank (null first, then marginal descending, then information
/// index), so ordering is integer comparison.
#[inline]
fn order_key(score: f64, c: &Candidate) -> u128 {
    ((descending_bits(score) as u128) << 64) | ((c.node as u128) << 32) | c.rank as u128
}

/// Puts the best `head` entries first, in order, and returns how many leading entries are in
/// order; the rest are all worse than those. What `select` keeps is the same as after a
/// full sort.
fn partial_order(order: &mut [(u128, u32)], head: usize) -> usize {
    if order.len() > head.saturating_mul(2) {
        order.select_nth_unstable_by_key(head, |e| e.0);
        order[..head].sort_unstable_by_key(|e| e.0);
        head
    } else {
        full_order(order);
        order.len()
    }
}

/// Sorts all entries; in parallel only when there are many.
fn full_order(order: &mut [(u128, u32)]) {
    if order.len() > PARALLEL_SORT_MIN {
        order.par_sort_unstable_by_key(|e| e.0);
    } else {
        order.sort_unstable_by_key(|e| e.0);
    }
}

/// Below this many candidates in a layer, expansion stays on the calling thread.
const PARALLEL_MIN_CANDIDATES: usize = 4096;

/// Below this many candidates a sequential sort beats rayon's.
const PARALLEL_SORT_MIN: usize = 50_000;

/// Appends the weighted entropy of every factor of a flat belief.
fn push_factor_entropies(es: &EntropyScore, layout: &Layout, flat: &[f64], out: &mut Vec<f64>) {
    for k in 0..layout.num_factors() {
        out.push(
            es.weights().factor_weight(k)
                * weighted_entropy_of(&flat[layout.range(k)], es.weights().factor(k)),
        );
    }
}

fn hash_belief(b: &[f64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for x in b {
        h ^= x.to_bits();
        h = h.wrapping_mul(0x0000_0100_0000_01b3).rotate_left(29);
    }
    h
}

fn check_problem(problem: &PlanProblem<'_>, mode: PlanMode) -> Result<()> {
    let layout = problem.start.layout();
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
    for (t, b) in problem.trajectory.iter().enumerate() {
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
    if let Some(es) = problem.score.entropy_form() {
        es.weights().check_layout(layout, "start_belief")?;
    }
    for (j, info) in problem.infos.iter().enumerate() {
        info.check(layout, &format!("info_space[{j}]"))?;
    }
    Ok(())
}
