//! # infogive-cli
//!
//! The `infogive` command: runs configured experiments (Table 1, Figures 2–4), writes
//! results folders with MCAP logs, and exposes the planner to other languages as JSON.
//! The binary is a thin shell over [`main_with_args`], which tests call directly.
#![warn(missing_docs)]

pub mod error;
pub mod fig2;
pub mod problem;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::io::Write;
use std::path::PathBuf;

/// Command-line arguments.
#[derive(Debug, Parser)]
#[command(name = "infogive", version, about = "Plan what information to give a human teammate (Chitnis et al., CoRL 2018)")]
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
    /// Solve a planning problem given as JSON (see docs/PLAN_JSON.md).
    Plan {
        /// The problem file (`-` for stdin).
        problem: PathBuf,
        /// Write the plan here instead of stdout.
        #[arg(long)]
        out: Option<PathBuf>,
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
        Command::Plan { problem, out } => {
            let text = if problem.as_os_str() == "-" {
                std::io::read_to_string(std::io::stdin()).context("reading the problem from stdin")?
            } else {
                std::fs::read_to_string(&problem)
                    .with_context(|| format!("reading {}", problem.display()))
                    .map_err(error::bad_input)?
            };
            let plan = problem::solve_json(&text)?;
            let json = serde_json::to_string_pretty(&plan)? + "\n";
            match out {
                Some(path) => write_atomically(&path, json.as_bytes())?,
                None => std::io::stdout().write_all(json.as_bytes())?,
            }
            Ok(())
        }
    }
}

/// Writes a file through a temporary sibling and a rename, so no half-written file ever
/// stands at `path`.
pub fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}
