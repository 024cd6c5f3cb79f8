//! Expanding one node: every edge's score, written into the node's slice of the layer's
//! candidate buffer. Workers own a [`Scratch`] and reuse it across nodes and layers.

use crate::belief::Layout;
use crate::entropy::neg_p_ln_p;
use crate::human::{ForwardModel, IDENTITY_TOLERANCE, jeffrey_update};
use crate::info::InfoSpace;
use crate::planner::estimate::potential;
use crate::planner::factor_memo::{FactorMemo, InfoOutcome};
use crate::planner::layer::{belief_hash, factor_hash};
use crate::score::{EntropyScore, Score};

/// Candidate key of null information; information j has key j + 1.
pub(crate) const NULL_KEY: u32 = 0;

/// Below this mass on either side the closed form is skipped for the direct update, so that
/// the edge's score and the materialized child agree on the edge rules.
const CLOSED_FORM_MIN_MASS: f64 = 1e-9;

/// Below this share of the factor's mass on the side where the information does not hold,
/// the closed form is skipped for the direct update too: that side's sums are the factor's
/// less the information's, and the subtraction's rounding (about 1e-16 of the factor's sums)
/// is scaled by β = (1 − q) / rest. At a share of 3e-9 the entropy was off by 4.5e-6, enough
/// to score an edge just under the threshold as just over it; at 1e-4 the error is about
/// 1e-12 of the factor's entropy.
const CLOSED_FORM_MIN_REST_SHARE: f64 = 1e-4;

/// One scored edge out of a node.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Candidate {
    /// Path score of the child through this edge.
    pub total: f64,
    /// Ordering key: `total` plus the optimistic estimate (pruned mode), else `total`.
    pub priority: f64,
    /// Parent node index in its layer.
    pub node: u32,
    /// [`NULL_KEY`] or information index + 1.
    pub key: u32,
}

/// The per-layer facts every node's expansion shares.
pub(crate) struct LayerContext<'a> {
    pub layout: &'a Layout,
    pub forward: &'a dyn ForwardModel,
    pub score: &'a dyn Score,
    pub infos: &'a InfoSpace,
    /// τ_{B_A}[t](i) for every information i.
    pub marginals: &'a [f64],
    /// Per factor, the weighted entropy of the agent's final planned belief (the target of
    /// the optimistic estimate), when the estimate is on.
    pub targets: Option<&'a [f64]>,
    /// The factors where some information may change a node's belief, ascending; `None`
    /// means every factor. Exact: with an identity T_H a node's factor can differ from the
    /// agent's only where the agent's belief has moved from the start belief.
    pub live_factors: Option<&'a [usize]>,
    /// Per factor, its informations in index order.
    pub factor_infos: &'a [Vec<u32>],
    /// The lowest-indexed information on a factor outside `live_factors` (all such are
    /// identities at every node), if any.
    pub silent_outside: Option<u32>,
    /// Pruned mode, entropy form, identity T_H: skip settled factors. A factor is settled at a
    /// node when its weighted entropy S_k(B_H) is below the threshold (an information on it
    /// gains at most S_k(B_H), so each scores below the threshold now) and the human's belief
    /// already allows every value the agent's does (nothing the human believes needs
    /// correcting). Such edges are not scored (counted as pruned).
    pub skip_below_threshold: bool,
    /// Entropy form: informations that score below the threshold are not candidates (counted
    /// as pruned).
    pub skip_penalized: bool,
    /// τ_{B_A}[t], flat.
    pub agent: &'a [f64],
    /// The plan's [`next_memo_id`](super::factor_memo::next_memo_id): the workers' factor
    /// memos hold only its outcomes.
    pub memo_epoch: u64,
    /// This layer's [`next_memo_id`](super::factor_memo::next_memo_id).
    pub layer_id: u64,
    /// Per factor, its version in this layer: renewed where the marginals of the factor's
    /// informations or its target changed (the memo's entries are keyed by it).
    pub factor_versions: &'a [u64],
    /// Whether candidates should carry their child hashes (exact mode's sharded merge).
    pub child_hashes: bool,
}

