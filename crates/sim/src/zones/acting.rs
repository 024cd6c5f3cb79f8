//! The acting plan under the maximum-likelihood determinization, its predictions, and the
//! test for a violated prediction.
//!
//! # Determinization
//! Every unrecovered object is taken to be at its **mode** (see
//! [`ObjectEstimate`]: the heaviest cell of a
//! `mode_cell_m` histogram of its particles, refined by a weighted mean over the cell and
//! its neighbours). An object is **localized** when at least `localize_mass` of its
//! particle mass lies within `localize_radius_m` of the mode.
//!
//! # The plan
//! 1. Localized objects, grouped by pose: `Move` to the object's *reach pose* (the
//!    candidate pose whose reach cone holds the mode closest to its axis), then `Recover`.
//! 2. The others are searched greedily. Each particle of an unlocalized object is listed
//!    with the candidate poses whose view cone (in range; occlusion ignored) contains it, and
//!    each pose scores the particle mass it covers — the expected number of objects a
//!    `Detect` there finds. Repeatedly: take the best pose, plan `Move` (unless already
//!    there) and `Detect`; every object whose mode that pose sees is predicted found, and
//!    gets `Move` to its reach pose and `Recover`; the covered particles are struck off and
//!    the scores updated incrementally. Stop when every object is predicted found or no
//!    pose covers any remaining mass.
//!
//! The plan is empty only when every object is recovered. It costs one pass over the
//! particles and poses (culled to the tables in view range; an object whose particles have
//! not moved since the last plan keeps that plan's tests, `SeenFrom`) plus a greedy loop
//! over poses.
//!
//! # Predictions and violations
//! - `Move(p)` predicts `Moved { pose: p }`.
//! - `Detect` predicts seeing exactly the unrecovered objects whose mode is in the view cone
//!   of the current pose (occlusion ignored), each at its mode, with no depth image.
//! - `Recover` predicts success on the object whose mode is closest to the gripper among
//!   those in the reach cone, failure when none is.
//!
//! An actual observation violates the prediction when the set of seen objects differs, when
//! a seen object is more than `violation_distance_m` from its predicted position, when
//! `Recover`'s success differs or it removed a different object, or when the kinds differ.

use crate::zones::belief::{ObjectEstimate, ParticleView, ZonesBelief};
use crate::zones::observation::{
    DetectObservation, Detection, RecoveredObject, ZonesAction, ZonesObservation,
};
use crate::zones::particles::ParticleFilter;
use crate::zones::scene::{Scene, V3, norm, sub};

/// Scratch buffers for planning, reused across calls, and per object the view poses of its
/// particles as the last plan found them. A planner belongs to one scene (its domain's).
#[derive(Debug, Clone, Default)]
pub(crate) struct Planner {
    alive: Vec<f64>,
    vis_start: Vec<u32>,
    vis_poses: Vec<u16>,
    by_pose_start: Vec<u32>,
    by_pose: Vec<u32>,
    scores: Vec<f64>,
    pub(super) seen_from: Vec<SeenFrom>,
}

/// One object's particle positions as a plan last saw them, and per particle the candidate
/// poses whose view cone holds it. Negative evidence changes weights, not positions, so
/// about half the objects a plan searches for have the positions of the plan before (56%
/// in `zones_episodes 5 5 100`), and their cone tests are not redone.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct SeenFrom {
    xs: Vec<f64>,
    ys: Vec<f64>,
    zs: Vec<f64>,
    zones: Vec<u16>,
    /// Particle i's poses are `poses[starts[i]..starts[i + 1]]`, in its table's batch order.
    starts: Vec<u32>,
    poses: Vec<u16>,
    /// The reverse lists: the particles pose k sees are `seen[seen_starts[k]..seen_starts[k
    /// + 1]]`, ascending.
    seen_starts: Vec<u32>,
    seen: Vec<u32>,
}

impl SeenFrom {
    /// The lists of `ps`, made afresh (for tests).
    #[cfg(test)]
    pub(super) fn of(scene: &Scene, ps: &ParticleView<'_>) -> Self {
        let mut lists = Self::default();
        lists.rebuild(scene, ps);
        lists
    }

