//! `infogive learn` end to end on a tiny config: outputs, the MCAP's training messages,
//! determinism across thread counts, bad `[learn]` keys exiting with code 2 (networks too
//! big for memory among them, preference changes named by their place in the file), and
//! a failing trial keeping the finished trials' results, a file that cannot be written
//! lost alone, and `run` and `learn` into one folder leaving only the last command's files.

use infogive_cli::experiment::{LEARN_ONLY_FILES, RUN_ONLY_FILES};
use std::path::Path;

const TINY: &str = r#"
name = "learn-tiny"
seed = 5
step_cap = 400

[domain]
kind = "gridworld"

[gridworld]
n = 2
m = 1

[human]
weights = [100.0, 10.0, 1.0, 1.0, 0.0]

[planner]
mode = "pruned"
beam_width = 4

[learn]
trials = 2
episodes = 6
target_scale = 10.0
epsilon = { start = 1.0, end = 0.01, decay_episodes = 3 }
mlp = { hidden = [16, 8], batch = 16 }

[[learn.changes]]
episode = 4
weights = [1.0, 1.0, 10.0, 100.0, 0.0]
epsilon = 0.5
"#;

/// Every file `learn` writes into its folder: its own, then the two `run` writes too.
fn outputs() -> impl Iterator<Item = &'static str> {
    LEARN_ONLY_FILES
        .into_iter()
        .chain(["summary.json", "log.mcap"])
}

/// The `summary.json` a command wrote into `dir`.
fn read_summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn run(cfg: &Path, out: &Path, threads: &str) -> i32 {
    command("learn", cfg, out, threads)
}

fn command(name: &str, cfg: &Path, out: &Path, threads: &str) -> i32 {
    infogive_cli::main_with_args([
        "infogive",
        name,
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        threads,
    ])
}

#[test]
fn learn_writes_curves_plots_summary_and_a_log_with_training() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let out1 = tmp.path().join("one");
    assert_eq!(run(&cfg, &out1, "1"), 0);
    for f in outputs() {
        assert!(out1.join(f).is_file(), "{f} missing");
    }
    let curves = std::fs::read_to_string(out1.join("curves.csv")).unwrap();
    assert_eq!(
        curves.lines().count(),
        1 + 2 * 6,
        "a line per trial and episode"
    );
    assert!(curves.starts_with("trial,episode,learned_score,oracle_score,epsilon,info_per_step"));
    let summary = read_summary(&out1);
    assert!(summary["after_decay_ratio"].is_number());
    assert_eq!(summary["changes"][0]["episode"], 4);

    // The log: training messages, predicted scores and exploration flags in steps.
    let bytes = std::fs::read(out1.join("log.mcap")).unwrap();
    let (mut train, mut steps, mut predicted, mut explored) = (0, 0, 0, 0);
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        match m.channel.topic.as_str() {
            "/infogive/train" => {
                train += 1;
                assert!(v["loss"].is_number() && v["dataset_size"].as_u64().unwrap() >= 1);
            }
            "/infogive/step" => {
                steps += 1;
                predicted += usize::from(v["predicted_score"].is_number());
                explored += usize::from(v["explored"] == true);
            }
            _ => {}
        }
    }
    assert!(train > 0, "no /infogive/train messages");
    let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0])
        .unwrap()
        .metadata;
    assert_eq!(meta["command"], "learn");
    assert_eq!(meta["trials"], "2", "learn.trials");
    assert_eq!(meta["config_toml"], TINY);
    assert_eq!(predicted, steps, "every step has a predicted score");
    assert!(explored > 0, "ε = 1 at the start explores");

    // Deterministic for a seed, whatever the thread count.
    let out2 = tmp.path().join("two");
    assert_eq!(run(&cfg, &out2, "2"), 0);
    assert_eq!(
        curves,
        std::fs::read_to_string(out2.join("curves.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read(out1.join("by_type.csv")).unwrap(),
        std::fs::read(out2.join("by_type.csv")).unwrap()
    );
}

#[test]
fn run_and_learn_into_one_folder_never_mix_their_files() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let out = tmp.path().join("shared");
    let run_cmd = |name: &str| command(name, &cfg, &out, "1");
    assert_eq!(run_cmd("run"), 0);
    // The tiny config's grid has no paper row, so `run` writes no table plot.
    for f in &RUN_ONLY_FILES[..3] {
        assert!(out.join(f).is_file(), "run wrote no {f}");
    }
    assert_eq!(run_cmd("learn"), 0);
    for f in RUN_ONLY_FILES {
        assert!(!out.join(f).exists(), "learn left run's {f}");
    }
    for f in outputs() {
        assert!(out.join(f).is_file(), "learn wrote no {f}");
    }
    assert_eq!(run_cmd("run"), 0);
    for f in LEARN_ONLY_FILES {
        assert!(!out.join(f).exists(), "run left learn's {f}");
    }
    let summary = read_summary(&out);
    assert!(summary["rows"].is_array(), "summary.json is run's");
}

