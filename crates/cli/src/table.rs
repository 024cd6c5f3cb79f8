//! `infogive table RESULTS_DIR`: Table 1 beside the paper's numbers.

use crate::error::bad_input;
use anyhow::Result;
use serde_json::Value;
use std::path::Path;

/// One row of the paper's Table 1: (domain, N, M, f, score, info per step, runtime s).
pub const PAPER_TABLE1: [(&str, usize, usize, &str, f64, f64, f64); 18] = [
    ("gridworld", 4, 1, "identity", 375.0, 0.34, 6.2),
    ("gridworld", 4, 5, "identity", 715.0, 0.25, 6.7),
    ("gridworld", 6, 5, "identity", 919.0, 0.24, 24.1),
    ("gridworld", 4, 1, "square", 13274.0, 0.25, 4.7),
    ("gridworld", 4, 5, "square", 33222.0, 0.2, 6.7),
    ("gridworld", 6, 5, "square", 41575.0, 0.19, 23.6),
    ("gridworld", 4, 1, "log", 68.0, 0.39, 5.6),
    ("gridworld", 4, 5, "log", 91.0, 0.32, 5.7),
    ("gridworld", 6, 5, "log", 142.0, 0.3, 23.8),
    ("zones", 5, 5, "identity", 362.0, 0.89, 0.4),
    ("zones", 5, 10, "identity", 724.0, 1.12, 2.0),
    ("zones", 10, 10, "identity", 806.0, 1.56, 48.4),
    ("zones", 5, 5, "square", 37982.0, 0.52, 0.4),
    ("zones", 5, 10, "square", 99894.0, 0.67, 1.8),
    ("zones", 10, 10, "square", 109207.0, 0.71, 39.7),
    ("zones", 5, 5, "log", 19.0, 1.05, 0.4),
    ("zones", 5, 10, "log", 31.0, 1.39, 1.8),
    ("zones", 10, 10, "log", 39.0, 1.7, 42.7),
];

/// The paper's row for (domain, N, M, f), if Table 1 has one.
pub fn paper_row(domain: &str, n: usize, m: usize, f: &str) -> Option<(f64, f64, f64)> {
    PAPER_TABLE1
        .iter()
        .find(|r| r.0 == domain && r.1 == n && r.2 == m && r.3 == f)
        .map(|r| (r.4, r.5, r.6))
}

/// Renders `summary.json` of a results folder as Markdown and CSV (our numbers beside the
/// paper's), writes `table.md`, `table.csv` and the plot there (see [`write`]), and returns
/// the Markdown.
pub fn table(dir: &Path) -> Result<String> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        bad_input(format!(
            "{}: {e} (is this a results folder of `infogive run`?)",
            path.display()
        ))
    })?;
    let summary: Value =
        serde_json::from_str(&text).map_err(|e| bad_input(format!("{}: {e}", path.display())))?;
    let rendered = render(&summary, &path)?;
    for (_, outcome) in write(dir, &rendered) {
        outcome?;
    }
    Ok(rendered.md)
}

/// Table 1 of a run, rendered: the Markdown, the CSV and the plot's rows.
pub struct Rendered {
    /// `table.md`.
    pub md: String,
    csv: String,
    plot_rows: Vec<crate::table_plot::PlotRow>,
    title: String,
}

/// Writes `table.md`, `table.csv` and the plot (`table.svg`, `table.png`; without rows of
/// the paper's an earlier plot is removed instead). Each is tried whatever happened to the
/// others, and one that could not be written is removed rather than left from an earlier
/// run. Returns each file's outcome.
pub fn write(dir: &Path, table: &Rendered) -> Vec<(std::path::PathBuf, Result<()>)> {
    let (svg, png) = (dir.join("table.svg"), dir.join("table.png"));
    let (svg_outcome, png_outcome) = if table.plot_rows.is_empty() {
        // No row has a paper counterpart: an earlier run's plot would pose as this one's.
        (
            crate::experiment::remove_stale(&svg),
            crate::experiment::remove_stale(&png),
        )
    } else {
        crate::table_plot::draw_table(&table.plot_rows, &table.title, &svg, &png)
    };
    let md = dir.join("table.md");
    let md_outcome = crate::write_atomically(&md, table.md.as_bytes());
    let csv = dir.join("table.csv");
    let csv_outcome = crate::write_atomically(&csv, table.csv.as_bytes());
    let outcomes = vec![
        (svg, svg_outcome),
        (png, png_outcome),
        (md, md_outcome),
        (csv, csv_outcome),
    ];
    for (path, outcome) in &outcomes {
        if outcome.is_err() {
            crate::experiment::remove_stale(path).ok();
        }
    }
    outcomes
}

