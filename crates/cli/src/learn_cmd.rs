//! `infogive learn CONFIG.toml [--out DIR] [--threads N]`: Algorithm 3's learning curves
//! (Figures 3 and 4 of the paper).
//!
//! The config is `run`'s format (one row) plus a `[learn]` section (docs/LEARNING.md).
//! Each trial runs `learn.episodes` episodes of the [`LearningAgent`], one fresh world per
//! episode (seeded from the trial seed and the episode index), and on the same world the
//! planner that knows R_H (the oracle, the reference line). Trials run in parallel; every
//! output depends only on the config's seed, not on the thread count.

use crate::config::{DomainSpec, Experiment, Row, trial_seed};
use crate::curves::{self, Band};
use crate::error::bad_input;
use crate::experiment::{CANCELLED, human_parts, prepare_out_dir};
use crate::mcap_log::LogWriter;
use crate::records::{LogMessage, Recorder, Topic};
use anyhow::{Context, Result};
use infogive_core::domain::Domain;
use infogive_core::info::InfoSpace;
use infogive_core::observer::{Observer, StepRecord};
use infogive_core::prelude::*;
use infogive_learn::prelude::*;
use infogive_sim::gridworld::GridDomain;
use infogive_sim::zones::ZonesDomain;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

pub use crate::learn_config::{
    LearnConfig, MAX_EPISODES, PreferenceChange, RECOVERY_WINDOW, RawEpsilon, RawLearn, RawMlp,
    TARGET_RATIO,
};

/// One line of `curves.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Trial.
    pub trial: usize,
    /// Episode.
    pub episode: usize,
    /// Σ R_H of the learning agent.
    pub learned_score: f64,
    /// Σ R_H of the planner that knows R_H, on the same world.
    pub oracle_score: f64,
    /// ε in that episode.
    pub epsilon: f64,
    /// The learning agent's information per timestep.
    pub info_per_step: f64,
    /// The oracle's information per timestep.
    pub oracle_info_per_step: f64,
    /// Timesteps.
    pub steps: usize,
}

/// Sums of the scores of given information per group (type or zone).
#[derive(Debug, Clone, Default, PartialEq)]
struct GroupSums {
    learned: BTreeMap<usize, (f64, usize)>,
    oracle: BTreeMap<usize, (f64, usize)>,
}

/// What one trial produced.
struct TrialOut {
    points: Vec<CurvePoint>,
    /// Per episode: messages and clock slots.
    logs: Vec<(Vec<LogMessage>, u64)>,
    groups: GroupSums,
    group_names: Vec<String>,
}

/// Collects (info, score) of each step.
#[derive(Default)]
struct Steps(Vec<(Option<usize>, f64)>);
impl Observer for Steps {
    fn step(&mut self, r: &StepRecord<'_>) {
        self.0.push((r.info, r.score));
    }
}

/// The value an information singles out: `At(T1, l)`/`NotAt(T1, l)` → T1,
/// `In(O1, Z3)`/`NotIn(O1, Z3)` → Z3.
fn singled_out(infos: &InfoSpace, j: usize, size: usize) -> usize {
    let i = infos.get(j);
    if i.values.len() == 1 || size < 2 {
        i.values[0]
    } else {
        (0..size).find(|v| !i.values.contains(v)).unwrap_or(0)
    }
}

fn add_groups(
    map: &mut BTreeMap<usize, (f64, usize)>,
    steps: &[(Option<usize>, f64)],
    infos: &InfoSpace,
    size: usize,
) {
    for &(info, score) in steps {
        if let Some(j) = info {
            let e = map.entry(singled_out(infos, j, size)).or_default();
            e.0 += score;
            e.1 += 1;
        }
    }
}

/// What a trial's agent is built from: the domain's factor sizes and the network's input.
struct AgentShape {
    sizes: Vec<usize>,
    group_names: Vec<String>,
    value_count: usize,
    belief_len: usize,
    agent_config: infogive_learn::agent::AgentConfig,
}