impl LayerContext<'_> {
    /// The factors to expand, ascending.
    pub(crate) fn factors(&self) -> impl Iterator<Item = usize> + '_ {
        let all = self.layout.num_factors();
        let live = self.live_factors;
        (0..live.map_or(all, <[usize]>::len)).map(move |i| live.map_or(i, |l| l[i]))
    }
}

/// A worker's buffers, sized once for a layout and reused.
pub(crate) struct Scratch {
    forwarded: Vec<f64>,
    weighted: Vec<f64>,
    weighted_log: Vec<f64>,
    factor_weighted: Vec<f64>,
    factor_weighted_log: Vec<f64>,
    factor_entropy: Vec<f64>,
    /// Per factor, the optimistic estimate's potential at the node expanded last (when on).
    factor_potential: Vec<f64>,
    factor_mass: Vec<f64>,
    factor_stamp: Vec<u32>,
    stamp: u32,
    edge_factor: Vec<f64>,
    rows: Vec<f64>,
    row_given: Vec<bool>,
    row_keys: Vec<u32>,
    row_scores: Vec<f64>,
    /// The candidates of the node being expanded.
    pub(crate) out: Vec<Candidate>,
    /// Scratch for child hashes and merge checks.
    pub(crate) compare: Vec<f64>,
    factor_memo: FactorMemo,
    pending_outcomes: Vec<InfoOutcome>,
    pending_hashes: Vec<u64>,
    factor_hashes: Vec<u64>,
    /// Per candidate of the node expanded last, the hash of its child's belief
    /// ([`belief_hash`]), when the expansion computed them ([`LayerContext::child_hashes`]).
    child_hashes: Vec<u64>,
    child_hashes_known: bool,
    /// The hash of the forwarded belief, when the expansion computed it.
    forwarded_hash: Option<u64>,
    /// Whether `forwarded` holds T_H of the node expanded last; otherwise (identity T_H,
    /// entropy form) the node's belief is its forwarded belief.
    forwarded_copied: bool,
}

impl Scratch {
    /// The belief width it was sized for.
    pub(crate) fn width(&self) -> usize {
        self.forwarded.len()
    }

    /// T_H of the node expanded last, whose belief was `belief`.
    fn forwarded<'a>(&'a self, belief: &'a [f64]) -> &'a [f64] {
        if self.forwarded_copied {
            &self.forwarded
        } else {
            belief
        }
    }

    /// [`belief_hash`] of [`Scratch::forwarded`], computed again unless the expansion did.
    pub(crate) fn forwarded_hash(&self, layout: &Layout, belief: &[f64]) -> u64 {
        self.forwarded_hash
            .unwrap_or_else(|| belief_hash(layout, self.forwarded(belief)))
    }

    /// The child hashes of the candidates of the node expanded last, in order, when the
    /// expansion computed them (the weighted-entropy expansion does, from the factor memo,
    /// when the layer asks for them).
    pub(crate) fn child_hashes(&self) -> Option<&[u64]> {
        self.child_hashes_known
            .then_some(self.child_hashes.as_slice())
    }

    /// Two belief-wide buffers for merge checks.
    pub(crate) fn compare_halves(&mut self, width: usize) -> (&mut [f64], &mut [f64]) {
        self.compare.resize(2 * width, 0.0);
        self.compare.split_at_mut(width)
    }

    /// The number of factors it was sized for.
    pub(crate) fn factors(&self) -> usize {
        self.factor_entropy.len()
    }

