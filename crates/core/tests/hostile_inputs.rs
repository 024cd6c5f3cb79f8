//! Input an embedding agent may hand the core that once panicked, overflowed or gave a wrong
//! answer: subnormal and rounding-residue probabilities in Jeffrey's rule, informations that
//! do not fit the belief, layouts past their bound, a layer too large for memory, and a
//! human whose score or start belief does not fit the domain.

use infogive_core::domain::{Domain, FactorSpec, Outcome};
use infogive_core::planner::{
    InfoPlanner, MAX_LAYER_CANDIDATES, PlanMode, PlanProblem, brute_force,
};
use infogive_core::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn belief(factors: &[Vec<f64>]) -> FactoredBelief {
    FactoredBelief::from_factors(factors, "test").unwrap()
}

fn identity() -> SymmetricNoise {
    SymmetricNoise::new(0.0).unwrap()
}

fn all_finite(b: &FactoredBelief) -> bool {
    b.as_flat()
        .iter()
        .all(|p| p.is_finite() && (0.0..=1.0).contains(p))
}

/// The problem of planning `trajectory` from `start` (no information the step before).
fn problem<'a>(
    forward: &'a dyn ForwardModel,
    score: &'a dyn Score,
    start: &'a FactoredBelief,
    trajectory: &'a [FactoredBelief],
    infos: &'a InfoSpace,
) -> PlanProblem<'a> {
    PlanProblem {
        forward,
        score,
        start,
        trajectory,
        infos,
        previous_given: false,
    }
}

fn exact(problem: &PlanProblem<'_>, max_nodes: usize) -> infogive_core::Result<InfoPlan> {
    InfoPlanner::new(PlanMode::Exact { max_nodes }).plan(problem)
}

/// Asserts that exact search scores what brute force does.
fn assert_exact_is_brute(problem: &PlanProblem<'_>, what: &str) {
    let exact = exact(problem, 100_000).unwrap();
    let brute = brute_force(problem);
    assert!(
        (exact.score - brute.score).abs() <= 1e-9 * brute.score.abs().max(1.0),
        "{what}: exact {} {:?}, brute force {} {:?}",
        exact.score,
        exact.infos,
        brute.score,
        brute.infos
    );
}

#[test]
fn subnormal_mass_on_the_told_side_is_spread_not_divided_by() {
    // q / 5e-324 overflows: the side's mass counts as none, and q is spread over it.
    let h = belief(&[vec![5e-324, 1.0]]);
    let at0 = Information::is_value(0, 0, "At(0)");
    let after = human_update(&identity(), &h, Some((&at0, 1.0)));
    assert_eq!(after.as_flat(), &[1.0, 0.0]);
    let score = EntropyScore::new(Weights::ones(h.layout()), ScoreParams::default()).unwrap();
    let input = ScoreInput {
        before: h.as_flat(),
        after: after.as_flat(),
        given: true,
        previous_given: false,
    };
    assert!(score.score(&input).is_finite());

    // A subnormal ε makes subnormal masses out of in-range inputs alone.
    let tiny = SymmetricNoise::new(1e-320).unwrap();
    let at1 = Information::is_value(0, 1, "At(1)");
    let after = human_update(&tiny, &belief(&[vec![1.0, 0.0, 0.0]]), Some((&at1, 1.0)));
    assert!(all_finite(&after), "{:?}", after.as_flat());
    assert_eq!(after.factor(0)[1], 1.0);

    // The planner and brute force agree on a finite score.
    let layout = Layout::uniform(1, 4).unwrap();
    let start = belief(&[vec![5e-324, 5e-324, 5e-324, 1.0]]);
    let infos =
        InfoSpace::is_and_is_not(&layout, |_| (0..4).collect(), |_, _, v| format!("{v}")).unwrap();
    let score = EntropyScore::new(Weights::ones(&layout), ScoreParams::default()).unwrap();
    let trajectory = [belief(&[vec![1.0, 0.0, 0.0, 0.0]])];
    let forward = identity();
    let problem = problem(&forward, &score, &start, &trajectory, &infos);
    let plan = exact(&problem, 1000).unwrap();
    assert!(plan.score.is_finite() && brute_force(&problem).score.is_finite());
    assert_exact_is_brute(&problem, "subnormal start");
}