    /// True when the reverse lists are the pose lists inverted: pose k sees exactly the
    /// particles whose lists hold k, in ascending order (for tests).
    #[cfg(test)]
    pub(super) fn reverse_lists_invert_pose_lists(&self, n_poses: usize) -> bool {
        let mut inverted = vec![Vec::new(); n_poses];
        for i in 0..self.xs.len() {
            for &k in &self.poses[self.starts[i] as usize..self.starts[i + 1] as usize] {
                inverted[k as usize].push(i as u32);
            }
        }
        self.seen_starts.len() == n_poses + 1
            && (0..n_poses).all(|k| self.seen_by(k) == inverted[k].as_slice())
    }

    /// True when `ps` holds the very positions (bit for bit) and tables seen last.
    pub(super) fn holds(&self, ps: &ParticleView<'_>) -> bool {
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
        };
        same(&self.xs, ps.xs)
            && same(&self.ys, ps.ys)
            && same(&self.zs, ps.zs)
            && self.zones == ps.zones
    }

    /// Tests every particle of `ps` against its table's view cones.
    fn rebuild(&mut self, scene: &Scene, ps: &ParticleView<'_>) {
        self.xs.clear();
        self.xs.extend_from_slice(ps.xs);
        self.ys.clear();
        self.ys.extend_from_slice(ps.ys);
        self.zs.clear();
        self.zs.extend_from_slice(ps.zs);
        self.zones.clear();
        self.zones.extend_from_slice(ps.zones);
        self.starts.clear();
        self.poses.clear();
        for i in 0..ps.xs.len() {
            self.starts.push(self.poses.len() as u32);
            let point = [ps.xs[i], ps.ys[i], ps.zs[i]];
            scene
                .view_batch_of_table(ps.zones[i] as usize)
                .for_each_inside(&scene.view, point, |k| self.poses.push(k));
        }
        self.starts.push(self.poses.len() as u32);
        let n_poses = scene.n_poses();
        self.seen_starts.clear();
        self.seen_starts.resize(n_poses + 1, 0);
        for &k in &self.poses {
            self.seen_starts[k as usize + 1] += 1;
        }
        for k in 0..n_poses {
            self.seen_starts[k + 1] += self.seen_starts[k];
        }
        // Filled from the back, each list's end counting down to its start: then entry k + 1
        // holds where list k starts, and one shift puts every start in its place.
        self.seen.clear();
        self.seen.resize(self.poses.len(), 0);
        for i in (0..ps.xs.len()).rev() {
            for &k in &self.poses[self.starts[i] as usize..self.starts[i + 1] as usize] {
                let end = &mut self.seen_starts[k as usize + 1];
                *end -= 1;
                self.seen[*end as usize] = i as u32;
            }
        }
        self.seen_starts.remove(0);
        self.seen_starts.push(self.seen.len() as u32);
    }

    /// The particles pose `k` sees, ascending.
    fn seen_by(&self, k: usize) -> &[u32] {
        &self.seen[self.seen_starts[k] as usize..self.seen_starts[k + 1] as usize]
    }
}

/// The candidate pose whose reach cone holds `p` closest to its axis; if none holds it, the
/// table pose pointing closest to it (a `Recover` there will fail and teach the filter).
pub(crate) fn reach_pose(scene: &Scene, p: V3) -> usize {
    let mut best = (usize::MAX, f64::INFINITY);
    let mut fallback = (0, f64::NEG_INFINITY);
    for (k, pose) in scene.poses.iter().enumerate() {
        if let Some(cp) = scene.reach.project(pose, p) {
            let r = cp.u * cp.u + cp.v * cp.v;
            if r < best.1 {
                best = (k, r);
            }
        } else if pose.table.is_some() {
            let q = sub(p, pose.position_m);
            let c = crate::zones::scene::dot(q, pose.forward) / norm(q);
            if c > fallback.1 {
                fallback = (k, c);
            }
        }
    }
    if best.0 == usize::MAX {
        fallback.0
    } else {
        best.0
    }
}

