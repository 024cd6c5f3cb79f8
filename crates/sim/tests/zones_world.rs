//! The zones world: placement, settling, layout, configuration checks.

use infogive_sim::zones::{Placement, Scene, ZonesConfig, ZonesDomain, ZonesError, ZonesWorld};
use rapier3d::prelude::*;

fn cfg(n_zones: usize, n_objects: usize) -> ZonesConfig {
    ZonesConfig {
        n_zones,
        n_objects,
        ..ZonesConfig::default()
    }
}

fn build(c: &ZonesConfig, seed: u64) -> (Scene, ZonesWorld) {
    let scene = Scene::new(c).unwrap();
    let world = ZonesWorld::build(c, &scene, Placement::Random, seed).unwrap();
    (scene, world)
}

#[test]
fn placement_is_collision_free_by_rapier_queries() {
    for (n, m) in [(5, 5), (5, 10), (10, 10), (2, 12)] {
        for seed in 0..4 {
            let c = cfg(n, m);
            let (_, world) = build(&c, seed);
            let physics = world.physics();
            let h = c.object_half_size_m as f32;
            for o in 0..m {
                let handle = world.object_collider(o).unwrap();
                let pose = *physics.colliders[handle].position();
                // The cube itself overlaps no other object.
                let cube = Cuboid::new(Vector::new(h, h, h));
                let tables: Vec<ColliderHandle> = (0..n).map(|k| world.table_collider(k)).collect();
                let others: Vec<ColliderHandle> = physics
                    .intersect_shape(pose, &cube, QueryFilter::default().exclude_collider(handle))
                    .map(|(ch, _)| ch)
                    .filter(|ch| !tables.contains(ch))
                    .collect();
                assert!(
                    others.is_empty(),
                    "N={n} M={m} seed={seed}: object {o} overlaps {others:?}"
                );
                // Shrunk by 2 mm it does not reach into the table either: it rests on top.
                let shrunk = Cuboid::new(Vector::new(h - 0.002, h - 0.002, h - 0.002));
                let hits = physics
                    .intersect_shape(
                        pose,
                        &shrunk,
                        QueryFilter::default().exclude_collider(handle),
                    )
                    .count();
                assert_eq!(
                    hits, 0,
                    "N={n} M={m} seed={seed}: object {o} sinks into a table"
                );
                // Control: grown by 1 mm it touches its table, so the queries see the world.
                let grown = Cuboid::new(Vector::new(h + 0.001, h + 0.001, h + 0.001));
                let touching: Vec<ColliderHandle> = physics
                    .intersect_shape(
                        pose,
                        &grown,
                        QueryFilter::default().exclude_collider(handle),
                    )
                    .map(|(ch, _)| ch)
                    .collect();
                assert!(
                    touching.iter().any(|ch| tables.contains(ch)),
                    "object {o} floats"
                );
            }
        }
    }
}

#[test]
fn settled_objects_rest_on_a_table_top() {
    for seed in 0..5 {
        let c = cfg(5, 8);
        let (scene, world) = build(&c, seed);
        let report = world.settle_report();
        assert!(report.at_rest, "seed {seed}: {report:?}");
        assert!(report.steps < c.settle_step_limit);
        assert!(report.max_speed_mps < c.settle_speed_mps);
        for o in 0..c.n_objects {
            let p = world.object_position(o).unwrap();
            let rest_z = c.table_height_m + c.object_half_size_m;
            assert!(
                (p[2] - rest_z).abs() < 1e-3,
                "seed {seed}: object {o} at z = {}",
                p[2]
            );
            assert!(
                scene.zone_of(p[0], p[1], 1e-3).is_some(),
                "object {o} is off the tables"
            );
            // It fell straight down: it moved little sideways.
            let s = world.object_spawn(o);
            let drift = ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2)).sqrt();
            assert!(drift < 0.01, "object {o} drifted {drift} m while settling");
            // Settled objects are fixed: nothing moves any more.
            let handle = world.object_collider(o).unwrap();
            let body = world.physics().colliders[handle].parent().unwrap();
            assert!(world.physics().bodies[body].is_fixed());
        }
    }
}