/// The agent's shape on `probe`'s factors, checked against the network limits (bad input
/// when the domain's input makes the network too big, or factors cannot be folded).
fn agent_shape<D: Domain>(probe: &D, lc: &LearnConfig) -> Result<AgentShape> {
    let factors = probe.factors();
    let sizes: Vec<usize> = factors.iter().map(|f| f.values.len()).collect();
    let group_names = factors[0].values.clone();
    let value_count = sizes[0];
    let belief_len: usize = sizes.iter().sum();
    let mut agent_config = lc.agent.clone();
    if agent_config.fold_values.is_some() {
        if sizes.iter().any(|&s| s != value_count) {
            return Err(bad_input(
                "learn.fold_factors = true needs every factor to have the same values",
            ));
        }
        agent_config.fold_values = Some(value_count);
    }
    let input_width = agent_config.fold_values.unwrap_or(belief_len)
        + usize::from(agent_config.given_bit)
        + usize::from(agent_config.history);
    crate::learn_config::check_network_size(&agent_config.mlp, input_width)?;
    Ok(AgentShape {
        sizes,
        group_names,
        value_count,
        belief_len,
        agent_config,
    })
}

/// Builds trial 0's first domain and checks the agent's shape on it, so that a config whose
/// domain cannot be built, or whose network would be too big for it, is rejected before any
/// file is touched.
pub fn check_learn(exp: &Experiment, lc: &LearnConfig) -> Result<()> {
    let row = &exp.rows[0];
    let world = trial_seed(trial_seed(exp.seed, 0, 0), 1, 0);
    match &row.domain {
        DomainSpec::Grid(g) => {
            agent_shape(&GridDomain::new(g.clone(), world).map_err(bad_input)?, lc)?;
        }
        DomainSpec::Zones(z) => {
            agent_shape(
                &ZonesDomain::new((**z).clone(), world).map_err(bad_input)?,
                lc,
            )?;
        }
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn run_trial_in<D: Domain>(
    make: &dyn Fn(u64) -> Result<D>,
    exp: &Experiment,
    row: &Row,
    lc: &LearnConfig,
    trial: usize,
    seed: u64,
) -> Result<TrialOut> {
    let AgentShape {
        sizes,
        group_names,
        value_count,
        belief_len,
        agent_config,
    } = agent_shape(&make(trial_seed(seed, 1, 0))?, lc)?;
    let agent_seed = trial_seed(seed, 2, 0);
    let mut agent = LearningAgent::new(belief_len, &agent_config, agent_seed).map_err(bad_input)?;
    // The human the agent hears: s̃ = R_H + noise; the agent never sees R_H.
    let mut heard =
        NoisyHuman::new(lc.noise_sigma, human_noise_seed(agent_seed)).map_err(bad_input)?;
    let config = EpisodeConfig {
        step_cap: exp.step_cap,
        mode: row.mode,
        info_horizon: exp.info_horizon,
        skip_penalized: exp.skip_penalized,
    };
    let first_change = lc.changes.first().map_or(lc.episodes, |c| c.episode);
    // The after-decay episodes, or the one before the change when the decay outlasts it.
    let by_type_from = after_decay_window(lc.decay_episodes, first_change)
        .map_or(first_change.saturating_sub(1), |[from, _]| from);
    let mut out = TrialOut {
        points: Vec::with_capacity(lc.episodes),
        logs: Vec::with_capacity(lc.episodes),
        groups: GroupSums::default(),
        group_names,
    };
    let mut human_row = row.clone();
    for episode in 0..lc.episodes {
        if let Some(c) = lc.changes.iter().find(|c| c.episode == episode) {
            let decay = c.decay_episodes.unwrap_or(lc.decay_episodes);
            agent.restart_epsilon(c.epsilon, decay).map_err(bad_input)?;
        }
        human_row.human.weights = lc.weights_at(&row.human.weights, episode).to_vec();
        let h = human_parts(&human_row, &sizes)?;
        let human = Human {
            forward: &h.forward,
            score: &h.score,
            start: &h.start,
        };
        let world = trial_seed(seed, 1, episode);
        let epsilon = agent.epsilon();
        let mut domain = make(world)?;
        let infos = domain.info_space().clone();
        let mut recorder = Recorder::new(
            trial,
            episode,
            world,
            &human_row.label,
            &human_row.human,
            &exp.log,
        );
        let learned = run_episode_reported(
            &mut domain,
            &human,
            &mut heard,
            &mut agent,
            &config,
            &mut recorder,
        )
        .with_context(|| format!("trial {trial}, episode {episode} (world seed {world})"))?;
        if agent.diverged() {
            // Its loss and predictions are NaN from here: the trial's results would mean
            // nothing, and its log would break the schema.
            anyhow::bail!(
                "trial {trial}, episode {episode}: the network diverged (a training loss was \
                 not a finite number); lower learn.mlp.learning_rate or learn.mlp.l2, or \
                 raise learn.target_scale"
            );
        }
        let mut oracle_steps = Steps::default();
        let oracle = run_episode(
            &mut make(world)?,
            &human,
            &mut KnownScore(&h.score),
            &config,
            &mut oracle_steps,
        )
        .with_context(|| format!("oracle, trial {trial}, episode {episode}"))?;
        agent.next_episode();
        if episode >= by_type_from && episode < first_change {
            let steps: Vec<(Option<usize>, f64)> =
                recorder.steps.iter().map(|s| (s.info, s.score)).collect();
            add_groups(&mut out.groups.learned, &steps, &infos, value_count);
            add_groups(&mut out.groups.oracle, &oracle_steps.0, &infos, value_count);
        }
        out.points.push(CurvePoint {
            trial,
            episode,
            learned_score: learned.human_score,
            oracle_score: oracle.human_score,
            epsilon,
            info_per_step: learned.info_per_step,
            oracle_info_per_step: oracle.info_per_step,
            steps: learned.steps,
        });
        let slots = recorder.slots();
        out.logs
            .push((std::mem::take(&mut recorder.messages), slots));
    }
    Ok(out)
}

fn run_trial(exp: &Experiment, lc: &LearnConfig, trial: usize) -> Result<TrialOut> {
    let row = &exp.rows[0];
    let seed = trial_seed(exp.seed, 0, trial);
    match &row.domain {
        DomainSpec::Grid(g) => {
            // `check_learn` built trial 0's first world as bad input; any later world that
            // cannot be built is an ordinary failure (other episodes may have finished).
            let make = |s: u64| GridDomain::new(g.clone(), s).map_err(anyhow::Error::new);
            run_trial_in(&make, exp, row, lc, trial, seed)
        }
        DomainSpec::Zones(z) => {
            let make = |s: u64| ZonesDomain::new((**z).clone(), s).map_err(anyhow::Error::new);
            run_trial_in(&make, exp, row, lc, trial, seed)
        }
    }
}

/// The recovery after one preference change.
#[derive(Debug, Clone, Serialize)]
pub struct Recovery {
    /// The change's episode.
    pub episode: usize,
    /// Episodes played under the new preferences until the agent is back: the smallest k
    /// such that the last [`RECOVERY_WINDOW`] of those k episodes reach [`TARGET_RATIO`] of
    /// the oracle's mean score together (none: not within the segment).
    pub recovery_episodes: Option<usize>,
    /// Mean learned / mean oracle over the segment's second half.
    pub late_ratio: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct LearnSummary {
    /// Experiment name.
    pub experiment: String,
    /// Domain.
    pub domain: String,
    /// (N, M).
    pub n: usize,
    /// M.
    pub m: usize,
    /// Base seed.
    pub seed: u64,
    /// Trials finished (the figures cover these).
    pub trials: usize,
    /// Trials the config asked for.
    pub trials_asked: usize,
    /// True when Ctrl-C stopped the run early (the figures cover the finished trials).
    pub cancelled: bool,
    /// The first failing trial's error, when one failed (the figures cover the finished
    /// trials; the command still exits with that error).
    pub failure: Option<String>,
    /// The files of the results folder this learn could not write (each removed rather
    /// than left from an earlier run; the command exits with code 1); empty when all were.
    pub unwritten: Vec<String>,
    /// Episodes per trial.
    pub episodes: usize,
    /// Episodes of the ε decay.
    pub decay_episodes: f64,
    /// History bit in the model.
    pub history: bool,
    /// Input folded over factors.
    pub fold_factors: bool,
    /// Minibatch steps per timestep.
    pub train_steps: usize,
    /// Target scale.
    pub target_scale: f64,
    /// Mean learned / mean oracle over the last quarter of the episodes (or of the last
    /// preference segment).
    pub final_ratio: f64,
    /// The episodes the after-decay figures average over: `[from, to)`, from the end of the
    /// ε decay to the first preference change (or the end); none when the decay does not
    /// end before it, and then the three figures below are none too.
    pub after_decay_episodes: Option<[usize; 2]>,
    /// Mean learned score per episode after the decay.
    pub after_decay_learned: Option<f64>,
    /// Mean oracle score per episode over the same episodes.
    pub after_decay_oracle: Option<f64>,
    /// Their ratio (the target is ≥ 0.9).
    pub after_decay_ratio: Option<f64>,
    /// Episodes played from the start until the last [`RECOVERY_WINDOW`] of them first reach
    /// the target ratio together (as `recovery_episodes`), before the first change.
    pub learning_episodes: Option<usize>,
    /// Per preference change.
    pub changes: Vec<Recovery>,
    /// Wall-clock seconds of the run.
    pub runtime_s: f64,
}

/// Mean over trials per episode: (learned, oracle).
fn episode_means(points: &[CurvePoint], episodes: usize) -> Vec<(f64, f64)> {
    let mut sums = vec![(0.0, 0.0, 0usize); episodes];
    for p in points {
        let s = &mut sums[p.episode];
        s.0 += p.learned_score;
        s.1 += p.oracle_score;
        s.2 += 1;
    }
    sums.iter()
        .map(|&(a, b, n)| (a / n.max(1) as f64, b / n.max(1) as f64))
        .collect()
}

fn mean_of(means: &[(f64, f64)], part: impl Fn(&(f64, f64)) -> f64) -> f64 {
    means.iter().map(part).sum::<f64>() / means.len().max(1) as f64
}

fn ratio(means: &[(f64, f64)]) -> f64 {
    let l: f64 = means.iter().map(|m| m.0).sum();
    let o: f64 = means.iter().map(|m| m.1).sum();
    if o == 0.0 { f64::NAN } else { l / o }
}

/// Episodes played from `from` until the last [`RECOVERY_WINDOW`] of them reach the target
/// together: the smallest k with the means of `[from + k − window, from + k)` at
/// [`TARGET_RATIO`] or above, with `from + k ≤ to` (a window never reaches before `from`
/// nor is cut short at `to`).
fn recovery(means: &[(f64, f64)], from: usize, to: usize) -> Option<usize> {
    (from + RECOVERY_WINDOW..=to.min(means.len())).find_map(|end| {
        (ratio(&means[end - RECOVERY_WINDOW..end]) >= TARGET_RATIO).then_some(end - from)
    })
}

/// The after-decay window `[from, to)`: from the end of the ε decay to the first change (or
/// the end of the run); none when the decay does not end before it.
fn after_decay_window(decay_episodes: f64, first_change: usize) -> Option<[usize; 2]> {
    let from = decay_episodes.ceil() as usize;
    (from < first_change).then_some([from, first_change])
}

/// Reads, checks and runs a learning config; writes every output into the folder.
pub fn run_learn(config: &Path, out: Option<PathBuf>, threads: Option<usize>) -> Result<()> {
    let text = std::fs::read_to_string(config)
        .map_err(|e| bad_input(format!("{}: {e}", config.display())))?;
    let stem = config
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("learn")
        .to_string();
    let mut raw: crate::config::RawConfig =
        toml::from_str(&text).map_err(|e| bad_input(format!("{}: {e}", config.display())))?;
    if raw.rows.len() > 1 {
        return Err(bad_input(format!(
            "{}: learn takes one row, found {} [[rows]]",
            config.display(),
            raw.rows.len()
        )));
    }
    let learn = raw.learn.take();
    if let Some(trials) = raw.trials
        && learn.as_ref().is_none_or(|t| !t.contains_key("trials"))
    {
        return Err(bad_input(format!(
            "{}: trials = {trials} is `run`'s trial count; learn takes its own from \
             learn.trials (default {}): set learn.trials",
            config.display(),
            crate::learn_config::DEFAULT_TRIALS
        )));
    }
    let exp = Experiment {
        source_toml: text.clone(),
        ..Experiment::from_raw(raw, &stem).with_context(|| format!("in {}", config.display()))?
    };
    let lc = LearnConfig::from_table(learn, &exp.rows[0])
        .and_then(|lc| check_learn(&exp, &lc).map(|()| lc))
        .with_context(|| format!("in {}", config.display()))?;
    let dir = crate::config::out_dir(out, &exp.name)?;
    crate::install_ctrlc();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("starting worker threads")?;
    let summary = pool.install(|| learn_experiment(&exp, &lc, &dir))?;
    let after_decay = match (
        summary.after_decay_ratio,
        summary.after_decay_learned,
        summary.after_decay_oracle,
    ) {
        (Some(r), Some(l), Some(o)) => format!("{r:.3} ({l:.1} / {o:.1})"),
        _ => format!(
            "none (the ε decay of {} episodes does not end before episode {})",
            summary.decay_episodes,
            summary
                .changes
                .first()
                .map_or(summary.episodes, |c| c.episode)
        ),
    };
    println!(
        "{}: {} trials x {} episodes in {}: after the decay learned/oracle = {after_decay}, last quarter {:.3}{}",
        summary.experiment,
        summary.trials,
        summary.episodes,
        dir.display(),
        summary.final_ratio,
        summary
            .changes
            .iter()
            .map(|c| format!(
                "; change at {}: recovered in {}",
                c.episode,
                c.recovery_episodes
                    .map_or("never".to_string(), |k| format!("{k} episodes"))
            ))
            .collect::<String>()
    );
    if summary.cancelled {
        return Err(anyhow::Error::new(crate::error::Interrupted(format!(
            "interrupted: the {} finished trials of {} are in {}",
            summary.trials,
            summary.trials_asked,
            dir.display()
        ))));
    }
    Ok(())
}

/// Runs the trials in the current rayon pool and writes the folder; returns the summary.
///
/// Like `run`: a Ctrl-C ([`CANCELLED`]) or a failing trial stops new trials from starting;
/// the trials that finished are written out whole (every file through a temporary sibling
/// and a rename), then the first failure is returned, or the summary says `cancelled`.
/// When no trial finished, nothing is written and the folder keeps what it held.
pub fn learn_experiment(exp: &Experiment, lc: &LearnConfig, dir: &Path) -> Result<LearnSummary> {
    let created = prepare_out_dir(dir)?;
    let started = std::time::Instant::now();
    // The lowest trial index that failed so far: a trial above it does not start, and one
    // below it always does, so the trials kept (every one before the first failing trial)
    // do not depend on the thread count.
    let first_failed = AtomicUsize::new(usize::MAX);
    let outcomes: Vec<Option<Result<TrialOut>>> = (0..lc.trials)
        .into_par_iter()
        .map(|t| {
            if CANCELLED.load(Ordering::SeqCst) || t > first_failed.load(Ordering::SeqCst) {
                return None;
            }
            let out = run_trial(exp, lc, t);
            if out.is_err() {
                first_failed.fetch_min(t, Ordering::SeqCst);
            }
            Some(out)
        })
        .collect();
    let ran = outcomes.iter().filter(|o| o.is_some()).count();
    let mut trials = Vec::with_capacity(outcomes.len());
    let mut failure = None;
    for outcome in outcomes.into_iter().flatten() {
        match outcome {
            Ok(t) => trials.push(t),
            Err(e) => {
                failure = Some(e);
                break;
            }
        }
    }
    // A signal that came after the last trial had started stopped nothing.
    let cancelled = CANCELLED.load(Ordering::SeqCst) && ran < lc.trials;
    if trials.is_empty() {
        return Err(crate::experiment::nothing_finished(dir, &created, failure));
    }
    let failure_text = failure.as_ref().map(|e| format!("{e:#}"));
    let written = write_outputs(exp, lc, dir, &trials, started, cancelled, failure_text);
    match (failure, written) {
        (None, written) => written,
        (Some(e), Ok(s)) => {
            eprintln!(
                "the {} finished trials of {} are in {}",
                s.trials,
                s.trials_asked,
                dir.display()
            );
            Err(e)
        }
        (Some(e), Err(w)) => {
            eprintln!("error: writing the finished trials: {w:#}");
            Err(e)
        }
    }
}

/// Writes every output of the finished `trials` (at least one) into `dir`, each through a
/// temporary sibling and a rename. A file that cannot be written does not stop the others;
/// the first such error is returned once all were tried.
fn write_outputs(
    exp: &Experiment,
    lc: &LearnConfig,
    dir: &Path,
    trials: &[TrialOut],
    started: std::time::Instant,
    cancelled: bool,
    failure: Option<String>,
) -> Result<LearnSummary> {
    let mut written = crate::experiment::Outputs::default();
    let points: Vec<CurvePoint> = trials.iter().flat_map(|t| t.points.clone()).collect();

    // curves.csv
    let mut csv = String::from(
        "trial,episode,learned_score,oracle_score,epsilon,info_per_step,oracle_info_per_step,steps\n",
    );
    for p in &points {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            p.trial,
            p.episode,
            p.learned_score,
            p.oracle_score,
            p.epsilon,
            p.info_per_step,
            p.oracle_info_per_step,
            p.steps
        ));
    }
    let curves_csv = dir.join("curves.csv");
    written.keep(
        &curves_csv,
        crate::write_atomically(&curves_csv, csv.as_bytes()),
    );

    // by_type.csv
    let row = &exp.rows[0];
    let names = &trials[0].group_names;
    let mut groups = GroupSums::default();
    for t in trials {
        for (src, dst) in [
            (&t.groups.learned, &mut groups.learned),
            (&t.groups.oracle, &mut groups.oracle),
        ] {
            for (&k, &(s, n)) in src {
                let e = dst.entry(k).or_default();
                e.0 += s;
                e.1 += n;
            }
        }
    }
    let group_word = match row.domain {
        DomainSpec::Grid(_) => "type",
        DomainSpec::Zones(_) => "zone",
    };
    let mut by_type = format!(
        "{group_word},weight,learned_mean_score,learned_count,oracle_mean_score,oracle_count\n"
    );
    let mut bars = Vec::new();
    for (k, name) in names.iter().enumerate() {
        let (ls, ln) = groups.learned.get(&k).copied().unwrap_or_default();
        let (os, on) = groups.oracle.get(&k).copied().unwrap_or_default();
        if ln == 0 && on == 0 && name == "empty" {
            continue;
        }
        let lm = if ln > 0 { ls / ln as f64 } else { 0.0 };
        let om = if on > 0 { os / on as f64 } else { 0.0 };
        by_type.push_str(&format!(
            "{name},{},{lm},{ln},{om},{on}\n",
            row.human.weights.get(k).copied().unwrap_or(f64::NAN)
        ));
        bars.push(curves::Bar {
            label: format!(
                "{name} (w={})",
                row.human.weights.get(k).copied().unwrap_or(f64::NAN)
            ),
            learned: lm,
            oracle: om,
        });
    }
    let by_type_csv = dir.join("by_type.csv");
    written.keep(
        &by_type_csv,
        crate::write_atomically(&by_type_csv, by_type.as_bytes()),
    );

    // summary.json
    let means = episode_means(&points, lc.episodes);
    let first_change = lc.changes.first().map_or(lc.episodes, |c| c.episode);
    let after_decay = after_decay_window(lc.decay_episodes, first_change);
    let changes = lc
        .changes
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let to = lc.changes.get(i + 1).map_or(lc.episodes, |n| n.episode);
            let half = c.episode + (to - c.episode) / 2;
            Recovery {
                episode: c.episode,
                recovery_episodes: recovery(&means, c.episode, to),
                late_ratio: ratio(&means[half..to]),
            }
        })
        .collect();
    let (n, m) = row.domain.n_m();
    let mut summary = LearnSummary {
        experiment: exp.name.clone(),
        domain: row.domain.kind().into(),
        n,
        m,
        seed: exp.seed,
        trials: trials.len(),
        trials_asked: lc.trials,
        cancelled,
        failure,
        unwritten: Vec::new(),
        episodes: lc.episodes,
        decay_episodes: lc.decay_episodes,
        history: lc.agent.history,
        fold_factors: lc.agent.fold_values.is_some(),
        train_steps: lc.agent.train_steps,
        target_scale: lc.agent.target_scale,
        final_ratio: {
            let seg = lc.changes.last().map_or(0, |c| c.episode);
            let from = lc.episodes - (lc.episodes - seg).div_ceil(4);
            ratio(&means[from..])
        },
        after_decay_episodes: after_decay,
        after_decay_learned: after_decay.map(|[a, b]| mean_of(&means[a..b], |m| m.0)),
        after_decay_oracle: after_decay.map(|[a, b]| mean_of(&means[a..b], |m| m.1)),
        after_decay_ratio: after_decay.map(|[a, b]| ratio(&means[a..b])),
        learning_episodes: recovery(&means, 0, first_change),
        changes,
        runtime_s: started.elapsed().as_secs_f64(),
    };
    // Plots.
    let bands = Band::of(&points, lc.episodes);
    let change_eps: Vec<usize> = lc.changes.iter().map(|c| c.episode).collect();
    let title = format!(
        "{}: {} (N={}, M={}), {} trials",
        exp.name,
        row.domain.kind(),
        row.domain.n_m().0,
        row.domain.n_m().1,
        trials.len()
    );
    let (curves_svg, curves_png) = (dir.join("curves.svg"), dir.join("curves.png"));
    let (svg_drawn, png_drawn) =
        curves::draw_curves(&bands, &change_eps, &title, &curves_svg, &curves_png);
    written.keep(&curves_svg, svg_drawn);
    written.keep(&curves_png, png_drawn);
    let (by_type_svg, by_type_png) = (dir.join("by_type.svg"), dir.join("by_type.png"));
    let (svg_drawn, png_drawn) = curves::draw_by_type(
        &bars,
        &format!(
            "{}: mean score of given information by {group_word}",
            exp.name
        ),
        &by_type_svg,
        &by_type_png,
    );
    written.keep(&by_type_svg, svg_drawn);
    written.keep(&by_type_png, png_drawn);

    // log.mcap (written to log.mcap.tmp, renamed on `finish`).
    let log_mcap = dir.join("log.mcap");
    if exp.log.mcap {
        let metadata = exp.log_metadata("learn", lc.trials);
        written.keep(&log_mcap, write_log(trials, &log_mcap, &metadata));
    } else {
        // An earlier run's log would pose as this run's.
        written.keep(&log_mcap, crate::experiment::remove_stale(&log_mcap));
    }
    // `run`'s own files, if `dir` held a run, would pose as this learn's.
    for f in crate::experiment::RUN_ONLY_FILES {
        let path = dir.join(f);
        written.keep(&path, crate::experiment::remove_stale(&path));
    }
    // Last, so that it names every file that could not be written.
    summary.unwritten = written.unwritten.clone();
    written.summary(dir, &summary);
    match written.first_error {
        Some(e) => Err(e),
        None => Ok(summary),
    }
}