#[test]
fn a_marginal_certain_up_to_rounding_leaves_no_residue() {
    // The agent has ruled value 1 out; its other values sum to 1 − 2⁻⁵³ after
    // normalization, so NotAt(1)'s marginal is certain only up to rounding.
    let agent = belief(&[vec![0.09, 0.0, 0.9100001]]);
    let not1 = Information::new(0, vec![0, 2], "NotAt(1)");
    let at0 = Information::is_value(0, 0, "At(0)");
    assert_eq!(not1.marginal(&agent), 1.0);
    let h = belief(&[vec![0.5, 0.5, 0.0]]);
    let told = human_update(&identity(), &h, Some((&not1, not1.marginal(&agent))));
    assert_eq!(told.factor(0)[1], 0.0, "a residue on the ruled-out value");
    // Then At(0): the rest side has no mass, so its share is spread (the documented rule),
    // not handed whole to the value the agent ruled out.
    let then = human_update(&identity(), &told, Some((&at0, at0.marginal(&agent))));
    let p = then.factor(0);
    assert!((p[1] - p[2]).abs() < 1e-12, "{p:?}");
}

/// A belief over `sizes` with some values ruled out (zeros) and the others random, so that
/// complements' marginals are certain only up to rounding.
fn belief_with_zeros(rng: &mut ChaCha8Rng, size: usize) -> FactoredBelief {
    let mut p: Vec<f64> = (0..size)
        .map(|_| {
            if rng.random_bool(0.4) {
                0.0
            } else {
                rng.random::<f64>()
            }
        })
        .collect();
    if p.iter().all(|&x| x == 0.0) {
        p[0] = 1.0;
    }
    let s: f64 = p.iter().sum();
    p.iter_mut().for_each(|x| *x /= s);
    belief(&[p])
}

#[test]
fn exact_search_equals_brute_force_when_the_agent_rules_values_out() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let forward = identity();
    for case in 0..1000 {
        let size = rng.random_range(2..=4);
        let layout = Layout::uniform(1, size).unwrap();
        let infos =
            InfoSpace::is_and_is_not(&layout, |_| (0..size).collect(), |_, _, v| format!("{v}"))
                .unwrap();
        let weights: Vec<f64> = (0..size).map(|_| rng.random_range(0.5..10.0)).collect();
        let f = [GainFn::Identity, GainFn::Square][case % 2];
        let params = ScoreParams {
            f,
            threshold: [-1.0, 0.1, 0.5, 1.0][case % 4],
            ..ScoreParams::default()
        };
        let score = EntropyScore::new(Weights::repeated(&weights, 1).unwrap(), params).unwrap();
        let steps = rng.random_range(1..=3);
        let trajectory: Vec<FactoredBelief> = (0..steps)
            .map(|_| belief_with_zeros(&mut rng, size))
            .collect();
        let start = belief_with_zeros(&mut rng, size);
        let problem = problem(&forward, &score, &start, &trajectory, &infos);
        assert_exact_is_brute(&problem, &format!("case {case}"));
    }
}

