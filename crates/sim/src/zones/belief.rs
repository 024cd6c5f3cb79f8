//! The agent's belief B_A: the pose, one particle cloud per object over its continuous
//! position, which objects are recovered, and the negative evidence so far; updated by the
//! particle filter (`particles.rs`).
//!
//! # Representation
//! Object identities are known to the agent: every detection names its object, so each
//! object has its own filter. A particle is an object-centre hypothesis (x, y, z) on some
//! table's *support region* (the top inset by the object's half size, where a resting
//! centre can be), z being the resting centre height. All particles live in flat arrays
//! (`xs`, `ys`, `zs`, `weights`, `zones`), object o owning the slice `o·n .. (o+1)·n`.
//! Weights are normalized per object. At the start every object's particles are uniform over
//! the table tops, stratified by table: particle j goes on table j mod N (all tables have the
//! same area), at a point uniform over its top, and weighs 1/(N · the table's count), so
//! every zone's mass is exactly 1/N, the human's starting belief (§6.2: both start
//! uniform). Drawn without strata, the zones' masses would differ from 1/N by their sampling
//! noise, and the agent would tell that noise as if it had observed it.
//!

use crate::zones::observation::DepthImage;
use crate::zones::scene::{Scene, V3};
use rand_chacha::ChaCha8Rng;
use std::cell::{Cell, RefCell};
use std::fmt;
use std::sync::Arc;

/// Which cone an evidence record is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConeKind {
    /// The visibility cone (a `Detect`).
    View,
    /// The reachability cone (a failed `Recover`).
    Reach,
}

/// A cone that saw no sign of some objects: the negative evidence of one step.
#[derive(Debug, Clone, PartialEq)]
pub struct EvidenceRecord {
    /// The pose the cone was at.
    pub pose: usize,
    /// Which cone.
    pub cone: ConeKind,
    /// The depth image (None: nothing occluded).
    pub depth: Option<Arc<DepthImage>>,
    /// The objects that were seen (no negative evidence for them), sorted.
    pub seen: Vec<usize>,
}

/// The most negative-evidence records a belief keeps; past it the oldest are dropped, and
/// re-seeding no longer avoids what they saw (Table 1's episodes hold a few dozen).
pub const MAX_EVIDENCE_RECORDS: usize = 16_384;

/// The most depth-image bytes a belief's records may hold (64 MiB: 256 images of the
/// largest, 256 × 256 pixels); past it the oldest records are dropped.
pub const MAX_EVIDENCE_DEPTH_BYTES: usize = 64 << 20;

impl EvidenceRecord {
    fn depth_bytes(&self) -> usize {
        self.depth
            .as_ref()
            .map_or(0, |d| d.depths_m.len() * std::mem::size_of::<f32>())
    }
}

/// The agent's belief: the pose, per-object particle filters, which objects are recovered,
/// and the negative-evidence records used for re-seeding (the newest, within
/// [`MAX_EVIDENCE_RECORDS`] and [`MAX_EVIDENCE_DEPTH_BYTES`], so that a long episode's
/// memory stays bounded).
#[derive(Debug, Clone, PartialEq)]
pub struct ZonesBelief {
    pub(super) pose: usize,
    pub(super) n: usize,
    pub(super) n_zones: usize,
    pub(super) xs: Vec<f64>,
    pub(super) ys: Vec<f64>,
    pub(super) zs: Vec<f64>,
    pub(super) weights: Vec<f64>,
    pub(super) zones: Vec<u16>,
    pub(super) recovered: Vec<bool>,
    pub(super) history: Vec<Arc<EvidenceRecord>>,
    /// The depth-image bytes of `history`.
    pub(super) history_depth_bytes: usize,
    /// How many updates the belief has had since the initial one (which update's draws the
    /// next one takes, `particles::Draws`).
    pub(super) updates: u64,
    pub(super) cache: ObjectCache,
}

