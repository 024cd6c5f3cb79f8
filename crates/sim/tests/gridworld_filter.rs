//! The agent's Bayes filter: hand-computed posteriors, normalization, recoveries.

use infogive_core::domain::Domain;
use infogive_sim::gridworld::{
    Dir, GridAction, GridBelief, GridConfig, GridDomain, GridObservation,
};
use proptest::prelude::*;

const DETECT_POS: GridObservation = GridObservation::Detect(true);
const DETECT_NEG: GridObservation = GridObservation::Detect(false);

fn noisy(n: usize, m: usize, fp: f64, fnr: f64) -> GridDomain {
    let mut c = GridConfig::new(n, m);
    c.detect_false_positive = fp;
    c.detect_false_negative = fnr;
    GridDomain::new(c, 3).unwrap()
}

fn close(a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() < 1e-12, "{a:?} vs {b:?}");
    }
}

#[test]
fn noisy_detect_posteriors_match_hand_computation() {
    // fp = 0.1, fn = 0.2, prior uniform over T1..T4, empty (0.2 each).
    let mut d = noisy(2, 1, 0.1, 0.2);
    let b0 = d.initial_belief();
    // Positive on T1: T1 ∝ 0.2·0.8 = 0.16, others ∝ 0.2·0.1 = 0.02; sum 0.24.
    let b1 = d.update(&b0, &GridAction::Detect(0), &DETECT_POS);
    let p1 = [2.0 / 3.0, 1.0 / 12.0, 1.0 / 12.0, 1.0 / 12.0, 1.0 / 12.0];
    close(b1.cell(0), &p1);
    // Other cells are untouched.
    close(b1.cell(1), &[0.2; 5]);
    // Negative on T1 from uniform: T1 ∝ 0.2·0.2, others ∝ 0.2·0.9; sum 0.76.
    let bn = d.update(&b0, &GridAction::Detect(0), &DETECT_NEG);
    close(
        bn.cell(0),
        &[1.0 / 19.0, 9.0 / 38.0, 9.0 / 38.0, 9.0 / 38.0, 9.0 / 38.0],
    );
    // Then positive on T2: T1 ∝ (2/3)·0.1, T2 ∝ (1/12)·0.8, rest ∝ (1/12)·0.1; sum 19/120.
    let b2 = d.update(&b1, &GridAction::Detect(1), &DETECT_POS);
    close(
        b2.cell(0),
        &[8.0 / 19.0, 8.0 / 19.0, 1.0 / 19.0, 1.0 / 19.0, 1.0 / 19.0],
    );
    // A failed Recover(T1) rules T1 out exactly (recovery is noise-free).
    let b3 = d.update(
        &b1,
        &GridAction::Recover(0),
        &GridObservation::Recover(false),
    );
    close(b3.cell(0), &[0.0, 0.25, 0.25, 0.25, 0.25]);
}

#[test]
fn noisy_predictions_are_maximum_likelihood() {
    let mut d = noisy(2, 1, 0.1, 0.2);
    let b0 = d.initial_belief();
    // P(positive) = 0.8·0.2 + 0.1·0.8 = 0.24 < 1/2.
    assert_eq!(d.predict(&b0, &GridAction::Detect(0)), DETECT_NEG);
    let b1 = d.update(&b0, &GridAction::Detect(0), &DETECT_POS);
    // P(positive) = 0.8·2/3 + 0.1·1/3 ≈ 0.567 > 1/2.
    assert_eq!(d.predict(&b1, &GridAction::Detect(0)), DETECT_POS);
    // P(success) = 2/3 > 1/2.
    assert_eq!(
        d.predict(&b1, &GridAction::Recover(0)),
        GridObservation::Recover(true)
    );
    assert_eq!(
        d.predict(&b1, &GridAction::Recover(1)),
        GridObservation::Recover(false)
    );
    assert_eq!(
        d.predict(&b1, &GridAction::Move(Dir::E)),
        GridObservation::Moved
    );
    assert!(d.violates(&DETECT_NEG, &DETECT_POS));
    assert!(!d.violates(&DETECT_NEG, &DETECT_NEG));
}