#[test]
fn twins_stay_exact_when_a_complement_is_certain_up_to_rounding() {
    // Agent beliefs that rule one value out and whose other values sum to 1 − 2⁻⁵³: the
    // twin with the higher marginal (the complement, 1 − 2⁻⁵³ where its twin has 0) once
    // left a residue that a later step handed a whole side, and exact search then lost
    // to brute force.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut residue_beliefs = Vec::new();
    while residue_beliefs.len() < 8 {
        let a = rng.random::<f64>();
        let b = belief(&[vec![a, 0.0, 1.0 - a + 1e-7]]);
        if b.factor(0)[0] + b.factor(0)[2] != 1.0 {
            residue_beliefs.push(b);
        }
    }
    let layout = Layout::uniform(1, 3).unwrap();
    let infos =
        InfoSpace::is_and_is_not(&layout, |_| (0..3).collect(), |_, _, v| format!("{v}")).unwrap();
    let forward = identity();
    for case in 0..400 {
        let weights: Vec<f64> = (0..3).map(|_| [1.0, 5.0][rng.random_range(0..2)]).collect();
        let params = ScoreParams {
            f: [GainFn::Identity, GainFn::Square][case % 2],
            threshold: [-1.0, 0.1][rng.random_range(0..2)],
            ..ScoreParams::default()
        };
        let score = EntropyScore::new(Weights::repeated(&weights, 1).unwrap(), params).unwrap();
        let start = belief_with_zeros(&mut rng, 3);
        let trajectory: Vec<FactoredBelief> = (0..3)
            .map(|_| residue_beliefs[rng.random_range(0..residue_beliefs.len())].clone())
            .collect();
        let problem = problem(&forward, &score, &start, &trajectory, &infos);
        assert_exact_is_brute(&problem, &format!("case {case}"));
    }
}