    pub(crate) fn new(layout: &Layout) -> Self {
        let f = layout.num_factors();
        Self {
            forwarded: vec![0.0; layout.len()],
            weighted: vec![0.0; layout.len()],
            weighted_log: vec![0.0; layout.len()],
            factor_weighted: vec![0.0; f],
            factor_weighted_log: vec![0.0; f],
            factor_entropy: vec![0.0; f],
            factor_potential: vec![0.0; f],
            factor_mass: vec![0.0; f],
            factor_stamp: vec![0; f],
            stamp: 0,
            edge_factor: Vec::new(),
            rows: Vec::new(),
            row_given: Vec::new(),
            row_keys: Vec::new(),
            row_scores: Vec::new(),
            out: Vec::new(),
            compare: Vec::new(),
            factor_memo: FactorMemo::default(),
            pending_outcomes: Vec::new(),
            pending_hashes: Vec::new(),
            factor_hashes: vec![0; f],
            child_hashes: Vec::new(),
            child_hashes_known: false,
            forwarded_hash: None,
            forwarded_copied: false,
        }
    }
}

/// T_H applied to a flat belief, written into `out`.
pub(crate) fn forward_into(
    layout: &Layout,
    forward: &dyn ForwardModel,
    src: &[f64],
    out: &mut [f64],
) {
    out.copy_from_slice(src);
    if !forward.is_identity() {
        for k in 0..layout.num_factors() {
            forward.forward_factor(k, &mut out[layout.range(k)]);
        }
    }
}

#[inline]
fn x_ln_x(x: f64) -> f64 {
    if x > 0.0 { x * x.ln() } else { 0.0 }
}

/// Fills the per-entry terms and per-factor sums of factor `k` of the forwarded belief and
/// returns its weighted entropy.
fn prepare_factor(
    es: &EntropyScore,
    w: &[f64],
    layout: &Layout,
    (s, fw): (&mut Scratch, &[f64]),
    k: usize,
) -> f64 {
    let r = layout.range(k);
    let (mut wsum, mut wlog, mut mass) = (0.0, 0.0, 0.0);
    for i in r {
        let p = fw[i];
        let a = w[i] * p;
        let e = w[i] * x_ln_x(p);
        s.weighted[i] = a;
        s.weighted_log[i] = e;
        wsum += a;
        wlog += e;
        mass += p;
    }
    s.factor_weighted[k] = wsum;
    s.factor_weighted_log[k] = wlog;
    s.factor_mass[k] = mass;
    s.factor_stamp[k] = s.stamp;
    -es.weights().factor_weight(k) * wlog
}

/// Expands one node into `out`; returns the number of candidates written and the number of
/// edge scores computed.
#[allow(clippy::too_many_arguments)]
pub(crate) fn expand_node(
    ctx: &LayerContext<'_>,
    scratch: &mut Scratch,
    node: u32,
    belief: &[f64],
    entropy: f64,
    factor_entropy: &[f64],
    g: f64,
    previous_given: bool,
    out: &mut [Candidate],
) -> (usize, u64, u64) {
    scratch.forwarded_hash = None;
    scratch.child_hashes_known = false;
    let terms = NodeTerms {
        node,
        entropy,
        factor_entropy,
        g,
        previous_given,
    };
    // With an identity T_H the entropy form reads the node's belief in place: a copy per node
    // is memory traffic that two cores share.
    let entropy_form = ctx.score.entropy_form();
    let copied = !ctx.forward.is_identity() || entropy_form.is_none();
    let mut forwarded = std::mem::take(&mut scratch.forwarded);
    if copied {
        forward_into(ctx.layout, ctx.forward, belief, &mut forwarded);
    }
    scratch.forwarded_copied = copied;
    let fw: &[f64] = if copied { &forwarded } else { belief };
    // Compiled twice, so that layers without child hashes pay nothing per edge for them.
    let counts = match entropy_form {
        Some(es) if ctx.child_hashes => expand_entropy::<true>(ctx, es, scratch, fw, &terms, out),
        Some(es) => expand_entropy::<false>(ctx, es, scratch, fw, &terms, out),
        None => expand_generic(ctx, (scratch, fw), node, belief, g, previous_given, out),
    };
    scratch.forwarded = forwarded;
    counts
}

/// The node being expanded: its index, weighted entropy (in all and per factor), path
/// score and history bit.
struct NodeTerms<'n> {
    node: u32,
    entropy: f64,
    factor_entropy: &'n [f64],
    g: f64,
    previous_given: bool,
}