/// Per object, functions of its current particles computed on first use: the mode estimate
/// (the acting planner and every prediction along τ ask for it, mostly of objects whose
/// particles did not change) and the zone masses (every predicted step of τ projects the
/// belief onto the human-facing factors). Every update that changes an object's particles
/// clears its entries.
#[derive(Clone, Default)]
pub(super) struct ObjectCache {
    pub(super) estimates: Vec<Cell<Option<ObjectEstimate>>>,
    /// Per object, its `n_zones` masses, valid when `masses_valid[o]`.
    pub(super) masses: RefCell<Vec<f64>>,
    pub(super) masses_valid: Vec<Cell<bool>>,
}

impl ObjectCache {
    fn new(n_objects: usize, n_zones: usize) -> Self {
        Self {
            estimates: vec![Cell::new(None); n_objects],
            masses: RefCell::new(vec![0.0; n_objects * n_zones]),
            masses_valid: vec![Cell::new(false); n_objects],
        }
    }

    pub(super) fn clear(&self, o: usize) {
        self.estimates[o].set(None);
        self.masses_valid[o].set(false);
    }
}

/// The cache holds a function of the particles, so it never makes two beliefs differ.
impl PartialEq for ObjectCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl fmt::Debug for ObjectCache {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("ObjectCache")
    }
}

/// Read-only view of one object's particles.
#[derive(Debug, Clone, Copy)]
pub struct ParticleView<'a> {
    /// x, metres.
    pub xs: &'a [f64],
    /// y, metres.
    pub ys: &'a [f64],
    /// z (resting centre height), metres.
    pub zs: &'a [f64],
    /// Normalized weights.
    pub weights: &'a [f64],
    /// The zone (table) of each particle.
    pub zones: &'a [u16],
}

impl ParticleView<'_> {
    /// Effective sample size 1/Σw².
    pub fn ess(&self) -> f64 {
        1.0 / self.weights.iter().map(|w| w * w).sum::<f64>()
    }
}

/// A point estimate of one object's position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectEstimate {
    /// The mode: the weighted mean of the particles in the heaviest histogram cell
    /// (`mode_cell_m`) and its 8 neighbours, metres.
    pub mode_m: V3,
    /// The mode's zone.
    pub zone: usize,
    /// Particle mass within `localize_radius_m` of the mode (horizontal distance).
    pub mass_near: f64,
    /// True when `mass_near ≥ localize_mass`.
    pub localized: bool,
}

impl ZonesBelief {
    /// The initial belief: at home (pose 0), `n` particles per object uniform over the tables,
    /// stratified by table (module docs).
    pub fn uniform(scene: &Scene, n_objects: usize, n: usize, rng: &mut ChaCha8Rng) -> Self {
        let total = n_objects * n;
        let mut b = Self {
            pose: 0,
            n,
            n_zones: scene.n_zones(),
            xs: Vec::with_capacity(total),
            ys: Vec::with_capacity(total),
            zs: vec![scene.object_center_z_m; total],
            weights: vec![1.0 / n as f64; total],
            zones: Vec::with_capacity(total),
            recovered: vec![false; n_objects],
            history: Vec::new(),
            history_depth_bytes: 0,
            updates: 0,
            cache: ObjectCache::new(n_objects, scene.n_zones()),
        };
        // Stratified by table (module docs): every zone starts at exactly the human's 1/N.
        let n_zones = scene.n_zones();
        let per_zone = |zone: usize| (n - zone).div_ceil(n_zones);
        for o in 0..n_objects {
            for j in 0..n {
                let zone = j % n_zones;
                let (x, y) = scene.sample_on_table(zone, rng);
                b.xs.push(x);
                b.ys.push(y);
                b.zones.push(zone as u16);
                b.weights[o * n + j] = 1.0 / (n_zones * per_zone(zone)) as f64;
            }
        }
        b
    }

    /// The current pose index.
    pub fn pose(&self) -> usize {
        self.pose
    }

