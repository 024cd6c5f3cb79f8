//! `infogive run`: rows × trials in parallel, results folder, MCAP log.

use crate::config::{DomainSpec, Experiment, Row};
use crate::error::bad_input;
use crate::mcap_log::LogWriter;
use crate::records::{LogMessage, Recorder, StepData, Topic};
use crate::stats::MeanCi;
use anyhow::{Context, Result};
use infogive_core::domain::Domain;
use infogive_core::observer::EpisodeSummary;
use infogive_core::prelude::*;
use infogive_sim::gridworld::GridDomain;
use infogive_sim::zones::ZonesDomain;
use rayon::prelude::*;
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by Ctrl-C: no new trial starts; finished ones are written out.
pub static CANCELLED: AtomicBool = AtomicBool::new(false);

/// Everything one trial produced.
#[derive(Debug, Clone)]
pub struct TrialResult {
    /// Row index.
    pub row: usize,
    /// Trial index within the row.
    pub trial: usize,
    /// The trial's seed.
    pub seed: u64,
    /// The episode summary.
    pub summary: EpisodeSummary,
    /// Log messages.
    pub messages: Vec<LogMessage>,
    /// Slots the trial occupies on the log clock.
    pub slots: u64,
    /// Per step.
    pub steps: Vec<StepData>,
}

/// Builds the simulated human for a domain's factors.
pub struct HumanParts {
    /// B_H⁰.
    pub start: FactoredBelief,
    /// T_H.
    pub forward: SymmetricNoise,
    /// R_H.
    pub score: EntropyScore,
}

/// The human of `row` for a domain with these factor sizes.
pub fn human_parts(row: &Row, sizes: &[usize]) -> Result<HumanParts> {
    let layout = Layout::new(sizes)?;
    let weights = Weights::repeated(&row.human.weights, sizes.len())?;
    weights.check_layout(&layout, "human.weights")?;
    Ok(HumanParts {
        start: FactoredBelief::uniform(layout),
        forward: SymmetricNoise::new(row.human.forward_epsilon)?,
        score: EntropyScore::new(weights, row.human.score)?,
    })
}

pub(crate) fn run_in<D: Domain>(
    domain: &mut D,
    exp: &Experiment,
    row_index: usize,
    row: &Row,
    trial: usize,
    seed: u64,
    hook: Option<crate::records::StepHook<'_>>,
) -> Result<TrialResult> {
    let sizes: Vec<usize> = domain.factors().iter().map(|f| f.values.len()).collect();
    let h = human_parts(row, &sizes)?;
    let mut recorder = Recorder::new(trial, 0, seed, &row.label, &row.human, &exp.log);
    recorder.after_step = hook;
    let human = Human {
        forward: &h.forward,
        score: &h.score,
        start: &h.start,
    };
    let config = EpisodeConfig {
        step_cap: exp.step_cap,
        mode: row.mode,
        info_horizon: exp.info_horizon,
        skip_penalized: exp.skip_penalized,
    };
    let summary = run_episode(
        domain,
        &human,
        &mut KnownScore(&h.score),
        &config,
        &mut recorder,
    )
    .with_context(|| format!("row {:?}, trial {trial} (seed {seed})", row.label))?;
    Ok(TrialResult {
        row: row_index,
        trial,
        seed,
        summary,
        slots: recorder.slots(),
        messages: std::mem::take(&mut recorder.messages),
        steps: std::mem::take(&mut recorder.steps),
    })
}