#[test]
fn informations_that_do_not_fit_are_errors() {
    let layout = Layout::uniform(1, 4).unwrap();
    // Duplicate or unsorted values (the fields are public, and serde bypasses `new`).
    let twice = Information {
        factor: 0,
        values: vec![3, 3],
        text: "At(T4)".into(),
    };
    let err = twice.check(&layout, "info").unwrap_err().to_string();
    assert!(err.contains("sorted and distinct"), "{err}");
    assert!(InfoSpace::new(vec![twice], &layout).is_err());
    let parsed: Information = serde_json::from_str(r#"{"factor": 0, "values": [2, 0]}"#).unwrap();
    assert!(parsed.check(&layout, "info").is_err());
    // Through the checked human update: an empty set, a value out of range, a NaN marginal.
    let h = FactoredBelief::uniform(layout.clone());
    let empty = Information::new(0, vec![], "nothing");
    assert!(try_human_update(&identity(), &h, Some((&empty, 0.5))).is_err());
    let out = Information::is_value(0, 9, "At(9)");
    assert!(try_human_update(&identity(), &h, Some((&out, 0.5))).is_err());
    let at0 = Information::is_value(0, 0, "At(0)");
    assert!(try_human_update(&identity(), &h, Some((&at0, f64::NAN))).is_err());
    assert!(try_human_update(&identity(), &h, Some((&at0, 0.5))).is_ok());

    // A space built for another layout.
    let small = Layout::uniform(1, 3).unwrap();
    let infos =
        InfoSpace::is_and_is_not(&small, |_| (0..3).collect(), |_, _, v| format!("{v}")).unwrap();
    let score = EntropyScore::new(Weights::ones(&layout), ScoreParams::default()).unwrap();
    let trajectory = [belief(&[vec![0.0, 0.0, 0.5, 0.5]])];
    let forward = identity();
    let problem = problem(&forward, &score, &h, &trajectory, &infos);
    let err = InfoPlanner::new(PlanMode::default())
        .plan(&problem)
        .unwrap_err()
        .to_string();
    assert!(err.contains("built for a layout"), "{err}");

    // A factor of one value has nothing to tell.
    let with_single = Layout::new(&[1, 3]).unwrap();
    let space = InfoSpace::is_and_is_not(
        &with_single,
        |k| (0..[1, 3][k]).collect(),
        |_, _, v| format!("{v}"),
    )
    .unwrap();
    assert_eq!(space.len(), 6);
    assert!(space.iter().all(|i| i.factor == 1));
}

#[test]
fn layouts_past_their_bound_or_malformed_are_errors() {
    assert!(Layout::new(&[usize::MAX, 1]).is_err());
    assert!(Layout::new(&[1 << 40]).is_err());
    assert!(Layout::new(&[infogive_core::belief::MAX_LAYOUT_LEN]).is_ok());
    assert!(Layout::new(&[infogive_core::belief::MAX_LAYOUT_LEN, 1]).is_err());
    for bad in [
        r#"{"offsets": []}"#,
        r#"{"offsets": [0]}"#,
        r#"{"offsets": [0, 5, 3]}"#,
        r#"{"offsets": [2, 4]}"#,
        r#"{"offsets": [0, 0]}"#,
    ] {
        assert!(serde_json::from_str::<Layout>(bad).is_err(), "{bad}");
    }
    let layout = Layout::new(&[2, 3]).unwrap();
    let text = serde_json::to_string(&layout).unwrap();
    assert_eq!(serde_json::from_str::<Layout>(&text).unwrap(), layout);
}

#[test]
fn a_layer_too_large_for_memory_is_an_error_and_a_huge_beam_is_fine() {
    // Every proper subset of 16 values: 65534 informations, so at most 512 nodes a layer;
    // the root's distinct children are 32768 (a subset and its complement give one).
    let size = 16;
    let layout = Layout::uniform(1, size).unwrap();
    let infos: Vec<Information> = (1..(1u32 << size) - 1)
        .map(|m| Information::new(0, (0..size).filter(|v| m >> v & 1 == 1).collect(), ""))
        .collect();
    let infos = InfoSpace::new(infos, &layout).unwrap();
    let nodes_allowed = MAX_LAYER_CANDIDATES / (infos.len() + 1);
    assert!(nodes_allowed < 1000);
    let score = EntropyScore::new(
        Weights::ones(&layout),
        ScoreParams {
            threshold: 1e-6,
            ..ScoreParams::default()
        },
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let trajectory: Vec<FactoredBelief> = (0..4)
        .map(|_| {
            let p: Vec<f64> = (0..size).map(|_| rng.random::<f64>() + 0.01).collect();
            let s: f64 = p.iter().sum();
            belief(&[p.iter().map(|x| x / s).collect()])
        })
        .collect();
    let start = FactoredBelief::uniform(layout);
    let forward = identity();
    let many = problem(&forward, &score, &start, &trajectory, &infos);
    let err = exact(&many, PlanMode::DEFAULT_MAX_NODES).unwrap_err();
    assert!(
        matches!(err, CoreError::LayerTooLarge { t: 1, .. }),
        "{err}"
    );
    // A beam wider than any layer stays within the bound, and no arithmetic overflows.
    let small = Layout::uniform(1, 2).unwrap();
    let start = FactoredBelief::uniform(small.clone());
    let infos = InfoSpace::new(vec![Information::is_value(0, 0, "At(0)")], &small).unwrap();
    let score = EntropyScore::new(Weights::ones(&small), ScoreParams::default()).unwrap();
    let trajectory = [belief(&[vec![1.0, 0.0]])];
    let problem = problem(&forward, &score, &start, &trajectory, &infos);
    let plan = InfoPlanner::new(PlanMode::Pruned {
        beam_width: usize::MAX,
    })
    .plan(&problem)
    .unwrap();
    assert_eq!(plan.infos.len(), 1);
}

/// One room of two to tell about; the domain's factor has `values` values.
struct Room {
    values: usize,
    infos: InfoSpace,
    done: bool,
}

impl Room {
    fn new(values: usize) -> Self {
        let layout = Layout::uniform(1, values).unwrap();
        Self {
            values,
            infos: InfoSpace::new(vec![Information::is_value(0, 0, "In(A)")], &layout).unwrap(),
            done: false,
        }
    }
}

impl Domain for Room {
    type Action = u8;
    type Observation = bool;
    type Belief = ();

    fn name(&self) -> &str {
        "room"
    }
    fn factors(&self) -> Vec<FactorSpec> {
        vec![FactorSpec {
            name: "room".into(),
            values: (0..self.values).map(|v| v.to_string()).collect(),
        }]
    }
    fn info_space(&self) -> &InfoSpace {
        &self.infos
    }
    fn initial_belief(&mut self) {}
    fn human_facing(&self, _: &()) -> FactoredBelief {
        let mut p = vec![0.0; self.values];
        p[0] = 1.0;
        belief(&[p])
    }
    fn plan_actions(&mut self, _: &()) -> Vec<u8> {
        vec![0]
    }
    fn predict(&mut self, _: &(), _: &u8) -> bool {
        true
    }
    fn update(&mut self, _: &(), _: &u8, _: &bool) {}
    fn violates(&self, _: &bool, _: &bool) -> bool {
        false
    }
    fn execute(&mut self, _: &u8) -> infogive_core::Result<Outcome<bool>> {
        self.done = true;
        Ok(Outcome {
            observation: true,
            reward: -1.0,
        })
    }
    fn is_done(&self) -> bool {
        self.done
    }
}

#[test]
fn a_human_who_does_not_fit_the_domain_is_an_error() {
    let forward = identity();
    let run = |domain_values: usize, start_values: usize, score_values: usize| {
        let start = FactoredBelief::uniform(Layout::uniform(1, start_values).unwrap());
        let score = EntropyScore::new(
            Weights::ones(&Layout::uniform(1, score_values).unwrap()),
            ScoreParams::default(),
        )
        .unwrap();
        let human = Human {
            forward: &forward,
            score: &score,
            start: &start,
        };
        run_episode(
            &mut Room::new(domain_values),
            &human,
            &mut KnownScore(&score),
            &EpisodeConfig::default(),
            &mut NoObserver,
        )
    };
    assert!(run(2, 2, 2).is_ok());
    let err = run(2, 2, 3).unwrap_err().to_string();
    assert!(err.contains("true score"), "{err}");
    let err = run(2, 3, 3).unwrap_err().to_string();
    assert!(err.contains("start belief"), "{err}");
    // An information space built on another layout: its value fits, its mask does not.
    let mut wide = Room::new(2);
    wide.infos = InfoSpace::new(
        vec![Information::is_value(0, 0, "In(A)")],
        &Layout::uniform(1, 3).unwrap(),
    )
    .unwrap();
    let start = FactoredBelief::uniform(Layout::uniform(1, 2).unwrap());
    let score = EntropyScore::new(
        Weights::ones(&Layout::uniform(1, 2).unwrap()),
        ScoreParams::default(),
    )
    .unwrap();
    let human = Human {
        forward: &forward,
        score: &score,
        start: &start,
    };
    let err = run_episode(
        &mut wide,
        &human,
        &mut KnownScore(&score),
        &EpisodeConfig::default(),
        &mut NoObserver,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("info_space[0]") && err.contains("mask"),
        "{err}"
    );
}

#[test]
fn a_factor_is_live_as_soon_as_one_information_on_it_is_not_silent() {
    // (a) Per value the agent is within 1e-12 of the human; a two-value information is not.
    let start = belief(&[vec![1e-13, 0.5 - 2e-13, 0.5 - 2e-13, 1e-13, 2e-13]]);
    let near = belief(&[vec![
        1e-13,
        0.5 - 2e-13 - 9e-13,
        0.5 - 2e-13 - 9e-13,
        1e-13 + 9e-13,
        2e-13 + 9e-13,
    ]]);
    let later = belief(&[vec![0.5, 0.0, 0.0, 0.5, 0.0]]);
    let layout = start.layout().clone();
    let infos = InfoSpace::new(
        vec![
            Information::new(0, vec![3, 4], "{3, 4}"),
            Information::new(0, vec![0, 3], "{0, 3}"),
        ],
        &layout,
    )
    .unwrap();
    let params = ScoreParams {
        threshold: 0.0,
        null: 0.0,
        ..ScoreParams::default()
    };
    let score = EntropyScore::new(Weights::ones(&layout), params).unwrap();
    let trajectory = [near, later];
    // (b) A single-value information whose snapped marginal leaves the human's mass.
    let start_b = belief(&[vec![0.5, 1.5e-12, 0.5 - 1.6e-12, 1e-13]]);
    let trajectory_b = [
        belief(&[vec![0.5 + 7e-13, 8e-13, 0.5 - 1.6e-12, 1e-13]]),
        belief(&[vec![0.0, 0.5, 0.0, 0.5]]),
    ];
    let infos_b = InfoSpace::new(
        vec![
            Information::new(0, vec![3], "{3}"),
            Information::new(0, vec![1], "{1}"),
            Information::new(0, vec![0, 2], "{0, 2}"),
        ],
        start_b.layout(),
    )
    .unwrap();
    let params_b = ScoreParams {
        threshold: -1.0,
        ..ScoreParams::default()
    };
    let score_b = EntropyScore::new(Weights::ones(start_b.layout()), params_b).unwrap();
    let forward = identity();
    for (start, trajectory, infos, score) in [
        (&start, &trajectory, &infos, &score),
        (&start_b, &trajectory_b, &infos_b, &score_b),
    ] {
        let problem = problem(&forward, score, start, trajectory, infos);
        assert_exact_is_brute(&problem, "a review's case");
    }
}

#[test]
fn a_layer_of_wide_beliefs_too_large_for_memory_is_an_error() {
    // Beliefs of 2^21 values and 128 informations on distinct factors: the root's 129
    // children would hold just over 2^28 values.
    let layout = Layout::uniform(1 << 20, 2).unwrap();
    let infos: Vec<Information> = (0..128).map(|k| Information::is_value(k, 0, "")).collect();
    let infos = InfoSpace::new(infos, &layout).unwrap();
    let start = FactoredBelief::uniform(layout.clone());
    let mut agent = start.to_factors();
    for f in agent.iter_mut().take(128) {
        *f = vec![0.9, 0.1];
    }
    let trajectory = vec![belief(&agent); 2];
    let score = EntropyScore::new(
        Weights::ones(&layout),
        ScoreParams {
            threshold: -1.0,
            ..ScoreParams::default()
        },
    )
    .unwrap();
    let forward = identity();
    let problem = problem(&forward, &score, &start, &trajectory, &infos);
    let err = exact(&problem, PlanMode::DEFAULT_MAX_NODES).unwrap_err();
    assert!(
        matches!(
            err,
            CoreError::LayerBeliefsTooLarge {
                t: 1,
                nodes: 129,
                ..
            }
        ),
        "{err}"
    );
    // A layout too long is an error before its sizes are listed.
    assert!(Layout::uniform(1 << 40, 1).is_err());
}

#[test]
fn an_agent_choosing_an_information_the_space_lacks_is_an_error() {
    struct Far<'a>(&'a dyn Score);
    impl InfoAgent for Far<'_> {
        fn planning_score(&self) -> &dyn Score {
            self.0
        }
        fn choose(&mut self, _: Option<usize>, infos: &InfoSpace) -> infogive_core::runner::Choice {
            infogive_core::runner::Choice {
                info: Some(infos.len() + 3),
                explored: true,
            }
        }
    }
    let forward = identity();
    let start = FactoredBelief::uniform(Layout::uniform(1, 2).unwrap());
    let score = EntropyScore::new(Weights::ones(start.layout()), ScoreParams::default()).unwrap();
    let human = Human {
        forward: &forward,
        score: &score,
        start: &start,
    };
    let err = run_episode(
        &mut Room::new(2),
        &human,
        &mut Far(&score),
        &EpisodeConfig::default(),
        &mut NoObserver,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("the agent's choice"), "{err}");
}

