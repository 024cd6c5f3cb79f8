//! Algorithm 3's loop end to end on a tiny search domain: the learning agent raises the
//! human's score to near the oracle's within a bounded number of seeded episodes, its
//! score plugs into the planner, history reaches the planner, and runs are deterministic.

use infogive_core::domain::{Domain, FactorSpec, Outcome};
use infogive_core::observer::{NoObserver, Observer, TrainRecord};
use infogive_core::prelude::*;
use infogive_core::runner::Choice;
use infogive_learn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt;

/// `F` locations, each holding one of `V` types; `Detect(k, v)` answers whether location
/// k holds type v. The acting plan sweeps the types of each location in order.
struct Tiny {
    values: usize,
    truth: Vec<usize>,
    checked: Vec<Vec<bool>>,
    infos: InfoSpace,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Detect(usize, usize);

impl fmt::Display for Detect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Detect(T{}, L{})", self.1 + 1, self.0)
    }
}

impl Tiny {
    fn new(factors: usize, values: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let layout = Layout::uniform(factors, values).unwrap();
        let infos = InfoSpace::is_and_is_not(
            &layout,
            |_| (0..values).collect(),
            |is, k, v| format!("{}(T{}, L{k})", if is { "At" } else { "NotAt" }, v + 1),
        )
        .unwrap();
        Self {
            values,
            truth: (0..factors).map(|_| rng.random_range(0..values)).collect(),
            checked: vec![vec![false; values]; factors],
            infos,
        }
    }
}

impl Domain for Tiny {
    type Action = Detect;
    type Observation = bool;
    type Belief = FactoredBelief;

    fn name(&self) -> &str {
        "tiny"
    }
    fn factors(&self) -> Vec<FactorSpec> {
        (0..self.truth.len())
            .map(|k| FactorSpec {
                name: format!("L{k}"),
                values: (1..=self.values).map(|v| format!("T{v}")).collect(),
            })
            .collect()
    }
    fn info_space(&self) -> &InfoSpace {
        &self.infos
    }
    fn initial_belief(&mut self) -> FactoredBelief {
        FactoredBelief::uniform(Layout::uniform(self.truth.len(), self.values).unwrap())
    }
    fn human_facing(&self, b: &FactoredBelief) -> FactoredBelief {
        b.clone()
    }
    fn plan_actions(&mut self, b: &FactoredBelief) -> Vec<Detect> {
        let mut plan = Vec::new();
        for k in 0..self.truth.len() {
            let d = b.factor(k);
            if d.iter().filter(|&&p| p > 0.0).count() > 1 {
                plan.extend(
                    (0..self.values)
                        .filter(|&v| d[v] > 0.0)
                        .map(|v| Detect(k, v)),
                );
                plan.pop(); // the last candidate is known once the others are ruled out
            }
        }
        plan
    }
    fn predict(&mut self, _: &FactoredBelief, _: &Detect) -> bool {
        false
    }
    fn update(&mut self, b: &FactoredBelief, a: &Detect, o: &bool) -> FactoredBelief {
        let mut rows = b.to_factors();
        let d = &mut rows[a.0];
        for (v, p) in d.iter_mut().enumerate() {
            if (v == a.1) != *o {
                *p = 0.0;
            }
        }
        let s: f64 = d.iter().sum();
        d.iter_mut().for_each(|p| *p /= s);
        FactoredBelief::from_factors(&rows, "tiny").unwrap()
    }
    fn violates(&self, predicted: &bool, actual: &bool) -> bool {
        predicted != actual
    }
    fn execute(&mut self, a: &Detect) -> infogive_core::Result<Outcome<bool>> {
        self.checked[a.0][a.1] = true;
        Ok(Outcome {
            observation: self.truth[a.0] == a.1,
            reward: -1.0,
        })
    }
    fn is_done(&self) -> bool {
        self.truth
            .iter()
            .zip(&self.checked)
            .all(|(&t, c)| c[t] || c.iter().filter(|&&x| x).count() == self.values - 1)
    }
}

const FACTORS: usize = 8;
/// σ of the simulated human's score noise.
const NOISE_SIGMA: f64 = 0.5;
const VALUES: usize = 4;

