//! The agent's particle filters, human-facing factors and information space.

use infogive_core::domain::Domain;
use infogive_sim::zones::{
    Placement, ZonesAction, ZonesBelief, ZonesConfig, ZonesDomain, ZonesObservation,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Particle mass of object `o` inside the view cone of pose `p` (range and angle only).
fn mass_in_cone(d: &ZonesDomain, b: &ZonesBelief, o: usize, p: usize) -> f64 {
    let s = d.scene();
    let ps = b.particles(o);
    (0..ps.xs.len())
        .filter(|&i| s.view.contains(&s.poses[p], [ps.xs[i], ps.ys[i], ps.zs[i]]))
        .map(|i| ps.weights[i])
        .sum()
}

fn step(d: &mut ZonesDomain, b: &ZonesBelief, a: ZonesAction) -> (ZonesBelief, ZonesObservation) {
    let out = d.execute(&a).unwrap();
    let nb = d.update(b, &a, &out.observation);
    (nb, out.observation)
}

#[test]
fn initial_belief_is_uniform_over_zones() {
    let c = ZonesConfig {
        n_zones: 4,
        n_objects: 3,
        particles_per_object: 4000,
        ..ZonesConfig::default()
    };
    let mut d = ZonesDomain::new(c, 1).unwrap();
    let b = d.initial_belief();
    assert!(b.is_normalized());
    let h = d.human_facing(&b);
    assert_eq!(h.num_factors(), 3);
    for o in 0..3 {
        for &m in h.factor(o) {
            assert!((m - 0.25).abs() < 0.03, "{m}");
        }
        // Every particle is on a table top, at resting height.
        let ps = b.particles(o);
        for i in 0..ps.xs.len() {
            assert_eq!(
                d.scene().zone_of(ps.xs[i], ps.ys[i], 1e-9),
                Some(ps.zones[i] as usize)
            );
        }
    }
}

#[test]
fn negative_evidence_moves_mass_out_of_the_seen_region() {
    // One object, on table 3; look at table 0, which is empty.
    let c = ZonesConfig {
        n_objects: 1,
        ..ZonesConfig::default()
    };
    let probe = ZonesDomain::new(c.clone(), 0).unwrap();
    let (x, y) = probe.scene().tables[3].to_world(0.0, 0.0);
    let mut d =
        ZonesDomain::with_placement(c.clone(), 2, Placement::Explicit(vec![[x, y]])).unwrap();
    let b0 = d.initial_belief();
    let p = 2; // table 0, near row, centre column
    let (b1, _) = step(&mut d, &b0, ZonesAction::Move(p));
    let before = mass_in_cone(&d, &b1, 0, p);
    assert!(before > 0.02, "the cone holds some prior mass: {before}");
    let (b2, obs) = step(&mut d, &b1, ZonesAction::Detect);
    match &obs {
        ZonesObservation::Detect(o) => assert!(o.seen.is_empty()),
        other => panic!("{other:?}"),
    }
    let after = mass_in_cone(&d, &b2, 0, p);
    // Exactly: m·ε / (m·ε + 1 − m) with ε the false negative rate, unless resampled.
    let eps = c.false_negative_rate;
    let expected = before * eps / (before * eps + 1.0 - before);
    assert!(after < before * 0.2, "{before} → {after}");
    assert!((after - expected).abs() < 0.02, "{after} vs {expected}");
    // The zone looked at lost mass; the others gained.
    let h1 = d.human_facing(&b1);
    let h2 = d.human_facing(&b2);
    assert!(h2.factor(0)[0] < h1.factor(0)[0]);
    for z in 1..c.n_zones {
        assert!(h2.factor(0)[z] > h1.factor(0)[z]);
    }
    assert!(b2.is_normalized());
}

#[test]
fn a_detection_localizes_its_object() {
    let c = ZonesConfig {
        n_objects: 1,
        ..ZonesConfig::default()
    };
    let probe = ZonesDomain::new(c.clone(), 0).unwrap();
    let (x, y) = probe.scene().tables[0].to_world(0.0, 0.0);
    let mut d =
        ZonesDomain::with_placement(c.clone(), 2, Placement::Explicit(vec![[x, y]])).unwrap();
    let b = d.initial_belief();
    let p = (1..d.scene().n_poses())
        .find(|&p| d.world().visible_objects(d.scene(), p) == vec![0])
        .unwrap();
    let (b, _) = step(&mut d, &b, ZonesAction::Move(p));
    let (b, obs) = step(&mut d, &b, ZonesAction::Detect);
    assert!(matches!(&obs, ZonesObservation::Detect(o) if o.seen.len() == 1));
    let e = d.estimate(&b, 0).unwrap();
    let truth = d.world().object_position(0).unwrap();
    let err = ((e.mode_m[0] - truth[0]).powi(2) + (e.mode_m[1] - truth[1]).powi(2)).sqrt();
    assert!(err < 4.0 * c.position_sigma_m, "mode {err} m off");
    assert!(e.localized);
    assert_eq!(e.zone, 0);
    assert!(d.human_facing(&b).factor(0)[0] > 0.99);
    // The plan now goes straight for it.
    let plan = d.plan_actions(&b);
    assert_eq!(plan.last(), Some(&ZonesAction::Recover));
    assert!(plan.len() <= 2, "{plan:?}");
}

#[test]
fn the_filter_stays_normalized_and_never_depletes() {
    let c = ZonesConfig {
        n_zones: 5,
        n_objects: 5,
        ..ZonesConfig::default()
    };
    let n = c.particles_per_object;
    let mut d = ZonesDomain::new(c, 11).unwrap();
    let mut b = d.initial_belief();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let n_poses = d.scene().n_poses();
    for t in 0..300 {
        let p = rng.random_range(0..n_poses);
        b = step(&mut d, &b, ZonesAction::Move(p)).0;
        b = step(&mut d, &b, ZonesAction::Detect).0;
        // Now and then a recover attempt (mostly failures: more negative evidence).
        if t % 10 == 9 {
            b = step(&mut d, &b, ZonesAction::Recover).0;
        }
        assert!(b.is_normalized(), "step {t}");
        for o in b.unrecovered().collect::<Vec<_>>() {
            let ps = b.particles(o);
            assert!(
                ps.xs
                    .iter()
                    .chain(ps.ys)
                    .chain(ps.zs)
                    .all(|x| x.is_finite())
            );
            let ess = ps.ess();
            assert!(ess >= 0.25 * n as f64, "step {t}, object {o}: ESS {ess}");
            // Not collapsed onto a few points: many distinct positions (1 mm grid).
            let mut cells: Vec<(i64, i64)> = (0..n)
                .map(|i| {
                    (
                        (ps.xs[i] * 1e3).round() as i64,
                        (ps.ys[i] * 1e3).round() as i64,
                    )
                })
                .collect();
            cells.sort_unstable();
            cells.dedup();
            assert!(
                cells.len() >= n / 5,
                "step {t}, object {o}: {} distinct",
                cells.len()
            );
        }
        let h = d.human_facing(&b);
        for o in 0..h.num_factors() {
            assert!((h.factor(o).iter().sum::<f64>() - 1.0).abs() < 1e-9);
        }
    }
}

#[test]
fn info_space_is_in_and_not_in_for_every_object_and_zone() {
    let c = ZonesConfig {
        n_zones: 3,
        n_objects: 2,
        ..ZonesConfig::default()
    };
    let d = ZonesDomain::new(c, 0).unwrap();
    let space = d.info_space();
    assert_eq!(space.len(), 2 * 2 * 3);
    let texts: Vec<&str> = space.iter().map(|i| i.text.as_str()).collect();
    assert_eq!(
        &texts[..4],
        &["In(O1, Z1)", "NotIn(O1, Z1)", "In(O1, Z2)", "NotIn(O1, Z2)"]
    );
    assert_eq!(space.get(5).values, vec![0, 1]); // NotIn(O1, Z3)
    assert_eq!(d.name(), "zones");
    let f = d.factors();
    assert_eq!(f[1].name, "O2");
    assert_eq!(f[1].values, vec!["Z1", "Z2", "Z3"]);
}