#[test]
fn noise_free_detects_rule_types_out_or_in() {
    let mut d = GridDomain::new(GridConfig::new(3, 2), 0).unwrap();
    let b0 = d.initial_belief();
    let b1 = d.update(&b0, &GridAction::Detect(2), &DETECT_NEG);
    close(b1.cell(0), &[0.25, 0.25, 0.0, 0.25, 0.25]);
    let b2 = d.update(&b1, &GridAction::Detect(0), &DETECT_POS);
    close(b2.cell(0), &[1.0, 0.0, 0.0, 0.0, 0.0]);
    // An observation impossible under the belief resets the cell to the likelihood.
    let b3 = d.update(&b2, &GridAction::Detect(1), &DETECT_POS);
    close(b3.cell(0), &[0.0, 1.0, 0.0, 0.0, 0.0]);
    // Ties predict negative: {T4: 1/2, empty: 1/2}.
    let mut b = b0.clone();
    for t in 0..3 {
        b = d.update(&b, &GridAction::Detect(t), &DETECT_NEG);
    }
    close(b.cell(0), &[0.0, 0.0, 0.0, 0.5, 0.5]);
    assert_eq!(d.predict(&b, &GridAction::Detect(3)), DETECT_NEG);
    assert_eq!(
        d.predict(&b, &GridAction::Recover(3)),
        GridObservation::Recover(false)
    );
}

#[test]
fn moves_and_recoveries_update_the_known_parts() {
    let mut d = GridDomain::new(GridConfig::new(3, 2), 0).unwrap();
    let b0 = d.initial_belief();
    assert_eq!(b0.pos(), (0, 0));
    let b1 = d.update(&b0, &GridAction::Move(Dir::N), &GridObservation::Moved);
    assert_eq!(b1.pos(), (0, 1));
    assert_eq!(b1.probs(), b0.probs());
    // A successful Recover makes the cell empty and counts.
    let b2 = d.update(
        &b1,
        &GridAction::Recover(1),
        &GridObservation::Recover(true),
    );
    close(b2.cell(1), &[0.0, 0.0, 0.0, 0.0, 1.0]);
    assert!(b2.is_recovered(1));
    assert_eq!(b2.recovered_count(), 1);
    // Observations at a recovered cell change nothing.
    let b3 = d.update(&b2, &GridAction::Detect(1), &DETECT_POS);
    assert_eq!(b3, b2);
    // The agent knows M = 2: after the second recovery every other cell is empty.
    let b4 = d.update(&b3, &GridAction::Move(Dir::E), &GridObservation::Moved);
    let b5 = d.update(
        &b4,
        &GridAction::Recover(0),
        &GridObservation::Recover(true),
    );
    assert_eq!(b5.recovered_count(), 2);
    for c in 0..9 {
        close(b5.cell(c), &[0.0, 0.0, 0.0, 0.0, 1.0]);
    }
    assert!(d.plan_actions(&b5).is_empty());
}

#[test]
fn without_empty_a_recovered_cell_keeps_its_type() {
    let mut c = GridConfig::new(1, 1);
    c.empty_value = false;
    let mut d = GridDomain::with_objects(c, vec![((0, 0), 2)]).unwrap();
    let b0 = d.initial_belief();
    assert_eq!(b0.values_per_cell(), 4);
    let b1 = d.update(
        &b0,
        &GridAction::Recover(2),
        &GridObservation::Recover(true),
    );
    close(b1.cell(0), &[0.0, 0.0, 1.0, 0.0]);
    assert!(b1.is_recovered(0));
}

fn check_normalized(d: &GridDomain, b: &GridBelief) {
    let v = b.values_per_cell();
    for cell in b.probs().chunks(v) {
        let sum: f64 = cell.iter().sum();
        assert!((sum - 1.0).abs() < 1e-9, "{cell:?}");
        assert!(cell.iter().all(|p| (0.0..=1.0).contains(p)), "{cell:?}");
    }
    // The core checks normalization again when it builds the human-facing belief.
    let human = d.human_facing(b);
    assert_eq!(human.num_factors(), b.probs().len() / v);
}

proptest! {
    #[test]
    fn the_filter_stays_normalized(
        fp in 0.0f64..0.45,
        fnr in 0.0f64..0.45,
        empty_value in any::<bool>(),
        steps in prop::collection::vec((0usize..6, 0usize..4, any::<bool>()), 1..60),
    ) {
        let mut c = GridConfig::new(2, 4);
        c.detect_false_positive = fp;
        c.detect_false_negative = fnr;
        c.empty_value = empty_value;
        let mut d = GridDomain::new(c, 11).unwrap();
        let mut b = d.initial_belief();
        for (kind, t, flag) in steps {
            let (a, o) = match kind {
                0 => (GridAction::Move(Dir::ALL[t]), GridObservation::Moved),
                1..=3 => (GridAction::Detect(t), GridObservation::Detect(flag)),
                _ => (GridAction::Recover(t), GridObservation::Recover(flag)),
            };
            b = d.update(&b, &a, &o);
            check_normalized(&d, &b);
            prop_assert!(b.pos().0 < 2 && b.pos().1 < 2);
        }
    }
}
