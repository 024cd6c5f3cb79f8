//! The layer-by-layer longest-path search over the DAG of human beliefs.

use super::dedup::{DedupContext, HashedEntry, Numbering, SHARDS, Shard, split_numbering};
use super::estimate::targets;
use super::expand::{Candidate, LayerContext, NULL_KEY, Scratch, expand_node};
use super::factor_memo::next_memo_id;
use super::layer::{ChildHasher, GroupWork, Layer, NodeBuilder, factor_entropy};
use super::order::{GroupOrder, order_key};
use super::pool::{WarmPool, Workers, share_groups};
use super::ranking::{Ranking, key_of_rank};
use super::twins::Twins;
use super::walk::{AssumedMerges, Walk, WalkBuffers, WalkInput, walk_layer};
use super::{InfoPlan, PlanMode, PlanProblem, PlanStats};
use crate::belief::Layout;
use crate::error::{CoreError, Result};
use crate::score::EntropyScore;
use std::sync::Mutex;
use std::time::Instant;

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
    /// Per factor, its informations in index order.
    factor_infos: Vec<Vec<u32>>,
    current: Layer,
    next: Layer,
    counts: Vec<(usize, u64, u64)>,
    /// Per group of nodes, its candidates in order; a layer uses the first of them.
    groups: Vec<GroupOrder>,
    walker: WalkBuffers,
    /// τ_{B_A} marginals and ranks of this layer, and the marginals of the one before
    /// (whose edges built this one).
    ranking: Ranking,
    /// The informations' twin classes, and per layer the ones expanded.
    twins: Twins,
    scratch: Option<Scratch>,
    /// Exact mode on several threads: the shards of a layer's merge.
    shards: Vec<Shard>,
    /// Merges a walk assumed from equal hashes, on their way to be confirmed, and how many
    /// the plan's last such walk assumed.
    assumed: AssumedMerges,
    assumed_before: usize,
    /// Scratch for the pool's other threads, kept from layer to layer.
    helper_scratch: Mutex<Vec<Scratch>>,
    settled_skip: bool,
    penalized_skip: bool,
    /// Per group of the last layer, how many candidates the walk took from its lists (by
    /// priority, by path score): what the next layer's group of the same index orders first.
    head_hints: (Vec<usize>, Vec<usize>),
}

