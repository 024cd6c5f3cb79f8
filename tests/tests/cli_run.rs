//! `infogive run` end to end on small configs, through the CLI's library entry.

mod common;
use common::*;
use infogive_core::prelude::*;
use serde_json::Value;

fn write_config(dir: &std::path::Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// `infogive run CFG --out OUT --threads THREADS`: its exit code.
fn run_on_threads(cfg: &str, out: &std::path::Path, threads: &str) -> i32 {
    cli(&[
        "run",
        cfg,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        threads,
    ])
}

/// The lines of `episodes.csv` in `out` (header first) without the planning-time column.
fn episodes_without_runtime(out: &std::path::Path) -> Vec<String> {
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    csv.lines()
        .map(|l| {
            let mut c: Vec<&str> = l.split(',').collect();
            c.remove(9);
            c.join(",")
        })
        .collect()
}

fn factors(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|f| {
            f.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn run_writes_outputs_and_the_log_agrees_with_the_core_math() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "small.toml", SMALL_GRID);
    let out = tmp.path().join("out");
    assert_eq!(cli(&["run", &cfg, "--out", out.to_str().unwrap()]), 0);
    for f in [
        "summary.json",
        "episodes.csv",
        "log.mcap",
        "table.md",
        "table.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert!(!out.join("log.mcap.tmp").exists());
    let msgs = read_mcap(&out.join("log.mcap"));
    let counts = topic_counts(&msgs);
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(lines.len(), 12, "2 rows × 6 trials");
    assert_eq!(counts["/infogive/episode"], 12);
    assert_eq!(counts["/infogive/summary"], 12);
    let total_steps: usize = lines
        .iter()
        .map(|l| l.split(',').nth(7).unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(counts["/infogive/step"], total_steps);
    let total_plans: usize = lines
        .iter()
        .map(|l| l.split(',').nth(10).unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(counts["/infogive/plan"], total_plans);

    // Log time is simulated and never goes backwards.
    let times: Vec<u64> = msgs.iter().map(|m| m.1).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]));

    // Every logged step's human update and score agree with the core math.
    let mut current: Option<(EntropyScore, SymmetricNoise, Vec<Value>)> = None;
    let mut checked = 0;
    for (topic, _, m) in &msgs {
        match topic.as_str() {
            "/infogive/episode" => {
                let w = Weights::new(&factors(&m["weights"]), None).unwrap();
                let p = ScoreParams {
                    f: serde_json::from_value(m["score"]["f"].clone()).unwrap(),
                    threshold: m["score"]["threshold"].as_f64().unwrap(),
                    below_threshold: m["score"]["below_threshold"].as_f64().unwrap(),
                    null: m["score"]["null"].as_f64().unwrap(),
                    repeat_penalty: m["score"]["repeat_penalty"].as_f64().unwrap(),
                };
                let eps = m["forward_epsilon"].as_f64().unwrap();
                current = Some((
                    EntropyScore::new(w, p).unwrap(),
                    SymmetricNoise::new(eps).unwrap(),
                    m["info_space"].as_array().unwrap().clone(),
                ));
            }
            "/infogive/step" => {
                let (score, forward, _) = current.as_ref().unwrap();
                let before =
                    FactoredBelief::from_factors(&factors(&m["human_belief_before"]), "before")
                        .unwrap();
                let agent =
                    FactoredBelief::from_factors(&factors(&m["agent_belief"]), "agent").unwrap();
                let info = (!m["info"].is_null()).then(|| {
                    Information::new(
                        m["info"]["factor"].as_u64().unwrap() as usize,
                        m["info"]["values"]
                            .as_array()
                            .unwrap()
                            .iter()
                            .map(|v| v.as_u64().unwrap() as usize)
                            .collect(),
                        "",
                    )
                });
                let q = info.as_ref().map(|i| i.marginal(&agent));
                if let Some(q) = q {
                    assert!((q - m["marginal"].as_f64().unwrap()).abs() < 1e-12);
                }
                let after = human_update(forward, &before, info.as_ref().zip(q));
                let logged_after = factors(&m["human_belief_after"]);
                for (a, b) in after.as_flat().iter().zip(logged_after.concat()) {
                    assert!((a - b).abs() < 1e-12);
                }
                let s = score.score(&ScoreInput {
                    before: before.as_flat(),
                    after: after.as_flat(),
                    given: info.is_some(),
                    previous_given: false,
                });
                assert!((s - m["score"].as_f64().unwrap()).abs() < 1e-9 * s.abs().max(1.0));
                checked += 1;
            }
            _ => {}
        }
    }
    assert_eq!(checked, total_steps);

    // summary.json agrees with episodes.csv.
    let summary = read_summary(&out);
    for (r, row) in summary["rows"].as_array().unwrap().iter().enumerate() {
        let scores: Vec<f64> = lines
            .iter()
            .filter(|l| l.split(',').next().unwrap() == r.to_string())
            .map(|l| l.split(',').nth(4).unwrap().parse().unwrap())
            .collect();
        assert_eq!(row["trials"].as_u64().unwrap() as usize, scores.len());
        let mean = scores.iter().sum::<f64>() / scores.len() as f64;
        assert!(
            (mean - row["human_score"]["mean"].as_f64().unwrap()).abs()
                < 1e-9 * mean.abs().max(1.0)
        );
    }
}

#[test]
fn the_same_seed_gives_the_same_results_with_1_2_and_8_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "small.toml", SMALL_GRID);
    let mut logs = Vec::new();
    let mut csvs = Vec::new();
    for threads in ["1", "2", "8"] {
        let out = tmp.path().join(format!("out{threads}"));
        assert_eq!(run_on_threads(&cfg, &out, threads), 0);
        logs.push(
            read_mcap(&out.join("log.mcap"))
                .into_iter()
                .map(|(t, time, v)| (t, time, without_wall_clock(v)))
                .collect::<Vec<_>>(),
        );
        csvs.push(episodes_without_runtime(&out));
    }
    for other in 1..csvs.len() {
        assert_eq!(csvs[0], csvs[other]);
        assert_eq!(logs[0].len(), logs[other].len());
        for (a, b) in logs[0].iter().zip(&logs[other]) {
            assert_eq!(a, b);
        }
    }
}

