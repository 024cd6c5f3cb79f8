//! 3D scenes of the zones domain as Foxglove `foxglove.SceneUpdate` messages, so an MCAP log
//! opens in Foxglove's 3D panel and replays the episode.
//!
//! The log contract (docs/LOG_FORMAT.md) writes JSON messages on channels whose
//! schemas are JSON Schema. Foxglove's well-known schemas ship in that form in the npm package
//! `@foxglove/schemas` (MIT); `schemas/foxglove.SceneUpdate.json` is its `SceneUpdate`
//! schema, vendored unchanged (see `schemas/LICENSE`), and [`scene_schema_json`] returns it
//! for the MCAP schema record. The messages are this module's own serde structs (not the
//! `foxglove` crate), because enums are integers in the JSON-Schema form
//! ([`LineType`], [`SceneEntityDeletionType`]).
//!
//! # What one [`scene_update`] draws
//! Every entity is in frame [`FRAME_ID`] (`"world"`: z up, metres, the robot's base at the
//! origin, the zones domain's own frame), so no `foxglove.FrameTransforms` message is needed:
//! the 3D panel uses `world` as its display frame when it is the only frame. Each message
//! carries every entity with a fixed id, so it replaces the previous step's entities of
//! the same id; nothing needs deleting (`deletions` is empty), and a recovered object
//! vanishes because the `objects` entity no longer lists it.
//!
//! | entity id | primitives |
//! |---|---|
//! | `tables` | per table a cube (the top slab) and a pedestal cube, a label `Z1`… |
//! | `objects` | per object still in the world a cube at its true pose, in its colour ([`object_rgb`]), a label `O1`… |
//! | `robot` | the fixed base (cylinder at the origin), the arm (a line from the base to the sensor), the sensor (a small cube in the pose's frame) and its viewing direction (an arrow); metadata: pose label and index |
//! | `view_cone` | the visibility cone: translucent triangles (a fan from the apex to a ring at the cone's range, plus a flat cap) and a wireframe (the ring and four generators) |
//! | `reach_cone` | the reachability cone, the same way, in another colour |
//! | `particles` | per object not yet recovered, one `LINE_LIST` in the object's colour: each particle a short vertical spike whose height is proportional to its weight |
//! | `human_belief` | per table, one bar per object standing on the table's far edge, its height proportional to the human's probability that the object is in that zone; and a text above the table listing the probabilities of at least 0.05 |
//!
//! # Choices
//! - **Particles as spikes in one `LINE_LIST` per object.** A `LinePrimitive` has no point
//!   type, and a sphere or cube per particle costs a pose, a size and a colour each (about
//!   180 bytes of JSON); a spike costs two points (about 70 bytes), shares one colour, renders
//!   as a dot from above (scale-invariant thickness, [`PARTICLE_THICKNESS_PX`] pixels) and
//!   shows the particle's weight from the side: height = [`PARTICLE_SPIKE_M`] × (weight ×
//!   particle count), so equal weights give equal spikes, and particles the sensor saw empty
//!   shrink. Heights are clamped to [`PARTICLE_SPIKE_MIN_M`]..=[`PARTICLE_SPIKE_MAX_M`].
//! - **Subsampling.** At most [`MAX_PARTICLES_PER_OBJECT`] particles per object are drawn:
//!   evenly strided indices `⌊i·n/K⌋`, i = 0..K (deterministic; the particles of a filter are
//!   exchangeable, so a stride keeps the cloud's spread). The spike heights use each drawn
//!   particle's own weight.
//! - **Coordinates are rounded to 0.1 mm** ([`round_m`]) to keep the JSON short.
//! - **The human's belief** is `human_zone_belief[o][z]` = B_H(In(o, z)). Missing entries
//!   (a shorter list, or an empty slice) draw nothing; probabilities are clamped to [0, 1]
//!   and a non-finite one counts as 0. Bars are [`BELIEF_BAR_MAX_M`] tall at probability 1.

use infogive_sim::zones::{Cone, SensorPose, Table, VisualState};

