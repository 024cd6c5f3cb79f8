//! The static scene both sides know: the tables (zones), the candidate sensor poses and the
//! two cones. The agent knows this map; it does not know where the objects are.
//!
//! # Table layout
//! Table k (zone `Z{k+1}`) sits at angle θ_k = 2πk/N on a ring of radius R around the robot's
//! base at the origin. Its top is a `table_width_m` × `table_depth_m` rectangle at height
//! `table_height_m`, the width running along the ring (tangential axis t = (−sin θ, cos θ)),
//! the depth towards the robot (radial axis r = (cos θ, sin θ)). With g = `table_gap_m`,
//! R = max(`min_ring_radius_m`, depth/2 + (width/2 + g/2) / tan(π/N)) for N ≥ 3: the
//! second term puts each inner corner g/2 · cos(π/N) from the bisector between neighbouring
//! tables, so neighbours' inner corners (their nearest points) are g · cos(π/N) apart, not g
//! (0.243 m for N = 5, 0.285 m for N = 10 with g = 0.3 m); more when `min_ring_radius_m`
//! is the larger. For N = 2, R = max(`min_ring_radius_m`, depth/2 + g/2): the two tables
//! face each other across the robot, their near edges at least g apart.
//!
//! With the defaults (0.6 m × 0.4 m tables, gap 0.3 m, minimum radius 1 m) R is 1.0 m for
//! N = 5 (the minimum radius; neighbours 0.455 m apart) and 1.585 m for N = 10 (0.285 m).

use crate::zones::ZonesError;
use crate::zones::cone_batch::ConeBatch;
use crate::zones::config::ZonesConfig;
use crate::zones::poses::{self, SensorPose};
use rand::RngExt;
use serde::Serialize;

pub(crate) type V3 = [f64; 3];

#[inline]
pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub(crate) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
pub(crate) fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub(crate) fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline]
pub(crate) fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
#[inline]
pub(crate) fn normalize(a: V3) -> V3 {
    scale(a, 1.0 / norm(a))
}

/// One table: a zone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table {
    /// Centre of the top surface, metres.
    pub top_center_m: V3,
    /// Rotation about z, radians: the table's local x axis is the radial direction.
    pub yaw_rad: f64,
    /// Half the extent along the ring (tangential), metres.
    pub half_width_m: f64,
    /// Half the extent towards the robot (radial), metres.
    pub half_depth_m: f64,
    /// Thickness of the top slab, metres (the slab spans `top − thickness .. top`).
    pub thickness_m: f64,
}

impl Table {
    /// The radial unit vector (x, y) pointing away from the robot.
    pub fn radial(&self) -> [f64; 2] {
        [self.yaw_rad.cos(), self.yaw_rad.sin()]
    }

    /// The tangential unit vector (x, y), counter-clockwise along the ring.
    pub fn tangential(&self) -> [f64; 2] {
        [-self.yaw_rad.sin(), self.yaw_rad.cos()]
    }

    /// World (x, y) to table coordinates (tangential u, radial v) about the top centre.
    pub fn to_local(&self, x: f64, y: f64) -> (f64, f64) {
        TableFrame::of(self).to_local(x, y)
    }

    /// Table coordinates (u, v) to world (x, y).
    pub fn to_world(&self, u: f64, v: f64) -> (f64, f64) {
        TableFrame::of(self).to_world(u, v)
    }

    /// Height of the top surface, metres.
    pub fn top_z_m(&self) -> f64 {
        self.top_center_m[2]
    }

    /// The four corners of the top surface, counter-clockwise, metres.
    pub fn corners_m(&self) -> [V3; 4] {
        let (w, d, z) = (self.half_width_m, self.half_depth_m, self.top_z_m());
        [(-w, -d), (w, -d), (w, d), (-w, d)].map(|(u, v)| {
            let (x, y) = self.to_world(u, v);
            [x, y, z]
        })
    }
}

/// A table's frame in the ground plane, its sines and cosines computed once: snapping and
/// clamping particles (every resampling) would otherwise recompute them per table per call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TableFrame {
    center: [f64; 2],
    tangential: [f64; 2],
    radial: [f64; 2],
}

impl TableFrame {
    pub(crate) fn of(t: &Table) -> Self {
        Self {
            center: [t.top_center_m[0], t.top_center_m[1]],
            tangential: t.tangential(),
            radial: t.radial(),
        }
    }