/// Exact search whose node limit the 2 × 2 rows stay under and the 3 × 3 row exceeds.
const FAILS_IN_THE_MIDDLE: &str = r#"
name = "fails-in-the-middle"
seed = 1
trials = 2
[domain]
kind = "gridworld"
[gridworld]
n = 2
m = 1
[human]
weights = [100.0, 10.0, 1.0, 1.0, 0.0]
[planner]
mode = "exact"
max_nodes = 100000
[log]
mcap = false
[[rows]]
n = 2
m = 1
[[rows]]
n = 3
m = 2
[[rows]]
n = 2
m = 1
"#;

#[test]
fn a_failing_trial_keeps_the_trials_before_it_whatever_the_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "fails.toml", FAILS_IN_THE_MIDDLE);
    let mut kept = Vec::new();
    for threads in ["1", "2", "8"] {
        let out = tmp.path().join(format!("out{threads}"));
        assert_eq!(run_on_threads(&cfg, &out, threads), 1);
        let summary = read_summary(&out);
        assert!(
            summary["failure"]
                .as_str()
                .unwrap()
                .contains("exceeded max_nodes"),
            "{summary}"
        );
        // Row, trial and results of every episode kept, the planning time aside.
        kept.push(episodes_without_runtime(&out).split_off(1));
    }
    // The first row's two trials, and nothing of the third row, though with 2 and 8
    // threads its trials finish in the same batch as the failing one.
    assert_eq!(kept[0].len(), 2, "{:?}", kept[0]);
    assert!(kept[0].iter().all(|l| l.starts_with("0,")), "{:?}", kept[0]);
    assert_eq!(kept[0], kept[1]);
    assert_eq!(kept[0], kept[2]);
}

