//! Detection, occlusion, the depth image and recovery, on scenes built by hand.

use infogive_core::domain::Domain;
use infogive_sim::zones::{Placement, ZonesAction, ZonesConfig, ZonesDomain, ZonesObservation};

/// A low sensor (5 cm above the table top, level with the cubes) makes occlusion common:
/// two cubes on the line of sight hide each other.
fn low_sensor(n_objects: usize) -> ZonesConfig {
    ZonesConfig {
        n_zones: 5,
        n_objects,
        sensor_height_m: 0.05,
        // Seen from this low the table tops are foreshortened: wider cones cover them.
        view_half_angle_deg: 30.0,
        reach_half_angle_deg: 20.0,
        ..ZonesConfig::default()
    }
}

/// Table 0 lies along +x; its poses sit on the x axis on the robot's side. Objects at
/// radial offsets `vs` on the table's centre line.
fn scene_on_centre_line(c: &ZonesConfig, vs: &[f64], seed: u64) -> ZonesDomain {
    let probe = ZonesDomain::new(
        ZonesConfig {
            n_objects: 1,
            ..c.clone()
        },
        0,
    )
    .unwrap();
    let t = &probe.scene().tables[0];
    let ps = vs.iter().map(|&v| {
        let (x, y) = t.to_world(0.0, v);
        [x, y]
    });
    ZonesDomain::with_placement(c.clone(), seed, Placement::Explicit(ps.collect())).unwrap()
}

/// The first pose of table 0 whose view cone holds every object.
fn pose_seeing_all(d: &ZonesDomain) -> usize {
    let s = d.scene();
    (1..s.n_poses())
        .find(|&p| {
            s.poses[p].table == Some(0)
                && (0..d.world().n_objects())
                    .filter_map(|o| d.world().object_position(o))
                    .all(|x| s.view.contains(&s.poses[p], x))
        })
        .expect("a pose of table 0 sees both objects")
}