impl InfoPlanner {
    /// A planner for `mode`.
    pub fn new(mode: PlanMode) -> Self {
        Self {
            mode,
            layers_back: Vec::new(),
            factor_infos: Vec::new(),
            current: Layer::default(),
            next: Layer::default(),
            counts: Vec::new(),
            groups: Vec::new(),
            walker: WalkBuffers::default(),
            ranking: Ranking::default(),
            twins: Twins::default(),
            scratch: None,
            shards: Vec::new(),
            assumed: AssumedMerges::default(),
            assumed_before: 0,
            helper_scratch: Mutex::new(Vec::new()),
            settled_skip: true,
            penalized_skip: false,
            head_hints: (Vec::new(), Vec::new()),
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

    /// Turns the penalized-information rule on or off (off by default, so that exact search
    /// is exhaustive; the episode runner turns it on, `[planner] skip_penalized`): with the
    /// weighted-entropy score, in either mode, an information whose gain is below the
    /// threshold is not a candidate. Such an information scores the penalty now and can pay
    /// only by making a later one larger: with weights that differ, telling the truth about a
    /// low-weight value can raise the weighted entropy, and a superlinear f then rewards first
    /// raising the human's uncertainty and then removing it. A planner for a human teammate should not
    /// send what the human penalizes; this is what gives the paper's pattern of information
    /// rates (docs/RESULTS.md).
    pub fn with_penalized_skip(mut self, on: bool) -> Self {
        self.penalized_skip = on;
        self
    }

    /// The search mode.
    pub fn mode(&self) -> PlanMode {
        self.mode
    }

    /// Plans information for every timestep of `problem.trajectory`.
    pub fn plan(&mut self, problem: &PlanProblem<'_>) -> Result<InfoPlan> {
        let started = Instant::now();
        problem.check(self.mode)?;
        let layout = problem.start.layout().clone();
        let width = layout.len();
        let stride = problem.infos.len() + 2;
        let history = problem.score.uses_history();
        let entropy_form = problem.score.entropy_form();

        let factors = layout.num_factors();
        let targets = match self.mode {
            PlanMode::Pruned { .. } => {
                entropy_form.map(|es| targets(es, &layout, problem.trajectory))
            }
            PlanMode::Exact { .. } => None,
        };

        let mut stats = PlanStats {
            nodes: 1,
            ..PlanStats::default()
        };
        self.walker.keep_backs(&mut self.layers_back);
        self.assumed_before = 0;
        self.head_hints.0.clear();
        self.head_hints.1.clear();
        self.plant_root(problem, &layout);

        // Reused from plan to plan: a zones plan made a list per object.
        let mut factor_infos = std::mem::take(&mut self.factor_infos);
        factor_infos.truncate(factors);
        factor_infos.iter_mut().for_each(Vec::clear);
        factor_infos.resize_with(factors, Vec::new);
        for (j, info) in problem.infos.iter().enumerate() {
            factor_infos[info.factor].push(j as u32);
        }
        self.twins
            .find(&factor_infos, |j| problem.infos.mask(j as usize));
        let mut live = problem
            .forward
            .is_identity()
            .then(|| LiveFactors::new(factors));
        // Each information's mass under B_H⁰, summed as the expansion sums a node's.
        let start_masses: Vec<f64> = if live.is_some() {
            problem
                .infos
                .iter()
                .map(|info| {
                    let dist = problem.start.factor(info.factor);
                    let mut m = 0.0;
                    for &v in &info.values {
                        m += dist[v];
                    }
                    m
                })
                .collect()
        } else {
            Vec::new()
        };

        let (limit, exact) = match self.mode {
            PlanMode::Exact { max_nodes } => (max_nodes, true),
            PlanMode::Pruned { beam_width } => (beam_width, false),
        };
        // In pruned mode with the optimistic estimate on, the first part of the beam goes by
        // path score plus estimate and the rest by path score alone, so that a misleading
        // estimate cannot empty the beam of the best paths so far.
        let by_estimate = if exact || targets.is_none() {
            limit
        } else {
            limit - limit / 2
        };
        let two_phase = by_estimate < limit;
        let walk = Walk {
            limit,
            exact,
            by_estimate,
        };
        let entropy_rows = if entropy_form.is_some() { factors } else { 0 };
        let memo_epoch = next_memo_id();
        let mut factor_versions = vec![0u64; factors];
        let mut sharded_before = None;
        let mut warm: Option<WarmPool> = None;
        for (t, agent) in problem.trajectory.iter().enumerate() {
            // Ranks: null first, then informations by marginal descending, index ascending.
            self.ranking.advance(
                t,
                agent,
                t.checked_sub(1).map(|s| &problem.trajectory[s]),
                problem.infos,
                &factor_infos,
            );
            if let Some(live) = &mut live {
                live.advance(&self.ranking.marginals, &start_masses, &factor_infos);
            }
            let silent_outside = live.as_ref().and_then(|l| l.silent_outside(&factor_infos));
            let n_nodes = self.current.len();
            let edges = problem.infos.len() + 1;
            if n_nodes.saturating_mul(edges) > super::MAX_LAYER_CANDIDATES {
                return Err(CoreError::LayerTooLarge {
                    t,
                    nodes: n_nodes,
                    edges,
                    allowed: super::MAX_LAYER_CANDIDATES,
                });
            }
            if n_nodes.saturating_mul(width) > super::MAX_LAYER_BELIEF_VALUES {
                return Err(CoreError::LayerBeliefsTooLarge {
                    t,
                    nodes: n_nodes,
                    width,
                    allowed: super::MAX_LAYER_BELIEF_VALUES,
                });
            }
            // Small layers stay on this thread: handing them to the pool costs more than it saves.
            let parallel = n_nodes >= 2
                && n_nodes * stride >= PARALLEL_MIN_CANDIDATES
                && rayon::current_num_threads() > 1;
            // Exact mode on several threads merges identical children by shard, in parallel.
            let sharded = exact && parallel;
            // Memo entries hold child hashes in sharded layers only: a change of kind starts
            // every factor afresh.
            renew_versions(
                &mut factor_versions,
                sharded_before != Some(sharded),
                &factor_infos,
                (&self.ranking.marginals, &self.ranking.parent_marginals),
                targets.as_deref().map(|all| {
                    let now = &all[t * factors..(t + 1) * factors];
                    (
                        now,
                        t.checked_sub(1).map(|s| &all[s * factors..t * factors]),
                    )
                }),
            );
            sharded_before = Some(sharded);
            let layer_infos = self.twins.active(
                &factor_infos,
                &self.ranking.ranks,
                !self.ranking.changed_any,
                exact.then_some(&self.ranking.marginals[..]),
            );
            let ctx = LayerContext {
                layout: &layout,
                forward: problem.forward,
                score: problem.score,
                infos: problem.infos,
                marginals: &self.ranking.marginals,
                targets: targets
                    .as_deref()
                    .map(|all| &all[t * factors..(t + 1) * factors]),
                live_factors: live.as_ref().map(LiveFactors::list),
                factor_infos: layer_infos,
                silent_outside,
                skip_below_threshold: self.settled_skip && targets.is_some() && live.is_some(),
                skip_penalized: self.penalized_skip && entropy_form.is_some(),
                agent: agent.as_flat(),
                memo_epoch,
                layer_id: next_memo_id(),
                factor_versions: &factor_versions,
                child_hashes: sharded,
            };
            // A small layer is one group: one bounded selection over all its candidates
            // costs less than ordering the head of every node's list and merging them.
            let group_nodes = if n_nodes * stride < PARALLEL_MIN_CANDIDATES {
                n_nodes.max(1)
            } else {
                n_nodes.div_ceil(GROUPS).max(1)
            };
            let n_groups = n_nodes.div_ceil(group_nodes);
            // What each group orders up front: a share of twice the beam, or, when the walk
            // took more from the group of the same index in the last layer, that and a
            // quarter more. The best nodes come first in a layer, so the first groups give the
            // walk most of its candidates, and ordering more of a group when the walk reaches
            // the end of its prefix is serial work.
            let head = (!exact).then(|| limit.saturating_mul(2).div_ceil(n_groups).max(16));
            let hinted = |hints: &[usize], g: usize| head.map(|h| h.max(expected_take(hints, g)));
            let head_hints = &self.head_hints;

            self.counts.resize(n_nodes, (0, 0, 0));
            // Never shrunk: a layer with fewer groups (the first ones of every plan) would
            // drop the others' lists, which the large layers would then grow again page by
            // page.
            if self.groups.len() < n_groups {
                self.groups.resize_with(n_groups, GroupOrder::default);
            }
            let origins = t.checked_sub(1).map(|s| self.layers_back[s].as_slice());
            self.current.size_for(n_nodes, width, entropy_rows);
            let nodes = NodeBuilder {
                layout: &layout,
                forward: problem.forward,
                infos: problem.infos,
                entropy_form,
                parents: &self.next,
                parent_marginals: &self.ranking.parent_marginals,
            };
            let ranks = &self.ranking.ranks;
            let marginals = &self.ranking.marginals;
            let rank_order = &self.ranking.rank_order;
            let hasher = ChildHasher {
                layout: &layout,
                forward: problem.forward,
                infos: problem.infos,
                marginals,
            };
            // Each group builds its nodes' beliefs from their parents, expands them, then
            // orders its candidates by both keys: the serial walk that follows touches few.
            let run_group = |scratch: &mut Scratch, g: usize, mut work: GroupWork<'_>| {
                // The lists grow in locals, not through the groups' headers, which share
                // cache lines with their neighbours' (written by other threads).
                let mut by_priority = std::mem::take(&mut work.order.by_priority.list);
                let mut by_total = std::mem::take(&mut work.order.by_total.list);
                let mut hashed = std::mem::take(&mut work.order.hashed.list);
                by_priority.clear();
                by_total.clear();
                hashed.clear();
                let mut out = std::mem::take(&mut scratch.out);
                out.resize(stride, Candidate::default());
                for local in 0..work.len() {
                    let i = g * group_nodes + local;
                    let (row, count) = work.node(local);
                    if let Some(origins) = origins {
                        *row.entropy = nodes.build(origins[i], row.belief, row.factor_entropy);
                    }
                    *count = expand_node(
                        &ctx,
                        scratch,
                        i as u32,
                        row.belief,
                        *row.entropy,
                        row.factor_entropy,
                        row.g,
                        row.given,
                        &mut out,
                    );
                    let forwarded_hash = scratch.forwarded_hash(&layout, row.belief);
                    *row.forwarded_hash = forwarded_hash;
                    if sharded {
                        let candidates = &out[..count.0];
                        let entry = |c: &Candidate, hash| HashedEntry {
                            key: order_key(c.priority, c.node, ranks[c.key as usize]),
                            total: c.total,
                            hash,
                        };
                        if let Some(hashes) = scratch.child_hashes() {
                            hashed.extend(candidates.iter().zip(hashes).map(|(c, &h)| entry(c, h)));
                            continue;
                        }
                        let mut buf = std::mem::take(&mut scratch.compare);
                        for c in candidates {
                            let hash = hasher.hash((&*row.belief, forwarded_hash), c.key, &mut buf);
                            hashed.push(entry(c, hash));
                        }
                        scratch.compare = buf;
                        continue;
                    }
                    // One capacity check per node, not per candidate.
                    let candidates = &out[..count.0];
                    by_priority.extend(candidates.iter().map(|c| {
                        let rank = ranks[c.key as usize];
                        (order_key(c.priority, c.node, rank), c.total)
                    }));
                    if two_phase {
                        by_total.extend(
                            candidates
                                .iter()
                                .map(|c| order_key(c.total, c.node, ranks[c.key as usize])),
                        );
                    }
                }
                scratch.out = out;
                work.order.by_priority.list = by_priority;
                work.order.by_total.list = by_total;
                work.order.hashed.list = hashed;
                if sharded {
                    work.order.hashed.prepare();
                } else {
                    work.order.by_priority.prepare(hinted(&head_hints.0, g));
                    work.order.by_total.prepare(hinted(&head_hints.1, g));
                    if parallel {
                        // The walk's thread would read these parents' rows from this core's
                        // cache; the children at the head of the lists are hashed here.
                        let first = g * group_nodes;
                        let (order, beliefs, forwarded) = work.order_and_rows();
                        let mut buf = std::mem::take(&mut scratch.compare);
                        {
                            let mut hash = |node: u32, rank: u32| {
                                let local = node as usize - first;
                                let row = &beliefs[local * width..(local + 1) * width];
                                let key = key_of_rank(rank_order, rank);
                                hasher.hash((row, forwarded[local]), key, &mut buf)
                            };
                            // Only what the walk is expected to take: hashing the whole
                            // ordered head (16 or more per list) cost more than it saved,
                            // since the walk takes about a fifth of it.
                            order
                                .by_priority
                                .hash_head(expected_take(&head_hints.0, g), &mut hash);
                            order
                                .by_total
                                .hash_head(expected_take(&head_hints.1, g), &mut hash);
                        }
                        scratch.compare = buf;
                    }
                }
            };
            let works = GroupWork::split(
                &mut self.counts[..n_nodes],
                &mut self.groups[..n_groups],
                &mut self.current,
                group_nodes,
                (width, entropy_rows),
            );
            let scratch = self.scratch.get_or_insert_with(|| Scratch::new(&layout));
            if scratch.width() != layout.len() || scratch.factors() != factors {
                *scratch = Scratch::new(&layout);
            }
            let mut sharded_back = None;
            if parallel {
                let warm = &*warm.get_or_insert_with(WarmPool::new);
                let workers = (&mut *scratch, &self.helper_scratch, &layout);
                share_groups(works, workers, warm, &run_group);
                if sharded {
                    self.shards.resize_with(SHARDS, Shard::default);
                    let lists: Vec<_> = self.groups[..n_groups].iter().map(|g| &g.hashed).collect();
                    let builder = NodeBuilder {
                        layout: &layout,
                        forward: problem.forward,
                        infos: problem.infos,
                        entropy_form: None,
                        parents: &self.current,
                        parent_marginals: &self.ranking.marginals,
                    };
                    let dedup = DedupContext {
                        groups: &lists,
                        rank_order: &self.ranking.rank_order,
                        history,
                        builder: &builder,
                    };
                    let run_shard = |scratch: &mut Scratch, s: usize, shard: &mut Shard| {
                        shard.dedup(s, &dedup, scratch.compare_halves(width));
                    };
                    let shards: Vec<&mut Shard> = self.shards.iter_mut().collect();
                    let workers = (&mut *scratch, &self.helper_scratch, &layout);
                    share_groups(shards, workers, warm, &run_shard);
                    sharded_back = Some(number_survivors(
                        &self.shards,
                        (&mut self.next, self.walker.spare_back()),
                        (scratch, &self.helper_scratch, &layout),
                        (limit, t, warm),
                        &mut stats,
                    ));
                }
            } else {
                for (g, work) in works.into_iter().enumerate() {
                    run_group(scratch, g, work);
                }
            }
            let mut candidates_total = 0u64;
            for &(n, edges, skipped) in &self.counts[..n_nodes] {
                stats.edges += edges;
                stats.pruned += skipped;
                candidates_total += n as u64;
            }
            let back = if let Some(back) = sharded_back {
                back?
            } else {
                let warm = warm.as_ref().filter(|_| parallel);
                self.select(
                    &layout,
                    problem,
                    walk,
                    (candidates_total, t, n_groups),
                    &mut stats,
                    warm,
                )?
            };
            if !exact {
                let (by_priority, by_total) = &mut self.head_hints;
                by_priority.clear();
                by_total.clear();
                for group in &self.groups[..n_groups] {
                    by_priority.push(group.by_priority.reached());
                    by_total.push(group.by_total.reached());
                }
            }
            self.layers_back.push(back);
            std::mem::swap(&mut self.current, &mut self.next);
        }

        self.factor_infos = factor_infos;
        let (score, infos) = self.best_path(problem.trajectory.len());
        stats.runtime_s = started.elapsed().as_secs_f64();
        Ok(InfoPlan {
            infos,
            score,
            stats,
        })
    }

    /// Makes the root (B_H⁰, 0) the only node of the current layer.
    fn plant_root(&mut self, problem: &PlanProblem<'_>, layout: &Layout) {
        // The rows keep their length from the last plan: emptying them would have the
        // first large layers zero-fill them again, serial work (6% of an exact plan).
        let root = &mut self.current;
        root.clear_nodes();
        let width = layout.len();
        let entropy_rows = problem
            .score
            .entropy_form()
            .map_or(0, |_| layout.num_factors());
        root.size_for(1, width, entropy_rows);
        root.beliefs[..width].copy_from_slice(problem.start.as_flat());
        root.g.push(0.0);
        root.entropy[0] = match problem.score.entropy_form() {
            Some(es) => {
                let mut entropies = Vec::with_capacity(entropy_rows);
                push_factor_entropies(es, layout, problem.start.as_flat(), &mut entropies);
                root.factor_entropy[..entropy_rows].copy_from_slice(&entropies);
                entropies.iter().sum()
            }
            None => 0.0,
        };
        root.given
            .push(problem.score.uses_history() && problem.previous_given);
    }

    /// The plan's score and informations: the last layer's best node (highest path score,
    /// the first in layer order on ties), followed back to the root.
    fn best_path(&self, steps: usize) -> (f64, Vec<Option<usize>>) {
        let last = &self.current;
        let mut best = 0usize;
        for i in 1..last.len() {
            if last.g[i] > last.g[best] {
                best = i;
            }
        }
        let score = if steps == 0 { 0.0 } else { last.g[best] };
        let mut infos = vec![None; steps];
        let mut node = best as u32;
        for t in (0..self.layers_back.len()).rev() {
            let (parent, key) = self.layers_back[t][node as usize];
            infos[t] = (key != NULL_KEY).then(|| key as usize - 1);
            node = parent;
        }
        (score, infos)
    }

    /// Walks the candidates in the documented order, merges children with identical beliefs
    /// and keeps at most `walk.limit` (an error in exact mode, a cut in pruned mode). Children
    /// are not built here: a child's hash comes from its parent's and the one factor its
    /// information changes, and the next layer builds the kept children's beliefs in parallel.
    /// On several threads another thread confirms the merges the walk assumes, as it goes,
    /// and the walking thread joins it when the walk is over.
    fn select(
        &mut self,
        layout: &Layout,
        problem: &PlanProblem<'_>,
        walk: Walk,
        (candidates_total, t, n_groups): (u64, usize, usize),
        stats: &mut PlanStats,
        warm: Option<&WarmPool>,
    ) -> Result<Vec<(u32, u32)>> {
        let builder = NodeBuilder {
            layout,
            forward: problem.forward,
            infos: problem.infos,
            entropy_form: None,
            parents: &self.current,
            parent_marginals: &self.ranking.marginals,
        };
        let input = WalkInput {
            builder: &builder,
            rank_order: &self.ranking.rank_order,
            history: problem.score.uses_history(),
            walk,
            candidates_total,
            t,
        };
        let before = *stats;
        if let Some(warm) = warm {
            self.assumed.open(candidates_total);
            let assumed = &self.assumed;
            let walked = Mutex::new(None);
            let width = layout.len();
            let jobs = vec![
                SelectJob::Walk {
                    buffers: &mut self.walker,
                    groups: &mut self.groups[..n_groups],
                    next: &mut self.next,
                    stats: &mut *stats,
                },
                SelectJob::Confirm,
            ];
            let run = |scratch: &mut Scratch, _: usize, job: SelectJob<'_>| match job {
                SelectJob::Walk {
                    buffers,
                    groups,
                    next,
                    stats,
                } => {
                    let back = {
                        let _closer = assumed.closer();
                        walk_layer(buffers, groups, next, &input, stats, Some(assumed))
                    };
                    *walked.lock().unwrap_or_else(|e| e.into_inner()) = Some(back);
                    // What the other thread has not confirmed yet (all of it, when that
                    // thread starts late) is shared with it.
                    assumed.confirm(&builder, scratch.compare_halves(width));
                }
                SelectJob::Confirm => assumed.confirm(&builder, scratch.compare_halves(width)),
            };
            let scratch = self.scratch.get_or_insert_with(|| Scratch::new(layout));
            if self.assumed_before > CONFIRM_INLINE_MAX {
                let workers = (scratch, &self.helper_scratch, layout);
                share_groups(jobs, workers, warm, &run);
            } else {
                // The last walk assumed a handful of merges: confirming them here costs less
                // than a parallel section for the walk and the confirmation.
                for job in jobs {
                    run(scratch, 0, job);
                }
            }
            let walked = walked.into_inner().unwrap_or_else(|e| e.into_inner());
            let back = walked.expect("the walk job always runs")?;
            self.assumed_before = assumed.handed();
            if assumed.all_same() && !doubting_merges() {
                return Ok(back);
            }
            // Two different children with equal hashes (about one in 2^64): walk again,
            // confirming each merge before the next step.
            *stats = before;
        }
        walk_layer(
            &mut self.walker,
            &mut self.groups[..n_groups],
            &mut self.next,
            &input,
            stats,
            None,
        )
    }
}

