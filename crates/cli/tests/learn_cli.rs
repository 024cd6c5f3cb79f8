//! `infogive learn` end to end on a tiny config: outputs, the MCAP's training messages,
//! determinism across thread counts, and bad `[learn]` keys exiting with code 2.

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

fn run(cfg: &Path, out: &Path, threads: &str) -> i32 {
    infogive_cli::main_with_args([
        "infogive",
        "learn",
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
    for f in [
        "curves.csv",
        "curves.svg",
        "curves.png",
        "by_type.csv",
        "by_type.svg",
        "by_type.png",
        "summary.json",
        "log.mcap",
    ] {
        assert!(out1.join(f).is_file(), "{f} missing");
    }
    let curves = std::fs::read_to_string(out1.join("curves.csv")).unwrap();
    assert_eq!(
        curves.lines().count(),
        1 + 2 * 6,
        "a line per trial and episode"
    );
    assert!(curves.starts_with("trial,episode,learned_score,oracle_score,epsilon,info_per_step"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out1.join("summary.json")).unwrap()).unwrap();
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