    /// World (x, y) to table coordinates (tangential u, radial v) about the top centre.
    #[inline]
    pub(crate) fn to_local(self, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - self.center[0], y - self.center[1]);
        let (t, r) = (self.tangential, self.radial);
        (dx * t[0] + dy * t[1], dx * r[0] + dy * r[1])
    }

    /// Table coordinates (u, v) to world (x, y).
    #[inline]
    pub(crate) fn to_world(self, u: f64, v: f64) -> (f64, f64) {
        let (t, r) = (self.tangential, self.radial);
        (
            self.center[0] + u * t[0] + v * r[0],
            self.center[1] + u * t[1] + v * r[1],
        )
    }
}

/// A cone with its apex at a sensor pose: the visibility cone or the reachability cone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cone {
    /// Half-angle, radians.
    pub half_angle_rad: f64,
    /// Range from the apex, metres.
    pub range_m: f64,
    #[serde(skip)]
    tan_half: f64,
}

/// Where a point falls in a cone: normalized image coordinates (u, v), with u² + v² ≤ 1
/// inside, and the distance from the apex.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConePoint {
    /// Along the pose's `right` axis, 1 at the cone's edge.
    pub u: f64,
    /// Along the pose's `up` axis, 1 at the cone's edge.
    pub v: f64,
    /// Distance from the apex, metres.
    pub dist_m: f64,
}

impl Cone {
    /// A cone of half-angle `half_angle_deg` degrees and range `range_m` metres.
    pub fn new(half_angle_deg: f64, range_m: f64) -> Self {
        let half_angle_rad = half_angle_deg.to_radians();
        Self {
            half_angle_rad,
            range_m,
            tan_half: half_angle_rad.tan(),
        }
    }

    /// tan(half-angle).
    pub fn tan_half(&self) -> f64 {
        self.tan_half
    }

    /// Projects `p` into the cone of `pose`: `Some` iff p is inside the cone (angle from the
    /// forward axis ≤ half-angle) and within range.
    #[inline]
    pub fn project(&self, pose: &SensorPose, p: V3) -> Option<ConePoint> {
        // Written so that a NaN coordinate fails every test: such a point is in no cone.
        let q = sub(p, pose.position_m);
        let z = dot(q, pose.forward);
        if z.is_nan() || z <= 0.0 {
            return None;
        }
        let d2 = dot(q, q);
        if d2.is_nan() || d2 > self.range_m * self.range_m {
            return None;
        }
        let s = 1.0 / (z * self.tan_half);
        let u = dot(q, pose.right) * s;
        let v = dot(q, pose.up) * s;
        let r2 = u * u + v * v;
        if r2.is_nan() || r2 > 1.0 {
            return None;
        }
        Some(ConePoint {
            u,
            v,
            dist_m: d2.sqrt(),
        })
    }

    /// Whether some point of the ball of `radius` around `center` may be inside the cone of
    /// `pose` and within range (false only when none is).
    fn may_meet_ball(&self, pose: &SensorPose, center: V3, radius: f64) -> bool {
        let q = sub(center, pose.position_m);
        let d = norm(q);
        if d - radius > self.range_m {
            return false;
        }
        if d <= radius {
            return true;
        }
        let angle = (dot(q, pose.forward) / d).clamp(-1.0, 1.0).acos();
        angle <= self.half_angle_rad + (radius / d).asin()
    }

    /// True when `p` is inside the cone of `pose` and within range.
    #[inline]
    pub fn contains(&self, pose: &SensorPose, p: V3) -> bool {
        self.project(pose, p).is_some()
    }

    /// The unit direction of image point (u, v) of `pose`.
    pub fn direction(&self, pose: &SensorPose, u: f64, v: f64) -> V3 {
        let d = add(
            pose.forward,
            add(
                scale(pose.right, u * self.tan_half),
                scale(pose.up, v * self.tan_half),
            ),
        );
        normalize(d)
    }
}

