//! The agent's particle filters, human-facing factors and information space.

use infogive_core::domain::Domain;
use infogive_sim::zones::{
    DetectObservation, Placement, ZonesAction, ZonesBelief, ZonesConfig, ZonesDomain,
    ZonesObservation,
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

/// The agent starts where the human does (§6.2: both beliefs uniform): every zone holds
/// exactly 1/N of each object's mass, whatever N and the particle count, and the particles
/// are spread over each table top rather than stacked.
#[test]
fn initial_belief_is_uniform_over_zones() {
    for (n_zones, particles) in [(4, 4000), (5, 200), (7, 200), (10, 201)] {
        let c = ZonesConfig {
            n_zones,
            n_objects: 3,
            particles_per_object: particles,
            ..ZonesConfig::default()
        };
        let mut d = ZonesDomain::new(c, 1).unwrap();
        let b = d.initial_belief();
        assert!(b.is_normalized());
        let h = d.human_facing(&b);
        assert_eq!(h.num_factors(), 3);
        let uniform = 1.0 / n_zones as f64;
        for o in 0..3 {
            for &m in h.factor(o) {
                assert!((m - uniform).abs() < 1e-12, "N = {n_zones}: zone mass {m}");
            }
            let ps = b.particles(o);
            for i in 0..ps.xs.len() {
                // Every particle is on a table top, at resting height.
                assert_eq!(
                    d.scene().zone_of(ps.xs[i], ps.ys[i], 1e-9),
                    Some(ps.zones[i] as usize)
                );
            }
            for zone in 0..n_zones {
                let on: Vec<usize> = (0..ps.xs.len())
                    .filter(|&i| ps.zones[i] as usize == zone)
                    .collect();
                let distinct = on
                    .iter()
                    .map(|&i| (ps.xs[i].to_bits(), ps.ys[i].to_bits()))
                    .collect::<std::collections::HashSet<_>>();
                assert_eq!(distinct.len(), on.len(), "N = {n_zones}: stacked particles");
            }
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

/// Particle mass of object `o` on table `zone`.
fn mass_on_zone(b: &ZonesBelief, o: usize, zone: usize) -> f64 {
    let ps = b.particles(o);
    (0..ps.xs.len())
        .filter(|&i| usize::from(ps.zones[i]) == zone)
        .map(|i| ps.weights[i])
        .sum()
}

/// Particle mass of object `o` within `radius_m` of `p` (in x and y).
fn mass_near(b: &ZonesBelief, o: usize, p: [f64; 3], radius_m: f64) -> f64 {
    let ps = b.particles(o);
    (0..ps.xs.len())
        .filter(|&i| (ps.xs[i] - p[0]).powi(2) + (ps.ys[i] - p[1]).powi(2) <= radius_m.powi(2))
        .map(|i| ps.weights[i])
        .sum()
}

/// The weighted mean (x, y) of object `o`'s particles and their RMS distance from it.
fn mean_and_spread(b: &ZonesBelief, o: usize) -> ([f64; 2], f64) {
    let ps = b.particles(o);
    let mut mean = [0.0, 0.0];
    for i in 0..ps.xs.len() {
        mean[0] += ps.weights[i] * ps.xs[i];
        mean[1] += ps.weights[i] * ps.ys[i];
    }
    let variance: f64 = (0..ps.xs.len())
        .map(|i| ps.weights[i] * ((ps.xs[i] - mean[0]).powi(2) + (ps.ys[i] - mean[1]).powi(2)))
        .sum();
    (mean, variance.sqrt())
}

/// The table the object's true centre rests on.
fn true_zone(d: &ZonesDomain, o: usize) -> usize {
    let p = d.world().object_position(o).unwrap();
    d.scene().snap(p[0], p[1]).0
}

/// For 12 worlds, 300 random moves, each with a Detect (and a Recover every tenth): the
/// filter neither loses an object nor collapses onto a point. Until an object is first seen
/// its true table keeps at least 2% of its mass (the prior gives 20%; the lowest seen was
/// 4.2%). From then on, until it is recovered, at least 90% lies within 5 cm of it (lowest
/// seen 95.5%), and the cloud is not overconfident: its mean is within 4 spreads (RMS
/// distance from the mean) of the truth (at most 2.12 seen). A filter with no jitter that
/// resamples on every update collapses and fails the last; one without sensor resetting
/// fails it from the first detection. (The ESS and distinct-position checks this replaces
/// held by construction: every update leaves the ESS above `resample_ess_fraction · n` or
/// resamples to uniform weights, and jitter spreads even a collapsed cloud over many 1 mm
/// cells.)
#[test]
fn the_filter_stays_normalized_and_never_loses_an_object() {
    let c = ZonesConfig {
        n_zones: 5,
        n_objects: 5,
        ..ZonesConfig::default()
    };
    let (mut undetected_checks, mut detected_checks) = (0, 0);
    for seed in 0..12 {
        let mut d = ZonesDomain::new(c.clone(), seed).unwrap();
        let mut b = d.initial_belief();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n_poses = d.scene().n_poses();
        let mut seen = vec![false; c.n_objects];
        for t in 0..300 {
            let p = rng.random_range(0..n_poses);
            b = step(&mut d, &b, ZonesAction::Move(p)).0;
            let (after, obs) = step(&mut d, &b, ZonesAction::Detect);
            b = after;
            if let ZonesObservation::Detect(o) = &obs {
                for s in &o.seen {
                    seen[s.object] = true;
                }
            }
            // Now and then a recover attempt (mostly failures: more negative evidence).
            if t % 10 == 9 {
                b = step(&mut d, &b, ZonesAction::Recover).0;
            }
            assert!(b.is_normalized(), "seed {seed}, step {t}");
            for o in b.unrecovered().collect::<Vec<_>>() {
                let ps = b.particles(o);
                assert!(
                    ps.xs
                        .iter()
                        .chain(ps.ys)
                        .chain(ps.zs)
                        .all(|x| x.is_finite())
                );
                let at = format!("seed {seed}, step {t}, object {o}");
                if seen[o] {
                    let truth = d.world().object_position(o).unwrap();
                    let near = mass_near(&b, o, truth, 0.05);
                    assert!(near >= 0.9, "{at}: {near} within 5 cm");
                    let (mean, spread) = mean_and_spread(&b, o);
                    let off = ((mean[0] - truth[0]).powi(2) + (mean[1] - truth[1]).powi(2)).sqrt();
                    assert!(
                        off <= 4.0 * spread,
                        "{at}: the cloud is {off} m off with a spread of {spread} m"
                    );
                    detected_checks += 1;
                } else {
                    let on_table = mass_on_zone(&b, o, true_zone(&d, o));
                    assert!(on_table >= 0.02, "{at}: {on_table} on its table");
                    undetected_checks += 1;
                }
            }
            let h = d.human_facing(&b);
            for o in 0..h.num_factors() {
                assert!((h.factor(o).iter().sum::<f64>() - 1.0).abs() < 1e-9);
            }
        }
    }
    // Both kinds of check ran (339 and 9,780 times).
    assert!(undetected_checks >= 100 && detected_checks >= 1000);
}

/// Depletion: a sensor that missed the object twice from every pose that sees it leaves
/// the filter (which trusts its sensor: `false_negative_rate` 0.05) with almost no mass
/// where the object is. The robot then looks from every other pose, 500 times at random:
/// every place but the object's is seen empty far more often than its own, so the
/// posterior should come back to the object's table. Only re-seeding can bring it back (the
/// particles left there were resampled away). Whether it does within 400 steps depends on
/// the draws, so the test counts seeds: with re-seeding at least 54 of 60 get there and stay
/// (at least 90% of the mass on the object's table at every step from 400 on: 58 with this
/// filter's draws, 57 with those of the filter before each update drew from its own stream),
/// and with `reseed_fraction` and `inject_fraction` at 0 at most half do (2 and 4).
#[test]
fn a_filter_misled_by_missed_detections_recovers_the_objects_table() {
    let c = ZonesConfig {
        n_objects: 1,
        ..ZonesConfig::default()
    };
    let without = ZonesConfig {
        reseed_fraction: 0.0,
        inject_fraction: 0.0,
        ..c.clone()
    };
    let with_reseeding = recovered_seeds(&c, 0..60);
    assert!(
        with_reseeding.len() >= 54,
        "re-seeding brought back only {} of 60 seeds",
        with_reseeding.len()
    );
    let without_reseeding = recovered_seeds(&without, 0..60);
    assert!(
        without_reseeding.len() <= 30,
        "{} of 60 seeds came back without re-seeding: the case does not need it",
        without_reseeding.len()
    );
}

/// The seeds whose filter, misled as above, holds at least 90% of the object's mass on its
/// table at every step from 400 to 499.
fn recovered_seeds(c: &ZonesConfig, seeds: std::ops::Range<u64>) -> Vec<u64> {
    let missed = ZonesObservation::Detect(DetectObservation {
        seen: Vec::new(),
        depth: None,
    });
    let mut recovered = Vec::new();
    for seed in seeds {
        let mut d = ZonesDomain::new(c.clone(), seed).unwrap();
        let mut b = d.initial_belief();
        let (seeing, blind): (Vec<usize>, Vec<usize>) = (0..d.scene().n_poses())
            .partition(|&p| !d.world().visible_objects(d.scene(), p).is_empty());
        let zone = true_zone(&d, 0);
        for _ in 0..2 {
            for &p in &seeing {
                b = step(&mut d, &b, ZonesAction::Move(p)).0;
                b = d.update(&b, &ZonesAction::Detect, &missed);
            }
        }
        let misled = mass_on_zone(&b, 0, zone);
        assert!(misled < 0.2, "seed {seed}: the misses left {misled}");
        let mut rng = ChaCha8Rng::seed_from_u64(seed + 1000);
        let mut held = true;
        for t in 0..500 {
            let p = blind[rng.random_range(0..blind.len())];
            b = step(&mut d, &b, ZonesAction::Move(p)).0;
            let (after, obs) = step(&mut d, &b, ZonesAction::Detect);
            assert!(matches!(&obs, ZonesObservation::Detect(o) if o.seen.is_empty()));
            b = after;
            if t >= 400 && mass_on_zone(&b, 0, zone) < 0.9 {
                held = false;
                break;
            }
        }
        if held {
            recovered.push(seed);
        }
    }
    recovered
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
