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

/// Per row, per trial: (seed, steps, env_return, infos_given) from `episodes.csv`.
fn episodes_by_row(out: &std::path::Path) -> Vec<Vec<(String, String, String, String)>> {
    let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let mut rows: Vec<Vec<_>> = Vec::new();
    for line in csv.lines().skip(1) {
        // row,label,trial,seed,human_score,info_per_step,infos_given,steps,env_return,...
        let c: Vec<&str> = line.split(',').collect();
        let row: usize = c[0].parse().unwrap();
        if rows.len() <= row {
            rows.resize_with(row + 1, Vec::new);
        }
        rows[row].push((c[3].into(), c[7].into(), c[8].into(), c[6].into()));
    }
    rows
}

/// Rows with the same domain play the same worlds (common random numbers): rows that
/// differ only in f have the same seeds, steps and R_E trial by trial, and differ in what
/// was told; a row with another domain draws other worlds. In both domains.
#[test]
fn rows_that_differ_only_in_f_play_the_same_episodes() {
    let zones_rows = r#"
name = "paired-zones"
seed = 7
trials = 4
step_cap = 400
[domain]
kind = "zones"
[human]
weights = [100.0, 50.0, 10.0, 10.0, 1.0]
[[rows]]
n = 5
m = 5
f = "identity"
[[rows]]
n = 5
m = 5
f = "square"
[[rows]]
n = 5
m = 5
f = "log"
[[rows]]
n = 5
m = 3
f = "log"
"#;
    let grid_rows = r#"
name = "paired-grid"
seed = 7
trials = 4
[domain]
kind = "gridworld"
[gridworld]
n = 4
m = 5
[human]
weights = [100.0, 10.0, 1.0, 1.0, 0.0]
[[rows]]
n = 4
m = 5
f = "identity"
[[rows]]
n = 4
m = 5
f = "square"
[[rows]]
n = 4
m = 5
f = "log"
[[rows]]
n = 4
m = 1
f = "log"
"#;
    let tmp = tempfile::tempdir().unwrap();
    for (name, text) in [("zones", zones_rows), ("grid", grid_rows)] {
        let cfg = tmp.path().join(format!("{name}.toml"));
        std::fs::write(&cfg, text).unwrap();
        let out = tmp.path().join(name);
        assert_eq!(
            cli(&["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]),
            0,
            "{name}"
        );
        let rows = episodes_by_row(&out);
        assert_eq!(rows.len(), 4, "{name}");
        let world = |r: &[(String, String, String, String)]| {
            r.iter()
                .map(|(seed, steps, ret, _)| (seed.clone(), steps.clone(), ret.clone()))
                .collect::<Vec<_>>()
        };
        let told = |r: &[(String, String, String, String)]| {
            r.iter().map(|e| e.3.clone()).collect::<Vec<_>>()
        };
        for r in 1..3 {
            assert_eq!(world(&rows[r]), world(&rows[0]), "{name}: row {r}");
        }
        assert!(
            (1..3).any(|r| told(&rows[r]) != told(&rows[0])),
            "{name}: every f told as much: the rows compare nothing"
        );
        let seeds = |r: &[(String, String, String, String)]| {
            r.iter().map(|e| e.0.clone()).collect::<Vec<_>>()
        };
        assert!(
            seeds(&rows[3]).iter().all(|s| !seeds(&rows[0]).contains(s)),
            "{name}: another domain drew the same seeds"
        );
    }
}
