//! `infogive run` on the 3D zones domain: the `/scene` log validates against Foxglove's schema,
//! and the log is the same with 1 and 2 threads.

mod common;
use common::*;

const SMALL_ZONES: &str = r#"
name = "zones-small"
seed = 3
trials = 3
step_cap = 300

[domain]
kind = "zones"

[zones]
n_zones = 4
n_objects = 3

[human]
weights = [10.0, 5.0, 1.0, 1.0]
f = "log"

[log]
beliefs = true
scene = true
"#;

#[test]
fn zones_run_logs_valid_scenes_and_is_thread_count_independent() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("z.toml");
    std::fs::write(&cfg, SMALL_ZONES).unwrap();
    let schema: serde_json::Value =
        serde_json::from_str(infogive_cli::scene::scene_schema_json()).unwrap();
    let validator = jsonschema::validator_for(&schema).unwrap();
    let mut logs = Vec::new();
    for threads in ["1", "2"] {
        let out = tmp.path().join(format!("out{threads}"));
        assert_eq!(
            cli(&[
                "run",
                cfg.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--threads",
                threads
            ]),
            0
        );
        let msgs = read_mcap(&out.join("log.mcap"));
        let counts = topic_counts(&msgs);
        assert_eq!(
            counts["/scene"], counts["/infogive/step"],
            "one scene per step"
        );
        for (topic, _, m) in &msgs {
            if topic == "/scene" {
                assert!(validator.is_valid(m), "scene message does not validate");
            }
        }
        // Every episode terminated (all objects recovered).
        for (topic, _, m) in &msgs {
            if topic == "/infogive/summary" {
                assert_eq!(m["terminated"], true);
            }
        }
        logs.push(
            msgs.into_iter()
                .map(|(t, time, v)| (t, time, without_wall_clock(v)))
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(logs[0], logs[1]);
}

#[test]
fn topview_draws_svg_and_png() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("z.toml");
    std::fs::write(&cfg, SMALL_ZONES).unwrap();
    let out = tmp.path().join("tv");
    assert_eq!(
        cli(&[
            "topview",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--steps",
            "3"
        ]),
        0
    );
    let svg = std::fs::read_to_string(out.join("topview-step3.svg")).unwrap();
    assert!(svg.contains("<svg"));
    let png = std::fs::read(out.join("topview-step3.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

/// One trial's line of `episodes.csv`: what the world did, and how much was told.
#[derive(Debug, Clone, PartialEq)]
struct Trial {
    seed: String,
    steps: String,
    env_return: String,
    infos_given: String,
}

/// Per row, its trials from `episodes.csv`.
fn trials_by_row(out: &std::path::Path) -> Vec<Vec<Trial>> {
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let mut rows: Vec<Vec<Trial>> = Vec::new();
    for line in csv.lines().skip(1) {
        // row,label,trial,seed,human_score,info_per_step,infos_given,steps,env_return,...
        let c: Vec<&str> = line.split(',').collect();
        let row: usize = c[0].parse().unwrap();
        if rows.len() <= row {
            rows.resize_with(row + 1, Vec::new);
        }
        rows[row].push(Trial {
            seed: c[3].into(),
            steps: c[7].into(),
            env_return: c[8].into(),
            infos_given: c[6].into(),
        });
    }
    rows
}

/// `[[rows]]` for `(n, m)` under f = identity, square and log, then one log row for `other`.
fn three_f_and_another_domain((n, m): (usize, usize), other: (usize, usize)) -> String {
    let row =
        |(n, m): (usize, usize), f: &str| format!("[[rows]]\nn = {n}\nm = {m}\nf = \"{f}\"\n");
    ["identity", "square", "log"]
        .iter()
        .map(|f| row((n, m), f))
        .chain([row(other, "log")])
        .collect()
}

/// Rows with the same domain play the same worlds (common random numbers): rows that
/// differ only in f have the same seeds, steps and R_E trial by trial, and differ in what
/// was told; a row with another domain draws other worlds. In both domains.
#[test]
fn rows_that_differ_only_in_f_play_the_same_episodes() {
    let zones = format!(
        "name = \"paired-zones\"\nseed = 7\ntrials = 4\nstep_cap = 400\n[domain]\nkind = \"zones\"\n\
         [human]\nweights = [100.0, 50.0, 10.0, 10.0, 1.0]\n{}",
        three_f_and_another_domain((5, 5), (5, 3))
    );
    let grid = format!(
        "name = \"paired-grid\"\nseed = 7\ntrials = 4\n[domain]\nkind = \"gridworld\"\n\
         [gridworld]\nn = 4\nm = 5\n[human]\nweights = [100.0, 10.0, 1.0, 1.0, 0.0]\n{}",
        three_f_and_another_domain((4, 5), (4, 1))
    );
    let tmp = tempfile::tempdir().unwrap();
    for (name, text) in [("zones", zones), ("grid", grid)] {
        let cfg = tmp.path().join(format!("{name}.toml"));
        std::fs::write(&cfg, text).unwrap();
        let out = tmp.path().join(name);
        assert_eq!(
            cli(&["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]),
            0,
            "{name}"
        );
        let rows = trials_by_row(&out);
        assert_eq!(rows.len(), 4, "{name}");
        let world = |r: &[Trial]| -> Vec<(String, String, String)> {
            r.iter()
                .map(|t| (t.seed.clone(), t.steps.clone(), t.env_return.clone()))
                .collect()
        };
        for r in 1..3 {
            assert_eq!(world(&rows[r]), world(&rows[0]), "{name}: row {r}");
        }
        assert!(
            (1..3).any(|r| rows[r] != rows[0]),
            "{name}: every f told as much: the rows compare nothing"
        );
        assert!(
            rows[3]
                .iter()
                .all(|t| rows[0].iter().all(|u| u.seed != t.seed)),
            "{name}: another domain drew the same seeds"
        );
    }
}