/// The two jobs of a walk on several threads: the walk itself, and confirming the merges it
/// assumes while it goes.
enum SelectJob<'a> {
    Walk {
        buffers: &'a mut WalkBuffers,
        groups: &'a mut [GroupOrder],
        next: &'a mut Layer,
        stats: &'a mut PlanStats,
    },
    Confirm,
}

/// Exact mode on several threads: numbers the shards' survivors in the documented order as
/// the next layer's nodes (an error past `limit`), key ranges in parallel.
fn number_survivors(
    shards: &[Shard],
    (next, mut back): (&mut Layer, Vec<(u32, u32)>),
    (scratch, spare, layout): Workers<'_>,
    (limit, t, warm): (usize, usize, &WarmPool),
    stats: &mut PlanStats,
) -> Result<Vec<(u32, u32)>> {
    let kept: usize = shards.iter().map(|s| s.survivors.len()).sum();
    if kept > limit {
        return Err(CoreError::NodeLimit { limit, t });
    }
    next.clear_nodes();
    next.g.resize(kept, 0.0);
    next.given.resize(kept, false);
    back.resize(kept, (0, 0));
    let ranges = split_numbering(shards, &mut next.g, &mut next.given, &mut back);
    share_groups(
        ranges,
        (scratch, spare, layout),
        warm,
        &|_, _, range: Numbering<'_>| range.run(shards),
    );
    stats.nodes += kept as u64;
    stats.merged += shards.iter().map(|s| s.merged).sum::<u64>();
    Ok(back)
}