fn truth(repeat_penalty: f64) -> EntropyScore {
    let weights = Weights::repeated(&[10.0, 4.0, 1.0, 0.0], FACTORS).unwrap();
    EntropyScore::new(
        weights,
        ScoreParams {
            repeat_penalty,
            ..ScoreParams::default()
        },
    )
    .unwrap()
}

fn config(history: bool) -> AgentConfig {
    AgentConfig {
        mlp: MlpConfig {
            hidden: vec![32, 16],
            batch_size: 32,
            ..MlpConfig::default()
        },
        epsilon: EpsilonSchedule::new(1.0, 0.01, 8.0).unwrap(),
        target_scale: 5.0,
        history,
        train_steps: 5,
        fold_values: Some(VALUES),
        ..AgentConfig::default()
    }
}

/// The simulated human's parts: R_H, a noise-free T_H and the uniform B_H⁰.
struct HumanParts {
    score: EntropyScore,
    forward: SymmetricNoise,
    start: FactoredBelief,
}

impl HumanParts {
    fn new(repeat_penalty: f64) -> Self {
        Self {
            score: truth(repeat_penalty),
            forward: SymmetricNoise::new(0.0).unwrap(),
            start: FactoredBelief::uniform(Layout::uniform(FACTORS, VALUES).unwrap()),
        }
    }

    fn human(&self) -> Human<'_> {
        Human {
            forward: &self.forward,
            score: &self.score,
            start: &self.start,
        }
    }
}

#[derive(Default)]
struct Trains(Vec<TrainRecord>);
impl Observer for Trains {
    fn train(&mut self, r: &TrainRecord) {
        self.0.push(*r);
    }
}