fn detect(d: &mut ZonesDomain) -> infogive_sim::zones::DetectObservation {
    match d.execute(&ZonesAction::Detect).unwrap().observation {
        ZonesObservation::Detect(obs) => obs,
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_object_behind_another_is_not_detected() {
    let c = low_sensor(2);
    // Object 0 in front (near edge side), object 1 behind it on the same line of sight.
    let mut d = scene_on_centre_line(&c, &[-0.1, 0.1], 3);
    let p = pose_seeing_all(&d);
    assert_eq!(d.world().visible_objects(d.scene(), p), vec![0]);
    d.execute(&ZonesAction::Move(p)).unwrap();
    let obs = detect(&mut d);
    let seen: Vec<usize> = obs.seen.iter().map(|s| s.object).collect();
    assert_eq!(seen, vec![0]);
    // The noisy position is near the truth.
    let truth = d.world().object_position(0).unwrap();
    let err: f64 = (0..3)
        .map(|k| (obs.seen[0].position_m[k] - truth[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(err < 6.0 * c.position_sigma_m, "{err}");
    // The depth image knows the hidden object's place is occluded, and the space in front
    // of the first object is empty.
    let hidden = d.world().object_position(1).unwrap();
    assert!(!d.seen_empty(p, &obs, hidden));
    let s = d.scene();
    let front = {
        let q = s.poses[p].position_m;
        [(q[0] + truth[0]) / 2.0, (q[1] + truth[1]) / 2.0, truth[2]]
    };
    if s.view.contains(&s.poses[p], front) {
        assert!(d.seen_empty(p, &obs, front));
    }
}

#[test]
fn the_hidden_object_is_seen_alone() {
    // The same back position without the occluder is visible.
    let c = low_sensor(1);
    let d = scene_on_centre_line(&c, &[0.1], 3);
    let p = pose_seeing_all(&d);
    assert_eq!(d.world().visible_objects(d.scene(), p), vec![0]);
}

#[test]
fn recover_removes_the_closest_object_then_the_hidden_one_shows() {
    let c = low_sensor(2);
    let mut d = scene_on_centre_line(&c, &[-0.1, 0.1], 5);
    let s = d.scene().clone();
    let w = d.world();
    let in_reach =
        |p: usize, o: usize| s.reach.contains(&s.poses[p], w.object_position(o).unwrap());
    // A pose reaching both if there is one, else one reaching the front object.
    let p = (1..s.n_poses())
        .find(|&p| in_reach(p, 0) && in_reach(p, 1))
        .or_else(|| (1..s.n_poses()).find(|&p| in_reach(p, 0)))
        .expect("the front object is reachable");
    let expected = if in_reach(p, 1) && w.distance_to(&s, p, 1) < w.distance_to(&s, p, 0) {
        1
    } else {
        0
    };
    d.execute(&ZonesAction::Move(p)).unwrap();
    let out = d.execute(&ZonesAction::Recover).unwrap();
    match out.observation {
        ZonesObservation::Recover { recovered: Some(r) } => {
            assert_eq!(r.object, expected, "the closest reachable object goes");
            assert_eq!(out.reward, -20.0);
            assert!(d.world().is_recovered(expected));
            assert!(d.world().object_collider(expected).is_none());
            assert_eq!(d.world().remaining(), 1);
        }
        other => panic!("{other:?}"),
    }
    // The occluder is gone from the rapier world: the queries see the object behind it.
    let p = pose_seeing_all(&d);
    d.execute(&ZonesAction::Move(p)).unwrap();
    let obs = detect(&mut d);
    assert_eq!(
        obs.seen.iter().map(|s| s.object).collect::<Vec<_>>(),
        vec![1 - expected]
    );
    assert_eq!(
        expected, 0,
        "from the near side the front object is the closer one"
    );
}

#[test]
fn recover_with_an_empty_reach_cone_fails() {
    let c = ZonesConfig::default();
    let mut d = scene_on_centre_line(&ZonesConfig { n_objects: 1, ..c }, &[0.0], 1);
    // A pose of another table reaches nothing.
    let p = 1 + 2 * 6;
    assert_eq!(d.scene().poses[p].table, Some(2));
    d.execute(&ZonesAction::Move(p)).unwrap();
    let out = d.execute(&ZonesAction::Recover).unwrap();
    assert_eq!(
        out.observation,
        ZonesObservation::Recover { recovered: None }
    );
    assert_eq!(out.reward, -100.0);
    assert!(!d.is_done());
    // Move and Detect rewards; an invalid pose is an error.
    assert_eq!(d.execute(&ZonesAction::Move(0)).unwrap().reward, -1.0);
    assert_eq!(d.execute(&ZonesAction::Detect).unwrap().reward, -5.0);
    assert!(d.execute(&ZonesAction::Move(10_000)).is_err());
}

#[test]
fn depth_image_reports_the_first_surface() {
    let c = ZonesConfig::default();
    let d = scene_on_centre_line(
        &ZonesConfig {
            n_objects: 1,
            ..c.clone()
        },
        &[0.0],
        1,
    );
    let s = d.scene();
    let p = pose_seeing_all(&d);
    let img = d.world().depth_image(s, p);
    assert_eq!(img.depths_m.len(), c.depth_pixels * c.depth_pixels);
    // Every hit point lies on a table slab, on the object, or at the end of the range.
    let o = d.world().object_position(0).unwrap();
    for (pt, &depth) in img.points(&s.poses[p], &s.view).iter().zip(&img.depths_m) {
        let on_top = s.tables.iter().any(|t| {
            let (u, v) = t.to_local(pt[0], pt[1]);
            u.abs() <= t.half_width_m + 2e-3
                && v.abs() <= t.half_depth_m + 2e-3
                && pt[2] <= t.top_z_m() + 2e-3
                && pt[2] >= t.top_z_m() - t.thickness_m - 2e-3
        });
        let on_object = (0..3).all(|k| (pt[k] - o[k]).abs() < c.object_half_size_m + 2e-3);
        let at_range = (f64::from(depth) - c.view_range_m).abs() < 1e-4;
        assert!(on_top || on_object || at_range, "{pt:?} at depth {depth}");
    }
    // The pixel looking at the object stops at its near face.
    let cp = s.view.project(&s.poses[p], o).unwrap();
    let depth = img.depth_at(cp.u, cp.v);
    assert!(
        depth < cp.dist_m && depth > cp.dist_m - 2.0 * c.object_half_size_m,
        "{depth} vs {}",
        cp.dist_m
    );
}