/// Runs one trial of one row.
pub fn run_trial(exp: &Experiment, row_index: usize, trial: usize) -> Result<TrialResult> {
    let row = &exp.rows[row_index];
    let seed = exp.trial_seed(row_index, trial);
    let at = || format!("row {:?}, trial {trial} (seed {seed})", row.label);
    match &row.domain {
        DomainSpec::Grid(g) => {
            // Not bad input (exit code 2 means nothing was written): `check_domains` built
            // every row's first trial before any file was touched, so a world that cannot be
            // built here is a later trial's, after others may have finished.
            let mut d = GridDomain::new(g.clone(), seed).with_context(at)?;
            run_in(&mut d, exp, row_index, row, trial, seed, None)
        }
        DomainSpec::Zones(z) => {
            let mut d = ZonesDomain::new((**z).clone(), seed).with_context(at)?;
            run_in(&mut d, exp, row_index, row, trial, seed, None)
        }
    }
}

/// One row's aggregate, as `summary.json` holds it.
#[derive(Debug, Clone, Serialize)]
pub struct RowSummary {
    /// Label.
    pub label: String,
    /// Domain.
    pub domain: String,
    /// N.
    pub n: usize,
    /// M.
    pub m: usize,
    /// f.
    pub f: String,
    /// Trials finished.
    pub trials: usize,
    /// Σ R_H per episode.
    pub human_score: MeanCi,
    /// Information per timestep.
    pub info_per_step: MeanCi,
    /// Σ R_E per episode.
    pub env_return: MeanCi,
    /// Planning seconds per episode.
    pub plan_runtime_s: MeanCi,
    /// Steps per episode.
    pub steps: MeanCi,
    /// Fraction of episodes that reached a terminal state.
    pub terminated_fraction: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// Experiment name.
    pub experiment: String,
    /// Base seed.
    pub seed: u64,
    /// Trials asked per row.
    pub trials_per_row: usize,
    /// Planner mode.
    pub mode: String,
    /// True when Ctrl-C stopped the run early (the rows hold the finished trials).
    pub cancelled: bool,
    /// The first failing trial's error, when one failed (the rows hold the finished
    /// trials; the command still exits with that error).
    pub failure: Option<String>,
    /// The files of the results folder this run could not write (each removed rather than
    /// left from an earlier run; the command exits with code 1); empty when all were.
    pub unwritten: Vec<String>,
    /// Per row.
    pub rows: Vec<RowSummary>,
}

/// Aggregates trial results per row.
pub fn summarize(exp: &Experiment, results: &[TrialResult], cancelled: bool) -> RunSummary {
    let rows = exp
        .rows
        .iter()
        .enumerate()
        .map(|(r, row)| {
            let mine: Vec<&TrialResult> = results.iter().filter(|t| t.row == r).collect();
            let col = |f: &dyn Fn(&EpisodeSummary) -> f64| {
                MeanCi::of(&mine.iter().map(|t| f(&t.summary)).collect::<Vec<_>>())
            };
            let (n, m) = row.domain.n_m();
            RowSummary {
                label: row.label.clone(),
                domain: row.domain.kind().into(),
                n,
                m,
                f: row.human.score.f.name().into(),
                trials: mine.len(),
                human_score: col(&|s| s.human_score),
                info_per_step: col(&|s| s.info_per_step),
                env_return: col(&|s| s.env_return),
                plan_runtime_s: col(&|s| s.plan_runtime_s),
                steps: col(&|s| s.steps as f64),
                terminated_fraction: if mine.is_empty() {
                    0.0
                } else {
                    mine.iter().filter(|t| t.summary.terminated).count() as f64 / mine.len() as f64
                },
            }
        })
        .collect();
    RunSummary {
        experiment: exp.name.clone(),
        seed: exp.seed,
        trials_per_row: exp.trials,
        mode: exp.mode.name().into(),
        cancelled,
        failure: None,
        unwritten: Vec::new(),
        rows,
    }
}

/// The header of `episodes.csv`.
pub const EPISODES_HEADER: &str = "row,label,trial,seed,human_score,info_per_step,infos_given,steps,env_return,plan_runtime_s,plans,terminated";