#[test]
fn bad_configs_exit_with_code_2_name_the_key_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: [(&str, &str, &str); 16] = [
        (
            "unknown key",
            "[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\ncolour = 3\n",
            "colour",
        ),
        (
            "negative weight",
            "[human]\nweights = [1.0, -1.0, 1.0, 1.0, 1.0]\n",
            "human.weights[1]",
        ),
        (
            "M > N²",
            "[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\n[gridworld]\nn = 2\nm = 5\n",
            "m = 5",
        ),
        (
            "epsilon",
            "[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\nforward_epsilon = 1.0\n",
            "human.forward_epsilon",
        ),
        (
            "unknown f",
            "[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\nf = \"cube\"\n",
            "human.f",
        ),
        (
            "zero trials",
            "trials = 0\n[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\n",
            "trials",
        ),
        (
            "weights length",
            "[human]\nweights = [1.0, 1.0]\n",
            "human.weights",
        ),
        (
            "huge weight",
            "[human]\nweights = [1e300, 1.0, 1.0, 1.0, 1.0]\n",
            "human.weights",
        ),
        (
            "huge null score",
            "[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\nnull = 1e308\n",
            "human.null = 1e308 is out of range",
        ),
        (
            "name escaping results",
            "name = \"../escape\"\n[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\n",
            "name",
        ),
        (
            "empty name",
            "name = \"\"\n[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\n",
            "name",
        ),
        (
            "three start coordinates",
            "[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\n[gridworld]\nn = 3\nm = 1\nstart = [1, 1, 1]\n",
            "start has 3 coordinates",
        ),
        (
            "a grid too large for memory",
            "[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\n[gridworld]\nn = 64\nm = 1\n",
            "n = 64",
        ),
        (
            "a beam too wide for memory",
            "[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\n[gridworld]\nn = 20\nm = 1\n[planner]\nbeam_width = 20000\n",
            "planner.beam_width = 20000",
        ),
        (
            "a mistyped [learn] key",
            "[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\n[learn]\nepisodez = 3\n",
            "episodez",
        ),
        (
            "zones cones that miss the tables",
            "[domain]\nkind = \"zones\"\n[zones]\nview_range_m = 0.2\n[human]\nweights = [1.0, 1.0, 1.0, 1.0, 1.0]\n",
            "view cone",
        ),
    ];
    for (what, body, key) in cases {
        let mut text = String::from("[domain]\nkind = \"gridworld\"\n");
        if body.contains("[domain]") {
            text.clear();
        } else if !body.contains("[gridworld]") {
            text.push_str("[gridworld]\nn = 3\nm = 1\n");
        }
        let (pre, post) = body.split_at(body.find('[').unwrap());
        let text = format!("{pre}{text}{post}");
        let cfg = write_config(tmp.path(), "bad.toml", &text);
        let out = tmp.path().join(format!("out-{}", what.replace(' ', "-")));
        let args = [
            "infogive",
            "run",
            cfg.as_str(),
            "--out",
            out.to_str().unwrap(),
        ];
        let err = infogive_cli::run(clap::Parser::parse_from(args)).expect_err(what);
        assert_eq!(infogive_cli::error::exit_code(&err), 2, "{what}: {err:#}");
        assert!(
            format!("{err:#}").contains(key),
            "{what}: message {err:#} does not name {key}"
        );
        assert_eq!(cli(&args[1..]), 2, "{what}");
        assert!(!out.exists(), "{what}: wrote {}", out.display());
    }
}

#[test]
fn an_unwritable_output_folder_is_an_error_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "small.toml", SMALL_GRID);
    let blocker = tmp.path().join("file");
    std::fs::write(&blocker, b"x").unwrap();
    let out = blocker.join("out");
    assert_eq!(cli(&["run", &cfg, "--out", out.to_str().unwrap()]), 2);
}

#[test]
fn a_run_that_fails_before_any_trial_finishes_leaves_an_earlier_results_folder_as_it_was() {
    let tmp = tempfile::tempdir().unwrap();
    let good = write_config(tmp.path(), "small.toml", SMALL_GRID);
    let out = tmp.path().join("out");
    assert_eq!(cli(&["run", &good, "--out", out.to_str().unwrap()]), 0);
    let files = [
        "summary.json",
        "episodes.csv",
        "log.mcap",
        "table.md",
        "table.csv",
    ];
    let before: Vec<Vec<u8>> = files
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    // Exact search that may keep one node a layer: every trial fails while it plans.
    let failing = SMALL_GRID.replace(
        "[log]",
        "[planner]\nmode = \"exact\"\nmax_nodes = 1\n\n[log]",
    );
    let bad = write_config(tmp.path(), "failing.toml", &failing);
    assert_ne!(cli(&["run", &bad, "--out", out.to_str().unwrap()]), 0);
    for (f, old) in files.iter().zip(&before) {
        assert_eq!(&std::fs::read(out.join(f)).unwrap(), old, "{f} changed");
    }
    assert!(
        !out.join("log.mcap.tmp").exists(),
        "a temporary log was left"
    );
}