/// When the last walk assumed at most this many merges, the next walk's are confirmed on
/// the calling thread after it, not by another thread while it runs.
const CONFIRM_INLINE_MAX: usize = 64;

/// A layer's nodes are split into at most this many groups, each built, expanded and
/// ordered as one task (a layer of fewer than [`PARALLEL_MIN_CANDIDATES`] candidates is one
/// group); the grouping depends on the layer's size only, never on the thread count. Each
/// group orders at least 16 candidates of each list up front: with 64 groups a beam of 256
/// ordered about five times what its walk takes (32 groups: 2–4% faster on two threads).
const GROUPS: usize = 32;

/// Below this many candidates in a layer, expansion stays on the calling thread.
const PARALLEL_MIN_CANDIDATES: usize = 4096;

/// What the walk is expected to take from group `g`'s list this layer: what it took from
/// the group of the same index in the last layer (`hints`), a quarter more, and two.
fn expected_take(hints: &[usize], g: usize) -> usize {
    let seen = hints.get(g).copied().unwrap_or(0);
    seen + seen / 4 + 2
}

/// With an identity T_H, the factors on which some information's marginal under τ has so far
/// differed from its mass under B_H⁰ by more than `IDENTITY_TOLERANCE` (the test the
/// expansion applies). On every other factor no information was ever told, so every node's
/// factor is still the start's, and every information on it is silent: Jeffrey's rule is
/// the identity there.
struct LiveFactors {
    live: Vec<bool>,
    list: Vec<usize>,
}