/// One line of `episodes.csv`.
pub fn episode_line(exp: &Experiment, t: &TrialResult) -> String {
    let s = &t.summary;
    format!(
        "{},\"{}\",{},{},{},{},{},{},{},{},{},{}",
        t.row,
        exp.rows[t.row].label.replace('"', "\"\""),
        t.trial,
        t.seed,
        s.human_score,
        s.info_per_step,
        s.infos_given,
        s.steps,
        s.env_return,
        s.plan_runtime_s,
        s.plans,
        s.terminated
    )
}

/// Makes sure `dir` exists and can be written, before any work starts.
pub fn prepare_out_dir(dir: &Path) -> Result<CreatedDirs> {
    // The folders this call creates, the results folder first, then its new parents.
    let created: Vec<PathBuf> = dir
        .ancestors()
        .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
        .map(Path::to_path_buf)
        .collect();
    std::fs::create_dir_all(dir).map_err(|e| {
        bad_input(format!(
            "output folder {} cannot be created: {e}",
            dir.display()
        ))
    })?;
    let probe = dir.join(".infogive-write-test");
    std::fs::write(&probe, b"ok").map_err(|e| {
        bad_input(format!(
            "output folder {} cannot be written: {e}",
            dir.display()
        ))
    })?;
    std::fs::remove_file(&probe).ok();
    Ok(CreatedDirs(created))
}

/// The folders [`prepare_out_dir`] created (the results folder and any parents it needed),
/// so that a run that writes nothing can remove them again.
#[derive(Debug, Default)]
pub struct CreatedDirs(Vec<PathBuf>);

impl CreatedDirs {
    /// Removes the created folders that are still empty, innermost first.
    pub fn remove_empty(&self) {
        for d in &self.0 {
            if std::fs::remove_dir(d).is_err() {
                break;
            }
        }
    }
}

/// Builds each row's domain for its first trial before anything is written, so that a
/// config the domain rejects (zones cones that miss a table, say) fails with nothing
/// written.
pub fn check_domains(exp: &Experiment) -> Result<()> {
    for (r, row) in exp.rows.iter().enumerate() {
        let seed = exp.trial_seed(r, 0);
        let at = || format!("row {:?}", row.label);
        match &row.domain {
            DomainSpec::Grid(g) => {
                GridDomain::new(g.clone(), seed)
                    .map_err(bad_input)
                    .with_context(at)?;
            }
            DomainSpec::Zones(z) => {
                ZonesDomain::new((**z).clone(), seed)
                    .map_err(bad_input)
                    .with_context(at)?;
            }
        }
    }
    Ok(())
}

/// What a run or learn wrote: the first error, and every file it could not write removed.
#[derive(Default)]
pub(crate) struct Outputs {
    pub(crate) first_error: Option<anyhow::Error>,
    /// The names of the files that could not be written, in the order tried.
    pub(crate) unwritten: Vec<String>,
}

impl Outputs {
    /// Records the outcome of writing `path`; a failure removes what an earlier run left
    /// there.
    pub(crate) fn keep(&mut self, path: &Path, outcome: Result<()>) {
        if let Err(e) = outcome {
            remove_stale(path).ok();
            self.lost(path, e);
        }
    }

    /// Writes `summary.json`, pretty-printed.
    pub(crate) fn summary(&mut self, dir: &Path, summary: &impl serde::Serialize) {
        let path = dir.join("summary.json");
        let written = serde_json::to_string_pretty(summary)
            .map_err(anyhow::Error::from)
            .and_then(|json| crate::write_atomically(&path, (json + "\n").as_bytes()));
        self.keep(&path, written);
    }

