//! The real world: a rapier3d scene of tables and objects, the sensor and the gripper.
//!
//! # Building
//! 1. Each table top is a cuboid collider (friction `friction`) on a fixed body, its top
//!    surface at `table_height_m` (see [`crate::zones::scene`] for the layout).
//! 2. Objects are cubes of half edge `object_half_size_m` on dynamic bodies (density
//!    500 kg/m³, restitution 0). [`Placement::Random`] places them one by one by rejection
//!    sampling: a table uniformly, a centre uniformly in the table's top inset so that a cube
//!    of any yaw fits with `object_gap_m` to spare, a yaw uniformly in [0, π/2), dropped
//!    `drop_height_m` above the top; a candidate is accepted when a rapier intersection
//!    query (`PhysicsWorld::intersect_shape`) of the cube grown by `object_gap_m` sideways
//!    finds no collider (tables or objects already placed). Queries see only what collision
//!    detection has seen, so after each insertion the world takes one physics step with
//!    gravity off (nothing moves: bodies start at rest, apart from each other and above the
//!    tables). Not `detect_collisions`: in rapier 0.36 a dynamic body that a stand-alone
//!    collision pass has seen is never simulated afterwards (its change flags are consumed
//!    but not cleared, rapier issue #815), so it would never fall. [`Placement::Explicit`] takes the centres (x, y) from the caller
//!    (for hand-built test scenes): yaw 0, same drop and collision check, an error instead of
//!    a retry.
//! 3. Settling: the physics steps (1/60 s, gravity −9.81 m/s² along z) until every object's
//!    linear speed has stayed below `settle_speed_mps` for `settle_quiet_steps` consecutive
//!    steps, or `settle_step_limit` steps have run. Then every object's body is made
//!    *fixed*: nothing moves again, and later queries cost no dynamics. A world whose objects
//!    did not come to rest within the limit is an error ([`ZonesError::NotAtRest`]), not a
//!    world with cubes frozen in mid-air.
//!
//! # Sensing and acting
//! - `Detect` from the current pose sees object o when its centre is inside the view cone
//!   and in range and a ray cast from the sensor towards the centre hits o's collider first
//!   (nothing occludes it). Each sighting is missed with probability `sensor_miss_rate`
//!   (default 0), and reports the centre plus Gaussian noise (σ = `position_sigma_m` per
//!   axis). It also returns a `depth_pixels²` depth image (one ray per pixel, batched through
//!   one query pipeline): the negative evidence.
//! - `Recover` removes the object whose centre is closest to the gripper among those inside
//!   the reach cone (occlusion does not matter to the gripper); none there is a failure.
//!
//! All randomness comes from one ChaCha8 stream seeded by the world's `u64` seed (stream 0),
//! first for placement, then for sensor noise.

use crate::zones::ZonesError;
use crate::zones::config::ZonesConfig;
use crate::zones::observation::{DepthImage, DetectObservation, Detection, RecoveredObject};
use crate::zones::scene::{Scene, V3, norm, scale, sub};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rapier3d::prelude::*;
use std::sync::Arc;

const OBJECT_DENSITY: f32 = 500.0;

/// Where the objects go.
#[derive(Debug, Clone, PartialEq)]
pub enum Placement {
    /// Random collision-free positions by rejection sampling (seeded).
    Random,
    /// Explicit object centres (x, y), metres, one per object; each must lie on a table top
    /// inset by the half size and must not collide with the others.
    Explicit(Vec<[f64; 2]>),
}

/// How settling went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettleReport {
    /// Physics steps run.
    pub steps: usize,
    /// True when every object came to rest within the step limit; always true in a world
    /// that [`ZonesWorld::build`] returned (otherwise it returns [`ZonesError::NotAtRest`]).
    pub at_rest: bool,
    /// The largest linear speed of an object at the last step, m/s.
    pub max_speed_mps: f64,
}

#[derive(Debug, Clone)]
struct WorldObject {
    body: RigidBodyHandle,
    collider: ColliderHandle,
    recovered: bool,
    position_m: V3,
    rotation_xyzw: [f64; 4],
    spawn_m: V3,
}

