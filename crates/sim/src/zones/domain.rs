//! [`ZonesDomain`]: the world and the agent's model behind core's [`Domain`] trait.

use crate::zones::acting::{self, Planner};
use crate::zones::belief::{ConeKind, EvidenceRecord, ObjectEstimate, ZonesBelief};
use crate::zones::config::{ZonesConfig, ZonesError};
use crate::zones::observation::{
    DETECT_REWARD, DetectObservation, MOVE_REWARD, RECOVER_FAILURE_REWARD, RECOVER_SUCCESS_REWARD,
    ZonesAction, ZonesObservation,
};
use crate::zones::particles::{Draws, ParticleFilter};
use crate::zones::poses::SensorPose;
use crate::zones::scene::{Cone, Scene, Table, V3};
use crate::zones::world::{Placement, ZonesWorld};
use infogive_core::belief::{FactoredBelief, Layout};
use infogive_core::domain::{Domain, FactorSpec, Outcome};
use infogive_core::info::InfoSpace;
use infogive_core::{CoreError, Result};
use serde::Serialize;

/// The 3D search-and-recover domain (§6.2) on rapier3d.
///
/// Seeding: the world (placement, then sensor noise) uses ChaCha8 stream 0 of `seed`; the
/// agent (initial particles, resampling, jitter, re-seeding) uses streams 1 and up of the same
/// seed, one per update of a belief (`particles::Draws`), so the agent's randomness never
/// shifts the world's, and the planner's predictions never shift the agent's real updates.
pub struct ZonesDomain {
    config: ZonesConfig,
    seed: u64,
    scene: Scene,
    world: ZonesWorld,
    filter: ParticleFilter,
    planner: Planner,
    layout: Layout,
    factors: Vec<FactorSpec>,
    info_space: InfoSpace,
}

/// A true object, for visualization.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectState {
    /// The object (0-based).
    pub object: usize,
    /// Its centre, metres.
    pub position_m: V3,
    /// Its orientation, quaternion (x, y, z, w).
    pub rotation_xyzw: [f64; 4],
    /// Half its edge, metres.
    pub half_size_m: f64,
}

/// One object's particle cloud, for visualization.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParticleCloud {
    /// The object (0-based).
    pub object: usize,
    /// True once recovered.
    pub recovered: bool,
    /// x, metres.
    pub xs: Vec<f64>,
    /// y, metres.
    pub ys: Vec<f64>,
    /// z, metres.
    pub zs: Vec<f64>,
    /// Normalized weights.
    pub weights: Vec<f64>,
}

/// Everything a visualizer draws: tables, true objects, the robot's pose and cones, and the
/// agent's particles.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisualState {
    /// The tables (zones).
    pub tables: Vec<Table>,
    /// The objects still in the world.
    pub objects: Vec<ObjectState>,
    /// The robot's current sensor/gripper pose.
    pub robot_pose: SensorPose,
    /// Its index.
    pub robot_pose_index: usize,
    /// The visibility cone.
    pub view: Cone,
    /// The reachability cone.
    pub reach: Cone,
    /// Per object, the agent's particles.
    pub particles: Vec<ParticleCloud>,
}

impl ZonesDomain {
    /// A domain with objects at random collision-free, settled positions.
    pub fn new(config: ZonesConfig, seed: u64) -> std::result::Result<Self, ZonesError> {
        Self::with_placement(config, seed, Placement::Random)
    }