/// Appends `Move(p)` unless the sensor is already at `p`.
fn go(plan: &mut Vec<ZonesAction>, cur: &mut usize, p: usize) {
    if *cur != p {
        plan.push(ZonesAction::Move(p));
        *cur = p;
    }
}

impl Planner {
    /// The acting plan from `b` (see the module docs).
    pub(crate) fn plan(
        &mut self,
        scene: &Scene,
        filter: &mut ParticleFilter,
        b: &ZonesBelief,
    ) -> Vec<ZonesAction> {
        let unrecovered: Vec<usize> = b.unrecovered().collect();
        if unrecovered.is_empty() {
            return Vec::new();
        }
        let estimates: Vec<(usize, ObjectEstimate)> = unrecovered
            .iter()
            .map(|&o| (o, filter.estimate(scene, b, o)))
            .collect();
        let mut plan = Vec::new();
        let mut cur = b.pose();

        // 1. Recover the localized objects, grouped by reach pose.
        let mut localized: Vec<(usize, usize)> = estimates
            .iter()
            .filter(|(_, e)| e.localized)
            .map(|(o, e)| (reach_pose(scene, e.mode_m), *o))
            .collect();
        localized.sort_unstable();
        for &(p, _) in &localized {
            go(&mut plan, &mut cur, p);
            plan.push(ZonesAction::Recover);
        }

        // 2. Greedy search for the others.
        let search: Vec<(usize, ObjectEstimate)> = estimates
            .iter()
            .filter(|(_, e)| !e.localized)
            .copied()
            .collect();
        if search.is_empty() {
            return plan;
        }
        let n_poses = scene.n_poses();
        self.alive.clear();
        self.vis_start.clear();
        self.vis_poses.clear();
        if self.seen_from.len() < b.n_objects() {
            self.seen_from.resize_with(b.n_objects(), SeenFrom::default);
        }
        for &(o, _) in &search {
            let ps = b.particles(o);
            let seen_from = &mut self.seen_from[o];
            if !seen_from.holds(&ps) {
                seen_from.rebuild(scene, &ps);
            }
            // Copied into flat lists: the strike-off below walks particles across objects,
            // and reading each object's lists there instead planned 5% slower
            // (`zones_episodes 5 5 100` and `5 10 100`).
            let base = self.vis_poses.len() as u32;
            self.vis_start
                .extend(seen_from.starts[..ps.xs.len()].iter().map(|&s| base + s));
            self.alive.extend_from_slice(ps.weights);
            self.vis_poses.extend_from_slice(&seen_from.poses);
        }
        self.vis_start.push(self.vis_poses.len() as u32);
        // The reverse lists, per pose the particles it sees (ascending), from the objects'
        // own; and each pose's score, the mass it sees, summed in the same order. Summing
        // pose by pose keeps each sum in a register: adding every particle's weight to its
        // poses' scores in turn chained each addition through memory.
        self.by_pose_start.clear();
        self.by_pose_start.push(0);
        self.by_pose.clear();
        self.by_pose.reserve(self.vis_poses.len());
        for k in 0..n_poses {
            let mut offset = 0u32;
            for &(o, _) in &search {
                let seen_from = &self.seen_from[o];
                self.by_pose
                    .extend(seen_from.seen_by(k).iter().map(|&local| offset + local));
                offset += seen_from.xs.len() as u32;
            }
            self.by_pose_start.push(self.by_pose.len() as u32);
        }
        self.scores.clear();
        self.scores.extend(self.by_pose_start.windows(2).map(|w| {
            let seen = &self.by_pose[w[0] as usize..w[1] as usize];
            seen.iter()
                .fold(0.0, |score, &i| score + self.alive[i as usize])
        }));
        let mut found = vec![false; search.len()];
        for _ in 0..n_poses {
            if found.iter().all(|&f| f) {
                break;
            }
            // Best pose; ties go to the current pose, then to the lowest index.
            let mut best = (cur, self.scores[cur]);
            for (k, &s) in self.scores.iter().enumerate() {
                if s > best.1 + 1e-12 {
                    best = (k, s);
                }
            }
            if best.1 <= 1e-9 {
                break;
            }
            let p = best.0;
            go(&mut plan, &mut cur, p);
            plan.push(ZonesAction::Detect);
            let pose = &scene.poses[p];
            for (s, (_, e)) in search.iter().enumerate() {
                if !found[s] && scene.view.contains(pose, e.mode_m) {
                    found[s] = true;
                    go(&mut plan, &mut cur, reach_pose(scene, e.mode_m));
                    plan.push(ZonesAction::Recover);
                }
            }
            // Strike off the particles this Detect covers.
            for &i in
                &self.by_pose[self.by_pose_start[p] as usize..self.by_pose_start[p + 1] as usize]
            {
                let i = i as usize;
                let w = self.alive[i];
                if w == 0.0 {
                    continue;
                }
                for &q in
                    &self.vis_poses[self.vis_start[i] as usize..self.vis_start[i + 1] as usize]
                {
                    self.scores[q as usize] -= w;
                }
                self.alive[i] = 0.0;
            }
            self.scores[p] = 0.0;
        }
        if plan.is_empty() {
            // Nothing coverable (cannot happen with a covering pose set): look towards the
            // first object's mode anyway.
            let p = reach_pose(scene, search[0].1.mode_m);
            go(&mut plan, &mut cur, p);
            plan.push(ZonesAction::Detect);
        }
        plan
    }
}