/// The rapier world with the robot's sensor/gripper.
pub struct ZonesWorld {
    physics: PhysicsWorld,
    tables: Vec<ColliderHandle>,
    objects: Vec<WorldObject>,
    robot_pose: usize,
    rng: ChaCha8Rng,
    settle: SettleReport,
    sigma_m: f64,
    miss_rate: f64,
    depth_pixels: usize,
}

#[inline]
fn vf(p: V3) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

#[inline]
fn vd(p: Vector) -> V3 {
    [f64::from(p.x), f64::from(p.y), f64::from(p.z)]
}

impl ZonesWorld {
    /// Builds, places and settles a world for `scene` (which must come from `cfg`).
    pub fn build(
        cfg: &ZonesConfig,
        scene: &Scene,
        placement: Placement,
        seed: u64,
    ) -> Result<Self, ZonesError> {
        cfg.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(0);
        let mut physics = PhysicsWorld::new();
        // Gravity off while placing; see the module docs.
        physics.gravity = Vector::ZERO;
        let friction = cfg.friction as f32;
        let mut tables = Vec::with_capacity(scene.tables.len());
        for t in &scene.tables {
            let center = [
                t.top_center_m[0],
                t.top_center_m[1],
                t.top_z_m() - t.thickness_m / 2.0,
            ];
            let pose = Pose::from_parts(vf(center), Rotation::from_rotation_z(t.yaw_rad as f32));
            let body = RigidBodyBuilder::fixed().pose(pose);
            let collider = ColliderBuilder::cuboid(
                t.half_depth_m as f32,
                t.half_width_m as f32,
                (t.thickness_m / 2.0) as f32,
            )
            .friction(friction);
            let (_, ch) = physics.insert(body, collider);
            tables.push(ch);
        }
        physics.step();

        let h = cfg.object_half_size_m;
        let spawn_z = cfg.table_height_m + h + cfg.drop_height_m;
        let grown = Cuboid::new(Vector::new(
            (h + cfg.object_gap_m) as f32,
            (h + cfg.object_gap_m) as f32,
            h as f32,
        ));
        // From the validated config, not the scene, so that `validate`'s fit check is what
        // keeps these ranges non-empty (for a scene of `cfg` the values are the same).
        let inset = cfg.placement_inset_m();
        let (su, sv) = (
            cfg.table_width_m / 2.0 - inset,
            cfg.table_depth_m / 2.0 - inset,
        );
        let free = |physics: &PhysicsWorld, pose: Pose| {
            physics
                .intersect_shape(pose, &grown, QueryFilter::default())
                .next()
                .is_none()
        };
        let mut objects = Vec::with_capacity(cfg.n_objects);
        if let Placement::Explicit(ps) = &placement
            && ps.len() != cfg.n_objects
        {
            return Err(ZonesError::ExplicitPosition {
                object: ps.len().min(cfg.n_objects),
                detail: format!(
                    "{} positions given for n_objects = {}",
                    ps.len(),
                    cfg.n_objects
                ),
            });
        }
        for o in 0..cfg.n_objects {
            let (spawn, yaw) = match &placement {
                Placement::Random => {
                    let mut found = None;
                    for _ in 0..cfg.placement_tries {
                        let zone = rng.random_range(0..scene.tables.len());
                        let u = rng.random_range(-su..=su);
                        let v = rng.random_range(-sv..=sv);
                        let yaw = rng.random_range(0.0..std::f64::consts::FRAC_PI_2);
                        let (x, y) = scene.tables[zone].to_world(u, v);
                        let spawn = [x, y, spawn_z];
                        let pose =
                            Pose::from_parts(vf(spawn), Rotation::from_rotation_z(yaw as f32));
                        if free(&physics, pose) {
                            found = Some((spawn, yaw));
                            break;
                        }
                    }
                    found.ok_or(ZonesError::Placement {
                        object: o,
                        tries: cfg.placement_tries,
                    })?
                }
                Placement::Explicit(ps) => {
                    let [x, y] = ps[o];
                    if scene.zone_of(x, y, 0.0).is_none() {
                        return Err(ZonesError::ExplicitPosition {
                            object: o,
                            detail: format!(
                                "({x}, {y}) is not on a table top inset by object_half_size_m"
                            ),
                        });
                    }
                    let spawn = [x, y, spawn_z];
                    if !free(&physics, Pose::from_translation(vf(spawn))) {
                        return Err(ZonesError::ExplicitPosition {
                            object: o,
                            detail: format!(
                                "({x}, {y}) collides with a table or an earlier object"
                            ),
                        });
                    }
                    (spawn, 0.0)
                }
            };
            let body = RigidBodyBuilder::dynamic().pose(Pose::from_parts(
                vf(spawn),
                Rotation::from_rotation_z(yaw as f32),
            ));
            let collider = ColliderBuilder::cuboid(h as f32, h as f32, h as f32)
                .density(OBJECT_DENSITY)
                .friction(friction)
                .restitution(0.0);
            let (body, collider) = physics.insert(body, collider);
            physics.step();
            objects.push(WorldObject {
                body,
                collider,
                recovered: false,
                position_m: spawn,
                rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
                spawn_m: spawn,
            });
        }

        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        let mut world = Self {
            physics,
            tables,
            objects,
            robot_pose: 0,
            rng,
            settle: SettleReport {
                steps: 0,
                at_rest: false,
                max_speed_mps: f64::INFINITY,
            },
            sigma_m: cfg.position_sigma_m,
            miss_rate: cfg.sensor_miss_rate,
            depth_pixels: cfg.depth_pixels,
        };
        world.settle(cfg);
        if !world.settle.at_rest {
            return Err(ZonesError::NotAtRest {
                steps: world.settle.steps,
                max_speed_mps: world.settle.max_speed_mps,
                drop_height_m: cfg.drop_height_m,
            });
        }
        Ok(world)
    }

