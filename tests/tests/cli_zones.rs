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