    /// A domain with the given placement (explicit positions build test scenes by hand).
    pub fn with_placement(
        config: ZonesConfig,
        seed: u64,
        placement: Placement,
    ) -> std::result::Result<Self, ZonesError> {
        config.validate()?;
        let scene = Scene::new(&config)?;
        let world = ZonesWorld::build(&config, &scene, placement, seed)?;
        let filter = ParticleFilter::new(&config, Draws::new(seed));
        let (m, n) = (config.n_objects, config.n_zones);
        let layout = Layout::uniform(m, n).map_err(ZonesError::Core)?;
        let zone_names: Vec<String> = (1..=n).map(|z| format!("Z{z}")).collect();
        let factors = (1..=m)
            .map(|o| FactorSpec {
                name: format!("O{o}"),
                values: zone_names.clone(),
            })
            .collect();
        let info_space = InfoSpace::is_and_is_not(
            &layout,
            |_| (0..n).collect(),
            |is, o, z| {
                if is {
                    format!("In(O{}, Z{})", o + 1, z + 1)
                } else {
                    format!("NotIn(O{}, Z{})", o + 1, z + 1)
                }
            },
        )
        .map_err(ZonesError::Core)?;
        Ok(Self {
            config,
            seed,
            scene,
            world,
            filter,
            planner: Planner::default(),
            layout,
            factors,
            info_space,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &ZonesConfig {
        &self.config
    }

    /// The seed this domain was built with.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The static scene: tables, candidate poses, cones.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The real world (true object positions, the rapier world).
    pub fn world(&self) -> &ZonesWorld {
        &self.world
    }

    /// The robot's current sensor/gripper pose in the real world.
    pub fn robot_pose(&self) -> &SensorPose {
        &self.scene.poses[self.world.robot_pose()]
    }

    /// The agent's point estimate of object `o` (`None` once recovered).
    pub fn estimate(&mut self, belief: &ZonesBelief, o: usize) -> Option<ObjectEstimate> {
        (!belief.is_recovered(o)).then(|| self.filter.estimate(&self.scene, belief, o))
    }

    /// Would the agent's filter count `point` (an object-centre hypothesis) as seen empty by
    /// a `Detect` at pose `pose` that returned `obs`: inside the view cone, in range, and not
    /// occluded according to the observation's depth image? (The negative-evidence test.)
    pub fn seen_empty(&self, pose: usize, obs: &DetectObservation, point: V3) -> bool {
        let rec = EvidenceRecord {
            pose,
            cone: ConeKind::View,
            depth: obs.depth.clone(),
            seen: Vec::new(),
        };
        self.filter.visible(&self.scene, &rec, point)
    }

    /// Panics with a clear message on a belief another domain made: its shape (objects,
    /// particles, zones) says so. The `Domain` methods return no error, and a belief
    /// belongs to the domain that built it.
    fn check_belief(&self, b: &ZonesBelief) {
        let mine = (
            self.config.n_objects,
            self.config.particles_per_object,
            self.config.n_zones,
        );
        let its = (b.n_objects(), b.particles_per_object(), b.n_zones());
        assert_eq!(
            its, mine,
            "a zones belief of (objects, particles, zones) = {its:?} handed to a domain of \
             {mine:?}: a belief belongs to the domain that made it"
        );
    }

    /// What a visualizer needs to draw this step.
    pub fn visual_state(&self, belief: &ZonesBelief) -> VisualState {
        let objects = (0..self.world.n_objects())
            .filter_map(|o| {
                Some(ObjectState {
                    object: o,
                    position_m: self.world.object_position(o)?,
                    rotation_xyzw: self.world.object_rotation(o)?,
                    half_size_m: self.scene.object_half_size_m,
                })
            })
            .collect();
        let particles = (0..belief.n_objects())
            .map(|o| {
                let p = belief.particles(o);
                ParticleCloud {
                    object: o,
                    recovered: belief.is_recovered(o),
                    xs: p.xs.to_vec(),
                    ys: p.ys.to_vec(),
                    zs: p.zs.to_vec(),
                    weights: p.weights.to_vec(),
                }
            })
            .collect();
        VisualState {
            tables: self.scene.tables.clone(),
            objects,
            robot_pose: self.robot_pose().clone(),
            robot_pose_index: self.world.robot_pose(),
            view: self.scene.view,
            reach: self.scene.reach,
            particles,
        }
    }
}

impl Domain for ZonesDomain {
    type Action = ZonesAction;
    type Observation = ZonesObservation;
    type Belief = ZonesBelief;

    fn name(&self) -> &str {
        "zones"
    }

    fn factors(&self) -> Vec<FactorSpec> {
        self.factors.clone()
    }

    fn info_space(&self) -> &InfoSpace {
        &self.info_space
    }

    fn initial_belief(&mut self) -> ZonesBelief {
        ZonesBelief::uniform(
            &self.scene,
            self.config.n_objects,
            self.config.particles_per_object,
            self.filter.draws.start(),
        )
    }

    fn human_facing(&self, belief: &ZonesBelief) -> FactoredBelief {
        self.check_belief(belief);
        let mut flat = Vec::with_capacity(self.layout.len());
        for o in 0..belief.n_objects() {
            belief.extend_with_zone_masses(o, &mut flat);
        }
        FactoredBelief::from_flat(self.layout.clone(), flat, "zones agent belief")
            .expect("particle weights are kept normalized")
    }

    fn plan_actions(&mut self, belief: &ZonesBelief) -> Vec<ZonesAction> {
        self.check_belief(belief);
        self.planner.plan(&self.scene, &mut self.filter, belief)
    }

    fn predict(&mut self, belief: &ZonesBelief, action: &ZonesAction) -> ZonesObservation {
        self.check_belief(belief);
        acting::predict(&self.scene, &mut self.filter, belief, action)
    }

    /// The particle filter. The observation says what happened, so it drives the update
    /// (an observation of another kind than the action is applied as observed).
    fn update(
        &mut self,
        belief: &ZonesBelief,
        action: &ZonesAction,
        observation: &ZonesObservation,
    ) -> ZonesBelief {
        let mut b = belief.clone();
        self.update_in_place(&mut b, action, observation);
        b
    }

    fn update_in_place(
        &mut self,
        b: &mut ZonesBelief,
        _action: &ZonesAction,
        observation: &ZonesObservation,
    ) {
        self.check_belief(b);
        self.filter.draws.begin_update(b.updates);
        b.updates += 1;
        match observation {
            ZonesObservation::Moved { pose } => self.filter.apply_move(&self.scene, b, *pose),
            ZonesObservation::Detect(d) => self.filter.apply_detect(&self.scene, b, d),
            ZonesObservation::Recover { recovered } => {
                self.filter
                    .apply_recover(&self.scene, b, recovered.as_ref())
            }
        }
    }

    fn violates(&self, predicted: &ZonesObservation, actual: &ZonesObservation) -> bool {
        acting::violates(predicted, actual, self.config.violation_distance_m)
    }

    fn execute(&mut self, action: &ZonesAction) -> Result<Outcome<ZonesObservation>> {
        match *action {
            ZonesAction::Move(p) => {
                if p >= self.scene.n_poses() {
                    return Err(CoreError::Domain(format!(
                        "Move({p}): pose index out of range, allowed: 0..{}",
                        self.scene.n_poses()
                    )));
                }
                self.world.set_robot_pose(p);
                Ok(Outcome {
                    observation: ZonesObservation::Moved { pose: p },
                    reward: MOVE_REWARD,
                })
            }
            ZonesAction::Detect => Ok(Outcome {
                observation: ZonesObservation::Detect(self.world.detect(&self.scene)),
                reward: DETECT_REWARD,
            }),
            ZonesAction::Recover => {
                let recovered = self.world.recover(&self.scene);
                let reward = if recovered.is_some() {
                    RECOVER_SUCCESS_REWARD
                } else {
                    RECOVER_FAILURE_REWARD
                };
                Ok(Outcome {
                    observation: ZonesObservation::Recover { recovered },
                    reward,
                })
            }
        }
    }

    fn is_done(&self) -> bool {
        self.world.remaining() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::zones::acting::SeenFrom;

    /// The acting planner keeps each object's cone tests while its particle positions stay
    /// the same: along real episodes its plans are the plans of a planner that keeps nothing,
    /// and it does reuse its tests.
    #[test]
    fn kept_cone_tests_plan_as_fresh_ones() {
        let (mut reused, mut moved) = (0, 0);
        for seed in 0..40 {
            let (n_zones, n_objects) = [(5, 5), (5, 10), (10, 10)][seed as usize % 3];
            let config = ZonesConfig {
                n_zones,
                n_objects,
                ..ZonesConfig::default()
            };
            let mut d = ZonesDomain::new(config, seed).unwrap();
            let mut b = d.initial_belief();
            for _ in 0..120 {
                if d.is_done() {
                    break;
                }
                for o in b.unrecovered().collect::<Vec<_>>() {
                    let searched = d.estimate(&b, o).is_some_and(|e| !e.localized);
                    let before = d
                        .planner
                        .seen_from
                        .get(o)
                        .filter(|s| **s != SeenFrom::default());
                    if let (true, Some(s)) = (searched, before) {
                        let same = s.holds(&b.particles(o));
                        reused += usize::from(same);
                        moved += usize::from(!same);
                    }
                }
                let kept = d.plan_actions(&b);
                let fresh = Planner::default().plan(&d.scene, &mut d.filter, &b);
                assert_eq!(kept, fresh, "N = {n_zones}, M = {n_objects}, seed {seed}");
                // Every object searched for holds the tests of its particles now.
                for o in b.unrecovered().collect::<Vec<_>>() {
                    if d.estimate(&b, o).is_some_and(|e| e.localized) {
                        continue;
                    }
                    let now = SeenFrom::of(&d.scene, &b.particles(o));
                    assert_eq!(d.planner.seen_from[o], now);
                    assert!(now.reverse_lists_invert_pose_lists(d.scene.n_poses()));
                }
                let action = kept[0];
                let outcome = d.execute(&action).unwrap();
                d.update_in_place(&mut b, &action, &outcome.observation);
            }
        }
        assert!(
            reused > 100 && moved > 20,
            "kept tests reused {reused} times, redone after particles moved {moved} times"
        );
    }
}