    fn lost(&mut self, path: &Path, e: anyhow::Error) {
        self.unwritten.push(path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into(),
        ));
        self.first_error.get_or_insert(e);
    }

    /// The table of the finished trials (its Markdown), rendered from `summary` itself,
    /// so that it does not depend on `summary.json` having been written; each table file is
    /// kept or removed on its own.
    fn table(&mut self, dir: &Path, summary: &RunSummary) -> String {
        let rendered = serde_json::to_value(summary)
            .map_err(anyhow::Error::from)
            .and_then(|value| crate::table::render(&value, &dir.join("summary.json")));
        match rendered {
            Ok(table) => {
                // `write` has removed each file it could not write.
                for (path, outcome) in crate::table::write(dir, &table) {
                    if let Err(e) = outcome {
                        self.lost(&path, e);
                    }
                }
                table.md
            }
            Err(e) => {
                for f in ["table.md", "table.csv", "table.svg", "table.png"] {
                    remove_stale(&dir.join(f)).ok();
                    self.unwritten.push(f.into());
                }
                self.first_error.get_or_insert(e);
                String::new()
            }
        }
    }
}

/// The files of a results folder that only `run` writes; `learn` into the same folder
/// removes them, so that the folder never mixes the two commands' results.
pub const RUN_ONLY_FILES: [&str; 5] = [
    "episodes.csv",
    "table.md",
    "table.csv",
    "table.svg",
    "table.png",
];

/// The files of a results folder that only `learn` writes; `run` removes them.
pub const LEARN_ONLY_FILES: [&str; 6] = [
    "curves.csv",
    "curves.svg",
    "curves.png",
    "by_type.csv",
    "by_type.svg",
    "by_type.png",
];

/// The error of a run or learn that finished no trial: its first failure, or the
/// interruption. The folders it created (the results folder, and parents it needed) are
/// removed again; an earlier results folder was not touched.
pub fn nothing_finished(
    dir: &Path,
    created: &CreatedDirs,
    failure: Option<anyhow::Error>,
) -> anyhow::Error {
    created.remove_empty();
    failure.unwrap_or_else(|| {
        anyhow::Error::new(crate::error::Interrupted(format!(
            "interrupted before any trial finished: nothing was written to {}",
            dir.display()
        )))
    })
}

/// Removes a file left by an earlier run that this run does not write.
pub fn remove_stale(path: &Path) -> Result<()> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(e).with_context(|| format!("removing the stale {}", path.display()))
        }
        _ => Ok(()),
    }
}

/// What `run` wrote.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// The output folder.
    pub dir: PathBuf,
    /// The summary written to `summary.json`.
    pub summary: RunSummary,
    /// Every finished trial, in (row, trial) order.
    pub results: Vec<TrialResult>,
    /// Table 1 of the run, as Markdown (also in `table.md`).
    pub table: String,
}