#[test]
fn same_seed_same_positions_other_seed_other_positions() {
    let c = cfg(10, 10);
    let (_, a) = build(&c, 42);
    let (_, b) = build(&c, 42);
    let (_, other) = build(&c, 43);
    assert_eq!(a.object_positions(), b.object_positions());
    assert_ne!(a.object_positions(), other.object_positions());
}

#[test]
fn tables_lie_on_a_ring_without_overlapping() {
    for n in [2, 3, 5, 10, 32] {
        let scene = Scene::new(&cfg(n, 1)).unwrap();
        assert_eq!(scene.tables.len(), n);
        for t in &scene.tables {
            let r = (t.top_center_m[0].powi(2) + t.top_center_m[1].powi(2)).sqrt();
            assert!((r - scene.ring_radius_m).abs() < 1e-9);
        }
        // Adjacent tables: no corner of one lies on the other.
        for k in 0..n {
            let next = &scene.tables[(k + 1) % n];
            for c in scene.tables[k].corners_m() {
                let (u, v) = next.to_local(c[0], c[1]);
                assert!(
                    u.abs() > next.half_width_m || v.abs() > next.half_depth_m,
                    "N={n}: tables {k} and {} overlap",
                    (k + 1) % n
                );
            }
        }
        // Home plus poses_radial × poses_tangential per table.
        assert_eq!(scene.n_poses(), 1 + n * 6);
        assert_eq!(scene.poses[0].label, "home");
    }
}

#[test]
fn validate_names_the_field_and_range() {
    let bad = ZonesConfig {
        false_negative_rate: 0.0,
        ..ZonesConfig::default()
    };
    match bad.validate() {
        Err(ZonesError::Config { field, allowed, .. }) => {
            assert_eq!(field, "false_negative_rate");
            assert_eq!(allowed, "(0, 1)");
        }
        other => panic!("expected a config error, got {other:?}"),
    }
    let bad = ZonesConfig {
        n_zones: 1,
        ..ZonesConfig::default()
    };
    let e = ZonesDomain::new(bad, 0).err().unwrap();
    assert!(e.to_string().contains("n_zones = 1"), "{e}");
    assert!(e.to_string().contains("2..=32"), "{e}");
    let bad = ZonesConfig {
        object_half_size_m: 0.15,
        ..ZonesConfig::default()
    };
    assert!(matches!(
        bad.validate(),
        Err(ZonesError::CubeDoesNotFit {
            half_size_m: 0.15,
            ..
        })
    ));
}

#[test]
fn a_cone_too_narrow_to_cover_the_tables_is_rejected() {
    let bad = ZonesConfig {
        reach_half_angle_deg: 2.0,
        ..ZonesConfig::default()
    };
    let e = Scene::new(&bad).err().unwrap();
    assert!(
        matches!(e, ZonesError::Coverage { cone: "reach", .. }),
        "{e}"
    );
}

/// Home looks along +x, at table 0 only: its cones cover parts of table 0 that no table
/// pose covers on the other tables, so checking table 0 alone let this config through
/// (tables 1–4 each had 22 of their 242 sample points, view and reach, uncovered).
#[test]
fn coverage_is_checked_on_every_table_not_only_the_one_home_looks_at() {
    let wide_tables = ZonesConfig {
        table_width_m: 2.0,
        poses_tangential: 2,
        poses_radial: 1,
        view_half_angle_deg: 35.0,
        view_range_m: 3.0,
        reach_half_angle_deg: 35.0,
        reach_range_m: 3.0,
        ..ZonesConfig::default()
    };
    wide_tables.validate().unwrap();
    let e = Scene::new(&wide_tables).err().unwrap();
    assert!(
        matches!(e, ZonesError::Coverage { table, .. } if table > 0),
        "{e}"
    );
    assert!(ZonesDomain::new(wide_tables, 0).is_err());
}