/// Renders a run's summary (as `summary.json` holds it; `path` names it in errors).
pub fn render(summary: &Value, path: &Path) -> Result<Rendered> {
    let rows = summary["rows"]
        .as_array()
        .ok_or_else(|| bad_input(format!("{}: no \"rows\" list", path.display())))?;
    let mut md = String::from(
        "| experiment | score (ours) | 95% CI | score (paper) | ours/paper | info/step (ours) | info/step (paper) | plan s/episode (ours) | runtime s (paper) | paper/ours runtime |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut plot_rows = Vec::new();
    let mut csv = String::from(
        "domain,n,m,f,trials,score,score_ci95_low,score_ci95_high,paper_score,score_ratio,info_per_step,paper_info_per_step,plan_runtime_s,paper_runtime_s,speedup\n",
    );
    for (i, r) in rows.iter().enumerate() {
        let field = |name: &str, what: &str| {
            bad_input(format!(
                "{}: rows[{i}].{name} is missing or not {what}",
                path.display()
            ))
        };
        let text = |name: &str| r[name].as_str().ok_or_else(|| field(name, "a string"));
        let count = |name: &str| {
            r[name]
                .as_u64()
                .ok_or_else(|| field(name, "a whole number"))
        };
        let domain = text("domain")?;
        let n = count("n")? as usize;
        let m = count("m")? as usize;
        let f = text("f")?;
        let trials = count("trials")?;
        let number = |name: &str, part: &str| {
            r[name][part]
                .as_f64()
                .ok_or_else(|| field(&format!("{name}.{part}"), "a number"))
        };
        let short = match f {
            "identity" => "id",
            "square" => "sq",
            other => other,
        };
        if trials == 0 {
            // An interrupted run's rows that never ran: no numbers, rather than zeros.
            md.push_str(&format!(
                "| N={n} M={m} f={short} (no finished trials) | – | – | – | – | – | – | – | – | – |\n"
            ));
            csv.push_str(&format!("{domain},{n},{m},{f},0,,,,,,,,,,\n"));
            continue;
        }
        let score = number("human_score", "mean")?;
        let lo = number("human_score", "ci95_low")?;
        let hi = number("human_score", "ci95_high")?;
        let ips = number("info_per_step", "mean")?;
        let rt = number("plan_runtime_s", "mean")?;
        match paper_row(domain, n, m, f) {
            Some((ps, pi, pr)) => {
                plot_rows.push(crate::table_plot::PlotRow {
                    label: format!("{n}/{m} {short}"),
                    info_per_step: ips,
                    paper_info_per_step: pi,
                    score_ratio: score / ps,
                });
                md.push_str(&format!(
                    "| N={n} M={m} f={short} | {score:.0} | [{lo:.0}, {hi:.0}] | {ps:.0} | {:.2} | {ips:.3} | {pi} | {rt:.5} | {pr} | {:.0}× |\n",
                    score / ps,
                    pr / rt
                ));
                csv.push_str(&format!(
                    "{domain},{n},{m},{f},{trials},{score},{lo},{hi},{ps},{},{ips},{pi},{rt},{pr},{}\n",
                    score / ps,
                    pr / rt
                ));
            }
            None => {
                md.push_str(&format!(
                    "| N={n} M={m} f={short} | {score:.0} | [{lo:.0}, {hi:.0}] | – | – | {ips:.3} | – | {rt:.5} | – | – |\n"
                ));
                csv.push_str(&format!(
                    "{domain},{n},{m},{f},{trials},{score},{lo},{hi},,,{ips},,{rt},,\n"
                ));
            }
        }
    }
    Ok(Rendered {
        md,
        csv,
        plot_rows,
        title: summary["experiment"]
            .as_str()
            .unwrap_or("Table 1")
            .to_string(),
    })
}