/// The schema name of the messages, for the MCAP schema record.
pub const SCENE_SCHEMA_NAME: &str = "foxglove.SceneUpdate";

/// The topic the scene updates are meant for.
pub const SCENE_TOPIC: &str = "/scene";

/// The frame every entity is in.
pub const FRAME_ID: &str = "world";

/// At most this many particles per object are drawn (see the module docs).
pub const MAX_PARTICLES_PER_OBJECT: usize = 50;

/// Spike height of a particle of average weight, metres.
pub const PARTICLE_SPIKE_M: f64 = 0.01;
/// Smallest spike height, metres.
pub const PARTICLE_SPIKE_MIN_M: f64 = 0.002;
/// Largest spike height, metres.
pub const PARTICLE_SPIKE_MAX_M: f64 = 0.06;
/// Spike thickness, screen pixels.
pub const PARTICLE_THICKNESS_PX: f64 = 4.0;
/// Height of a human-belief bar at probability 1, metres.
pub const BELIEF_BAR_MAX_M: f64 = 0.25;

mod foxglove;
pub use foxglove::*;

// ---------------------------------------------------------------------------------------
// Building the scene.
// ---------------------------------------------------------------------------------------

/// The colour of object `o` (0-based): matplotlib's ten-colour palette, repeating.
pub fn object_rgb(o: usize) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 10] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
    ];
    PALETTE[o % PALETTE.len()]
}

/// Rounds a coordinate to 0.1 mm (non-finite values become 0, which JSON can carry).
pub fn round_m(x: f64) -> f64 {
    if x.is_finite() {
        (x * 1e4).round() / 1e4
    } else {
        0.0
    }
}

fn v3(p: [f64; 3]) -> Vector3 {
    Vector3 {
        x: round_m(p[0]),
        y: round_m(p[1]),
        z: round_m(p[2]),
    }
}

fn p3(p: [f64; 3]) -> Point3 {
    Point3 {
        x: round_m(p[0]),
        y: round_m(p[1]),
        z: round_m(p[2]),
    }
}

fn size(x: f64, y: f64, z: f64) -> Vector3 {
    v3([x, y, z])
}

fn text(pos: [f64; 3], font_size_m: f64, color: Color, s: String) -> TextPrimitive {
    TextPrimitive {
        pose: Pose::at(pos, Quaternion::IDENTITY),
        billboard: true,
        font_size: font_size_m,
        scale_invariant: false,
        color,
        text: s,
    }
}

const TABLE_RGB: [u8; 3] = [181, 136, 99];
const LABEL: Color = Color {
    r: 0.1,
    g: 0.1,
    b: 0.1,
    a: 1.0,
};

/// The scene of one step: tables, true objects, the robot, its cones, the agent's particles
/// and the human's zone belief (`human_zone_belief[o][z]`), stamped `log_time_ns`
/// (simulated time). See the module docs for what is drawn and how.
pub fn scene_update(
    state: &VisualState,
    human_zone_belief: &[Vec<f64>],
    log_time_ns: u64,
) -> SceneUpdate {
    let t = Timestamp::from_nanos(log_time_ns);
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![
            tables_entity(&state.tables, t),
            objects_entity(state, t),
            robot_entity(state, t),
            cone_entity(
                "view_cone",
                &state.view,
                &state.robot_pose,
                [255, 200, 0],
                32,
                t,
            ),
            cone_entity(
                "reach_cone",
                &state.reach,
                &state.robot_pose,
                [220, 50, 200],
                24,
                t,
            ),
            particles_entity(state, t),
            belief_entity(&state.tables, human_zone_belief, t),
        ],
    }
}

