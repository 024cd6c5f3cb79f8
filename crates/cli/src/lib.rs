//! # infogive-cli
//!
//! The `infogive` command: runs configured experiments (Table 1, Figures 2–4), writes
//! results folders with MCAP logs, and exposes the planner to other languages as JSON.
//! The binary is a thin shell over [`main_with_args`], which tests call directly.
#![warn(missing_docs)]

pub mod config;
pub mod curves;
pub mod error;
pub mod experiment;
pub mod fig2;
pub mod learn_cmd;
pub mod learn_config;
pub mod mcap_log;
pub mod plan_cmd;
pub mod problem;
pub mod records;
pub mod scene;
pub mod scene_log;
pub mod stats;
pub mod table;
pub mod table_plot;
pub mod topview;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::io::Write;
use std::path::PathBuf;

/// Command-line arguments.
#[derive(Debug, Parser)]
#[command(
    name = "infogive",
    version,
    about = "Plan what information to give a human teammate (Chitnis et al., CoRL 2018)"
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The paper's Figure 2 scenario with f = identity, square and log.
    Fig2 {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Run a configured experiment (see docs/CONFIG.md) into a results folder.
    Run {
        /// The TOML config.
        config: PathBuf,
        /// Results folder (default `results/<experiment name>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override the config's trials per row.
        #[arg(long)]
        trials: Option<usize>,
        /// Override the config's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Draw a top view of a zones scene (tables, objects, robot, cone, particles) as SVG and PNG:
    /// the first trial of the config's first row after `--steps` actions (0: the start), into
    /// `topview-step<N>.svg` and `.png`.
    Topview {
        /// A zones config.
        config: PathBuf,
        /// Output folder (default `results/<experiment name>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Actions to take first (following the agent's plan).
        #[arg(long, default_value_t = 0)]
        steps: usize,
    },
    /// Print Table 1 for a results folder beside the paper's numbers (writes table.md, table.csv).
    Table {
        /// A folder written by `infogive run`.
        dir: PathBuf,
    },
    /// Solve a planning problem given as JSON (see docs/PLAN_JSON.md).
    Plan {
        /// The problem file (`-` for stdin).
        problem: PathBuf,
        /// Write the plan to this file instead of stdout (`-`: stdout).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Learn the human's score online (Algorithm 3): learning curves, by-type scores, MCAP log.
    Learn {
        /// The TOML config (`run`'s format, one row, plus `[learn]`; see docs/LEARNING.md).
        config: PathBuf,
        /// Results folder (default `results/<experiment name>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
    },
}

/// Runs the CLI on `args` and returns the process exit code (0, 1 on failure, 2 on bad input).
pub fn main_with_args<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e:#}");
            error::exit_code(&e)
        }
    }
}

/// Runs a parsed command.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Fig2 { json } => {
            let runs = fig2::figure2()?;
            let text = if json {
                serde_json::to_string_pretty(&runs)? + "\n"
            } else {
                fig2::render(&runs)
            };
            std::io::stdout().write_all(text.as_bytes())?;
            Ok(())
        }
        Command::Run {
            config,
            out,
            trials,
            seed,
            threads,
        } => {
            let text = std::fs::read_to_string(&config)
                .map_err(|e| error::bad_input(format!("{}: {e}", config.display())))?;
            let stem = config
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("experiment")
                .to_string();
            let mut raw: config::RawConfig = toml::from_str(&text)
                .map_err(|e| error::bad_input(format!("{}: {e}", config.display())))?;
            if let Some(t) = trials {
                if !(1..=config::MAX_TRIALS).contains(&t) {
                    return Err(error::bad_input(format!(
                        "--trials = {t} is out of range, allowed: 1..={}",
                        config::MAX_TRIALS
                    )));
                }
                raw.trials = Some(t);
            }
            if let Some(s) = seed {
                raw.seed = s;
            }
            let learn = raw.learn.clone();
            let exp = config::Experiment {
                source_toml: text.clone(),
                ..config::Experiment::from_raw(raw, &stem)
                    .with_context(|| format!("in {}", config.display()))?
            };
            if learn.is_some() {
                // `run` does not learn, but a `[learn]` table in its config is checked as
                // `learn` would check it, so that a mistyped key is not silently ignored.
                learn_config::LearnConfig::from_table(learn, &exp.rows[0])
                    .with_context(|| format!("in {}", config.display()))?;
            }
            check_threads(threads)?;
            let dir = config::out_dir(out, &exp.name)?;
            install_ctrlc();
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads.unwrap_or(0))
                .build()
                .context("starting worker threads")?;
            let output = pool.install(|| experiment::run_experiment(&exp, &dir))?;
            let md = &output.table;
            let mut stdout = std::io::stdout();
            writeln!(
                stdout,
                "{}: {} trials in {}\n",
                exp.name,
                output.results.len(),
                output.dir.display()
            )?;
            stdout.write_all(md.as_bytes())?;
            if output.summary.cancelled {
                return Err(anyhow::Error::new(error::Interrupted(format!(
                    "interrupted: the {} finished trials are in {}",
                    output.results.len(),
                    output.dir.display()
                ))));
            }
            Ok(())
        }
        Command::Topview { config, out, steps } => {
            let text = std::fs::read_to_string(&config)
                .map_err(|e| error::bad_input(format!("{}: {e}", config.display())))?;
            let stem = config
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("experiment");
            let in_file = || format!("in {}", config.display());
            let exp = config::Experiment::from_toml(&text, stem).with_context(in_file)?;
            if !matches!(exp.rows[0].domain, config::DomainSpec::Zones(_)) {
                return Err(error::bad_input("topview needs domain.kind = \"zones\""))
                    .with_context(in_file);
            }
            experiment::check_domains(&exp).with_context(in_file)?;
            let dir = config::out_dir(out, &exp.name)?;
            experiment::prepare_out_dir(&dir)?;
            let (svg, png) = scene_log::draw_initial_scene(&exp, steps, &dir)?;
            println!("{}\n{}", svg.display(), png.display());
            Ok(())
        }
        Command::Table { dir } => {
            let md = table::table(&dir)?;
            std::io::stdout().write_all(md.as_bytes())?;
            Ok(())
        }
        Command::Learn {
            config,
            out,
            threads,
        } => {
            check_threads(threads)?;
            learn_cmd::run_learn(&config, out, threads)
        }
        Command::Plan { problem, out } => plan_cmd::plan_command(&problem, out.as_deref()),
    }
}