/// Runs an experiment into `dir`: trials in parallel (in the current rayon pool), written
/// in (row, trial) order, so outputs do not depend on the thread count.
pub fn run_experiment(exp: &Experiment, dir: &Path) -> Result<RunOutput> {
    check_domains(exp)?;
    let created = prepare_out_dir(dir)?;
    let jobs: Vec<(usize, usize)> = (0..exp.rows.len())
        .flat_map(|r| (0..exp.trials).map(move |t| (r, t)))
        .collect();
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(jobs.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} trials, {elapsed} elapsed, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let scene = crate::scene_log::scene_schema(exp);
    let mut topics = vec![Topic::Episode, Topic::Plan, Topic::Step, Topic::Summary];
    if scene.is_some() {
        topics.push(Topic::Scene);
    }
    let mut log_error: Option<anyhow::Error> = None;
    // A log that cannot be created is lost alone: the trials still run and are written.
    let mut log = if exp.log.mcap {
        LogWriter::create(
            &dir.join("log.mcap"),
            &topics,
            scene,
            &exp.log_metadata("run", exp.trials),
        )
        .map_err(|e| log_error.get_or_insert(e))
        .ok()
    } else {
        None
    };
    let chunk = (rayon::current_num_threads() * 4).max(4);
    let mut results: Vec<TrialResult> = Vec::with_capacity(jobs.len());
    let mut failure = None;
    // Trials that ran, finished or failed.
    let mut ran = 0;
    for group in jobs.chunks(chunk) {
        if CANCELLED.load(Ordering::SeqCst) {
            break;
        }
        let outcomes: Vec<Option<Result<TrialResult>>> = group
            .par_iter()
            .map(|&(r, t)| {
                if CANCELLED.load(Ordering::SeqCst) {
                    return None;
                }
                let out = crate::scene_log::run_trial_logged(exp, r, t);
                bar.inc(1);
                Some(out)
            })
            .collect();
        ran += outcomes.iter().filter(|o| o.is_some()).count();
        for outcome in outcomes.into_iter().flatten() {
            match outcome {
                Ok(mut res) => {
                    if let Some(writer) = log.as_mut()
                        && let Err(e) = writer.write_trial(&res.messages, res.slots)
                    {
                        // The log is lost, not the trials: the summary is still written.
                        if let Some(writer) = log.take() {
                            writer.abandon();
                        }
                        log_error.get_or_insert(
                            e.context(format!("writing {}", dir.join("log.mcap").display())),
                        );
                    }
                    res.messages = Vec::new();
                    results.push(res);
                }
                Err(e) => {
                    // The trials after the first failing one (in job order) are dropped even
                    // if they finished, so that what is kept does not depend on how many
                    // ran at once: always every trial before it.
                    failure = Some(e);
                    break;
                }
            }
        }
        if failure.is_some() {
            break;
        }
    }
    bar.finish_and_clear();
    // A signal that came after the last trial had started stopped nothing.
    let cancelled = CANCELLED.load(Ordering::SeqCst) && ran < jobs.len();
    if results.is_empty() && (failure.is_some() || cancelled) {
        // Nothing finished: an earlier run's results in `dir` stay as they were, and a
        // folder this run created goes again.
        if let Some(log) = log {
            log.abandon();
        }
        return Err(nothing_finished(dir, &created, failure));
    }
    // Whatever happened, what finished goes to disk, whole. Each file is tried even when
    // one before it failed, and a file this run could not write is removed, so that the
    // folder never mixes this run's files with an earlier run's.
    let log_path = dir.join("log.mcap");
    let mut written = Outputs::default();
    match (log, log_error) {
        (Some(writer), _) => written.keep(&log_path, writer.finish().map(|_| ())),
        (None, Some(e)) => written.keep(&log_path, Err(e)),
        // No log asked for: one of an earlier run would pose as this run's.
        (None, None) => written.keep(&log_path, remove_stale(&log_path)),
    }
    let mut csv = String::from(EPISODES_HEADER);
    csv.push('\n');
    for t in &results {
        csv.push_str(&episode_line(exp, t));
        csv.push('\n');
    }
    let csv_path = dir.join("episodes.csv");
    written.keep(
        &csv_path,
        crate::write_atomically(&csv_path, csv.as_bytes()),
    );
    for f in LEARN_ONLY_FILES {
        let path = dir.join(f);
        written.keep(&path, remove_stale(&path));
    }
    let mut summary = RunSummary {
        failure: failure.as_ref().map(|e| format!("{e:#}")),
        ..summarize(exp, &results, cancelled)
    };
    // The finished trials' table, also when a trial failed, so that every file in `dir` is
    // of this run.
    let table = written.table(dir, &summary);
    // Last, so that it names every file that could not be written.
    summary.unwritten = written.unwritten.clone();
    written.summary(dir, &summary);
    if let Some(e) = failure {
        eprintln!(
            "the {} finished trials of {} are in {}",
            results.len(),
            jobs.len(),
            dir.display()
        );
        if let Some(w) = written.first_error {
            eprintln!("error: {w:#}");
        }
        return Err(e);
    }
    if let Some(e) = written.first_error {
        return Err(e);
    }
    Ok(RunOutput {
        dir: dir.to_path_buf(),
        summary,
        results,
        table,
    })
}