fn tables_entity(tables: &[Table], t: Timestamp) -> SceneEntity {
    let mut e = SceneEntity::new("tables", t);
    let color = Color::rgb8(TABLE_RGB, 1.0);
    let leg = Color::rgb8([120, 90, 65], 1.0);
    for (k, table) in tables.iter().enumerate() {
        let q = Quaternion::from_yaw(table.yaw_rad);
        let [cx, cy, top] = table.top_center_m;
        let slab_z = top - table.thickness_m / 2.0;
        e.cubes.push(CubePrimitive {
            pose: Pose::at([cx, cy, slab_z], q),
            // The table's local x axis is radial (depth), y tangential (width).
            size: size(
                2.0 * table.half_depth_m,
                2.0 * table.half_width_m,
                table.thickness_m,
            ),
            color,
        });
        let leg_h = (top - table.thickness_m).max(0.0);
        let leg_w = 0.3 * table.half_depth_m.min(table.half_width_m);
        e.cubes.push(CubePrimitive {
            pose: Pose::at([cx, cy, leg_h / 2.0], q),
            size: size(leg_w, leg_w, leg_h),
            color: leg,
        });
        // The zone label, beyond the table's far edge on the floor side.
        let (lx, ly) = table.to_world(0.0, table.half_depth_m + 0.1);
        e.texts.push(text(
            [lx, ly, top + 0.02],
            0.08,
            LABEL,
            format!("Z{}", k + 1),
        ));
    }
    e
}

fn objects_entity(state: &VisualState, t: Timestamp) -> SceneEntity {
    let mut e = SceneEntity::new("objects", t);
    for obj in &state.objects {
        let [x, y, z, w] = obj.rotation_xyzw;
        let edge = 2.0 * obj.half_size_m;
        e.cubes.push(CubePrimitive {
            pose: Pose::at(obj.position_m, Quaternion { x, y, z, w }),
            size: size(edge, edge, edge),
            color: Color::rgb8(object_rgb(obj.object), 1.0),
        });
        let [px, py, pz] = obj.position_m;
        e.texts.push(text(
            [px, py, pz + obj.half_size_m + 0.03],
            0.035,
            LABEL,
            format!("O{}", obj.object + 1),
        ));
    }
    e
}

fn robot_entity(state: &VisualState, t: Timestamp) -> SceneEntity {
    let mut e = SceneEntity::new("robot", t);
    let pose = &state.robot_pose;
    let grey = Color::rgb8([90, 90, 100], 1.0);
    let base_h = state
        .tables
        .first()
        .map(|t| t.top_z_m())
        .unwrap_or(pose.position_m[2] / 2.0)
        .max(0.05);
    e.cylinders.push(CylinderPrimitive {
        pose: Pose::at([0.0, 0.0, base_h / 2.0], Quaternion::IDENTITY),
        size: size(0.2, 0.2, base_h),
        bottom_scale: 1.0,
        top_scale: 0.8,
        color: grey,
    });
    e.lines.push(LinePrimitive {
        kind: LineType::LineStrip,
        pose: Pose::IDENTITY,
        thickness: 0.02,
        scale_invariant: false,
        points: vec![p3([0.0, 0.0, base_h]), p3(pose.position_m)],
        color: grey,
        colors: Vec::new(),
        indices: Vec::new(),
    });
    let q = Quaternion::from_sensor(pose);
    e.cubes.push(CubePrimitive {
        pose: Pose::at(pose.position_m, q),
        size: size(0.06, 0.08, 0.05),
        color: Color::rgb8([40, 40, 40], 1.0),
    });
    e.arrows.push(ArrowPrimitive {
        pose: Pose::at(pose.position_m, q),
        shaft_length: 0.15,
        shaft_diameter: 0.012,
        head_length: 0.05,
        head_diameter: 0.03,
        color: Color::rgb8([230, 60, 30], 1.0),
    });
    e.metadata = vec![
        KeyValuePair {
            key: "pose".into(),
            value: pose.label.clone(),
        },
        KeyValuePair {
            key: "pose_index".into(),
            value: state.robot_pose_index.to_string(),
        },
    ];
    e
}