/// The learning agent's MCAP log of `trials`, one episode after another on the log clock;
/// on failure the temporary file is removed, so only a whole log ever stands at `path`.
fn write_log(
    trials: &[TrialOut],
    path: &Path,
    metadata: &std::collections::BTreeMap<String, String>,
) -> Result<()> {
    let topics = [
        Topic::Episode,
        Topic::Plan,
        Topic::Step,
        Topic::Summary,
        Topic::Train,
    ];
    let mut log = LogWriter::create(path, &topics, None, metadata)?;
    for t in trials {
        for (messages, slots) in &t.logs {
            if let Err(e) = log.write_trial(messages, *slots) {
                log.abandon();
                return Err(e);
            }
        }
    }
    log.finish().map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Means whose learned / oracle ratio per episode is `ratios` (oracle 100 throughout).
    fn means(ratios: &[f64]) -> Vec<(f64, f64)> {
        ratios.iter().map(|&r| (100.0 * r, 100.0)).collect()
    }

    #[test]
    fn recovery_counts_episodes_to_the_end_of_the_first_window_at_the_target() {
        // Change at 2; episodes 2..=4 average 0.8, 3..=5 average 0.95: back after 4
        // episodes under the new preferences (episodes 2, 3, 4 and 5).
        let m = means(&[1.0, 1.0, 0.5, 0.9, 1.0, 0.95, 0.9, 1.0]);
        assert_eq!(recovery(&m, 2, m.len()), Some(4));
        // Already at the target over the first three: 3, never fewer than a window.
        let m = means(&[1.0, 1.0, 1.0, 1.0]);
        assert_eq!(recovery(&m, 0, 4), Some(RECOVERY_WINDOW));
    }

    #[test]
    fn recovery_never_cuts_a_window_short_at_the_segment_end() {
        // One good episode at the end of the segment is not a recovery.
        let m = means(&[0.5, 0.5, 0.5, 0.5, 1.0]);
        assert_eq!(recovery(&m, 0, 5), None);
        // A window that would run into the next segment does not count either.
        let m = means(&[0.5, 0.5, 1.0, 1.0, 1.0, 1.0]);
        assert_eq!(recovery(&m, 0, 4), None);
        assert_eq!(recovery(&m, 0, 5), Some(5));
        // Too short a segment for any window.
        assert_eq!(recovery(&m, 3, 5), None);
    }

    #[test]
    fn the_ratio_is_of_sums_not_a_mean_of_ratios() {
        let m = vec![(50.0, 100.0), (300.0, 300.0)];
        assert!((ratio(&m) - 350.0 / 400.0).abs() < 1e-15);
        assert!(ratio(&[(1.0, 0.0)]).is_nan());
    }

    #[test]
    fn the_after_decay_window_exists_only_when_the_decay_ends_before_the_change() {
        assert_eq!(after_decay_window(20.0, 60), Some([20, 60]));
        assert_eq!(after_decay_window(19.5, 30), Some([20, 30]));
        assert_eq!(after_decay_window(20.0, 20), None);
        assert_eq!(after_decay_window(20.0, 15), None);
    }
}