/// The static scene: tables, candidate poses and cones.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scene {
    /// The tables, zone k = table k.
    pub tables: Vec<Table>,
    /// Ring radius R (robot base to table centres), metres.
    pub ring_radius_m: f64,
    /// Half the edge of the cube objects, metres.
    pub object_half_size_m: f64,
    /// Height of a resting object's centre, metres (table top + half size).
    pub object_center_z_m: f64,
    /// Half extents (tangential, radial) of the region where an object's centre can be on
    /// a table top: the top inset by the half size, metres. Particles live here.
    pub support_half_m: [f64; 2],
    /// The candidate sensor poses; index 0 is home. See [`poses`].
    pub poses: Vec<SensorPose>,
    /// The visibility cone.
    pub view: Cone,
    /// The reachability cone.
    pub reach: Cone,
    /// Per table, the poses whose view cone could reach some of it (a range test), as one
    /// batch of cones, in pose order.
    #[serde(skip)]
    table_view_batches: Vec<ConeBatch>,
    /// Per cone (view, then reach), pose and table: whether the cone at the pose can reach
    /// some of the table (the same range test).
    #[serde(skip)]
    cone_tables: Vec<bool>,
    /// Per table, its frame (from `tables`).
    #[serde(skip)]
    frames: Vec<TableFrame>,
    /// No point lies in two tables' support regions.
    #[serde(skip)]
    disjoint_supports: bool,
}

impl Scene {
    /// The scene of a validated config; errors when the candidate poses' cones leave part of
    /// a table top uncovered (then some objects could never be found or recovered).
    pub fn new(cfg: &ZonesConfig) -> Result<Self, ZonesError> {
        cfg.validate()?;
        let n = cfg.n_zones;
        let (hw, hd) = (cfg.table_width_m / 2.0, cfg.table_depth_m / 2.0);
        let half_angle = std::f64::consts::PI / n as f64;
        let tangent_radius = if n > 2 {
            hd + (hw + cfg.table_gap_m / 2.0) / half_angle.tan()
        } else {
            hd + cfg.table_gap_m / 2.0
        };
        let ring_radius_m = cfg.min_ring_radius_m.max(tangent_radius);
        let tables: Vec<Table> = (0..n)
            .map(|k| {
                let yaw = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                Table {
                    top_center_m: [
                        ring_radius_m * yaw.cos(),
                        ring_radius_m * yaw.sin(),
                        cfg.table_height_m,
                    ],
                    yaw_rad: yaw,
                    half_width_m: hw,
                    half_depth_m: hd,
                    thickness_m: cfg.table_thickness_m,
                }
            })
            .collect();
        let h = cfg.object_half_size_m;
        let support_half_m = [hw - h, hd - h];
        let view = Cone::new(cfg.view_half_angle_deg, cfg.view_range_m);
        let reach = Cone::new(cfg.reach_half_angle_deg, cfg.reach_range_m);
        let object_center_z_m = cfg.table_height_m + h;
        let poses = poses::candidate_poses(cfg, &tables, support_half_m, object_center_z_m);
        // Every table point fits in a ball of this radius around the table's top centre.
        let radius = (hw * hw + hd * hd).sqrt() + h;
        let mut cone_tables = Vec::with_capacity(2 * poses.len() * tables.len());
        for cone in [&view, &reach] {
            for pose in &poses {
                cone_tables.extend(
                    tables
                        .iter()
                        .map(|t| cone.may_meet_ball(pose, t.top_center_m, radius)),
                );
            }
        }
        let n_tables = tables.len();
        let table_view_poses: Vec<Vec<u16>> = (0..n_tables)
            .map(|t| {
                (0..poses.len())
                    .filter(|&k| cone_tables[k * n_tables + t])
                    .map(|k| k as u16)
                    .collect()
            })
            .collect();
        let table_view_batches = table_view_poses
            .iter()
            .map(|which| ConeBatch::new(&poses, which))
            .collect();
        let frames: Vec<TableFrame> = tables.iter().map(TableFrame::of).collect();
        // Disjoint when the circles around the support regions are: a sufficient test.
        let support_radius = (support_half_m[0].powi(2) + support_half_m[1].powi(2)).sqrt();
        let disjoint_supports = frames.iter().enumerate().all(|(i, a)| {
            frames[i + 1..].iter().all(|b| {
                let (dx, dy) = (a.center[0] - b.center[0], a.center[1] - b.center[1]);
                (dx * dx + dy * dy).sqrt() > 2.0 * support_radius
            })
        });
        let scene = Self {
            tables,
            ring_radius_m,
            object_half_size_m: h,
            object_center_z_m,
            support_half_m,
            poses,
            view,
            reach,
            table_view_batches,
            cone_tables,
            frames,
            disjoint_supports,
        };
        scene.check_coverage()?;
        Ok(scene)
    }