#[test]
fn twins_near_zero_or_one_are_both_expanded_in_exact_search() {
    let forward = identity();
    // At the snap boundary: {0} has 1e-12 + 3e-17, kept, while its complement's sum snaps
    // to 1; telling {0} first leaves a residue that {0,3} then scales to 0.9.
    let qa = 1e-12 + 3e-17;
    let start = belief(&[vec![0.0, 0.5, 0.5, 0.0]]);
    let trajectory = [
        belief(&[vec![qa, (1.0 - qa) / 2.0, (1.0 - qa) / 2.0, 0.0]]),
        belief(&[vec![0.45, 0.05, 0.05, 0.45]]),
    ];
    let infos = InfoSpace::new(
        vec![
            Information::new(0, vec![0], "{0}"),
            Information::new(0, vec![1, 2, 3], "{1,2,3}"),
            Information::new(0, vec![0, 3], "{0,3}"),
        ],
        start.layout(),
    )
    .unwrap();
    let params = ScoreParams {
        threshold: -1.0,
        null: 0.0,
        ..ScoreParams::default()
    };
    let score = EntropyScore::new(Weights::ones(start.layout()), params).unwrap();
    let p = problem(&forward, &score, &start, &trajectory, &infos);
    assert!(brute_force(&p).score > 0.29, "the instance lost its point");
    assert_exact_is_brute(&p, "a marginal at the snap boundary");

    // A small marginal that is not snapped: the complement's 1 − Σ is off by 2.6e-5 of it.
    let start = belief(&[vec![1e-310, 5e-324, 1e-15, 0.999999999999999]]);
    let agent = belief(&[vec![
        1.0053916563481695e-12,
        9.9999e-13,
        0.9999999997129769,
        2.850177121230712e-10,
    ]]);
    let trajectory = [agent.clone(), agent.clone(), agent];
    let infos = InfoSpace::is_and_is_not(
        start.layout(),
        |_| (0..4).collect(),
        |_, _, v| format!("{v}"),
    )
    .unwrap();
    let weights = Weights::new(&[vec![0.5, 1000.0, 1000.0, 1.0]], None).unwrap();
    let params = ScoreParams {
        f: GainFn::Square,
        threshold: -1.0,
        ..ScoreParams::default()
    };
    let score = EntropyScore::new(weights, params).unwrap();
    let p = problem(&forward, &score, &start, &trajectory, &infos);
    assert_exact_is_brute(&p, "a small marginal");
}

