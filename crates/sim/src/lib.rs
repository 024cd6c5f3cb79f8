//! # infogive-sim
//!
//! Domains for infogive: the 2D search-and-recover gridworld (§6.1) and the 3D
//! search-and-recover zones on rapier3d (§6.2). Each implements
//! [`infogive_core::domain::Domain`], which the determinize-and-replan runner drives.
//!
//! - [`gridworld`]: an N×N grid, M objects of K types, Move / Detect / Recover, a per-cell
//!   belief over `T1..TK, empty` and a snake-sweep acting plan.
//! - `zones`: M objects in N zones of a rapier3d scene.
//!
//! ```
//! use infogive_core::domain::Domain;
//! use infogive_sim::gridworld::{GridAction, GridConfig, GridDomain, GridObservation};
//!
//! // A 4×4 grid with 2 objects of 4 types, the agent at (0, 0), a noise-free sensor.
//! let mut domain = GridDomain::new(GridConfig::new(4, 2), 7).unwrap();
//! let belief = domain.initial_belief();
//! let plan = domain.plan_actions(&belief);
//! assert_eq!(plan[0], GridAction::Detect(0));
//! assert_eq!(plan[0].to_string(), "Detect(T1)");
//!
//! // Take the first action in the world and filter the belief.
//! let outcome = domain.execute(&plan[0]).unwrap();
//! assert_eq!(outcome.reward, -5.0);
//! let predicted = domain.predict(&belief, &plan[0]);
//! assert_eq!(predicted, GridObservation::Detect(false));
//! let belief = domain.update(&belief, &plan[0], &outcome.observation);
//! assert!((belief.cell(0).iter().sum::<f64>() - 1.0).abs() < 1e-12);
//! ```
#![warn(missing_docs)]

pub mod gridworld;
pub mod zones;