/// Per episode: (learned agent's score, oracle's score), and the agent at the end.
fn run(episodes: usize, seed: u64, penalty: f64) -> (Vec<(f64, f64)>, LearningAgent) {
    let parts = HumanParts::new(penalty);
    let (human, score) = (parts.human(), &parts.score);
    let ec = EpisodeConfig {
        step_cap: 200,
        mode: PlanMode::Pruned { beam_width: 8 },
        ..EpisodeConfig::default()
    };
    let mut agent = LearningAgent::new(FACTORS * VALUES, &config(penalty > 0.0), seed).unwrap();
    let mut heard = NoisyHuman::new(NOISE_SIGMA, human_noise_seed(seed)).unwrap();
    let mut out = Vec::new();
    for e in 0..episodes {
        let world = seed * 1000 + e as u64;
        let mut trains = Trains::default();
        let gradient_steps_before = agent.gradient_steps();
        let learned = run_episode_reported(
            &mut Tiny::new(FACTORS, VALUES, world),
            &human,
            &mut heard,
            &mut agent,
            &ec,
            &mut trains,
        )
        .unwrap();
        assert_eq!(
            trains.0.len(),
            learned.steps,
            "one training record per timestep"
        );
        assert_eq!(
            agent.gradient_steps() - gradient_steps_before,
            (learned.steps * config(penalty > 0.0).train_steps) as u64,
            "train_steps minibatch steps per timestep"
        );
        let oracle = run_episode(
            &mut Tiny::new(FACTORS, VALUES, world),
            &human,
            &mut KnownScore(score),
            &ec,
            &mut NoObserver,
        )
        .unwrap();
        out.push((learned.human_score, oracle.human_score));
        agent.next_episode();
    }
    (out, agent)
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = xs.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn training_raises_the_score_to_near_the_oracle() {
    let (curve, agent) = run(30, 7, 0.0);
    let early = mean(curve[..3].iter().map(|c| c.0));
    let late = mean(curve[20..].iter().map(|c| c.0));
    let oracle = mean(curve[20..].iter().map(|c| c.1));
    assert!(late > early + 1.0, "early {early}, late {late}");
    assert!(late >= 0.8 * oracle, "late {late}, oracle {oracle}");
    assert!(agent.epsilon() <= 0.011);
    assert!(agent.dataset().len() > 30);
}

#[test]
fn the_learned_score_plugs_into_the_planner() {
    let (_, agent) = run(20, 3, 0.0);
    let learned = agent.score();
    let score = truth(0.0);
    let forward = SymmetricNoise::new(0.0).unwrap();
    let mut domain = Tiny::new(FACTORS, VALUES, 99);
    let start = domain.initial_belief();
    // The agent's belief along a trajectory that finds location 0's object at T1.
    let trajectory = vec![domain.update(&start, &Detect(0, 0), &true), start.clone()];
    let problem = PlanProblem {
        forward: &forward,
        score: &learned,
        start: &start,
        trajectory: &trajectory,
        infos: domain.info_space(),
        previous_given: false,
    };
    let plan = InfoPlanner::new(PlanMode::Exact { max_nodes: 100_000 })
        .plan(&problem)
        .unwrap();
    assert_eq!(plan.infos.len(), 2);
    assert!(plan.score.is_finite());
    // The learned plan tells the human about T1 at location 0 first, as the oracle does.
    let oracle = InfoPlanner::new(PlanMode::Exact { max_nodes: 100_000 })
        .plan(&PlanProblem {
            score: &score,
            ..problem
        })
        .unwrap();
    let first = plan.infos[0].expect("informative first step");
    assert_eq!(domain.info_space().get(first).text, "At(T1, L0)");
    assert_eq!(plan.infos[0], oracle.infos[0]);
}

#[test]
fn history_reaches_the_planner() {
    let plain = LearningAgent::new(FACTORS * VALUES, &config(false), 1).unwrap();
    assert!(!plain.planning_score().uses_history());
    let agent = LearningAgent::new(FACTORS * VALUES, &config(true), 1).unwrap();
    assert!(agent.planning_score().uses_history());
    assert_eq!(
        agent.input().width(),
        VALUES + 1,
        "folded entries, then the bit"
    );
    assert!(agent.input().spec().history_bit);
}

#[test]
fn runs_are_deterministic_for_a_seed() {
    let (a, agent_a) = run(6, 11, 2.0);
    let (b, agent_b) = run(6, 11, 2.0);
    assert_eq!(a, b);
    assert_eq!(agent_a.mlp(), agent_b.mlp());
    let (c, _) = run(6, 12, 2.0);
    assert_ne!(a, c);
}

#[test]
fn exploration_follows_epsilon_and_reset() {
    let infos = Tiny::new(FACTORS, VALUES, 0).infos;
    let mut agent = LearningAgent::new(FACTORS * VALUES, &config(false), 5).unwrap();
    let explored = (0..200)
        .filter(|_| agent.choose(Some(0), &infos).explored)
        .count();
    assert_eq!(explored, 200, "ε = 1 at the start");
    for _ in 0..40 {
        agent.next_episode();
    }
    let explored = (0..2000)
        .filter(|_| agent.choose(Some(0), &infos).explored)
        .count();
    assert!(explored < 60, "ε = 0.01 after the decay: {explored}");
    agent.reset_epsilon(0.5).unwrap();
    assert_eq!(agent.epsilon(), 0.5);
    assert!(agent.reset_epsilon(1.5).is_err());
    let mut nulls = 0;
    agent.reset_epsilon(1.0).unwrap();
    for _ in 0..(infos.len() + 1) * 200 {
        nulls += usize::from(agent.choose(Some(0), &infos).info.is_none());
    }
    assert!(
        (100..300).contains(&nulls),
        "null drawn uniformly too: {nulls}"
    );
}

/// Gives information `info` instead of the plan's at step `at`, flagged as explored;
/// otherwise the plan's.
struct ExploresOnce<'a> {
    score: &'a EntropyScore,
    at: usize,
    info: usize,
    t: usize,
}

impl InfoAgent for ExploresOnce<'_> {
    fn planning_score(&self) -> &dyn Score {
        self.score
    }
    fn choose(&mut self, planned: Option<usize>, _infos: &InfoSpace) -> Choice {
        let t = self.t;
        self.t += 1;
        if t == self.at && planned != Some(self.info) {
            Choice {
                info: Some(self.info),
                explored: true,
            }
        } else {
            Choice {
                info: planned,
                explored: false,
            }
        }
    }
}

