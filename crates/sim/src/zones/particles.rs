//! The particle filter that updates the agent's belief B_A ([`ZonesBelief`], one filter per
//! object over its continuous position).
//!
//! # Updates (the Bayes filter)
//! - `Move(p)`: the pose becomes p (motion is deterministic and observed).
//! - `Detect`, object o **seen** at y: weights × exp(−|x − y|²/(2σ²)) over (x, y) (z is known
//!   per table), σ = `position_sigma_m`. When the cloud cannot explain the detection (the
//!   weights vanish, or the ESS falls below `reseed_ess_fraction · n`), the filter is reset
//!   from the sensor: every particle is drawn from N(y, σ²) and snapped onto the nearest
//!   support point (the posterior of a locally flat prior).
//! - `Detect`, object o **not seen**: negative evidence. A particle is *visible* when it is
//!   inside the view cone, in range, and not occluded; its weight is multiplied by
//!   `false_negative_rate` (never 0, so no particle is wiped out). Occlusion of a
//!   hypothetical particle is approximated by the depth image of the observation: the
//!   particle is occluded when the surface seen at its pixel is nearer than the particle's
//!   near face, i.e. depth < distance − half size − `depth_tolerance_m` (a discretized ray
//!   cast to the particle point). A predicted observation (the acting plan's determinization)
//!   has no depth image, and then occlusion is ignored: every particle of an object it does
//!   not predict seen that lies inside the cone and in range is down-weighted, even one
//!   behind a table or a predicted object.
//! - `Recover` success on object o: o's particles collapse onto the grasped position (it is
//!   known to be gone from there; its zone stays known). Failure: negative evidence like a
//!   detection that saw nothing, with the reach cone and no occlusion (the reach cone holds
//!   no object centre).
//!
//! # Resampling and depletion
//! After an update, if the effective sample size 1/Σw² is below `resample_ess_fraction · n`
//! the object's particles are resampled systematically (one uniform offset, n evenly spaced
//! pointers into the cumulative weights), then jittered by N(0, `jitter_sigma_m`²) in x and
//! y (clamped to the particle's table). Depletion by negative evidence (an ESS before
//! resampling below `reseed_ess_fraction · n` on an update that did not see the object) is
//! handled by re-seeding `reseed_fraction · n` evenly spaced particles: each is the best of
//! `reseed_tries` uniform draws over the tables, best meaning visible in the fewest of the
//! cones that failed to see the object so far (the belief keeps those records), so
//! re-seeded particles are consistent with the negative evidence whenever any draw is.
//! Exploration: every resample after negative evidence that did not deplete the filter re-seeds `inject_fraction · n`
//! particles by the same rule. Otherwise a spot that no particle happens to cover (say, a
//! corner of a table that only two poses see) is never looked at, and the agent can search
//! the covered spots forever.