impl LiveFactors {
    fn new(factors: usize) -> Self {
        Self {
            live: vec![false; factors],
            list: Vec::new(),
        }
    }

    /// Marks live every factor with an information whose marginal now (`marginals`, as the
    /// expansion takes them) is not silent against its mass under B_H⁰ (`start_masses`).
    fn advance(&mut self, marginals: &[f64], start_masses: &[f64], factor_infos: &[Vec<u32>]) {
        let mut added = false;
        for (k, is_live) in self.live.iter_mut().enumerate() {
            if !*is_live
                && factor_infos[k].iter().any(|&j| {
                    let j = j as usize;
                    (marginals[j] - start_masses[j]).abs() > crate::human::IDENTITY_TOLERANCE
                })
            {
                *is_live = true;
                added = true;
            }
        }
        if added {
            self.list.clear();
            self.list
                .extend((0..self.live.len()).filter(|&k| self.live[k]));
        }
    }

    /// The live factors, ascending.
    fn list(&self) -> &[usize] {
        &self.list
    }

    /// The lowest-indexed information on a factor that is not live: the one that stands
    /// for all the silent ones.
    fn silent_outside(&self, factor_infos: &[Vec<u32>]) -> Option<u32> {
        (0..self.live.len())
            .filter(|&k| !self.live[k])
            .filter_map(|k| factor_infos[k].first().copied())
            .min()
    }
}

