//! Input a user of the domains may hand them directly, which once panicked later or grew
//! without bound: a move to a pose the scene lacks, a NaN point in a cone, a type index at
//! the top of its range, a zero drop height, an object gap too wide for the table tops, and
//! an endless stream of Detects.

use infogive_core::domain::Domain;
use infogive_core::observer::NoObserver;
use infogive_core::prelude::*;
use infogive_sim::gridworld::{GridAction, GridConfig, GridDomain};
use infogive_sim::zones::belief::{MAX_EVIDENCE_DEPTH_BYTES, MAX_EVIDENCE_RECORDS};
use infogive_sim::zones::{
    DepthImage, DetectObservation, Placement, Scene, ZonesAction, ZonesConfig, ZonesDomain,
    ZonesError, ZonesObservation, ZonesWorld,
};
use std::sync::Arc;

#[test]
fn a_move_to_a_pose_the_scene_lacks_leaves_the_belief_where_it_was() {
    let mut d = ZonesDomain::new(ZonesConfig::default(), 7).unwrap();
    let b = d.initial_belief();
    let far = d.scene().n_poses() + 5;
    let moved = d.update(
        &b,
        &ZonesAction::Move(0),
        &ZonesObservation::Moved { pose: far },
    );
    assert_eq!(moved.pose(), b.pose());
    // Planning and sensing from it work as from the start.
    assert!(!d.plan_actions(&moved).is_empty());
    let empty = ZonesObservation::Detect(DetectObservation {
        seen: Vec::new(),
        depth: None,
    });
    let after = d.update(&moved, &ZonesAction::Detect, &empty);
    assert!(after.particles(0).weights.iter().all(|w| w.is_finite()));
}

#[test]
fn a_nan_point_is_in_no_cone() {
    let d = ZonesDomain::new(ZonesConfig::default(), 1).unwrap();
    let s = d.scene();
    for pose in &s.poses {
        for p in [
            [f64::NAN, 0.0, 0.8],
            [1.0, f64::NAN, 0.8],
            [f64::INFINITY, 0.0, 0.8],
        ] {
            assert!(!s.view.contains(pose, p) && !s.reach.contains(pose, p));
        }
    }
}

#[test]
fn the_largest_type_index_is_a_typed_error_not_an_overflow() {
    let mut g = GridDomain::new(GridConfig::new(3, 1), 0).unwrap();
    let err = g.execute(&GridAction::Recover(usize::MAX)).unwrap_err();
    assert!(err.to_string().contains("18446744073709551616"), "{err}");
    assert_eq!(
        GridAction::Detect(usize::MAX).to_string(),
        "Detect(T18446744073709551616)"
    );
}

#[test]
fn a_zero_drop_height_is_out_of_range_rather_than_a_placement_that_always_fails() {
    let zero = ZonesConfig {
        drop_height_m: 0.0,
        ..ZonesConfig::default()
    };
    let err = zero.validate().unwrap_err().to_string();
    assert!(err.contains("zones.drop_height_m"), "{err}");
    let least = ZonesConfig {
        drop_height_m: 0.001,
        ..ZonesConfig::default()
    };
    assert!(ZonesDomain::new(least, 3).is_ok());
}

/// The start puts particles on every table in turn (a stratified start at exactly 1/N a
/// zone), so fewer particles than tables cannot start uniform: a config error, not a belief
/// whose weights sum to less than 1.
#[test]
fn fewer_particles_than_tables_is_a_config_error() {
    let few = ZonesConfig {
        n_zones: 16,
        particles_per_object: 12,
        ..ZonesConfig::default()
    };
    let err = few.validate().unwrap_err().to_string();
    assert!(
        err.contains("zones.particles_per_object") && err.contains("16..=100000"),
        "{err}"
    );
    let enough = ZonesConfig {
        particles_per_object: 16,
        ..few
    };
    let mut d = ZonesDomain::new(enough, 3).unwrap();
    assert!(d.initial_belief().is_normalized());
}

/// With the defaults' 0.4 m table depth and 0.025 m half size, a gap of 0.2 m leaves
/// placement no room (0.2 − √2·0.025 − 0.2 < 0): once it passed validation and panicked
/// sampling an empty range.
#[test]
fn an_object_gap_too_wide_for_the_table_tops_is_a_config_error_not_a_panic() {
    let wide = ZonesConfig {
        object_gap_m: 0.2,
        ..ZonesConfig::default()
    };
    let err = wide.validate().unwrap_err();
    assert!(matches!(err, ZonesError::CubeDoesNotFit { .. }), "{err:?}");
    let text = err.to_string();
    for key in [
        "zones.object_gap_m = 0.2",
        "zones.object_half_size_m = 0.025",
        "zones.table_width_m",
        "zones.table_depth_m",
        "< min(zones.table_width_m, zones.table_depth_m) = 0.4",
    ] {
        assert!(text.contains(key), "{key} missing from: {text}");
    }
    assert!(ZonesDomain::new(wide.clone(), 0).is_err());
    assert!(Scene::new(&wide).is_err());
    // The world builder checks the config itself, whatever scene it is handed.
    let scene = Scene::new(&ZonesConfig::default()).unwrap();
    assert!(ZonesWorld::build(&wide, &scene, Placement::Random, 0).is_err());
    // Just inside the bound (0.2 − √2·0.025 = 0.1646) placement has room and succeeds.
    let narrow = ZonesConfig {
        object_gap_m: 0.16,
        n_objects: 3,
        ..ZonesConfig::default()
    };
    narrow.validate().unwrap();
    for seed in 0..5 {
        ZonesDomain::new(narrow.clone(), seed).unwrap();
    }
}

