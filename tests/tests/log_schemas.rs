//! Every message of every channel in the CLI's MCAP logs validates against the JSON Schema
//! its channel names: the `/infogive/*` topics as well as the Foxglove scenes, for `run` on
//! both domains and for `learn`. The configs use a short information window, so that the
//! logs hold plans of every reason the runner gives (a `horizon` plan among them).

mod common;
use common::*;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

const ZONES_SHORT_WINDOW: &str = r#"
name = "zones-window"
seed = 4
trials = 2
step_cap = 300

[domain]
kind = "zones"

[zones]
n_zones = 3
n_objects = 2

[human]
weights = [10.0, 5.0, 1.0]
f = "identity"

[planner]
horizon = 2

[log]
beliefs = true
scene = true
"#;

const LEARN_SHORT_WINDOW: &str = r#"
name = "learn-window"
seed = 5
step_cap = 300

[domain]
kind = "gridworld"

[gridworld]
n = 2
m = 1

[human]
weights = [100.0, 10.0, 1.0, 1.0, 0.0]

[planner]
beam_width = 4
horizon = 2

[log]
beliefs = true

[learn]
trials = 1
episodes = 3
target_scale = 10.0
epsilon = { start = 1.0, end = 0.01, decay_episodes = 2 }
mlp = { hidden = [8], batch = 8 }
"#;

/// Validates every message of `log` against its channel's schema and returns how many
/// messages each topic holds and the plan reasons seen.
fn validate_log(log: &Path) -> (BTreeMap<String, usize>, BTreeSet<String>) {
    let bytes = std::fs::read(log).expect("log exists");
    let mut validators: BTreeMap<u16, jsonschema::Validator> = BTreeMap::new();
    let mut counts = BTreeMap::new();
    let mut reasons = BTreeSet::new();
    for message in mcap::MessageStream::new(&bytes).expect("valid MCAP") {
        let message = message.expect("readable message");
        let channel = &message.channel;
        let schema = channel.schema.as_ref().expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema", "{}", channel.topic);
        let validator = validators.entry(schema.id).or_insert_with(|| {
            let schema: serde_json::Value =
                serde_json::from_slice(&schema.data).expect("the schema is JSON");
            jsonschema::validator_for(&schema).expect("the schema compiles")
        });
        let value: serde_json::Value =
            serde_json::from_slice(&message.data).expect("the message is JSON");
        let errors: Vec<String> = validator
            .iter_errors(&value)
            .map(|e| format!("{} at {}", e, e.instance_path()))
            .take(3)
            .collect();
        assert!(
            errors.is_empty(),
            "{} message at t = {} does not validate against {}: {errors:?}",
            channel.topic,
            message.log_time,
            schema.name
        );
        if channel.topic == "/infogive/plan" {
            reasons.insert(value["reason"].as_str().expect("a reason").to_owned());
        }
        *counts.entry(channel.topic.clone()).or_insert(0) += 1;
    }
    (counts, reasons)
}

fn run_cli(command: &str, config: &str, dir: &Path) -> std::path::PathBuf {
    let cfg = dir.join(format!("{command}.toml"));
    std::fs::write(&cfg, config).unwrap();
    let out = dir.join(format!("{command}-out"));
    let code = cli(&[
        command,
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "infogive {command} failed");
    out.join("log.mcap")
}

#[test]
fn grid_run_messages_validate_including_horizon_plans() {
    let tmp = tempfile::tempdir().unwrap();
    // The small grid of the other tests, with an information window of two steps.
    let config = SMALL_GRID.replace("[log]", "[planner]\nhorizon = 2\n\n[log]");
    let (counts, reasons) = validate_log(&run_cli("run", &config, tmp.path()));
    for topic in ["episode", "step", "plan", "summary"] {
        assert!(
            counts[&format!("/infogive/{topic}")] > 0,
            "no {topic} messages"
        );
    }
    for reason in ["start", "horizon"] {
        assert!(reasons.contains(reason), "no {reason} plan in {reasons:?}");
    }
}

#[test]
fn zones_run_messages_validate_including_scenes() {
    let tmp = tempfile::tempdir().unwrap();
    let (counts, reasons) = validate_log(&run_cli("run", ZONES_SHORT_WINDOW, tmp.path()));
    assert_eq!(
        counts["/scene"], counts["/infogive/step"],
        "one scene a step"
    );
    for reason in ["start", "observation", "horizon"] {
        assert!(reasons.contains(reason), "no {reason} plan in {reasons:?}");
    }
}

#[test]
fn learn_messages_validate_including_training() {
    let tmp = tempfile::tempdir().unwrap();
    let (counts, _) = validate_log(&run_cli("learn", LEARN_SHORT_WINDOW, tmp.path()));
    assert!(counts["/infogive/train"] > 0, "no training messages");
    assert!(counts["/infogive/plan"] > 0, "no plans");
}