/// Moves the factor memo's versions to a new layer: every factor gets a new version when
/// `all` is set (the first layer, or the memo's entries change form), otherwise those whose
/// informations' marginals (`now` against `before`, bit for bit) or target changed.
fn renew_versions(
    versions: &mut [u64],
    all: bool,
    factor_infos: &[Vec<u32>],
    (now, before): (&[f64], &[f64]),
    targets: Option<(&[f64], Option<&[f64]>)>,
) {
    let fresh = next_memo_id();
    let same_bits = |a: f64, b: f64| a.to_bits() == b.to_bits();
    for (k, version) in versions.iter_mut().enumerate() {
        let kept = !all
            && factor_infos[k]
                .iter()
                .all(|&j| same_bits(now[j as usize], before[j as usize]))
            && targets.is_none_or(|(t, b)| b.is_some_and(|b| same_bits(t[k], b[k])));
        if !kept {
            *version = fresh;
        }
    }
}

/// Appends the weighted entropy of every factor of a flat belief.
fn push_factor_entropies(es: &EntropyScore, layout: &Layout, flat: &[f64], out: &mut Vec<f64>) {
    out.extend((0..layout.num_factors()).map(|k| factor_entropy(es, layout, flat, k)));
}

/// Outside tests a confirmed speculative walk stands (tests can doubt it, to reach the
/// re-walk).
#[cfg(not(test))]
#[inline]
fn doubting_merges() -> bool {
    false
}