/// The most worker threads `--threads` may ask for.
pub const MAX_THREADS: usize = 1024;

fn check_threads(threads: Option<usize>) -> Result<()> {
    match threads {
        Some(t) if !(1..=MAX_THREADS).contains(&t) => Err(error::bad_input(format!(
            "--threads = {t} is out of range, allowed: 1..={MAX_THREADS}"
        ))),
        _ => Ok(()),
    }
}

/// Ctrl-C stops new trials from starting (of `run` and `learn`); the finished ones are
/// written out whole.
pub(crate) fn install_ctrlc() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            experiment::CANCELLED.store(true, std::sync::atomic::Ordering::SeqCst);
        });
    });
}

/// Writes a file through a temporary sibling and a rename, so no half-written file ever
/// stands at `path`.
pub fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let written = write_synced(&tmp, bytes)
        .with_context(|| format!("writing {}", tmp.display()))
        .and_then(|()| {
            std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))
        });
    if written.is_err() {
        std::fs::remove_file(&tmp).ok();
    }
    written
}

/// Writes `bytes` to `path` and syncs them to the disk, so that a rename after it never
/// leaves an empty file under the final name after a crash.
fn write_synced(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut file = std::fs::File::create(path)?;
    file.write_all(bytes)?;
    file.sync_all()
}

/// Syncs a file another writer closed (a plot, the log) before it is renamed into place.
pub(crate) fn sync_closed(path: &std::path::Path) -> std::io::Result<()> {
    std::fs::File::open(path)?.sync_all()
}

/// What drawing a plot as SVG and as PNG gave, each on its own.
pub type Drawn = (Result<()>, Result<()>);

/// The temporary sibling a plot is drawn into: `<stem>.tmp.<ext>`, so that plotters picks
/// the format from the extension and no file at `path` is ever half written.
pub fn temporary_plot_path(path: &std::path::Path) -> PathBuf {
    match path.extension().and_then(|e| e.to_str()) {
        Some(ext) => path.with_extension(format!("tmp.{ext}")),
        None => path.with_extension("tmp"),
    }
}

/// Draws a plot through [`temporary_plot_path`] and a rename; the temporary is removed on
/// error. `draw` must drop its backend before it returns (plotters writes on `present`).
pub fn draw_atomically(
    path: &std::path::Path,
    draw: impl FnOnce(&std::path::Path) -> Result<()>,
) -> Result<()> {
    let tmp = temporary_plot_path(path);
    let drawn = draw(&tmp)
        .and_then(|()| sync_closed(&tmp).map_err(anyhow::Error::from))
        .and_then(|()| std::fs::rename(&tmp, path).map_err(anyhow::Error::from))
        .with_context(|| format!("writing {}", path.display()));
    if drawn.is_err() {
        std::fs::remove_file(&tmp).ok();
    }
    drawn
}