/// Marginal of information `j` under the forwarded belief.
#[inline]
fn forwarded_mass(ctx: &LayerContext<'_>, forwarded: &[f64], j: usize) -> f64 {
    let info = ctx.infos.get(j);
    let base = ctx.layout.range(info.factor).start;
    info.values.iter().map(|&v| forwarded[base + v]).sum()
}

#[allow(clippy::needless_range_loop)] // `prepare_factor` needs the scratch, not a borrow of it
fn expand_entropy<const HASHES: bool>(
    ctx: &LayerContext<'_>,
    es: &EntropyScore,
    s: &mut Scratch,
    fw: &[f64],
    terms: &NodeTerms<'_>,
    out: &mut [Candidate],
) -> (usize, u64, u64) {
    let &NodeTerms {
        node,
        entropy: entropy_before,
        factor_entropy: factor_entropy_before,
        g,
        previous_given,
    } = terms;
    let layout = ctx.layout;
    let w = es.weights().as_flat();
    let identity = ctx.forward.is_identity();
    // Per-factor sums are computed lazily, only for factors some information changes; with
    // an identity T_H the other factors' entropies come from the node as they are.
    s.stamp = s.stamp.wrapping_add(1);
    if s.stamp == 0 {
        s.factor_stamp.iter_mut().for_each(|x| *x = 0);
        s.stamp = 1;
    }
    let mut forwarded_entropy = 0.0;
    for k in 0..layout.num_factors() {
        let ent = if identity {
            factor_entropy_before[k]
        } else {
            prepare_factor(es, w, layout, (s, fw), k)
        };
        s.factor_entropy[k] = ent;
        forwarded_entropy += ent;
    }
    if identity {
        forwarded_entropy = entropy_before;
    }
    let mut h_forwarded = 0.0;
    if let Some(t) = ctx.targets {
        // Kept per factor: each expanded factor needs its own again below, and with f = log
        // each is a logarithm.
        for ((&e, &target), p) in s.factor_entropy.iter().zip(t).zip(&mut s.factor_potential) {
            *p = potential(es, e - target);
            h_forwarded += *p;
        }
    }
    let mut n = 0;
    let mut edges = 0u64;
    // The factors' hashes key the memo and sum to the belief hash the walk needs.
    let mut forwarded_hash = 0u64;
    for k in 0..layout.num_factors() {
        let h = factor_hash(k, &fw[layout.range(k)]);
        s.factor_hashes[k] = h;
        forwarded_hash = forwarded_hash.wrapping_add(h);
    }
    s.forwarded_hash = Some(forwarded_hash);
    let mut child_hashes = std::mem::take(&mut s.child_hashes);
    child_hashes.clear();
    let mut push = |out: &mut [Candidate], total: f64, h: f64, key: u32, child_hash: u64| {
        out[n] = Candidate {
            total,
            priority: total + h,
            node,
            key,
        };
        if HASHES {
            child_hashes.push(child_hash);
        }
        n += 1;
    };
    // Null: the child is the forwarded belief.
    edges += 1;
    push(
        out,
        g + es.of_gain(entropy_before - forwarded_entropy, false, previous_given),
        h_forwarded,
        NULL_KEY,
        forwarded_hash,
    );
    let mut silent: Option<u32> = ctx.silent_outside;
    let threshold = es.params().threshold;
    let mut skipped = 0u64;
    let mut memo = std::mem::take(&mut s.factor_memo);
    memo.begin(ctx.memo_epoch, ctx.layer_id);
    for k in ctx.factors() {
        if ctx.skip_below_threshold
            && s.factor_entropy[k] < threshold
            && layout.range(k).all(|i| ctx.agent[i] <= 0.0 || fw[i] > 0.0)
        {
            skipped += ctx.factor_infos[k].len() as u64;
            continue;
        }
        let range = layout.range(k);
        let infos = &ctx.factor_infos[k];
        let version = ctx.factor_versions[k];
        let at = match memo.find(k, version, &fw[range.clone()], s.factor_hashes[k]) {
            Ok(at) => at,
            Err(vacancy) => {
                let mut pending = std::mem::take(&mut s.pending_outcomes);
                let mut hashes = std::mem::take(&mut s.pending_hashes);
                pending.clear();
                hashes.clear();
                for &j in infos {
                    pending.push(info_outcome(ctx, es, (s, fw), k, j as usize));
                    if HASHES {
                        hashes.push(updated_factor_hash(ctx, (s, fw), k, j as usize));
                    }
                }
                let at = memo.insert(vacancy, k, version, &fw[range], &pending, &hashes);
                s.pending_outcomes = pending;
                s.pending_hashes = hashes;
                at
            }
        };
        let potential_before = if ctx.targets.is_some() {
            s.factor_potential[k]
        } else {
            0.0
        };
        for (i, &j) in infos.iter().enumerate() {
            let InfoOutcome::Changes {
                factor_entropy,
                potential_after,
            } = memo.outcome(at, i)
            else {
                silent = Some(silent.map_or(j, |x| x.min(j)));
                continue;
            };
            let child_entropy = forwarded_entropy - s.factor_entropy[k] + factor_entropy;
            let gain = entropy_before - child_entropy;
            if ctx.skip_penalized && (gain < threshold || gain.is_nan()) {
                edges += 1;
                skipped += 1;
                continue;
            }
            let h = if ctx.targets.is_some() {
                h_forwarded - potential_before + potential_after
            } else {
                0.0
            };
            edges += 1;
            let child_hash = if HASHES {
                forwarded_hash
                    .wrapping_sub(s.factor_hashes[k])
                    .wrapping_add(memo.child_factor_hash(at, infos.len(), i))
            } else {
                0
            };
            push(
                out,
                g + es.of_gain(entropy_before - child_entropy, true, previous_given),
                h,
                j + 1,
                child_hash,
            );
        }
    }
    s.factor_memo = memo;
    if let Some(j) =
        silent.filter(|_| !ctx.skip_penalized || entropy_before - forwarded_entropy >= threshold)
    {
        edges += 1;
        let k = ctx.infos.get(j as usize).factor;
        let child_hash = if HASHES {
            forwarded_hash
                .wrapping_sub(s.factor_hashes[k])
                .wrapping_add(updated_factor_hash(ctx, (s, fw), k, j as usize))
        } else {
            0
        };
        push(
            out,
            g + es.of_gain(entropy_before - forwarded_entropy, true, previous_given),
            h_forwarded,
            j + 1,
            child_hash,
        );
    }
    s.child_hashes = child_hashes;
    s.child_hashes_known = HASHES;
    (n, edges, skipped)
}