#[test]
fn a_run_without_a_log_removes_an_earlier_runs_log() {
    let tmp = tempfile::tempdir().unwrap();
    let with_log = write_config(tmp.path(), "small.toml", SMALL_GRID);
    let out = tmp.path().join("out");
    assert_eq!(cli(&["run", &with_log, "--out", out.to_str().unwrap()]), 0);
    assert!(out.join("log.mcap").is_file());
    let no_log = SMALL_GRID.replace("[log]\nbeliefs = true", "[log]\nmcap = false");
    assert_ne!(no_log, SMALL_GRID, "the config changed");
    let cfg = write_config(tmp.path(), "nolog.toml", &no_log);
    assert_eq!(cli(&["run", &cfg, "--out", out.to_str().unwrap()]), 0);
    assert!(out.join("summary.json").is_file());
    assert!(
        !out.join("log.mcap").exists(),
        "the earlier run's log poses as this one's"
    );
}

#[test]
fn out_of_range_flags_are_bad_input_naming_the_flag() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "small.toml", SMALL_GRID);
    let out = tmp.path().join("out");
    let out = out.to_str().unwrap();
    for (flag, value) in [
        ("--trials", "0"),
        ("--threads", "0"),
        ("--threads", "100000"),
    ] {
        let args = ["infogive", "run", cfg.as_str(), "--out", out, flag, value];
        let err = infogive_cli::run(clap::Parser::parse_from(args)).expect_err(flag);
        assert_eq!(infogive_cli::error::exit_code(&err), 2, "{flag} {value}");
        assert!(
            format!("{err:#}").starts_with(&format!("{flag} = {value} is out of range")),
            "{flag} {value}: {err:#}"
        );
    }
    assert!(!tmp.path().join("out").exists());
}

#[test]
fn table_rejects_a_summary_with_broken_rows_naming_the_file_and_field() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let summary = dir.join("summary.json");
    for (text, field) in [
        (r#"{"experiment": "x"}"#, "no \"rows\" list"),
        (r#"{"rows": [{"garbage": 1}]}"#, "rows[0].domain"),
        (
            r#"{"rows": [{"domain": "gridworld", "n": 4, "m": 1, "f": "identity", "trials": 3, "human_score": {"mean": "high"}}]}"#,
            "rows[0].human_score.mean",
        ),
    ] {
        std::fs::write(&summary, text).unwrap();
        let err = infogive_cli::table::table(dir).expect_err(field);
        assert_eq!(infogive_cli::error::exit_code(&err), 2, "{field}");
        let message = format!("{err:#}");
        assert!(
            message.contains(field) && message.contains("summary.json"),
            "{message}"
        );
        assert!(!dir.join("table.md").exists(), "{field}: wrote a table");
    }
}

#[test]
fn topview_rejects_a_gridworld_config_before_making_its_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "small.toml", SMALL_GRID);
    let out = tmp.path().join("views");
    assert_eq!(cli(&["topview", &cfg, "--out", out.to_str().unwrap()]), 2);
    assert!(
        !out.exists(),
        "topview made its folder for a config it rejects"
    );
}

#[test]
fn a_log_that_cannot_be_written_loses_the_log_not_the_trials() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "small.toml", SMALL_GRID);
    let out = tmp.path().join("out");
    // A folder where the log should go: the log's rename fails after every trial ran.
    std::fs::create_dir_all(out.join("log.mcap")).unwrap();
    assert_eq!(cli(&["run", &cfg, "--out", out.to_str().unwrap()]), 1);
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 12,
        "every finished trial is in episodes.csv"
    );
    let summary = read_summary(&out);
    assert_eq!(
        summary["unwritten"],
        serde_json::json!(["log.mcap"]),
        "the summary names the lost file"
    );
    assert!(summary["failure"].is_null(), "no trial failed");
    assert!(
        !out.join("log.mcap.tmp").exists(),
        "a temporary log was left"
    );
}

