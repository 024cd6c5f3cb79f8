//! Domain 1's rules (§6.1): rewards, invalid actions, texts, factors and the information space.

use infogive_core::CoreError;
use infogive_core::domain::Domain;
use infogive_sim::gridworld::{
    Dir, GridAction, GridConfig, GridDomain, GridObservation, RECOVER_FAIL_REWARD,
};

/// 3×3 grid: T2 at the agent's start (0, 0), T4 at (2, 2).
fn small() -> GridDomain {
    GridDomain::with_objects(GridConfig::new(3, 2), vec![((0, 0), 1), ((2, 2), 3)]).unwrap()
}

#[test]
fn rewards_per_action_are_the_papers() {
    let mut d = small();
    let step = |d: &mut GridDomain, a| {
        let o = d.execute(&a).unwrap();
        (o.observation, o.reward)
    };
    assert_eq!(
        step(&mut d, GridAction::Detect(1)),
        (GridObservation::Detect(true), -5.0)
    );
    assert_eq!(
        step(&mut d, GridAction::Detect(0)),
        (GridObservation::Detect(false), -5.0)
    );
    assert_eq!(
        step(&mut d, GridAction::Recover(0)),
        (GridObservation::Recover(false), -100.0)
    );
    assert_eq!(d.remaining(), 2);
    assert_eq!(
        step(&mut d, GridAction::Recover(1)),
        (GridObservation::Recover(true), -20.0)
    );
    assert_eq!(d.remaining(), 1);
    assert_eq!(d.objects(), vec![((2, 2), 3)]);
    assert_eq!(d.object_at((0, 0)), None);
    // The object is gone: recovering again fails.
    assert_eq!(
        step(&mut d, GridAction::Recover(1)),
        (GridObservation::Recover(false), RECOVER_FAIL_REWARD)
    );
    assert_eq!(
        step(&mut d, GridAction::Move(Dir::E)),
        (GridObservation::Moved, -1.0)
    );
    assert_eq!(d.agent(), (1, 0));
    assert_eq!(
        step(&mut d, GridAction::Move(Dir::N)),
        (GridObservation::Moved, -1.0)
    );
    assert_eq!(d.agent(), (1, 1));
    for a in [Dir::E, Dir::N] {
        step(&mut d, GridAction::Move(a));
    }
    assert_eq!(d.agent(), (2, 2));
    assert!(!d.is_done());
    assert_eq!(
        step(&mut d, GridAction::Recover(3)),
        (GridObservation::Recover(true), -20.0)
    );
    assert!(d.is_done());
    assert_eq!(d.initial_objects(), &[((0, 0), 1), ((2, 2), 3)]);
}

#[test]
fn moving_off_the_grid_is_an_error() {
    let mut d = small();
    for dir in [Dir::S, Dir::W] {
        let err = d.execute(&GridAction::Move(dir)).unwrap_err();
        assert!(matches!(err, CoreError::Domain(_)), "{err}");
        assert_eq!(d.agent(), (0, 0), "an invalid move must not move the agent");
    }
    let err = d.execute(&GridAction::Move(Dir::S)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "domain: Move(S) from (0, 0) leaves the 3×3 grid"
    );
    d.execute(&GridAction::Move(Dir::E)).unwrap();
    d.execute(&GridAction::Move(Dir::E)).unwrap();
    assert!(d.execute(&GridAction::Move(Dir::E)).is_err());
    d.execute(&GridAction::Move(Dir::N)).unwrap();
    d.execute(&GridAction::Move(Dir::N)).unwrap();
    assert!(d.execute(&GridAction::Move(Dir::N)).is_err());
    assert_eq!(d.agent(), (2, 2));
}

#[test]
fn unknown_types_are_errors() {
    let mut d = small();
    for a in [GridAction::Detect(4), GridAction::Recover(7)] {
        let err = d.execute(&a).unwrap_err();
        assert!(matches!(err, CoreError::Domain(_)));
        assert!(err.to_string().contains("allowed: T1..T4"), "{err}");
    }
}

