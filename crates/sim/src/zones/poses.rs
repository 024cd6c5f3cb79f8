//! Candidate sensor/gripper poses: where `Move(p)` can take the sensor.
//!
//! # How they are generated
//! - Pose 0 is **home**: above the robot's base at the origin, at the sensor height
//!   (`table_height_m + sensor_height_m`), looking horizontally along +x. It is where every
//!   episode starts.
//! - Then, for each table k in order, `poses_radial × poses_tangential` poses share one
//!   sensor position: on the robot's side of the table, `sensor_standoff_m` horizontally
//!   inside its near edge, `sensor_height_m` above its top, on the table's centre line.
//!   They differ in viewing direction: each looks at the centre of one cell of a
//!   `poses_tangential × poses_radial` grid over the table's support region (the region an
//!   object's centre can occupy), at object-centre height. Pose index
//!   `1 + k · (poses_radial · poses_tangential) + i · poses_tangential + j` looks at row `i`
//!   (from the near edge) and column `j` (clockwise to counter-clockwise).
//!
//! A pose is a position plus an orthonormal frame: `forward` (the cone's axis), `right` and
//! `up` (the image axes of the depth image). The scene checks at construction that the
//! poses' view and reach cones together cover every table top.

use crate::zones::config::ZonesConfig;
use crate::zones::scene::{Table, V3, cross, normalize, sub};
use serde::Serialize;

/// A sensor/gripper pose: position and viewing direction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorPose {
    /// Display label, e.g. `home` or `Z3.4` (zone 3, its 4th pose; 1-based).
    pub label: String,
    /// Sensor position, metres.
    pub position_m: V3,
    /// Unit viewing direction: the axis of both cones.
    pub forward: V3,
    /// Unit image x axis (horizontal, perpendicular to `forward`).
    pub right: V3,
    /// Unit image y axis (`right × forward`).
    pub up: V3,
    /// The table this pose looks at (None for home).
    pub table: Option<usize>,
    /// The point the pose looks at, metres.
    pub target_m: V3,
}

impl SensorPose {
    /// A pose at `position_m` looking at `target_m`.
    pub fn looking_at(label: String, position_m: V3, target_m: V3, table: Option<usize>) -> Self {
        let forward = normalize(sub(target_m, position_m));
        // Horizontal right axis; the candidate poses never look straight down.
        let mut right = cross(forward, [0.0, 0.0, 1.0]);
        if right.iter().all(|c| c.abs() < 1e-9) {
            right = [0.0, -1.0, 0.0];
        }
        let right = normalize(right);
        let up = cross(right, forward);
        Self {
            label,
            position_m,
            forward,
            right,
            up,
            table,
            target_m,
        }
    }
}

/// The candidate poses for `tables` (see the module docs).
pub(crate) fn candidate_poses(
    cfg: &ZonesConfig,
    tables: &[Table],
    support_half_m: [f64; 2],
    object_center_z_m: f64,
) -> Vec<SensorPose> {
    let sensor_z = cfg.table_height_m + cfg.sensor_height_m;
    let mut poses = Vec::with_capacity(1 + tables.len() * cfg.poses_radial * cfg.poses_tangential);
    poses.push(SensorPose::looking_at(
        "home".into(),
        [0.0, 0.0, sensor_z],
        [1.0, 0.0, sensor_z],
        None,
    ));
    let (kt, kr) = (cfg.poses_tangential, cfg.poses_radial);
    for (k, t) in tables.iter().enumerate() {
        let (px, py) = t.to_world(0.0, -(t.half_depth_m + cfg.sensor_standoff_m));
        let position = [px, py, sensor_z];
        for i in 0..kr {
            for j in 0..kt {
                let u = -support_half_m[0] + (j as f64 + 0.5) * 2.0 * support_half_m[0] / kt as f64;
                let v = -support_half_m[1] + (i as f64 + 0.5) * 2.0 * support_half_m[1] / kr as f64;
                let (x, y) = t.to_world(u, v);
                let label = format!("Z{}.{}", k + 1, i * kt + j + 1);
                poses.push(SensorPose::looking_at(
                    label,
                    position,
                    [x, y, object_center_z_m],
                    Some(k),
                ));
            }
        }
    }
    poses
}