    /// Number of zones.
    pub fn n_zones(&self) -> usize {
        self.tables.len()
    }

    /// Number of candidate poses (home included).
    pub fn n_poses(&self) -> usize {
        self.poses.len()
    }

    /// Whether the view cone (`reach` false) or the reach cone at pose `pose` can reach some
    /// part of table `table`; when not, no point on it is inside the cone.
    #[inline]
    pub(crate) fn cone_may_reach_table(&self, reach: bool, pose: usize, table: usize) -> bool {
        let n = self.tables.len();
        self.cone_tables[(usize::from(reach) * self.poses.len() + pose) * n + table]
    }

    /// The poses whose view cone can reach some part of table `table`, as one batch of cones.
    #[inline]
    pub(crate) fn view_batch_of_table(&self, table: usize) -> &ConeBatch {
        &self.table_view_batches[table]
    }

    /// Every table point (object centre height) on an 11 × 11 grid over each table's support
    /// region must lie in some pose's view cone and some pose's reach cone. Every table is
    /// checked: the table poses are the same on each table up to a rotation about z, but
    /// home looks along +x, so it can cover parts of table 0 that no pose covers elsewhere.
    fn check_coverage(&self) -> Result<(), ZonesError> {
        let k = 10;
        for (table, frame) in self.frames.iter().enumerate() {
            for i in 0..=k {
                for j in 0..=k {
                    let u = -self.support_half_m[0]
                        + 2.0 * self.support_half_m[0] * i as f64 / k as f64;
                    let v = -self.support_half_m[1]
                        + 2.0 * self.support_half_m[1] * j as f64 / k as f64;
                    let (x, y) = frame.to_world(u, v);
                    let p = [x, y, self.object_center_z_m];
                    for (reach, cone, name) in
                        [(false, &self.view, "view"), (true, &self.reach, "reach")]
                    {
                        let covered = self.poses.iter().enumerate().any(|(pose_index, pose)| {
                            self.cone_may_reach_table(reach, pose_index, table)
                                && cone.contains(pose, p)
                        });
                        if !covered {
                            return Err(ZonesError::Coverage {
                                cone: name,
                                table,
                                point_m: p,
                            });
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// A point drawn uniformly over the support regions of all tables (all tables have the
    /// same area, so: a table uniformly, then a point uniformly on it). Returns (zone, x, y).
    pub fn sample_uniform<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> (usize, f64, f64) {
        let zone = rng.random_range(0..self.tables.len());
        let (x, y) = self.sample_on_table(zone, rng);
        (zone, x, y)
    }

    /// A point drawn uniformly over table `zone`'s support region: (x, y).
    pub fn sample_on_table<R: rand::Rng + ?Sized>(&self, zone: usize, rng: &mut R) -> (f64, f64) {
        let [su, sv] = self.support_half_m;
        let u = rng.random_range(-su..=su);
        let v = rng.random_range(-sv..=sv);
        self.frames[zone].to_world(u, v)
    }

    /// (x, y) in the coordinates of the table of frame `t`, and that point clamped onto its
    /// support region.
    #[inline]
    fn local_and_clamped(&self, t: TableFrame, x: f64, y: f64) -> ((f64, f64), (f64, f64)) {
        let (u, v) = t.to_local(x, y);
        let [su, sv] = self.support_half_m;
        ((u, v), (u.clamp(-su, su), v.clamp(-sv, sv)))
    }

    /// The support point nearest to (x, y): clamped onto each table's support region, the
    /// nearest of those. Returns (zone, x, y).
    pub fn snap(&self, x: f64, y: f64) -> (usize, f64, f64) {
        let mut best = (0, x, y, f64::INFINITY);
        for (k, &t) in self.frames.iter().enumerate() {
            let ((u, v), (cu, cv)) = self.local_and_clamped(t, x, y);
            let d2 = (u - cu).powi(2) + (v - cv).powi(2);
            if d2 < best.3 {
                let (wx, wy) = t.to_world(cu, cv);
                best = (k, wx, wy, d2);
                if d2 == 0.0 {
                    break;
                }
            }
        }
        (best.0, best.1, best.2)
    }

    /// [`Scene::snap`], trying table `hint` first: when the support regions are disjoint and
    /// (x, y) lies in `hint`'s, no other table can be as near, and the answer is the one
    /// `snap` gives. Consecutive draws around one detection mostly land on one table.
    pub(crate) fn snap_near(&self, hint: usize, x: f64, y: f64) -> (usize, f64, f64) {
        if self.disjoint_supports
            && let Some(&t) = self.frames.get(hint)
        {
            let (local, clamped) = self.local_and_clamped(t, x, y);
            if local == clamped {
                let (wx, wy) = t.to_world(clamped.0, clamped.1);
                return (hint, wx, wy);
            }
        }
        self.snap(x, y)
    }

    /// Clamp (x, y) onto table `zone`'s support region.
    #[inline]
    pub(crate) fn clamp_to(&self, zone: usize, x: f64, y: f64) -> (f64, f64) {
        let t = self.frames[zone];
        let (local, clamped) = self.local_and_clamped(t, x, y);
        if local == clamped {
            (x, y)
        } else {
            t.to_world(clamped.0, clamped.1)
        }
    }

    /// The zone whose support region (grown by `margin_m`) contains (x, y), if any.
    pub fn zone_of(&self, x: f64, y: f64, margin_m: f64) -> Option<usize> {
        self.frames.iter().position(|t| {
            let (u, v) = t.to_local(x, y);
            u.abs() <= self.support_half_m[0] + margin_m
                && v.abs() <= self.support_half_m[1] + margin_m
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scene of the default config with `n_zones` tables.
    fn scene_with(n_zones: usize) -> Scene {
        let cfg = ZonesConfig {
            n_zones,
            ..ZonesConfig::default()
        };
        Scene::new(&cfg).unwrap()
    }

    /// The cone culling never drops a table point that the cone holds: for 5 and 10 zones,
    /// every pose, both cones and a 21 × 21 grid over every table's support region. It does
    /// cull (else the test would pass on an all-true table).
    #[test]
    fn a_table_out_of_a_cones_reach_holds_no_point_of_that_cone() {
        for n_zones in [5, 10] {
            let scene = scene_with(n_zones);
            let mut culled = 0;
            for (k, pose) in scene.poses.iter().enumerate() {
                for (reach, cone) in [(false, &scene.view), (true, &scene.reach)] {
                    for (t, frame) in scene.frames.iter().enumerate() {
                        if scene.cone_may_reach_table(reach, k, t) {
                            continue;
                        }
                        culled += 1;
                        let [su, sv] = scene.support_half_m;
                        for i in 0..=20 {
                            for j in 0..=20 {
                                let u = -su + 2.0 * su * i as f64 / 20.0;
                                let v = -sv + 2.0 * sv * j as f64 / 20.0;
                                let (x, y) = frame.to_world(u, v);
                                let p = [x, y, scene.object_center_z_m];
                                assert!(!cone.contains(pose, p), "pose {k} table {t} {p:?}");
                            }
                        }
                    }
                }
            }
            assert!(
                culled > scene.n_poses(),
                "{n_zones} zones: only {culled} culled"
            );
        }
    }

    /// Snapping from a hint gives what a plain snap gives, whatever the hint, for points on,
    /// near and far from the tables; the hint's shortcut is taken (the supports are
    /// disjoint) for 5 and 10 zones.
    #[test]
    fn snapping_from_a_hint_gives_the_plain_snap() {
        use rand::SeedableRng;
        for n_zones in [5, 10] {
            let scene = scene_with(n_zones);
            assert!(scene.disjoint_supports, "{n_zones} zones");
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
            let mut inside = 0;
            for i in 0..4000 {
                let (zone, x, y) = scene.sample_uniform(&mut rng);
                let spread = [0.0, 0.01, 0.05, 0.5][i % 4];
                let x = x + spread * rng.random_range(-1.0..1.0);
                let y = y + spread * rng.random_range(-1.0..1.0);
                let plain = scene.snap(x, y);
                inside += usize::from(plain.0 == zone && (plain.1, plain.2) != (x, y));
                for hint in [zone, (zone + 1) % n_zones, n_zones] {
                    assert_eq!(scene.snap_near(hint, x, y), plain, "{x} {y} hint {hint}");
                }
            }
            assert!(inside > 0);
        }
    }
}