#[test]
fn the_negative_evidence_kept_is_bounded() {
    let cfg = ZonesConfig {
        depth_pixels: 256,
        ..ZonesConfig::default()
    };
    let side = cfg.depth_pixels;
    let mut d = ZonesDomain::new(cfg, 2).unwrap();
    let mut b = d.initial_belief();
    let detect = ZonesObservation::Detect(DetectObservation {
        seen: Vec::new(),
        depth: Some(Arc::new(DepthImage {
            side,
            depths_m: vec![0.05; side * side],
        })),
    });
    let image_bytes = side * side * 4;
    let most = MAX_EVIDENCE_DEPTH_BYTES / image_bytes;
    for _ in 0..most + 40 {
        d.update_in_place(&mut b, &ZonesAction::Detect, &detect);
    }
    assert_eq!(
        b.history().len(),
        most,
        "the newest records within the byte bound"
    );
    // Records without an image are bounded by count.
    let miss = ZonesObservation::Recover { recovered: None };
    for _ in 0..MAX_EVIDENCE_RECORDS + 10 {
        d.update_in_place(&mut b, &ZonesAction::Recover, &miss);
    }
    assert_eq!(b.history().len(), MAX_EVIDENCE_RECORDS);
    assert!(b.history().iter().all(|r| r.depth.is_none()));
}

#[test]
fn a_depth_image_short_of_its_pixels_occludes_nothing_where_it_has_none() {
    let mut d = ZonesDomain::new(ZonesConfig::default(), 4).unwrap();
    let b = d.initial_belief();
    for (side, depths_m) in [(24, Vec::new()), (0, Vec::new()), (24, vec![0.5; 10])] {
        let detect = ZonesObservation::Detect(DetectObservation {
            seen: Vec::new(),
            depth: Some(Arc::new(DepthImage { side, depths_m })),
        });
        let after = d.update(&b, &ZonesAction::Detect, &detect);
        let total: f64 = after.particles(0).weights.iter().sum();
        assert!((total - 1.0).abs() < 1e-9, "side {side}: {total}");
    }
}

#[test]
#[should_panic(expected = "a belief belongs to the domain that made it")]
fn a_zones_belief_of_another_domain_is_refused_by_name() {
    let mut three = ZonesDomain::new(
        ZonesConfig {
            n_objects: 3,
            ..ZonesConfig::default()
        },
        1,
    )
    .unwrap();
    let foreign = three.initial_belief();
    let mut five = ZonesDomain::new(ZonesConfig::default(), 1).unwrap();
    five.plan_actions(&foreign);
}

#[test]
#[should_panic(expected = "a belief belongs to the domain that made it")]
fn a_grid_belief_of_another_domain_is_refused_by_name() {
    let mut small = GridDomain::new(GridConfig::new(2, 1), 0).unwrap();
    let foreign = small.initial_belief();
    let large = GridDomain::new(GridConfig::new(5, 1), 0).unwrap();
    large.human_facing(&foreign);
}

/// A planning score whose weights do not fit the domain is an error at the episode's start,
/// before anything (the planner, or the runner's check for a step with nothing to tell)
/// could use it; that check once panicked on it first.
#[test]
fn a_planning_score_on_another_layout_is_an_error_not_a_panic() {
    let config = ZonesConfig {
        n_objects: 3,
        ..ZonesConfig::default()
    };
    let weights = |objects| Weights::repeated(&[100.0, 50.0, 10.0, 10.0, 1.0], objects).unwrap();
    let truth = EntropyScore::new(weights(3), ScoreParams::default()).unwrap();
    let planning = EntropyScore::new(weights(2), ScoreParams::default()).unwrap();
    let start = FactoredBelief::uniform(Layout::uniform(3, 5).unwrap());
    let forward = SymmetricNoise::new(0.0).unwrap();
    let human = Human {
        forward: &forward,
        score: &truth,
        start: &start,
    };
    let mut d = ZonesDomain::new(config, 2).unwrap();
    let err = run_episode(
        &mut d,
        &human,
        &mut KnownScore(&planning),
        &EpisodeConfig::default(),
        &mut NoObserver,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("do not match the weights"), "{err}");
}