#[test]
fn action_and_observation_texts() {
    assert_eq!(GridAction::Move(Dir::E).to_string(), "Move(E)");
    assert_eq!(GridAction::Move(Dir::N).to_string(), "Move(N)");
    assert_eq!(GridAction::Detect(1).to_string(), "Detect(T2)");
    assert_eq!(GridAction::Recover(1).to_string(), "Recover(T2)");
    assert_eq!(GridObservation::Detect(true).to_string(), "positive");
    assert_eq!(GridObservation::Recover(false).to_string(), "failed");
}

#[test]
fn factors_and_info_space() {
    let mut config = GridConfig::new(4, 3);
    config.k_types = 3;
    let mut d = GridDomain::new(config, 1).unwrap();
    assert_eq!(d.name(), "gridworld");
    let factors = d.factors();
    assert_eq!(factors.len(), 16);
    assert_eq!(factors[0].name, "(0, 0)");
    assert_eq!(factors[1].name, "(0, 1)");
    assert_eq!(factors[4].name, "(1, 0)");
    assert_eq!(factors[d.cell_index((2, 3))].name, "(2, 3)");
    assert_eq!(d.cell_at(d.cell_index((2, 3))), (2, 3));
    assert_eq!(factors[0].values, ["T1", "T2", "T3", "empty"]);

    let space = d.info_space();
    assert_eq!(space.len(), 2 * 3 * 16);
    let texts: Vec<&str> = space.iter().map(|i| i.text.as_str()).collect();
    assert!(texts.contains(&"At(T1, (2, 3))"));
    assert!(texts.contains(&"NotAt(T3, (0, 0))"));
    assert!(!texts.iter().any(|t| t.contains("empty")));
    let at = space.iter().find(|i| i.text == "At(T1, (2, 3))").unwrap();
    assert_eq!(
        (at.factor, at.values.clone()),
        (d.cell_index((2, 3)), vec![0])
    );
    let not_at = space
        .iter()
        .find(|i| i.text == "NotAt(T3, (0, 0))")
        .unwrap();
    assert_eq!((not_at.factor, not_at.values.clone()), (0, vec![0, 1, 3]));

    // The human-facing belief is the agent's belief, uniform at the start.
    let belief = d.initial_belief();
    let human = d.human_facing(&belief);
    assert_eq!(human.num_factors(), 16);
    assert!(human.as_flat().iter().all(|&p| (p - 0.25).abs() < 1e-15));
    assert_eq!(human.as_flat(), belief.probs());
}

#[test]
fn info_space_size_is_2_k_n_squared() {
    for (n, k) in [(1, 2), (4, 4), (6, 4), (5, 7)] {
        let mut config = GridConfig::new(n, 1);
        config.k_types = k;
        let d = GridDomain::new(config, 0).unwrap();
        assert_eq!(d.info_space().len(), 2 * k * n * n, "n = {n}, k = {k}");
    }
}

#[test]
fn random_worlds_have_m_distinct_cells_and_valid_types() {
    for seed in 0..20 {
        let d = GridDomain::new(GridConfig::new(4, 5), seed).unwrap();
        let objects = d.initial_objects();
        assert_eq!(objects.len(), 5);
        let mut cells: Vec<_> = objects.iter().map(|o| o.0).collect();
        cells.dedup();
        assert_eq!(cells.len(), 5, "distinct cells, sorted by index");
        assert!(objects.iter().all(|&((x, y), t)| x < 4 && y < 4 && t < 4));
        assert_eq!(d.agent(), (0, 0));
    }
    // A full grid is fine too.
    let d = GridDomain::new(GridConfig::new(3, 9), 5).unwrap();
    assert_eq!(d.objects().len(), 9);
}

#[test]
fn worlds_are_deterministic_per_seed() {
    let a = GridDomain::new(GridConfig::new(6, 5), 99).unwrap();
    let b = GridDomain::new(GridConfig::new(6, 5), 99).unwrap();
    assert_eq!(a.initial_objects(), b.initial_objects());
    let differ = (0..10).any(|s| {
        GridDomain::new(GridConfig::new(6, 5), s)
            .unwrap()
            .initial_objects()
            != a.initial_objects()
    });
    assert!(differ);
}