#[test]
fn a_file_that_cannot_be_written_is_lost_alone_and_named_in_the_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let out = tmp.path().join("out");
    // A folder where curves.csv's temporary should go: that file alone cannot be written.
    std::fs::create_dir_all(out.join("curves.csv.tmp")).unwrap();
    assert_eq!(run(&cfg, &out, "1"), 1);
    assert!(!out.join("curves.csv").exists());
    for f in outputs().filter(|&f| f != "curves.csv") {
        assert!(out.join(f).is_file(), "{f} was not written");
    }
    let summary = read_summary(&out);
    assert_eq!(summary["unwritten"], serde_json::json!(["curves.csv"]));
    assert!(summary["failure"].is_null() && summary["cancelled"] == false);
}

#[test]
fn a_top_level_trials_without_learn_trials_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    // `run`'s trial count alone, where learn takes its own from learn.trials.
    let text =
        TINY.replacen("trials = 2\n", "", 1)
            .replacen("seed = 5\n", "seed = 5\ntrials = 3\n", 1);
    let cfg = tmp.path().join("top.toml");
    std::fs::write(&cfg, text).unwrap();
    let (code, err) = run_bin(&cfg, &tmp.path().join("out"));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("set learn.trials"), "{err}");
    // Both given: a config for `run` and `learn` alike.
    let both = TINY.replacen("seed = 5\n", "seed = 5\ntrials = 3\n", 1);
    std::fs::write(&cfg, both).unwrap();
    assert_eq!(run(&cfg, &tmp.path().join("both"), "1"), 0);
}

#[test]
fn a_diverging_network_fails_its_trial_naming_the_keys() {
    let tmp = tempfile::tempdir().unwrap();
    let text = TINY
        .replacen(
            "mlp = { hidden = [16, 8], batch = 16 }",
            "mlp = { hidden = [16, 8], batch = 16, learning_rate = 1000.0 }",
            1,
        )
        .replacen("target_scale = 10.0", "target_scale = 0.001", 1);
    let cfg = tmp.path().join("diverging.toml");
    std::fs::write(&cfg, text).unwrap();
    let (code, err) = run_bin(&cfg, &tmp.path().join("out"));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("the network diverged"), "{err}");
    assert!(err.contains("learn.mlp.learning_rate"), "{err}");
}

#[test]
fn bad_learn_keys_exit_with_code_2() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        ("episodes = 6", "episodez = 6"),
        ("episodes = 6", "episodes = 0"),
        ("target_scale = 10.0", "target_scale = -1.0"),
        ("episode = 4\n", "episode = 60\n"),
        ("batch = 16", "batch = 0"),
        ("trials = 2", "trials = 2\nhistory = true"),
    ];
    for (i, (from, to)) in cases.iter().enumerate() {
        let cfg = tmp.path().join(format!("bad{i}.toml"));
        assert!(TINY.contains(from));
        std::fs::write(&cfg, TINY.replacen(from, to, 1)).unwrap();
        assert_eq!(
            run(&cfg, &tmp.path().join(format!("out{i}")), "1"),
            2,
            "{to:?} should be bad input"
        );
    }
}