/// A cone: translucent fan from the apex to a ring of `k` points at the cone's range (plus a
/// flat cap), and a wireframe of the ring and four generators.
fn cone_entity(
    id: &str,
    cone: &Cone,
    pose: &SensorPose,
    rgb: [u8; 3],
    k: usize,
    t: Timestamp,
) -> SceneEntity {
    let mut e = SceneEntity::new(id, t);
    let apex = pose.position_m;
    let at = |d: [f64; 3], r: f64| [apex[0] + d[0] * r, apex[1] + d[1] * r, apex[2] + d[2] * r];
    let mut points = vec![p3(apex)];
    for i in 0..k {
        let phi = std::f64::consts::TAU * i as f64 / k as f64;
        points.push(p3(at(
            cone.direction(pose, phi.cos(), phi.sin()),
            cone.range_m,
        )));
    }
    let cap = points.len() as u32;
    points.push(p3(at(
        pose.forward,
        cone.range_m * cone.half_angle_rad.cos(),
    )));
    let k32 = k as u32;
    let mut indices = Vec::with_capacity(6 * k);
    for i in 0..k32 {
        let (a, b) = (1 + i, 1 + (i + 1) % k32);
        indices.extend([0, a, b, cap, b, a]);
    }
    e.triangles.push(TriangleListPrimitive {
        pose: Pose::IDENTITY,
        points: points.clone(),
        color: Color::rgb8(rgb, 0.18),
        colors: Vec::new(),
        indices,
    });
    let edge = Color::rgb8(rgb, 0.9);
    e.lines.push(LinePrimitive {
        kind: LineType::LineLoop,
        pose: Pose::IDENTITY,
        thickness: 2.0,
        scale_invariant: true,
        points: points[1..=k].to_vec(),
        color: edge,
        colors: Vec::new(),
        indices: Vec::new(),
    });
    let generators = (0..4).flat_map(|j| [points[0], points[1 + j * k / 4]]);
    e.lines.push(LinePrimitive {
        kind: LineType::LineList,
        pose: Pose::IDENTITY,
        thickness: 2.0,
        scale_invariant: true,
        points: generators.collect(),
        color: edge,
        colors: Vec::new(),
        indices: Vec::new(),
    });
    e.metadata = vec![
        KeyValuePair {
            key: "half_angle_deg".into(),
            value: format!("{:.1}", cone.half_angle_rad.to_degrees()),
        },
        KeyValuePair {
            key: "range_m".into(),
            value: format!("{}", cone.range_m),
        },
    ];
    e
}

/// The drawn subsample of `n` particles: evenly strided indices, at most
/// [`MAX_PARTICLES_PER_OBJECT`].
pub fn particle_subsample(n: usize) -> impl Iterator<Item = usize> {
    let k = n.min(MAX_PARTICLES_PER_OBJECT);
    (0..k).map(move |i| i * n / k)
}

fn particles_entity(state: &VisualState, t: Timestamp) -> SceneEntity {
    let mut e = SceneEntity::new("particles", t);
    for cloud in state.particles.iter().filter(|c| !c.recovered) {
        let n = cloud
            .xs
            .len()
            .min(cloud.ys.len())
            .min(cloud.zs.len())
            .min(cloud.weights.len());
        if n == 0 {
            continue;
        }
        let mut points = Vec::with_capacity(2 * n.min(MAX_PARTICLES_PER_OBJECT));
        for i in particle_subsample(n) {
            let (x, y, z) = (cloud.xs[i], cloud.ys[i], cloud.zs[i]);
            let w = cloud.weights[i] * n as f64;
            let h = if w.is_finite() {
                (PARTICLE_SPIKE_M * w).clamp(PARTICLE_SPIKE_MIN_M, PARTICLE_SPIKE_MAX_M)
            } else {
                PARTICLE_SPIKE_MIN_M
            };
            points.push(p3([x, y, z]));
            points.push(p3([x, y, z + h]));
        }
        e.lines.push(LinePrimitive {
            kind: LineType::LineList,
            pose: Pose::IDENTITY,
            thickness: PARTICLE_THICKNESS_PX,
            scale_invariant: true,
            points,
            color: Color::rgb8(object_rgb(cloud.object), 0.85),
            colors: Vec::new(),
            indices: Vec::new(),
        });
    }
    e
}