/// Each plan's (t, reason, B_H, τ) and each step's B_H after it.
#[derive(Default)]
struct Plans {
    plans: Vec<(usize, &'static str, FactoredBelief, Vec<FactoredBelief>)>,
    after: Vec<FactoredBelief>,
}

impl Observer for Plans {
    fn plan(&mut self, r: &infogive_core::observer::PlanRecord<'_>) {
        self.plans.push((
            r.t,
            r.reason,
            r.start_belief.clone(),
            r.agent_belief_trajectory.to_vec(),
        ));
    }
    fn step(&mut self, r: &infogive_core::observer::StepRecord<'_>) {
        self.after.push(r.human_belief_after.clone());
    }
}

#[test]
fn an_explored_information_replans_the_window_from_the_belief_it_left() {
    let parts = HumanParts::new(0.0);
    let (human, score) = (parts.human(), &parts.score);
    let ec = EpisodeConfig {
        mode: PlanMode::Pruned { beam_width: 8 },
        ..EpisodeConfig::default()
    };
    let mut replanned = 0;
    for world in 0..20u64 {
        // The planner that knows R_H never explores, so it never plans for that reason.
        let mut known = Plans::default();
        run_episode(
            &mut Tiny::new(FACTORS, VALUES, world),
            &human,
            &mut KnownScore(score),
            &ec,
            &mut known,
        )
        .unwrap();
        assert!(known.plans.iter().all(|p| p.1 != "explored"));

        let at = 3;
        let mut agent = ExploresOnce {
            score,
            at,
            info: 0,
            t: 0,
        };
        let mut seen = Plans::default();
        run_episode(
            &mut Tiny::new(FACTORS, VALUES, world),
            &human,
            &mut agent,
            &ec,
            &mut seen,
        )
        .unwrap();
        // Nothing replans for exploration before it happens.
        let before: Vec<_> = seen.plans.iter().filter(|p| p.0 <= at).collect();
        assert!(before.iter().all(|p| p.1 != "explored"), "world {world}");
        let explored: Vec<_> = seen.plans.iter().filter(|p| p.1 == "explored").collect();
        let Some(next) = seen.plans.iter().find(|p| p.0 == at + 1) else {
            assert!(explored.is_empty(), "world {world}");
            continue;
        };
        if next.1 == "observation" {
            // A violated determinization replans everything at that step anyway.
            assert!(explored.is_empty(), "world {world}");
            continue;
        }
        assert_eq!(
            explored.len(),
            1,
            "world {world}: {:?}",
            seen.plans.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>()
        );
        let (t, _, belief, trajectory) = explored[0];
        assert_eq!(*t, at + 1);
        // From the human's belief the explored information left, not the plan's.
        assert_eq!(belief, &seen.after[at], "world {world}");
        // Over the rest of the τ the last plan predicted.
        let last = seen.plans.iter().rfind(|p| p.0 <= at).unwrap();
        let rest = &last.3[at + 1 - last.0..];
        let n = rest.len().min(trajectory.len());
        assert!(n > 0, "world {world}");
        assert_eq!(&trajectory[..n], &rest[..n], "world {world}");
        replanned += 1;
    }
    assert!(
        replanned >= 5,
        "only {replanned} of 20 worlds replanned after exploring"
    );
}

#[test]
fn a_step_whose_window_runs_out_as_its_observation_surprises_plans_once() {
    let parts = HumanParts::new(0.0);
    let (human, score) = (parts.human(), &parts.score);
    let ec = EpisodeConfig {
        mode: PlanMode::Pruned { beam_width: 8 },
        info_horizon: 2,
        ..EpisodeConfig::default()
    };
    let mut observed = 0;
    for world in 0..20u64 {
        let mut seen = Plans::default();
        let summary = run_episode(
            &mut Tiny::new(FACTORS, VALUES, world),
            &human,
            &mut KnownScore(score),
            &ec,
            &mut seen,
        )
        .unwrap();
        assert_eq!(summary.plans, seen.plans.len());
        for (i, (t, reason, _, _)) in seen.plans.iter().enumerate() {
            if *reason == "observation" {
                assert!(
                    !seen.plans.iter().any(|p| p.0 == *t && p.1 == "horizon"),
                    "world {world}: a horizon plan at step {t} was thrown away"
                );
                // The plan before it had its window run out at this very step.
                let before = i.checked_sub(1).map(|j| &seen.plans[j]);
                observed += usize::from(before.is_some_and(|p| p.0 + p.3.len() == *t));
            }
        }
    }
    assert!(
        observed > 0,
        "no observation replan fell on a step where the window ran out"
    );
}