/// The hash of factor `k` of the forwarded belief in `s` after Jeffrey's rule for information
/// `j`: the values a child built from the node holds there, so the same hash
/// [`super::layer::ChildHasher::hash`] finds.
fn updated_factor_hash(
    ctx: &LayerContext<'_>,
    (s, fw): (&mut Scratch, &[f64]),
    k: usize,
    j: usize,
) -> u64 {
    s.edge_factor.clear();
    s.edge_factor.extend_from_slice(&fw[ctx.layout.range(k)]);
    super::layer::updated_factor_hash(k, &mut s.edge_factor, ctx.infos.mask(j), ctx.marginals[j])
}

/// What information `j` on factor `k` does to the forwarded belief in `s` (see
/// [`InfoOutcome`]); a function of the factor's values and the layer only.
#[inline(always)] // two copies of the expansion call it; a call per miss costs more than the copy
fn info_outcome(
    ctx: &LayerContext<'_>,
    es: &EntropyScore,
    (s, fw): (&mut Scratch, &[f64]),
    k: usize,
    j: usize,
) -> InfoOutcome {
    let layout = ctx.layout;
    let info = ctx.infos.get(j);
    let base = layout.range(k).start;
    let mut m = 0.0;
    for &v in &info.values {
        m += fw[base + v];
    }
    let q = ctx.marginals[j];
    if (q - m).abs() <= IDENTITY_TOLERANCE {
        return InfoOutcome::Silent;
    }
    if s.factor_stamp[k] != s.stamp {
        prepare_factor(es, es.weights().as_flat(), layout, (s, fw), k);
    }
    let mut wh = 0.0;
    let mut eh = 0.0;
    for &v in &info.values {
        wh += s.weighted[base + v];
        eh += s.weighted_log[base + v];
    }
    let rest = s.factor_mass[k] - m;
    let closed_form = m > CLOSED_FORM_MIN_MASS
        && rest > CLOSED_FORM_MIN_MASS
        && rest > CLOSED_FORM_MIN_REST_SHARE * s.factor_mass[k];
    let factor_entropy = if closed_form {
        let alpha = q / m;
        let beta = (1.0 - q) / rest;
        let wn = s.factor_weighted[k] - wh;
        let en = s.factor_weighted_log[k] - eh;
        -es.weights().factor_weight(k)
            * (x_ln_x(alpha) * wh + alpha * eh + x_ln_x(beta) * wn + beta * en)
    } else {
        // A side without mass (the spread rule) or too little for the closed form: computed
        // directly.
        let r = layout.range(k);
        s.edge_factor.clear();
        s.edge_factor.extend_from_slice(&fw[r.clone()]);
        jeffrey_update(&mut s.edge_factor, ctx.infos.mask(j), q);
        let wk = es.weights().factor(k);
        es.weights().factor_weight(k)
            * s.edge_factor
                .iter()
                .zip(wk)
                .map(|(&p, &w)| w * neg_p_ln_p(p))
                .sum::<f64>()
    };
    InfoOutcome::Changes {
        factor_entropy,
        potential_after: ctx
            .targets
            .map_or(0.0, |t| potential(es, factor_entropy - t[k])),
    }
}