fn belief_entity(tables: &[Table], belief: &[Vec<f64>], t: Timestamp) -> SceneEntity {
    let mut e = SceneEntity::new("human_belief", t);
    let m = belief.len();
    if m == 0 {
        return e;
    }
    let clamp = |p: f64| {
        if p.is_finite() {
            p.clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    for (z, table) in tables.iter().enumerate() {
        let q = Quaternion::from_yaw(table.yaw_rad);
        let slot = 2.0 * table.half_width_m / m as f64;
        let side = (0.8 * slot).min(0.04);
        let v = table.half_depth_m - side / 2.0 - 0.01;
        let top = table.top_z_m();
        let mut lines = vec![format!("Z{} human", z + 1)];
        let mut sum = 0.0;
        for (o, row) in belief.iter().enumerate() {
            let Some(&p) = row.get(z) else { continue };
            let p = clamp(p);
            sum += p;
            let h = (BELIEF_BAR_MAX_M * p).max(0.001);
            let u = -table.half_width_m + (o as f64 + 0.5) * slot;
            let (x, y) = table.to_world(u, v);
            e.cubes.push(CubePrimitive {
                pose: Pose::at([x, y, top + h / 2.0], q),
                size: size(side, side, h),
                color: Color::rgb8(object_rgb(o), 0.6),
            });
            if p >= 0.05 {
                lines.push(format!("O{} {p:.2}", o + 1));
            }
        }
        lines[0].push_str(&format!(" (sum {sum:.2})"));
        let [cx, cy, _] = table.top_center_m;
        let n_lines = lines.len() as f64;
        e.texts.push(text(
            [cx, cy, top + BELIEF_BAR_MAX_M + 0.05 + 0.02 * n_lines],
            0.035,
            LABEL,
            lines.join("\n"),
        ));
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotate(q: Quaternion, v: [f64; 3]) -> [f64; 3] {
        let u = [q.x, q.y, q.z];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let t = cross(u, v);
        let t2 = cross(u, t);
        [0, 1, 2].map(|i| v[i] + 2.0 * (q.w * t[i] + t2[i]))
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9)
    }

    #[test]
    fn sensor_frame_maps_x_to_forward_and_z_to_up() {
        for (pos, target) in [
            ([0.0, 0.0, 1.25], [1.0, 0.0, 1.25]),
            ([0.3, -0.5, 1.25], [0.45, -0.9, 0.775]),
            ([-1.0, 0.2, 1.25], [-1.3, 0.1, 0.775]),
            ([0.0, 0.0, 1.0], [0.1, 0.0, 0.0]),
        ] {
            let pose = SensorPose::looking_at("p".into(), pos, target, None);
            let q = Quaternion::from_sensor(&pose);
            let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
            assert!((n - 1.0).abs() < 1e-12);
            assert!(close(rotate(q, [1.0, 0.0, 0.0]), pose.forward));
            assert!(close(rotate(q, [0.0, 0.0, 1.0]), pose.up));
            let right = rotate(q, [0.0, -1.0, 0.0]);
            assert!(close(right, pose.right));
        }
    }

    #[test]
    fn yaw_and_time() {
        let q = Quaternion::from_yaw(std::f64::consts::FRAC_PI_2);
        assert!(close(rotate(q, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
        assert_eq!(
            Timestamp::from_nanos(3_000_000_007),
            Timestamp { sec: 3, nsec: 7 }
        );
        assert_eq!(round_m(1.234_567), 1.2346);
        assert_eq!(round_m(f64::NAN), 0.0);
    }

    #[test]
    fn subsample_is_strided_and_capped() {
        let idx: Vec<usize> = particle_subsample(200).collect();
        assert_eq!(idx.len(), MAX_PARTICLES_PER_OBJECT);
        assert_eq!(&idx[..3], &[0, 4, 8]);
        assert_eq!(
            particle_subsample(7).collect::<Vec<_>>(),
            (0..7).collect::<Vec<_>>()
        );
        assert_eq!(particle_subsample(0).count(), 0);
    }
}