#[cfg(test)]
use tests::doubting_merges;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prelude::*;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

    /// Set by a test to make every confirmed speculative walk count as failed, so that the
    /// re-walk (otherwise reached only on a 64-bit hash collision) runs; counts re-walks.
    static DOUBT: AtomicBool = AtomicBool::new(false);
    static REWALKS: AtomicUsize = AtomicUsize::new(0);

    pub(super) fn doubting_merges() -> bool {
        let doubt = DOUBT.load(Ordering::Relaxed);
        if doubt {
            REWALKS.fetch_add(1, Ordering::Relaxed);
        }
        doubt
    }

    /// Four factors of 3–4 values over four steps: exact search on two threads shards its
    /// third and fourth layers.
    type Fixture = (
        FactoredBelief,
        Vec<FactoredBelief>,
        EntropyScore,
        InfoSpace,
        SymmetricNoise,
    );

    fn fixture() -> Fixture {
        let layout = Layout::new(&[3, 3, 4, 3]).unwrap();
        let start = FactoredBelief::uniform(layout.clone());
        let steps = [
            [
                vec![0.7, 0.2, 0.1],
                vec![0.2, 0.5, 0.3],
                vec![0.1, 0.1, 0.4, 0.4],
                vec![0.3, 0.3, 0.4],
            ],
            [
                vec![0.9, 0.1, 0.0],
                vec![0.2, 0.5, 0.3],
                vec![0.0, 0.2, 0.4, 0.4],
                vec![0.6, 0.3, 0.1],
            ],
            [
                vec![1.0, 0.0, 0.0],
                vec![0.1, 0.8, 0.1],
                vec![0.0, 0.0, 0.5, 0.5],
                vec![0.6, 0.3, 0.1],
            ],
            [
                vec![1.0, 0.0, 0.0],
                vec![0.0, 1.0, 0.0],
                vec![0.0, 0.0, 0.0, 1.0],
                vec![0.8, 0.2, 0.0],
            ],
        ];
        let trajectory: Vec<FactoredBelief> = steps
            .iter()
            .map(|f| FactoredBelief::from_factors(f, "agent").unwrap())
            .collect();
        let w: Vec<Vec<f64>> = [3, 3, 4, 3]
            .iter()
            .map(|&n| (0..n).map(|v| [1.0, 5.0, 10.0][v % 3]).collect())
            .collect();
        let params = ScoreParams {
            threshold: 0.1,
            ..ScoreParams::default()
        };
        let score = EntropyScore::new(Weights::new(&w, None).unwrap(), params).unwrap();
        let infos = InfoSpace::is_and_is_not(
            &layout,
            |k| (0..layout.size(k)).collect(),
            |is, k, v| format!("{is}{k}{v}"),
        )
        .unwrap();
        let forward = SymmetricNoise::new(0.0).unwrap();
        (start, trajectory, score, infos, forward)
    }

    fn problem_of(f: &Fixture) -> PlanProblem<'_> {
        PlanProblem {
            forward: &f.4,
            score: &f.2,
            start: &f.0,
            trajectory: &f.1,
            infos: &f.3,
            previous_given: false,
        }
    }

    fn two_threads() -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
    }

    /// Plan after plan, a planner keeps at most one plan's edge lists for the next: sharded
    /// layers take theirs from the pool too.
    #[test]
    fn the_spare_edge_lists_stay_one_plans_worth() {
        let f = fixture();
        let problem = problem_of(&f);
        let pool = two_threads();
        let mut planner = InfoPlanner::new(PlanMode::Exact {
            max_nodes: 1_000_000,
        });
        let first = pool.install(|| planner.plan(&problem)).unwrap();
        for _ in 0..5 {
            let again = pool.install(|| planner.plan(&problem)).unwrap();
            assert_eq!(again.infos, first.infos);
            assert_eq!(again.score.to_bits(), first.score.to_bits());
            assert!(
                planner.walker.spare_lists() + planner.layers_back.len() <= f.1.len(),
                "{} spare lists kept beside {} layers",
                planner.walker.spare_lists(),
                planner.layers_back.len()
            );
        }
    }

    /// The re-walk after a failed confirmation gives the plan and statistics of a walk that
    /// confirmed every merge at once.
    #[test]
    fn a_failed_confirmation_walks_the_layer_again_to_the_same_result() {
        let f = fixture();
        let problem = problem_of(&f);
        let pool = two_threads();
        let mode = PlanMode::Pruned { beam_width: 300 };
        let trusted = pool
            .install(|| InfoPlanner::new(mode).plan(&problem))
            .unwrap();
        DOUBT.store(true, Ordering::Relaxed);
        let doubted = pool.install(|| InfoPlanner::new(mode).plan(&problem));
        DOUBT.store(false, Ordering::Relaxed);
        let doubted = doubted.unwrap();
        assert!(
            REWALKS.load(Ordering::Relaxed) > 0,
            "no layer reached the pool"
        );
        assert!(trusted.stats.merged > 0);
        assert_eq!(doubted.infos, trusted.infos);
        assert_eq!(doubted.score.to_bits(), trusted.score.to_bits());
        let counts = |p: &InfoPlan| (p.stats.nodes, p.stats.edges, p.stats.merged, p.stats.pruned);
        assert_eq!(counts(&doubted), counts(&trusted));
    }
}