#[test]
fn a_small_side_of_the_partition_is_scored_as_the_direct_update_scores_it() {
    let forward = identity();
    // The side where NotAt(0) does not hold has mass 2e-9: its sums, taken as the factor's
    // less the information's, lost enough precision for a gain just under the threshold
    // (0.99999896) to score as just over it.
    let w = 1.442693454;
    let start = belief(&[vec![2e-9, 0.5, 0.499999998]]);
    let trajectory = [belief(&[vec![0.9999999999, 5e-11, 5e-11]])];
    let infos = InfoSpace::new(
        vec![Information::new(0, vec![1, 2], "NotAt(0)")],
        start.layout(),
    )
    .unwrap();
    let weights = Weights::new(&[vec![w, w, w]], None).unwrap();
    let score = EntropyScore::new(weights, ScoreParams::default()).unwrap();
    let p = problem(&forward, &score, &start, &trajectory, &infos);
    assert_eq!(
        brute_force(&p).infos,
        vec![None],
        "the instance lost its point"
    );
    assert_exact_is_brute(&p, "a gain just under the threshold");

    // The human nearly sure of not-T1 (1e-8 on it), the agent at 0.6 for NotAt(T1): the
    // plan's score must be the replayed one.
    let start = belief(&[vec![1e-8, 0.5 - 0.5e-8, 0.5 - 0.5e-8]]);
    let trajectory = [belief(&[vec![0.4, 0.3, 0.3]])];
    let infos = InfoSpace::new(
        vec![Information::new(0, vec![1, 2], "NotAt(T1)")],
        start.layout(),
    )
    .unwrap();
    let params = ScoreParams {
        null: -1000.0,
        threshold: -100.0,
        ..ScoreParams::default()
    };
    let score = EntropyScore::new(Weights::ones(start.layout()), params).unwrap();
    let p = problem(&forward, &score, &start, &trajectory, &infos);
    assert_exact_is_brute(&p, "a near-certain human told otherwise");
}