    fn settle(&mut self, cfg: &ZonesConfig) {
        let mut quiet = 0;
        let mut steps = 0;
        let mut max_speed = f64::INFINITY;
        let mut at_rest = false;
        while steps < cfg.settle_step_limit {
            self.physics.step();
            steps += 1;
            max_speed = self
                .objects
                .iter()
                .map(|o| f64::from(self.physics.bodies[o.body].linvel().length()))
                .fold(0.0, f64::max);
            if max_speed < cfg.settle_speed_mps {
                quiet += 1;
                if quiet >= cfg.settle_quiet_steps {
                    at_rest = true;
                    break;
                }
            } else {
                quiet = 0;
            }
        }
        for o in &mut self.objects {
            let body = &mut self.physics.bodies[o.body];
            o.position_m = vd(body.translation());
            let q = body.rotation();
            o.rotation_xyzw = [
                f64::from(q.x),
                f64::from(q.y),
                f64::from(q.z),
                f64::from(q.w),
            ];
            body.set_body_type(RigidBodyType::Fixed, false);
        }
        // Queries are stale until collision detection has seen the final poses.
        self.physics.detect_collisions(&(), &());
        self.settle = SettleReport {
            steps,
            at_rest,
            max_speed_mps: max_speed,
        };
    }

    /// How settling went.
    pub fn settle_report(&self) -> SettleReport {
        self.settle
    }

    /// The rapier world (for queries and visualization). Objects are fixed bodies after
    /// settling; recovered objects are removed from it.
    pub fn physics(&self) -> &PhysicsWorld {
        &self.physics
    }

    /// The collider of table `k`.
    pub fn table_collider(&self, k: usize) -> ColliderHandle {
        self.tables[k]
    }

    /// The collider of object `o`, `None` once it is recovered.
    pub fn object_collider(&self, o: usize) -> Option<ColliderHandle> {
        let obj = &self.objects[o];
        (!obj.recovered).then_some(obj.collider)
    }

    /// Number of objects (recovered ones included).
    pub fn n_objects(&self) -> usize {
        self.objects.len()
    }

    /// The true centre of object `o` after settling, metres; `None` once recovered.
    pub fn object_position(&self, o: usize) -> Option<V3> {
        let obj = &self.objects[o];
        (!obj.recovered).then_some(obj.position_m)
    }

    /// The true orientation of object `o` as a quaternion (x, y, z, w); `None` once recovered.
    pub fn object_rotation(&self, o: usize) -> Option<[f64; 4]> {
        let obj = &self.objects[o];
        (!obj.recovered).then_some(obj.rotation_xyzw)
    }

    /// Where object `o` was spawned before settling, metres.
    pub fn object_spawn(&self, o: usize) -> V3 {
        self.objects[o].spawn_m
    }

    /// The true centres of all objects (`None` for recovered ones).
    pub fn object_positions(&self) -> Vec<Option<V3>> {
        (0..self.objects.len())
            .map(|o| self.object_position(o))
            .collect()
    }