/// The configs the experiments and tests use all pass the coverage check: the defaults with
/// 2 to 32 zones and 1 to 64 objects (experiments/*.toml set only `n_zones` and
/// `n_objects` in `[zones]`), and the wider cones of the sensing tests.
#[test]
fn the_default_geometry_covers_every_table() {
    for n_zones in 2..=32 {
        Scene::new(&cfg(n_zones, 5)).unwrap();
    }
    for n_objects in [1, 3, 5, 10, 64] {
        Scene::new(&cfg(5, n_objects)).unwrap();
    }
    Scene::new(&ZonesConfig {
        view_half_angle_deg: 30.0,
        reach_half_angle_deg: 20.0,
        ..ZonesConfig::default()
    })
    .unwrap();
}

/// `table_gap_m` sets the ring radius; the nearest points of neighbouring tables (their
/// inner corners) are then `table_gap_m · cos(π/N)` apart for N ≥ 3, `table_gap_m` for
/// N = 2, and farther when `min_ring_radius_m` sets a larger radius (docs/CONFIG.md).
#[test]
fn neighbouring_tables_are_gap_times_cos_pi_over_n_apart() {
    let gap = ZonesConfig::default().table_gap_m;
    for n_zones in [2, 3, 4, 5, 10, 32] {
        let c = ZonesConfig {
            min_ring_radius_m: 0.0,
            ..cfg(n_zones, 1)
        };
        let scene = Scene::new(&c).unwrap();
        let expected = if n_zones == 2 {
            gap
        } else {
            gap * (std::f64::consts::PI / n_zones as f64).cos()
        };
        let nearest = nearest_edge_distance(&scene.tables[0], &scene.tables[1]);
        assert!(
            (nearest - expected).abs() < 1e-9,
            "N={n_zones}: {nearest} vs {expected}"
        );
        if n_zones > 2 {
            // The nearest points are the inner corners: counter-clockwise of table 0 and
            // clockwise of table 1.
            let [a, b] = [
                scene.tables[0].corners_m()[1],
                scene.tables[1].corners_m()[0],
            ];
            let corners = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            assert!((corners - expected).abs() < 1e-9, "N={n_zones}: {corners}");
        }
    }
    // With the defaults the minimum radius binds for N = 5 (R = 1 m): 0.455 m apart.
    let scene = Scene::new(&cfg(5, 1)).unwrap();
    let nearest = nearest_edge_distance(&scene.tables[0], &scene.tables[1]);
    assert!(nearest > gap && (nearest - 0.455).abs() < 1e-3, "{nearest}");
}