    /// Number of objects.
    pub fn n_objects(&self) -> usize {
        self.recovered.len()
    }

    /// Number of zones (tables) the belief is over.
    pub fn n_zones(&self) -> usize {
        self.n_zones
    }

    /// Particles per object.
    pub fn particles_per_object(&self) -> usize {
        self.n
    }

    /// Object `o`'s particles.
    pub fn particles(&self, o: usize) -> ParticleView<'_> {
        let r = o * self.n..(o + 1) * self.n;
        ParticleView {
            xs: &self.xs[r.clone()],
            ys: &self.ys[r.clone()],
            zs: &self.zs[r.clone()],
            weights: &self.weights[r.clone()],
            zones: &self.zones[r],
        }
    }

    /// True when object `o` has been recovered.
    pub fn is_recovered(&self, o: usize) -> bool {
        self.recovered[o]
    }

    /// Objects not yet recovered, in order.
    pub fn unrecovered(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.recovered.len()).filter(|&o| !self.recovered[o])
    }

    /// Per zone, the particle mass of object `o` on that table: B_A(In(o, z)).
    pub fn zone_masses(&self, o: usize) -> Vec<f64> {
        let mut m = Vec::with_capacity(self.n_zones);
        self.extend_with_zone_masses(o, &mut m);
        m
    }

    /// Appends [`ZonesBelief::zone_masses`] of object `o` to `out`, from the cache when its
    /// particles have not changed since they were last summed.
    pub fn extend_with_zone_masses(&self, o: usize, out: &mut Vec<f64>) {
        let range = o * self.n_zones..(o + 1) * self.n_zones;
        let mut cached = self.cache.masses.borrow_mut();
        if !self.cache.masses_valid[o].get() {
            let m = &mut cached[range.clone()];
            m.fill(0.0);
            let p = self.particles(o);
            // A run of particles on one table (resampled copies sit together) adds into a
            // register, stored when the run ends: the same additions in the same order, where
            // adding into `m` itself waited on each store.
            let mut run: Option<(usize, f64)> = None;
            for (&w, &z) in p.weights.iter().zip(p.zones) {
                let z = z as usize;
                run = Some(match run {
                    Some((table, sum)) if table == z => (table, sum + w),
                    Some((table, sum)) => {
                        m[table] = sum;
                        (z, m[z] + w)
                    }
                    None => (z, m[z] + w),
                });
            }
            if let Some((table, sum)) = run {
                m[table] = sum;
            }
            let s: f64 = m.iter().sum();
            for x in m.iter_mut() {
                *x /= s;
            }
            self.cache.masses_valid[o].set(true);
        }
        out.extend_from_slice(&cached[range]);
    }

    /// The negative-evidence records so far.
    pub fn history(&self) -> &[Arc<EvidenceRecord>] {
        &self.history
    }

    /// Adds a step's negative evidence, dropping the oldest records past the bounds.
    pub(super) fn push_evidence(&mut self, rec: Arc<EvidenceRecord>) {
        self.history_depth_bytes += rec.depth_bytes();
        self.history.push(rec);
        let mut dropped = 0;
        while dropped + 1 < self.history.len()
            && (self.history.len() - dropped > MAX_EVIDENCE_RECORDS
                || self.history_depth_bytes > MAX_EVIDENCE_DEPTH_BYTES)
        {
            self.history_depth_bytes -= self.history[dropped].depth_bytes();
            dropped += 1;
        }
        self.history.drain(..dropped);
    }

    /// True when no weight is NaN or infinite and every object's weights sum to 1 (±1e-9).
    pub fn is_normalized(&self) -> bool {
        (0..self.n_objects()).all(|o| {
            let w = self.particles(o).weights;
            w.iter().all(|x| x.is_finite() && *x >= 0.0)
                && (w.iter().sum::<f64>() - 1.0).abs() < 1e-9
        })
    }
}