/// A room the agent expects to find empty, but whose one `Detect` finds the object and
/// ends the episode.
struct Surprise {
    infos: InfoSpace,
    seen: bool,
}

impl Domain for Surprise {
    type Action = u8;
    type Observation = bool;
    type Belief = bool;

    fn name(&self) -> &str {
        "surprise"
    }
    fn factors(&self) -> Vec<FactorSpec> {
        vec![FactorSpec {
            name: "room".into(),
            values: vec!["object".into(), "empty".into()],
        }]
    }
    fn info_space(&self) -> &InfoSpace {
        &self.infos
    }
    fn initial_belief(&mut self) -> bool {
        false
    }
    fn human_facing(&self, seen: &bool) -> FactoredBelief {
        belief(&[if *seen {
            vec![1.0, 0.0]
        } else {
            vec![0.5, 0.5]
        }])
    }
    fn plan_actions(&mut self, _: &bool) -> Vec<u8> {
        assert!(
            !self.seen,
            "an acting plan asked for after the episode ended"
        );
        vec![0]
    }
    fn predict(&mut self, _: &bool, _: &u8) -> bool {
        false
    }
    fn update(&mut self, _: &bool, _: &u8, seen: &bool) -> bool {
        *seen
    }
    fn violates(&self, predicted: &bool, actual: &bool) -> bool {
        predicted != actual
    }
    fn execute(&mut self, _: &u8) -> infogive_core::Result<Outcome<bool>> {
        self.seen = true;
        Ok(Outcome {
            observation: true,
            reward: -5.0,
        })
    }
    fn is_done(&self) -> bool {
        self.seen
    }
}