/// Runs the binary (a crash shows as an exit code, not as the test harness dying) with
/// one thread, so trials run in order; returns the exit code and stderr.
fn run_bin(cfg: &Path, out: &Path) -> (i32, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_infogive"))
        .args([
            "learn",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--threads", "1"])
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A tiny zones config: 2 objects, 2 zones, `trials` trials of 3 episodes; `zones_extra`
/// goes into `[zones]`, `planner` is `[planner]`.
fn zones(seed: u64, trials: usize, zones_extra: &str, planner: &str) -> String {
    format!(
        r#"
name = "learn-zones-tiny"
seed = {seed}
step_cap = 200

[domain]
kind = "zones"

[zones]
n_zones = 2
n_objects = 2
{zones_extra}

[human]
weights = [10.0, 1.0]

[planner]
{planner}

[log]
beliefs = false

[learn]
trials = {trials}
episodes = 3
train_steps = 2
epsilon = {{ start = 1.0, end = 0.01, decay_episodes = 2 }}
mlp = {{ hidden = [8], batch = 10 }}
"#
    )
}

fn trials_in(dir: &Path) -> Vec<String> {
    let csv = std::fs::read_to_string(dir.join("curves.csv")).unwrap();
    let mut t: Vec<String> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    t.dedup();
    t
}

fn assert_whole_outputs(dir: &Path) {
    for f in outputs() {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(!name.contains(".tmp"), "temporary {name} left behind");
    }
    mcap::MessageStream::new(&std::fs::read(dir.join("log.mcap")).unwrap())
        .unwrap()
        .for_each(|m| drop(m.unwrap()));
}

#[test]
fn a_failing_trial_keeps_the_finished_trials_and_exits_with_its_code() {
    let tmp = tempfile::tempdir().unwrap();
    // Exact search with a node limit: trial 0 fits, trial 1 exceeds it in its first
    // episode (a failure, exit code 1). Found by trying limits for seed 4: 12 to 14 do this.
    let cfg = tmp.path().join("exact.toml");
    std::fs::write(&cfg, zones(4, 2, "", "mode = \"exact\"\nmax_nodes = 13")).unwrap();
    let out = tmp.path().join("exact");
    let (code, err) = run_bin(&cfg, &out);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("trial 1") && err.contains("max_nodes"),
        "{err}"
    );
    assert_whole_outputs(&out);
    assert_eq!(trials_in(&out), ["0"]);
    let s = read_summary(&out);
    assert_eq!(s["trials"], 1);
    assert_eq!(s["trials_asked"], 2);
    assert_eq!(s["cancelled"], false);
    assert!(s["failure"].as_str().unwrap().contains("max_nodes"), "{s}");

    // One placement try: the worlds of trial 2 cannot be placed. Trials 0 and 1 are kept,
    // so it is a trial failure (exit code 1), not bad input (2: nothing written).
    let cfg = tmp.path().join("placement.toml");
    std::fs::write(
        &cfg,
        zones(
            7,
            3,
            "placement_tries = 1",
            "mode = \"pruned\"\nbeam_width = 4",
        ),
    )
    .unwrap();
    let out = tmp.path().join("placement");
    let (code, err) = run_bin(&cfg, &out);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("or raise zones.placement_tries"), "{err}");
    assert_whole_outputs(&out);
    assert_eq!(trials_in(&out), ["0", "1"]);
}

#[test]
fn a_run_failing_before_any_trial_finishes_leaves_the_folder_as_it_was() {
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good.toml");
    std::fs::write(&good, zones(3, 2, "", "mode = \"pruned\"\nbeam_width = 4")).unwrap();
    let out = tmp.path().join("out");
    assert_eq!(run_bin(&good, &out).0, 0);
    let before: Vec<(std::ffi::OsString, Vec<u8>)> = {
        let mut v: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (e.file_name(), std::fs::read(e.path()).unwrap())
            })
            .collect();
        v.sort();
        v
    };
    assert_eq!(before.len(), 8);
    // Every trial fails in its first episode.
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, zones(3, 2, "", "mode = \"exact\"\nmax_nodes = 5")).unwrap();
    let (code, err) = run_bin(&bad, &out);
    assert_eq!(code, 1, "{err}");
    let mut after: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name(), std::fs::read(e.path()).unwrap())
        })
        .collect();
    after.sort();
    assert!(before == after, "the earlier results were changed");
}