/// The maximum-likelihood observation of `action` from `b`.
pub(crate) fn predict(
    scene: &Scene,
    filter: &mut ParticleFilter,
    b: &ZonesBelief,
    action: &ZonesAction,
) -> ZonesObservation {
    match *action {
        ZonesAction::Move(p) => ZonesObservation::Moved { pose: p },
        ZonesAction::Detect => {
            let pose = &scene.poses[b.pose().min(scene.n_poses() - 1)];
            let seen = b
                .unrecovered()
                .collect::<Vec<_>>()
                .into_iter()
                .filter_map(|o| {
                    let e = filter.estimate(scene, b, o);
                    scene.view.contains(pose, e.mode_m).then_some(Detection {
                        object: o,
                        position_m: e.mode_m,
                    })
                })
                .collect();
            ZonesObservation::Detect(DetectObservation { seen, depth: None })
        }
        ZonesAction::Recover => {
            let pose = &scene.poses[b.pose().min(scene.n_poses() - 1)];
            let mut best: Option<(f64, RecoveredObject)> = None;
            for o in b.unrecovered().collect::<Vec<_>>() {
                let e = filter.estimate(scene, b, o);
                if let Some(cp) = scene.reach.project(pose, e.mode_m)
                    && best.is_none_or(|(d, _)| cp.dist_m < d)
                {
                    best = Some((
                        cp.dist_m,
                        RecoveredObject {
                            object: o,
                            position_m: e.mode_m,
                        },
                    ));
                }
            }
            ZonesObservation::Recover {
                recovered: best.map(|(_, r)| r),
            }
        }
    }
}

/// True when `actual` violates `predicted` (see the module docs).
pub(crate) fn violates(
    predicted: &ZonesObservation,
    actual: &ZonesObservation,
    violation_distance_m: f64,
) -> bool {
    match (predicted, actual) {
        (ZonesObservation::Moved { pose: a }, ZonesObservation::Moved { pose: b }) => a != b,
        (ZonesObservation::Detect(p), ZonesObservation::Detect(a)) => {
            if p.seen.len() != a.seen.len() {
                return true;
            }
            p.seen.iter().any(|d| {
                a.seen
                    .iter()
                    .find(|x| x.object == d.object)
                    .is_none_or(|x| norm(sub(x.position_m, d.position_m)) > violation_distance_m)
            })
        }
        (
            ZonesObservation::Recover { recovered: p },
            ZonesObservation::Recover { recovered: a },
        ) => match (p, a) {
            (None, None) => false,
            (Some(p), Some(a)) => p.object != a.object,
            _ => true,
        },
        _ => true,
    }
}
