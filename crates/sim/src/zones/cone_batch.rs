//! The view cones that can reach one table, laid out lane by lane, so that a point is tested
//! against all of them in one branch-free pass: the acting planner tests every particle of
//! every unlocalized object against its table's cones (`acting.rs`), a tenth of a zones
//! replan when each test branched on its own. Each lane computes what [`Cone::project`]
//! computes, operation for operation, so the answers are the same bit for bit (a test
//! compares them).

use crate::zones::poses::SensorPose;
use crate::zones::scene::{Cone, V3};

const LANES: usize = 8;

/// Up to [`LANES`] poses; unused lanes look nowhere (a zero axis fails `z > 0`).
#[derive(Debug, Clone, Default, PartialEq)]
struct Chunk {
    pose: [u16; LANES],
    position: [[f64; LANES]; 3],
    forward: [[f64; LANES]; 3],
    right: [[f64; LANES]; 3],
    up: [[f64; LANES]; 3],
}

impl Chunk {
    /// Bit l set when the cone of lane l holds `p`.
    #[inline]
    fn inside(&self, cone: &Cone, p: V3) -> u32 {
        let range2 = cone.range_m * cone.range_m;
        let tan_half = cone.tan_half();
        let mut mask = 0u32;
        for l in 0..LANES {
            let q = [
                p[0] - self.position[0][l],
                p[1] - self.position[1][l],
                p[2] - self.position[2][l],
            ];
            let dot = |a: &[[f64; LANES]; 3]| q[0] * a[0][l] + q[1] * a[1][l] + q[2] * a[2][l];
            let z = dot(&self.forward);
            let d2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
            let s = 1.0 / (z * tan_half);
            let u = dot(&self.right) * s;
            let v = dot(&self.up) * s;
            let r2 = u * u + v * v;
            // NaN fails every comparison, as in `Cone::project`.
            let inside = (z > 0.0) & (d2 <= range2) & (r2 <= 1.0);
            mask |= u32::from(inside) << l;
        }
        mask
    }
}

/// The poses `which`, in that order, lane by lane.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct ConeBatch {
    chunks: Vec<Chunk>,
}

impl ConeBatch {
    pub(crate) fn new(poses: &[SensorPose], which: &[u16]) -> Self {
        let chunks = which
            .chunks(LANES)
            .map(|ks| {
                let mut c = Chunk::default();
                for (l, &k) in ks.iter().enumerate() {
                    let pose = &poses[k as usize];
                    c.pose[l] = k;
                    for d in 0..3 {
                        c.position[d][l] = pose.position_m[d];
                        c.forward[d][l] = pose.forward[d];
                        c.right[d][l] = pose.right[d];
                        c.up[d][l] = pose.up[d];
                    }
                }
                c
            })
            .collect();
        Self { chunks }
    }

    /// Calls `f` with every pose whose cone holds `p`, in the order the batch was built in.
    #[inline]
    pub(crate) fn for_each_inside(&self, cone: &Cone, p: V3, mut f: impl FnMut(u16)) {
        for c in &self.chunks {
            let mut mask = c.inside(cone, p);
            while mask != 0 {
                f(c.pose[mask.trailing_zeros() as usize]);
                mask &= mask - 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::zones::config::ZonesConfig;
    use crate::zones::scene::Scene;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Every pose's answer, for points on and around the tables, near the cones' edges, behind
    /// the sensors and with NaN coordinates, is the one `Cone::contains` gives.
    #[test]
    fn the_batch_answers_as_each_cone_does() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for n_zones in [2, 5, 10, 13] {
            let scene = Scene::new(&ZonesConfig {
                n_zones,
                ..ZonesConfig::default()
            })
            .unwrap();
            let all: Vec<u16> = (0..scene.n_poses() as u16).collect();
            let batch = ConeBatch::new(&scene.poses, &all);
            let mut points: Vec<V3> = (0..4000)
                .map(|_| {
                    let (_, x, y) = scene.sample_uniform(&mut rng);
                    let jitter = rng.random_range(-0.6..0.6);
                    [x + jitter, y - jitter, scene.object_center_z_m]
                })
                .collect();
            // Points on cone edges and axes, and ones no cone may hold.
            for pose in &scene.poses {
                for t in [0.0, 0.5, 1.0, 1.5, 1.5000001] {
                    let d = scene.view.direction(pose, 1.0, 0.0);
                    points.push(std::array::from_fn(|i| pose.position_m[i] + t * d[i]));
                    points.push(std::array::from_fn(|i| pose.position_m[i] - t * d[i]));
                }
            }
            points.push([f64::NAN, 0.0, 0.5]);
            points.push([0.0, 0.0, f64::INFINITY]);
            let mut inside_somewhere = 0;
            for p in points {
                let mut batched = Vec::new();
                batch.for_each_inside(&scene.view, p, |k| batched.push(k));
                let single: Vec<u16> = all
                    .iter()
                    .copied()
                    .filter(|&k| scene.view.contains(&scene.poses[k as usize], p))
                    .collect();
                assert_eq!(batched, single, "N = {n_zones}, point {p:?}");
                inside_somewhere += usize::from(!single.is_empty());
            }
            assert!(inside_somewhere > 1000, "N = {n_zones}: {inside_somewhere}");
        }
    }
}