#[test]
fn a_log_that_cannot_be_created_loses_the_log_not_the_trials() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "small.toml", SMALL_GRID);
    let out = tmp.path().join("out");
    assert_eq!(cli(&["run", &cfg, "--out", out.to_str().unwrap()]), 0);
    // A folder where the log's temporary should go: the log cannot even be opened.
    std::fs::create_dir(out.join("log.mcap.tmp")).unwrap();
    assert_eq!(
        cli(&["run", &cfg, "--out", out.to_str().unwrap(), "--seed", "7"]),
        1
    );
    let summary = read_summary(&out);
    assert_eq!(summary["seed"], 7, "the trials ran and were written");
    assert!(out.join("table.md").is_file() && out.join("episodes.csv").is_file());
    assert!(
        !out.join("log.mcap").exists(),
        "an earlier run's log poses as this run's"
    );
}

#[test]
fn a_table_file_that_cannot_be_written_loses_only_itself() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "small.toml", SMALL_GRID);
    for (blocked, lost) in [
        ("table.md.tmp", "table.md"),
        ("table.csv.tmp", "table.csv"),
        ("episodes.csv.tmp", "episodes.csv"),
        ("summary.json.tmp", "summary.json"),
    ] {
        let out = tmp.path().join(lost);
        assert_eq!(cli(&["run", &cfg, "--out", out.to_str().unwrap()]), 0);
        let earlier = std::fs::read(out.join("table.md")).unwrap();
        std::fs::create_dir(out.join(blocked)).unwrap();
        let args = ["run", &cfg, "--out", out.to_str().unwrap(), "--seed", "7"];
        assert_eq!(cli(&args), 1, "{blocked}");
        assert!(
            !out.join(lost).exists(),
            "{blocked}: an earlier {lost} was left"
        );
        for f in ["summary.json", "episodes.csv", "table.md", "table.csv"] {
            if f != lost {
                assert!(out.join(f).is_file(), "{blocked}: {f} was not written");
            }
        }
        if lost != "summary.json" {
            let summary = read_summary(&out);
            assert_eq!(
                summary["unwritten"],
                serde_json::json!([lost]),
                "{blocked}: the summary does not name the lost file"
            );
        }
        if lost != "table.md" {
            assert_ne!(
                std::fs::read(out.join("table.md")).unwrap(),
                earlier,
                "{blocked}: table.md is the earlier run's"
            );
        }
    }
}

#[test]
fn a_plot_that_cannot_be_drawn_loses_only_its_own_format() {
    let tmp = tempfile::tempdir().unwrap();
    // A grid with a row of the paper's Table 1, so that the table is also plotted.
    let text = SMALL_GRID
        .replace("n = 3\nm = 2", "n = 4\nm = 1")
        .replace("trials = 6", "trials = 2");
    let cfg = write_config(tmp.path(), "paper.toml", &text);
    for (blocked, lost, kept) in [
        ("table.tmp.svg", "table.svg", "table.png"),
        ("table.tmp.png", "table.png", "table.svg"),
    ] {
        let out = tmp.path().join(lost);
        assert_eq!(cli(&["run", &cfg, "--out", out.to_str().unwrap()]), 0);
        assert!(out.join(lost).is_file() && out.join(kept).is_file());
        std::fs::create_dir(out.join(blocked)).unwrap();
        let args = ["run", &cfg, "--out", out.to_str().unwrap(), "--seed", "7"];
        assert_eq!(cli(&args), 1, "{blocked}");
        assert!(
            !out.join(lost).exists(),
            "{blocked}: an earlier {lost} was left"
        );
        assert!(out.join(kept).is_file(), "{blocked}: {kept} was not drawn");
    }
}

#[test]
fn a_run_that_fails_before_any_trial_finishes_creates_no_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let failing = SMALL_GRID.replace(
        "[log]",
        "[planner]\nmode = \"exact\"\nmax_nodes = 1\n\n[log]",
    );
    let bad = write_config(tmp.path(), "failing.toml", &failing);
    let out = tmp.path().join("new");
    assert_ne!(cli(&["run", &bad, "--out", out.to_str().unwrap()]), 0);
    assert!(!out.exists(), "an empty results folder was left");
    // Nor the parents it needed.
    let nested = tmp.path().join("a").join("b").join("c");
    assert_ne!(cli(&["run", &bad, "--out", nested.to_str().unwrap()]), 0);
    assert!(
        !tmp.path().join("a").exists(),
        "empty parent folders were left"
    );
}