fn expand_generic(
    ctx: &LayerContext<'_>,
    (s, fw): (&mut Scratch, &[f64]),
    node: u32,
    belief: &[f64],
    g: f64,
    previous_given: bool,
    out: &mut [Candidate],
) -> (usize, u64, u64) {
    let width = belief.len();
    s.rows.clear();
    s.row_given.clear();
    s.row_keys.clear();
    // Null, then every changing information, then one silent representative.
    s.rows.extend_from_slice(fw);
    s.row_given.push(false);
    s.row_keys.push(NULL_KEY);
    let mut silent: Option<u32> = ctx.silent_outside;
    for j in ctx
        .factors()
        .flat_map(|k| ctx.factor_infos[k].iter().map(|&j| j as usize))
    {
        let m = forwarded_mass(ctx, fw, j);
        let q = ctx.marginals[j];
        if (q - m).abs() <= IDENTITY_TOLERANCE {
            silent = Some(silent.map_or(j as u32, |x| x.min(j as u32)));
            continue;
        }
        let start = s.rows.len();
        s.rows.extend_from_slice(fw);
        let r = ctx.layout.range(ctx.infos.get(j).factor);
        jeffrey_update(
            &mut s.rows[start + r.start..start + r.end],
            ctx.infos.mask(j),
            q,
        );
        s.row_given.push(true);
        s.row_keys.push(j as u32 + 1);
    }
    if let Some(j) = silent {
        s.rows.extend_from_slice(fw);
        s.row_given.push(true);
        s.row_keys.push(j + 1);
    }
    let count = s.row_keys.len();
    s.row_scores.clear();
    s.row_scores.resize(count, 0.0);
    ctx.score.score_batch(
        belief,
        &s.rows[..count * width],
        &s.row_given,
        previous_given,
        &mut s.row_scores,
    );
    for (i, slot) in out.iter_mut().enumerate().take(count) {
        let score = s.row_scores[i];
        let score = if score.is_finite() {
            score
        } else {
            f64::MIN / 4.0
        };
        let total = g + score;
        *slot = Candidate {
            total,
            priority: total,
            node,
            key: s.row_keys[i],
        };
    }
    (count, count as u64, 0)
}