#[test]
fn networks_too_big_for_memory_are_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    // One episode of one step, without the preference change.
    let small = TINY
        .split("[[learn.changes]]")
        .next()
        .unwrap()
        .replace("episodes = 6", "episodes = 1")
        .replace("step_cap = 400", "step_cap = 1");
    let cases = [
        // Each width inside the old range 1..=1048576 (an 8 TiB allocation, then an abort).
        (
            "hidden = [1048576, 1048576], batch = 16",
            "",
            "learn.mlp.hidden[0] = 1048576 is out of range, allowed: 1..=4096",
        ),
        (
            "hidden = [4096, 4096], batch = 16",
            "",
            "parameters after the input layer, allowed: at most 4194304",
        ),
        (
            "hidden = [16, 8], batch = 1000000",
            "",
            "learn.mlp.batch = 1000000 is out of range, allowed: 1..=65536",
        ),
        (
            "hidden = [4096], batch = 4096",
            "",
            "learn.mlp.batch = 4096 with learn.mlp.hidden = [4096] needs",
        ),
        // The input layer: a 16 × 16 grid has 1280 belief entries.
        (
            "hidden = [4096], batch = 16",
            "n = 16",
            "on this domain's input of 1280 features has 5251073 parameters, allowed: at most 4194304",
        ),
        // Floats are quoted compactly, not as hundreds of digits.
        (
            "hidden = [16, 8], batch = 16, learning_rate = 1e300",
            "",
            "learn.mlp.learning_rate = 1e300 is out of range, allowed: (0, 1000]",
        ),
        (
            "hidden = [16, 8], batch = 16, l2 = -1e-300",
            "",
            "learn.mlp.l2 = -1e-300 is out of range, allowed: [0, 1000]",
        ),
    ];
    for (i, (mlp, grid, message)) in cases.iter().enumerate() {
        let mut text = small.replace("hidden = [16, 8], batch = 16", mlp);
        if !grid.is_empty() {
            text = text.replace("n = 2", grid);
        }
        let cfg = tmp.path().join(format!("big{i}.toml"));
        std::fs::write(&cfg, text).unwrap();
        let out = tmp.path().join(format!("out{i}"));
        let (code, err) = run_bin(&cfg, &out);
        assert_eq!(code, 2, "{mlp}: {err}");
        assert!(err.contains(message), "{mlp}: {err}");
        // Checked with the config, before any file is touched: the error names the file.
        assert!(
            err.contains(&format!("in {}", cfg.display())),
            "{mlp}: {err}"
        );
        assert!(!out.exists(), "{mlp}: the results folder was created");
    }
}

#[test]
fn preference_change_errors_name_the_entry_by_its_place_in_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let second = "\n[[learn.changes]]\nepisode = 2\nweights = [1.0]\nepsilon = 0.5\n";
    let cases = [
        // The second entry (an earlier episode than the first) has too few weights.
        (second.to_string(), "learn.changes[1].weights has 1 entries"),
        (
            second
                .replace("weights = [1.0]", "weights = [1.0, 1.0, 1.0, 1.0, 0.0]")
                .replace("epsilon = 0.5", "epsilon = 2.0"),
            "learn.changes[1].epsilon = 2 is out of range",
        ),
        (
            second
                .replace("weights = [1.0]", "weights = [1.0, 1.0, 1.0, 1.0, 0.0]")
                .replace("episode = 2", "episode = 4"),
            "learn.changes[1].episode = 4 repeats learn.changes[0].episode",
        ),
    ];
    for (i, (extra, message)) in cases.iter().enumerate() {
        let cfg = tmp.path().join(format!("chg{i}.toml"));
        std::fs::write(&cfg, format!("{TINY}{extra}")).unwrap();
        let (code, err) = run_bin(&cfg, &tmp.path().join(format!("out{i}")));
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(message), "{message}: {err}");
    }
}