#[test]
fn the_log_says_what_made_it() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "small.toml", SMALL_GRID);
    let out = tmp.path().join("out");
    let args = [
        "run",
        &cfg,
        "--out",
        out.to_str().unwrap(),
        "--seed",
        "8",
        "--trials",
        "2",
    ];
    assert_eq!(cli(&args), 0);
    let meta = read_metadata(&out.join("log.mcap"));
    assert_eq!(meta["command"], "run");
    assert_eq!(
        meta["seed"], "8",
        "the seed the run used, after --seed (the config says 7)"
    );
    assert_eq!(meta["trials"], "2");
    assert_eq!(meta["config_toml"], SMALL_GRID, "the config as read");
    assert_eq!(meta["infogive_version"], env!("CARGO_PKG_VERSION"));
    assert!(!meta["experiment"].is_empty());
}

#[test]
fn rows_without_finished_trials_show_no_numbers_in_the_table() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let row = r#"{"domain": "gridworld", "n": 4, "m": 1, "f": "identity", "trials": 0,
        "human_score": {"mean": 0.0, "ci95_low": 0.0, "ci95_high": 0.0},
        "info_per_step": {"mean": 0.0}, "plan_runtime_s": {"mean": 0.0}}"#;
    std::fs::write(dir.join("summary.json"), format!(r#"{{"rows": [{row}]}}"#)).unwrap();
    let md = infogive_cli::table::table(dir).unwrap();
    assert!(
        md.contains("N=4 M=1 f=id (no finished trials) | – |"),
        "{md}"
    );
    assert!(!md.contains("inf×"), "{md}");
}

#[test]
fn a_file_name_that_cannot_name_a_results_folder_needs_a_name_or_out() {
    let tmp = tempfile::tempdir().unwrap();
    let unnamed = SMALL_GRID.replace("name = \"small\"\n", "");
    assert_ne!(unnamed, SMALL_GRID, "the config changed");
    let cfg = write_config(tmp.path(), "my config.toml", &unnamed);
    let err = infogive_cli::run(clap::Parser::parse_from(["infogive", "run", cfg.as_str()]))
        .expect_err("a name with a space");
    assert_eq!(infogive_cli::error::exit_code(&err), 2);
    assert!(format!("{err:#}").contains("\"my config\""), "{err:#}");
    let out = tmp.path().join("out");
    assert_eq!(cli(&["run", &cfg, "--out", out.to_str().unwrap()]), 0);
}

#[test]
fn exact_mode_lowers_its_default_node_limit_to_what_the_domain_allows() {
    let tmp = tempfile::tempdir().unwrap();
    let exact = SMALL_GRID.replace("[log]", "[planner]\nmode = \"exact\"\nhorizon = 3\n\n[log]");
    let cfg = write_config(tmp.path(), "exact.toml", &exact);
    let exp = infogive_cli::config::Experiment::from_toml(&exact, "exact").unwrap();
    // 3 × 3 cells, 4 types: 73 candidate edges a node. Each row's limit is fitted to it; the
    // experiment keeps the mode as configured.
    for row in &exp.rows {
        assert_eq!(
            row.mode,
            PlanMode::Exact {
                max_nodes: infogive_cli::config::MAX_LAYER_CANDIDATES / 73
            }
        );
    }
    assert_eq!(
        exp.mode,
        PlanMode::Exact {
            max_nodes: PlanMode::DEFAULT_MAX_NODES
        }
    );
    let out = tmp.path().join("out");
    assert_eq!(cli(&["run", &cfg, "--out", out.to_str().unwrap()]), 0);
    let set = exact.replace("horizon = 3", "horizon = 3\nmax_nodes = 1000000");
    let err = infogive_cli::config::Experiment::from_toml(&set, "exact").unwrap_err();
    assert!(
        format!("{err:#}").contains("planner.max_nodes = 1000000 is out of range"),
        "{err:#}"
    );
}