    /// True when object `o` has been recovered.
    pub fn is_recovered(&self, o: usize) -> bool {
        self.objects[o].recovered
    }

    /// Objects still in the world.
    pub fn remaining(&self) -> usize {
        self.objects.iter().filter(|o| !o.recovered).count()
    }

    /// The current pose index of the sensor/gripper.
    pub fn robot_pose(&self) -> usize {
        self.robot_pose
    }

    /// Moves the sensor/gripper to pose `p` (checked by the caller).
    pub fn set_robot_pose(&mut self, p: usize) {
        self.robot_pose = p;
    }

    /// Objects whose centre a noise-free sensor at pose `p` would see (inside the view cone,
    /// in range, first hit of the ray towards the centre), in object order.
    pub fn visible_objects(&self, scene: &Scene, p: usize) -> Vec<usize> {
        let pose = &scene.poses[p];
        let qp = self.physics.query_pipeline();
        let origin = vf(pose.position_m);
        self.objects
            .iter()
            .enumerate()
            .filter(|(_, obj)| !obj.recovered)
            .filter_map(|(o, obj)| {
                let cp = scene.view.project(pose, obj.position_m)?;
                let dir = scale(sub(obj.position_m, pose.position_m), 1.0 / cp.dist_m);
                let ray = Ray::new(origin, vf(dir));
                let (hit, _) = qp.cast_ray(&ray, cp.dist_m as f32, true)?;
                (hit == obj.collider).then_some(o)
            })
            .collect()
    }

    /// The depth image from pose `p` (see [`DepthImage`]): one ray per pixel, all through
    /// one query pipeline.
    pub fn depth_image(&self, scene: &Scene, p: usize) -> DepthImage {
        let pose = &scene.poses[p];
        let side = self.depth_pixels;
        let qp = self.physics.query_pipeline();
        let origin = vf(pose.position_m);
        let range = scene.view.range_m as f32;
        let mut depths_m = Vec::with_capacity(side * side);
        for i in 0..side {
            for j in 0..side {
                let (u, v) = DepthImage::pixel_center(side, i, j);
                let dir = scene.view.direction(pose, u, v);
                let ray = Ray::new(origin, vf(dir));
                let t = qp.cast_ray(&ray, range, true).map_or(range, |(_, t)| t);
                depths_m.push(t);
            }
        }
        DepthImage { side, depths_m }
    }

    /// `Detect` from the current pose: noisy sightings of the visible objects and the depth
    /// image.
    pub fn detect(&mut self, scene: &Scene) -> DetectObservation {
        let visible = self.visible_objects(scene, self.robot_pose);
        let depth = self.depth_image(scene, self.robot_pose);
        let mut seen = Vec::with_capacity(visible.len());
        for o in visible {
            if self.miss_rate > 0.0 && self.rng.random::<f64>() < self.miss_rate {
                continue;
            }
            let c = self.objects[o].position_m;
            let mut position_m = c;
            for x in &mut position_m {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                *x += self.sigma_m * z;
            }
            seen.push(Detection {
                object: o,
                position_m,
            });
        }
        DetectObservation {
            seen,
            depth: Some(Arc::new(depth)),
        }
    }

    /// `Recover` from the current pose: removes the closest object inside the reach cone.
    pub fn recover(&mut self, scene: &Scene) -> Option<RecoveredObject> {
        let pose = &scene.poses[self.robot_pose];
        let (o, _) = self
            .objects
            .iter()
            .enumerate()
            .filter(|(_, obj)| !obj.recovered)
            .filter_map(|(o, obj)| {
                scene
                    .reach
                    .project(pose, obj.position_m)
                    .map(|cp| (o, cp.dist_m))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let obj = &mut self.objects[o];
        obj.recovered = true;
        let position_m = obj.position_m;
        self.physics.remove_body(obj.body);
        self.physics.detect_collisions(&(), &());
        Some(RecoveredObject {
            object: o,
            position_m,
        })
    }

    /// Distance from the sensor at pose `p` to object `o`'s centre, metres (for tests).
    pub fn distance_to(&self, scene: &Scene, p: usize, o: usize) -> f64 {
        norm(sub(self.objects[o].position_m, scene.poses[p].position_m))
    }
}