use crate::zones::belief::{ConeKind, EvidenceRecord, ObjectEstimate, ZonesBelief};
use crate::zones::config::ZonesConfig;
use crate::zones::histogram::CellHistogram;
use crate::zones::observation::{DetectObservation, RecoveredObject};
use crate::zones::scene::{Cone, Scene, V3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::sync::Arc;

/// The filter's parameters (from a validated config) and its scratch buffers. It owns the
/// agent-side RNG, separate from the world's.
#[derive(Debug, Clone)]
pub(crate) struct ParticleFilter {
    sigma_m: f64,
    fnr: f64,
    depth_tol_m: f64,
    half_size_m: f64,
    resample_ess: f64,
    jitter_m: f64,
    reseed_ess: f64,
    reseed_fraction: f64,
    reseed_tries: usize,
    inject_fraction: f64,
    mode_cell_m: f64,
    localize_radius_m: f64,
    localize_mass: f64,
    pub(crate) draws: Draws,
    cum: Vec<f64>,
    tmp: Vec<f64>,
    tmp_z: Vec<u16>,
    anc: Vec<usize>,
    histogram: CellHistogram,
}

/// [`visible`] for a point on table `zone`: a table out of the cone's reach is not projected.
#[inline]
fn visible_on(
    scene: &Scene,
    rec: &EvidenceRecord,
    (half_size_m, tol_m): (f64, f64),
    p: V3,
    zone: usize,
) -> bool {
    scene.cone_may_reach_table(rec.cone == ConeKind::Reach, rec.pose, zone)
        && visible(scene, rec, half_size_m, tol_m, p)
}

#[inline]
fn visible(scene: &Scene, rec: &EvidenceRecord, half_size_m: f64, tol_m: f64, p: V3) -> bool {
    let cone: &Cone = match rec.cone {
        ConeKind::View => &scene.view,
        ConeKind::Reach => &scene.reach,
    };
    let Some(cp) = cone.project(&scene.poses[rec.pose], p) else {
        return false;
    };
    match &rec.depth {
        None => true,
        Some(d) => cp.dist_m - half_size_m <= d.depth_at(cp.u, cp.v) + tol_m,
    }
}

/// The agent's random draws (initial particles, resampling, jitter, re-seeding), from the
/// domain's seed. The initial belief draws from ChaCha8 stream 1; the k-th update of a belief
/// (counted from the initial one) draws from stream 2 + k, made when the update first draws.
/// So what an update draws depends only on the seed and the step it updates, not on how
/// many draws came before it: the planner's predictions along τ, whose number depends on the
/// human's score (a deferred window predicts none), leave the real episode unchanged, and a
/// prediction draws what the real update of the same step draws.
#[derive(Debug, Clone)]
pub(crate) struct Draws {
    seed: u64,
    rng: ChaCha8Rng,
    /// The stream the next draw starts, when the update under way has not drawn yet.
    pending: Option<u64>,
}

/// The initial belief's stream; update k draws from `FIRST_UPDATE_STREAM + k`.
const START_STREAM: u64 = 1;
const FIRST_UPDATE_STREAM: u64 = 2;

impl Draws {
    pub(crate) fn new(seed: u64) -> Self {
        Self {
            seed,
            rng: stream_of(seed, START_STREAM),
            pending: None,
        }
    }

    /// The initial belief's draws, from the start of its stream.
    pub(crate) fn start(&mut self) -> &mut ChaCha8Rng {
        self.pending = None;
        self.rng = stream_of(self.seed, START_STREAM);
        &mut self.rng
    }

    /// Readies the draws of the update of a belief that has had `updates` updates.
    pub(crate) fn begin_update(&mut self, updates: u64) {
        self.pending = Some(FIRST_UPDATE_STREAM.wrapping_add(updates));
    }

    fn rng(&mut self) -> &mut ChaCha8Rng {
        if let Some(stream) = self.pending.take() {
            self.rng = stream_of(self.seed, stream);
        }
        &mut self.rng
    }
}

fn stream_of(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

impl ParticleFilter {
    pub(crate) fn new(cfg: &ZonesConfig, draws: Draws) -> Self {
        Self {
            sigma_m: cfg.position_sigma_m,
            fnr: cfg.false_negative_rate,
            depth_tol_m: cfg.depth_tolerance_m,
            half_size_m: cfg.object_half_size_m,
            resample_ess: cfg.resample_ess_fraction,
            jitter_m: cfg.jitter_sigma_m,
            reseed_ess: cfg.reseed_ess_fraction,
            reseed_fraction: cfg.reseed_fraction,
            reseed_tries: cfg.reseed_tries,
            inject_fraction: cfg.inject_fraction,
            mode_cell_m: cfg.mode_cell_m,
            localize_radius_m: cfg.localize_radius_m,
            localize_mass: cfg.localize_mass,
            draws,
            cum: Vec::new(),
            tmp: Vec::new(),
            tmp_z: Vec::new(),
            anc: Vec::new(),
            histogram: CellHistogram::default(),
        }
    }

    /// Is point `p` visible in record `rec` (cone, range, depth image)?
    pub(crate) fn visible(&self, scene: &Scene, rec: &EvidenceRecord, p: V3) -> bool {
        visible(scene, rec, self.half_size_m, self.depth_tol_m, p)
    }

    /// `Move(p)`.
    /// An observed move to a pose the scene does not have (`execute` never reports one) is
    /// not applied: the belief stays at its pose.
    pub(crate) fn apply_move(&self, scene: &Scene, b: &mut ZonesBelief, p: usize) {
        if p < scene.n_poses() {
            b.pose = p;
        }
    }

    /// `Detect` with observation `obs` at the belief's pose.
    pub(crate) fn apply_detect(
        &mut self,
        scene: &Scene,
        b: &mut ZonesBelief,
        obs: &DetectObservation,
    ) {
        let mut seen: Vec<usize> = obs.seen.iter().map(|d| d.object).collect();
        seen.sort_unstable();
        seen.dedup();
        let rec = Arc::new(EvidenceRecord {
            pose: b.pose,
            cone: ConeKind::View,
            depth: obs.depth.clone(),
            seen,
        });
        b.push_evidence(rec.clone());
        for o in 0..b.n_objects() {
            if b.recovered[o] {
                continue;
            }
            match obs.seen.iter().find(|d| d.object == o) {
                Some(d) => self.positive(scene, b, o, d.position_m),
                None => self.negative(scene, b, o, &rec),
            }
        }
    }

    /// `Recover` with its outcome.
    pub(crate) fn apply_recover(
        &mut self,
        scene: &Scene,
        b: &mut ZonesBelief,
        recovered: Option<&RecoveredObject>,
    ) {
        match recovered {
            Some(r) => {
                let o = r.object;
                if o >= b.n_objects() {
                    return;
                }
                b.recovered[o] = true;
                b.cache.clear(o);
                let (zone, _, _) = scene.snap(r.position_m[0], r.position_m[1]);
                let range = o * b.n..(o + 1) * b.n;
                let w = 1.0 / b.n as f64;
                for i in range {
                    b.xs[i] = r.position_m[0];
                    b.ys[i] = r.position_m[1];
                    b.zs[i] = r.position_m[2];
                    b.weights[i] = w;
                    b.zones[i] = zone as u16;
                }
            }
            None => {
                let rec = Arc::new(EvidenceRecord {
                    pose: b.pose,
                    cone: ConeKind::Reach,
                    depth: None,
                    seen: Vec::new(),
                });
                b.push_evidence(rec.clone());
                for o in 0..b.n_objects() {
                    if !b.recovered[o] {
                        self.negative(scene, b, o, &rec);
                    }
                }
            }
        }
    }

    fn positive(&mut self, scene: &Scene, b: &mut ZonesBelief, o: usize, y: V3) {
        b.cache.clear(o);
        let n = b.n;
        let r = o * n..(o + 1) * n;
        let inv = 1.0 / (2.0 * self.sigma_m * self.sigma_m);
        let mut total = 0.0;
        for i in r.clone() {
            let d2 = (b.xs[i] - y[0]).powi(2) + (b.ys[i] - y[1]).powi(2);
            b.weights[i] *= gaussian_factor(-d2 * inv);
            total += b.weights[i];
        }
        let reset = if total > 1e-300 && total.is_finite() {
            let mut s2 = 0.0;
            for w in &mut b.weights[r.clone()] {
                *w /= total;
                s2 += *w * *w;
            }
            1.0 / s2 < self.reseed_ess * n as f64
        } else {
            true
        };
        if reset {
            // Sensor resetting: the particles come from the detection's likelihood.
            let w = 1.0 / n as f64;
            let mut hint = usize::MAX;
            for i in r {
                let dx: f64 = StandardNormal.sample(self.draws.rng());
                let dy: f64 = StandardNormal.sample(self.draws.rng());
                let (zone, x, yy) =
                    scene.snap_near(hint, y[0] + self.sigma_m * dx, y[1] + self.sigma_m * dy);
                hint = zone;
                b.xs[i] = x;
                b.ys[i] = yy;
                b.zs[i] = scene.object_center_z_m;
                b.zones[i] = zone as u16;
                b.weights[i] = w;
            }
        } else {
            self.maybe_resample(scene, b, o, false);
        }
    }

    fn negative(&mut self, scene: &Scene, b: &mut ZonesBelief, o: usize, rec: &EvidenceRecord) {
        let n = b.n;
        let mut total = 0.0;
        let mut changed = false;
        for i in o * n..(o + 1) * n {
            if visible_on(
                scene,
                rec,
                (self.half_size_m, self.depth_tol_m),
                [b.xs[i], b.ys[i], b.zs[i]],
                b.zones[i] as usize,
            ) {
                b.weights[i] *= self.fnr;
                changed = true;
            }
            total += b.weights[i];
        }
        if !changed {
            return;
        }
        b.cache.clear(o);
        for w in &mut b.weights[o * n..(o + 1) * n] {
            *w /= total;
        }
        self.maybe_resample(scene, b, o, true);
    }

    /// Resample when the ESS is low; after negative evidence, re-seed on depletion.
    fn maybe_resample(&mut self, scene: &Scene, b: &mut ZonesBelief, o: usize, negative: bool) {
        let n = b.n;
        let r = o * n..(o + 1) * n;
        let ess = 1.0 / b.weights[r.clone()].iter().map(|w| w * w).sum::<f64>();
        if ess >= self.resample_ess * n as f64 {
            return;
        }
        self.systematic(b, o);
        self.jitter(scene, b, o);
        if negative {
            let fraction = if ess < self.reseed_ess * n as f64 {
                self.reseed_fraction
            } else {
                self.inject_fraction
            };
            self.reseed(scene, b, o, fraction);
        }
    }

    fn systematic(&mut self, b: &mut ZonesBelief, o: usize) {
        let n = b.n;
        let base = o * n;
        self.cum.clear();
        let mut acc = 0.0;
        for &w in &b.weights[base..base + n] {
            acc += w;
            self.cum.push(acc);
        }
        let step = acc / n as f64;
        let mut pointer = self.draws.rng().random::<f64>() * step;
        let mut j = 0;
        self.anc.clear();
        for _ in 0..n {
            while j < n - 1 && self.cum[j] < pointer {
                j += 1;
            }
            self.anc.push(j);
            pointer += step;
        }
        for arr in [&mut b.xs, &mut b.ys, &mut b.zs] {
            self.tmp.clear();
            self.tmp.extend(self.anc.iter().map(|&a| arr[base + a]));
            arr[base..base + n].copy_from_slice(&self.tmp);
        }
        self.tmp_z.clear();
        self.tmp_z
            .extend(self.anc.iter().map(|&a| b.zones[base + a]));
        b.zones[base..base + n].copy_from_slice(&self.tmp_z);
        let w = 1.0 / n as f64;
        b.weights[base..base + n].fill(w);
    }

    fn jitter(&mut self, scene: &Scene, b: &mut ZonesBelief, o: usize) {
        if self.jitter_m <= 0.0 {
            return;
        }
        for i in o * b.n..(o + 1) * b.n {
            let dx: f64 = StandardNormal.sample(self.draws.rng());
            let dy: f64 = StandardNormal.sample(self.draws.rng());
            let (x, y) = scene.clamp_to(
                b.zones[i] as usize,
                b.xs[i] + self.jitter_m * dx,
                b.ys[i] + self.jitter_m * dy,
            );
            b.xs[i] = x;
            b.ys[i] = y;
        }
    }

    /// Re-seeds `fraction · n` evenly spaced particles of object `o` (see the module docs).
    fn reseed(&mut self, scene: &Scene, b: &mut ZonesBelief, o: usize, fraction: f64) {
        let n = b.n;
        let k = (fraction * n as f64).round() as usize;
        if k == 0 {
            return;
        }
        let records: Vec<&EvidenceRecord> = b
            .history
            .iter()
            .filter(|r| r.seen.binary_search(&o).is_err())
            .map(|r| r.as_ref())
            .collect();
        for j in 0..k {
            let i = o * n + ((j as f64 + 0.5) * n as f64 / k as f64) as usize;
            let mut best = (usize::MAX, 0, 0.0, 0.0);
            for _ in 0..self.reseed_tries {
                let (zone, x, y) = scene.sample_uniform(self.draws.rng());
                let p = [x, y, scene.object_center_z_m];
                let mut count = 0;
                for rec in &records {
                    if visible_on(scene, rec, (self.half_size_m, self.depth_tol_m), p, zone) {
                        count += 1;
                        if count >= best.0 {
                            break;
                        }
                    }
                }
                if count < best.0 {
                    best = (count, zone, x, y);
                    if count == 0 {
                        break;
                    }
                }
            }
            b.xs[i] = best.2;
            b.ys[i] = best.3;
            b.zs[i] = scene.object_center_z_m;
            b.zones[i] = best.1 as u16;
        }
    }

    /// The mode estimate of object `o` (see [`ObjectEstimate`]).
    pub(crate) fn estimate(&mut self, scene: &Scene, b: &ZonesBelief, o: usize) -> ObjectEstimate {
        if let Some(e) = b.cache.estimates[o].get() {
            return e;
        }
        let e = self.compute_estimate(scene, b, o);
        b.cache.estimates[o].set(Some(e));
        e
    }

    fn compute_estimate(&mut self, scene: &Scene, b: &ZonesBelief, o: usize) -> ObjectEstimate {
        let p = b.particles(o);
        let c = self.mode_cell_m;
        self.histogram.build(p.xs, p.ys, c, p.weights);
        let (bx, by) = self.histogram.heaviest_cell().unwrap_or((0, 0));
        let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
        let mut heaviest = (0usize, -1.0f64);
        // The 3 × 3 cells around the heaviest, in (x, y) order, each cell's particles in
        // index order.
        for kx in bx.saturating_sub(1)..=bx.saturating_add(1) {
            for ky in by.saturating_sub(1)..=by.saturating_add(1) {
                for i in self.histogram.particles_in((kx, ky)) {
                    let w = p.weights[i];
                    sx += w * p.xs[i];
                    sy += w * p.ys[i];
                    sw += w;
                    if w > heaviest.1 {
                        heaviest = (i, w);
                    }
                }
            }
        }
        let zone = p.zones[heaviest.0] as usize;
        let (mx, my) = if sw > 0.0 {
            scene.clamp_to(zone, sx / sw, sy / sw)
        } else {
            (p.xs[heaviest.0], p.ys[heaviest.0])
        };
        let r2 = self.localize_radius_m * self.localize_radius_m;
        let mass_near: f64 = (0..p.xs.len())
            .filter(|&i| (p.xs[i] - mx).powi(2) + (p.ys[i] - my).powi(2) <= r2)
            .map(|i| p.weights[i])
            .sum();
        ObjectEstimate {
            mode_m: [mx, my, p.zs[heaviest.0]],
            zone,
            mass_near,
            localized: mass_near >= self.localize_mass,
        }
    }
}

/// Below this exponent `exp` is 0 in every rounding (e^-750 is about 1.8e-326, far under
/// half the least subnormal), so it is not called: libm reaches such results through its
/// underflow path, which sets `errno`, and most particles of a detection are that far.
const EXP_ZERO_BELOW: f64 = -750.0;

/// `exponent.exp()`, bit for bit, without libm's underflow path.
#[inline]
fn gaussian_factor(exponent: f64) -> f64 {
    if exponent < EXP_ZERO_BELOW {
        0.0
    } else {
        exponent.exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::zones::observation::Detection;

    /// The shortcut answers as `exp` does, bit for bit, on both sides of its cut and on the
    /// special values; and the cut is where `exp` is already 0.
    #[test]
    fn gaussian_factor_is_exp_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let specials = [
            0.0,
            -0.0,
            -1.0,
            -700.0,
            -708.4,
            -745.1,
            -745.2,
            EXP_ZERO_BELOW,
            EXP_ZERO_BELOW - f64::EPSILON * 750.0,
            -1e4,
            -1e300,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let random = (0..100_000).map(|_| -rng.random::<f64>() * 2000.0);
        for x in specials.into_iter().chain(random) {
            assert_eq!(gaussian_factor(x).to_bits(), x.exp().to_bits(), "exp({x})");
        }
        assert_eq!(EXP_ZERO_BELOW.exp(), 0.0);
        // exp is 0 from about -745.13 on: the cut leaves a margin of about 4.9.
        assert!((-745.2f64).exp() == 0.0 && (-745.0f64).exp() > 0.0);
    }

    /// Every estimate and zone mass the cache hands out equals one computed afresh from the
    /// particles, through detections, negative evidence, resampling, re-seeding and recoveries.
    #[test]
    fn cached_estimates_and_masses_match_fresh_ones() {
        let cfg = ZonesConfig::default();
        let scene = Scene::new(&cfg).unwrap();
        let mut filter = ParticleFilter::new(&cfg, Draws::new(3));
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut b = ZonesBelief::uniform(&scene, cfg.n_objects, cfg.particles_per_object, &mut rng);
        let mut checked = 0;
        for step in 0..60 {
            let pose = step % scene.n_poses();
            filter.apply_move(&scene, &mut b, pose);
            let seen = if step % 7 == 3 {
                let (_, x, y) = scene.sample_uniform(&mut rng);
                vec![Detection {
                    object: step % cfg.n_objects,
                    position_m: [x, y, scene.object_center_z_m],
                }]
            } else {
                Vec::new()
            };
            filter.apply_detect(&scene, &mut b, &DetectObservation { seen, depth: None });
            if step % 11 == 10 {
                filter.apply_recover(&scene, &mut b, None);
            }
            for o in b.unrecovered().collect::<Vec<_>>() {
                let cached = filter.estimate(&scene, &b, o);
                assert_eq!(
                    cached,
                    filter.compute_estimate(&scene, &b, o),
                    "step {step}, O{o}"
                );
                checked += 1;
            }
            for o in 0..cfg.n_objects {
                assert_eq!(
                    b.zone_masses(o),
                    fresh_zone_masses(&b, o),
                    "step {step}, O{o}"
                );
            }
        }
        assert_eq!(checked, 60 * cfg.n_objects);
        // A recovery moves every particle of one object: its cached masses must go.
        let before = b.zone_masses(1);
        let (zone, x, y) = std::iter::repeat_with(|| scene.sample_uniform(&mut rng))
            .find(|&(zone, _, _)| before[zone] < 0.5)
            .unwrap();
        let recovered = RecoveredObject {
            object: 1,
            position_m: [x, y, scene.object_center_z_m],
        };
        filter.apply_recover(&scene, &mut b, Some(&recovered));
        let after = b.zone_masses(1);
        assert_eq!(after, fresh_zone_masses(&b, 1));
        assert_eq!(after[zone], 1.0);
    }

    /// Zone masses summed afresh from the particles, as the uncached code did.
    fn fresh_zone_masses(b: &ZonesBelief, o: usize) -> Vec<f64> {
        let mut m = vec![0.0; b.n_zones];
        let p = b.particles(o);
        for (w, &z) in p.weights.iter().zip(p.zones) {
            m[z as usize] += w;
        }
        let s: f64 = m.iter().sum();
        m.iter().map(|x| x / s).collect()
    }
}
