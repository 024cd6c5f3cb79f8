//! Helpers shared by the end-to-end tests (included with `mod common;`).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::Path;

/// Runs the CLI's library entry and returns its exit code.
pub fn cli(args: &[&str]) -> i32 {
    let mut all = vec!["infogive"];
    all.extend_from_slice(args);
    infogive_cli::main_with_args(all)
}

/// The `summary.json` a command wrote into `dir`.
pub fn read_summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Every message of an MCAP file: (topic, log_time, JSON).
/// The log's one `infogive` metadata record, found through the summary's index.
pub fn read_metadata(path: &Path) -> std::collections::BTreeMap<String, String> {
    let bytes = std::fs::read(path).expect("log exists");
    let summary = mcap::read::Summary::read(&bytes)
        .expect("readable summary")
        .expect("a summary section");
    assert_eq!(summary.metadata_indexes.len(), 1, "one metadata record");
    let index = &summary.metadata_indexes[0];
    assert_eq!(index.name, infogive_cli::mcap_log::METADATA_NAME);
    mcap::read::metadata(&bytes, index)
        .expect("readable metadata")
        .metadata
}

pub fn read_mcap(path: &Path) -> Vec<(String, u64, serde_json::Value)> {
    let bytes = std::fs::read(path).expect("log exists");
    mcap::MessageStream::new(&bytes)
        .expect("valid MCAP")
        .map(|m| {
            let m = m.expect("readable message");
            assert_eq!(m.channel.message_encoding, "json");
            let schema = m
                .channel
                .schema
                .as_ref()
                .expect("every channel has a schema");
            assert_eq!(schema.encoding, "jsonschema");
            (
                m.channel.topic.clone(),
                m.log_time,
                serde_json::from_slice(&m.data).expect("JSON message"),
            )
        })
        .collect()
}

/// Counts messages per topic.
pub fn topic_counts(msgs: &[(String, u64, serde_json::Value)]) -> BTreeMap<String, usize> {
    let mut c = BTreeMap::new();
    for (t, _, _) in msgs {
        *c.entry(t.clone()).or_insert(0) += 1;
    }
    c
}

/// Removes the wall-clock fields, which are allowed to differ run to run.
pub fn without_wall_clock(mut v: serde_json::Value) -> serde_json::Value {
    if let Some(o) = v.as_object_mut() {
        o.remove("runtime_s");
        o.remove("plan_runtime_s");
    }
    v
}

/// A small gridworld config.
pub const SMALL_GRID: &str = r#"
name = "small"
seed = 7
trials = 6
step_cap = 400

[domain]
kind = "gridworld"

[gridworld]
n = 3
m = 2

[human]
weights = [100.0, 10.0, 1.0, 1.0, 0.0]
f = "square"
forward_epsilon = 0.02

[log]
beliefs = true

[[rows]]
f = "identity"
[[rows]]
f = "log"
"#;