/// An observation that violates the prediction on the episode's last step still replans the
/// information (not the actions: there are none left), so the agent tells what it saw.
#[test]
fn a_surprise_on_the_last_step_is_told() {
    let layout = Layout::uniform(1, 2).unwrap();
    let mut domain = Surprise {
        infos: InfoSpace::new(vec![Information::is_value(0, 0, "In(A)")], &layout).unwrap(),
        seen: false,
    };
    let start = FactoredBelief::uniform(layout.clone());
    let score = EntropyScore::new(
        Weights::new(&[vec![10.0, 1.0]], None).unwrap(),
        ScoreParams::default(),
    )
    .unwrap();
    let forward = identity();
    let human = Human {
        forward: &forward,
        score: &score,
        start: &start,
    };
    let s = run_episode(
        &mut domain,
        &human,
        &mut KnownScore(&score),
        &EpisodeConfig::default(),
        &mut NoObserver,
    )
    .unwrap();
    assert!(s.terminated);
    assert_eq!((s.steps, s.infos_given, s.plans), (1, 1, 2));
    // S_w falls from (10 + 1) · ln 2 / 2 to 0.
    assert!(
        (s.human_score - 5.5 * 2f64.ln()).abs() < 1e-9,
        "{}",
        s.human_score
    );
}

/// An information the planner's layout does not hold is an error naming that information,
/// whichever position it has in the space.
#[test]
fn an_information_off_the_layout_is_named_by_its_index() {
    let built_on = Layout::new(&[2, 3]).unwrap();
    let infos = InfoSpace::new(
        vec![
            Information::is_value(0, 1, "In(A, 1)"),
            Information::is_value(0, 0, "In(A, 0)"),
            Information::is_value(1, 2, "In(B, 2)"),
        ],
        &built_on,
    )
    .unwrap();
    let layout = Layout::new(&[2]).unwrap();
    let start = FactoredBelief::uniform(layout.clone());
    let score = EntropyScore::new(Weights::ones(&layout), ScoreParams::default()).unwrap();
    let forward = SymmetricNoise::new(0.0).unwrap();
    let trajectory = vec![start.clone()];
    let problem = problem(&forward, &score, &start, &trajectory, &infos);
    for mode in [PlanMode::default(), PlanMode::Exact { max_nodes: 100 }] {
        let err = InfoPlanner::new(mode)
            .plan(&problem)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("info_space[2]") && err.contains("factor 1 is out of range"),
            "{err}"
        );
    }
}