/// The smallest distance between the outlines of two table tops (which do not overlap).
fn nearest_edge_distance(a: &infogive_sim::zones::Table, b: &infogive_sim::zones::Table) -> f64 {
    fn point_to_segment(p: [f64; 3], s0: [f64; 3], s1: [f64; 3]) -> f64 {
        let (dx, dy) = (s1[0] - s0[0], s1[1] - s0[1]);
        let t = (((p[0] - s0[0]) * dx + (p[1] - s0[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        ((p[0] - s0[0] - t * dx).powi(2) + (p[1] - s0[1] - t * dy).powi(2)).sqrt()
    }
    let (ca, cb) = (a.corners_m(), b.corners_m());
    let mut nearest = f64::INFINITY;
    for i in 0..4 {
        for j in 0..4 {
            let (a0, a1) = (ca[i], ca[(i + 1) % 4]);
            let (b0, b1) = (cb[j], cb[(j + 1) % 4]);
            // Two segments that do not cross are nearest at an endpoint of one of them.
            for d in [
                point_to_segment(a0, b0, b1),
                point_to_segment(a1, b0, b1),
                point_to_segment(b0, a0, a1),
                point_to_segment(b1, a0, a1),
            ] {
                nearest = nearest.min(d);
            }
        }
    }
    nearest
}

/// Cubes dropped from 0.5 m with a limit of 10 steps (1/6 s) are still falling: building
/// that world is an error naming both keys, not a world frozen in mid-air.
#[test]
fn objects_not_at_rest_within_the_step_limit_are_an_error() {
    let short = ZonesConfig {
        settle_step_limit: 10,
        drop_height_m: 0.5,
        ..ZonesConfig::default()
    };
    short.validate().unwrap();
    let scene = Scene::new(&short).unwrap();
    let e = ZonesWorld::build(&short, &scene, Placement::Random, 0)
        .err()
        .unwrap();
    assert!(
        matches!(e, ZonesError::NotAtRest { steps: 10, .. }),
        "{e:?}"
    );
    let text = e.to_string();
    for key in [
        "zones.settle_step_limit = 10",
        "zones.drop_height_m",
        "did not come to rest within",
    ] {
        assert!(text.contains(key), "{key} missing from: {text}");
    }
    assert!(ZonesDomain::new(short.clone(), 0).is_err());
    // The same drop with the default limit settles.
    let enough = ZonesConfig {
        settle_step_limit: ZonesConfig::default().settle_step_limit,
        ..short
    };
    let world = ZonesWorld::build(&enough, &scene, Placement::Random, 0).unwrap();
    assert!(world.settle_report().at_rest);
}

/// The default config settles well within its step limit for every seed tried (seeds 0..300
/// and 300 spread over the u64 range, as the runner's mixed trial seeds are), so the error
/// above does not fire on the experiments' configs. 1,800 worlds take well under a second.
#[test]
fn default_worlds_settle_within_the_step_limit() {
    let limit = ZonesConfig::default().settle_step_limit;
    for (n, m) in [(5, 5), (5, 10), (10, 10)] {
        let c = cfg(n, m);
        let scene = Scene::new(&c).unwrap();
        let (mut fewest, mut most) = (usize::MAX, 0);
        let spread = (0..300u64).map(|i| i.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        for seed in (0..300u64).chain(spread) {
            let world = ZonesWorld::build(&c, &scene, Placement::Random, seed)
                .unwrap_or_else(|e| panic!("N={n} M={m} seed={seed}: {e}"));
            let steps = world.settle_report().steps;
            fewest = fewest.min(steps);
            most = most.max(steps);
        }
        println!("N={n} M={m}: {fewest} to {most} settle steps, limit {limit}");
        assert!(most <= limit / 10, "N={n} M={m}: {most} steps");
    }
}

#[test]
fn explicit_positions_are_checked() {
    let c = cfg(5, 2);
    let scene = Scene::new(&c).unwrap();
    let t = &scene.tables[0];
    let (x, y) = t.to_world(0.0, 0.0);
    // Two cubes on top of each other collide.
    let e = ZonesWorld::build(
        &c,
        &scene,
        Placement::Explicit(vec![[x, y], [x + 0.01, y]]),
        0,
    )
    .err()
    .unwrap();
    assert!(
        matches!(e, ZonesError::ExplicitPosition { object: 1, .. }),
        "{e}"
    );
    // Off the tables.
    let e = ZonesWorld::build(&c, &scene, Placement::Explicit(vec![[0.0, 0.0], [x, y]]), 0)
        .err()
        .unwrap();
    assert!(
        matches!(e, ZonesError::ExplicitPosition { object: 0, .. }),
        "{e}"
    );
    // Wrong count.
    assert!(ZonesWorld::build(&c, &scene, Placement::Explicit(vec![[x, y]]), 0).is_err());
    // Fine, and they stay where they were put.
    let w = ZonesWorld::build(
        &c,
        &scene,
        Placement::Explicit(vec![[x, y], [x, y + 0.1]]),
        0,
    )
    .unwrap();
    let p = w.object_position(1).unwrap();
    assert!(
        (p[0] - x).abs() < 2e-3 && (p[1] - y - 0.1).abs() < 2e-3,
        "{p:?}"
    );
}
