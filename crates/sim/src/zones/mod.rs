//! Domain 2 of the paper (§6.2): 3D search-and-recover over N zones, on rapier3d.
//!
//! M cube objects rest at random, collision-free, physically settled positions on N tables
//! (the zones) laid out on a ring around a fixed-base robot at the origin. The robot moves
//! its sensor/gripper between candidate poses (`Move`, reward −1), detects every unoccluded
//! object in its visibility cone (`Detect`, −5: noisy positions plus a depth image, the
//! negative evidence), and recovers the closest object in its reachability cone
//! (`Recover`, −20, or −100 when the cone holds none). The episode ends when all M objects
//! are recovered.
//!
//! The agent's belief is one particle cloud per object over its continuous position
//! ([`belief`], updated by the filter in [`particles`]); the human-facing factors are, per
//! object, its distribution over the N zones (the particle mass on each table, B_A(In(o, z))), and the information space is
//! In(o, z) and NotIn(o, z) for every object and zone, plus null. The acting plan is
//! computed under the maximum-likelihood determinization ([`acting`]).
//!
//! | module | holds |
//! |---|---|
//! | [`config`] | [`ZonesConfig`] (serde, documented defaults and units), [`ZonesError`] |
//! | [`scene`] | tables, cones, the static map the agent knows |
//! | [`poses`] | candidate sensor poses |
//! | [`world`] | the rapier world: placement, settling, detection, recovery |
//! | [`observation`] | actions, observations, rewards |
//! | [`belief`] | the agent's belief: a particle cloud per object |
//! | [`particles`] | the particle filter that updates it |
//! | `histogram` | particles by grid cell, for the filters' mode estimates |
//! | `cone_batch` | one table's view cones, tested lane by lane |
//! | [`acting`] | acting plan, predictions, violations |
//! | [`domain`] | [`ZonesDomain`], the [`Domain`](infogive_core::domain::Domain) |
//!
//! ```
//! use infogive_core::domain::Domain;
//! use infogive_sim::zones::{ZonesConfig, ZonesDomain};
//!
//! let mut domain = ZonesDomain::new(ZonesConfig::default(), 7).unwrap();
//! let mut belief = domain.initial_belief();
//! let mut steps = 0;
//! while !domain.is_done() && steps < 500 {
//!     for action in domain.plan_actions(&belief) {
//!         let predicted = domain.predict(&belief, &action);
//!         let outcome = domain.execute(&action).unwrap();
//!         belief = domain.update(&belief, &action, &outcome.observation);
//!         steps += 1;
//!         if domain.violates(&predicted, &outcome.observation) {
//!             break; // replan
//!         }
//!     }
//! }
//! assert!(domain.is_done());
//! let human_facing = domain.human_facing(&belief);
//! assert_eq!(human_facing.num_factors(), 5);
//! ```

pub mod acting;
pub mod belief;
mod cone_batch;
pub mod config;
pub mod domain;
mod histogram;
pub mod observation;
pub mod particles;
pub mod poses;
pub mod scene;
pub mod world;

pub use belief::{ObjectEstimate, ParticleView, ZonesBelief};
pub use config::{ZonesConfig, ZonesError};
pub use domain::{ObjectState, ParticleCloud, VisualState, ZonesDomain};
pub use observation::{
    DepthImage, DetectObservation, Detection, RecoveredObject, ZonesAction, ZonesObservation,
};
pub use poses::SensorPose;
pub use scene::{Cone, Scene, Table};
pub use world::{Placement, SettleReport, ZonesWorld};
