//! The MCAP writer: JSON messages on JSON-Schema channels, zstd chunks, indexes and a
//! summary (the log contract, docs/LOG_FORMAT.md). It writes to `log.mcap.tmp` and renames to
//! `log.mcap` when finished, so a log that stands under its real name is always whole.

use crate::records::{LogMessage, STEP_NS, Topic};
use anyhow::{Context, Result};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Writes an experiment's log, trial after trial, on one simulated clock.
pub struct LogWriter {
    writer: mcap::Writer<BufWriter<File>>,
    /// Written on `finish`, after the last chunk of messages (written first, it closed a
    /// chunk holding only the schemas and channels).
    metadata: BTreeMap<String, String>,
    channels: BTreeMap<Topic, u16>,
    sequence: u32,
    clock: u64,
    tmp: PathBuf,
    path: PathBuf,
}

fn nullable(t: &str) -> Value {
    json!({"type": [t, "null"]})
}

fn belief_schema() -> Value {
    json!({"type": "array", "items": {"type": "array", "items": {"type": "number"}}})
}

/// An information, or null (none given or planned).
fn info_schema() -> Value {
    let mut info = information_schema();
    info["type"] = json!(["object", "null"]);
    info
}

/// An information (an entry of the information space: never null).
fn information_schema() -> Value {
    json!({"type": "object", "properties": {
        "factor": {"type": "integer", "minimum": 0},
        "values": {"type": "array", "items": {"type": "integer", "minimum": 0}},
        "text": {"type": "string"}}, "required": ["factor", "values", "text"]})
}

fn object(title: &str, props: Vec<(&str, Value)>) -> Value {
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let properties: serde_json::Map<String, Value> =
        props.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    json!({"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title,
           "type": "object", "properties": properties, "required": required})
}

/// The JSON Schema of one of our topics.
pub fn topic_schema(topic: Topic) -> Value {
    let int = || json!({"type": "integer", "minimum": 0});
    let num = || json!({"type": "number"});
    let nullable_belief = || {
        let mut b = belief_schema();
        b["type"] = json!(["array", "null"]);
        b
    };
    match topic {
        Topic::Episode => object(
            "infogive.Episode",
            vec![
                ("trial", int()),
                ("episode", int()),
                ("seed", int()),
                ("row", json!({"type": "string"})),
                ("domain", json!({"type": "string"})),
                (
                    "factors",
                    json!({"type": "array", "items": {"type": "object", "properties": {
                "name": {"type": "string"}, "values": {"type": "array", "items": {"type": "string"}}},
                "required": ["name", "values"]}}),
                ),
                ("weights", belief_schema()),
                (
                    "factor_weights",
                    json!({"type": "array", "items": {"type": "number"}}),
                ),
                (
                    "score",
                    json!({"type": "object", "properties": {"f": {"enum": ["identity", "square", "log"]},
                "threshold": {"type": "number"}, "below_threshold": {"type": "number"}, "null": {"type": "number"},
                "repeat_penalty": {"type": "number"}}, "required": ["f", "threshold", "below_threshold", "null", "repeat_penalty"]}),
                ),
                ("forward_epsilon", num()),
                ("human_belief", belief_schema()),
                (
                    "info_space",
                    json!({"type": "array", "items": information_schema()}),
                ),
            ],
        ),
        Topic::Step => object(
            "infogive.Step",
            vec![
                ("trial", int()),
                ("episode", int()),
                ("t", int()),
                ("action", json!({"type": "string"})),
                ("env_reward", num()),
                ("info", info_schema()),
                ("marginal", nullable("number")),
                ("agent_belief", nullable_belief()),
                ("human_belief_before", nullable_belief()),
                ("human_belief_after", nullable_belief()),
                ("gain", nullable("number")),
                ("score", num()),
                ("noisy_score", nullable("number")),
                ("predicted_score", nullable("number")),
                ("explored", json!({"type": "boolean"})),
                ("history_penalty", num()),
            ],
        ),
        Topic::Plan => object(
            "infogive.Plan",
            vec![
                ("trial", int()),
                ("episode", int()),
                ("t", int()),
                (
                    "reason",
                    json!({"enum": infogive_core::runner::PLAN_REASONS}),
                ),
                ("mode", json!({"enum": ["exact", "pruned"]})),
                ("start_belief", nullable_belief()),
                (
                    "agent_belief_trajectory",
                    json!({"type": ["array", "null"], "items": belief_schema()}),
                ),
                (
                    "planned_info",
                    json!({"type": "array", "items": info_schema()}),
                ),
                ("planned_score", num()),
                ("nodes", int()),
                ("edges", int()),
                ("merged", int()),
                ("pruned", int()),
                ("runtime_s", num()),
            ],
        ),
        Topic::Summary => object(
            "infogive.Summary",
            vec![
                ("trial", int()),
                ("episode", int()),
                ("env_return", num()),
                ("human_score", num()),
                ("infos_given", int()),
                ("steps", int()),
                ("info_per_step", num()),
                ("plan_runtime_s", num()),
                ("terminated", json!({"type": "boolean"})),
            ],
        ),
        Topic::Train => object(
            "infogive.Train",
            vec![
                ("trial", int()),
                ("episode", int()),
                ("t", int()),
                ("loss", num()),
                ("epsilon", num()),
                ("dataset_size", int()),
            ],
        ),
        Topic::Scene => json!({}),
    }
}

/// The name of the log's one Metadata record: what made the log (see docs/LOG_FORMAT.md).
pub const METADATA_NAME: &str = "infogive";

impl LogWriter {
    /// Opens `path.tmp` for writing; `path` appears only on [`LogWriter::finish`].
    /// `metadata` goes into one Metadata record named [`METADATA_NAME`], after the messages.
    pub fn create(
        path: &Path,
        topics: &[Topic],
        scene_schema: Option<(&str, &str)>,
        metadata: &BTreeMap<String, String>,
    ) -> Result<Self> {
        let tmp = path.with_extension("mcap.tmp");
        Self::start(path, &tmp, topics, scene_schema, metadata).inspect_err(|_| {
            std::fs::remove_file(&tmp).ok();
        })
    }

    fn start(
        path: &Path,
        tmp: &Path,
        topics: &[Topic],
        scene_schema: Option<(&str, &str)>,
        metadata: &BTreeMap<String, String>,
    ) -> Result<Self> {
        let file = File::create(tmp).with_context(|| format!("creating {}", tmp.display()))?;
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library(concat!("infogive-", env!("CARGO_PKG_VERSION")));
        let mut writer = options
            .create(BufWriter::new(file))
            .context("starting the MCAP log")?;
        let mut channels = BTreeMap::new();
        for &topic in topics {
            let (name, schema) = match (topic, scene_schema) {
                (Topic::Scene, Some((name, text))) => (name.to_string(), text.to_string()),
                (Topic::Scene, None) => continue,
                (t, _) => {
                    let s = topic_schema(t);
                    (
                        s["title"].as_str().unwrap_or("infogive").to_string(),
                        serde_json::to_string(&s)?,
                    )
                }
            };
            let schema_id = writer.add_schema(&name, "jsonschema", schema.as_bytes())?;
            let channel = writer.add_channel(schema_id, topic.name(), "json", &BTreeMap::new())?;
            channels.insert(topic, channel);
        }
        Ok(Self {
            writer,
            metadata: metadata.clone(),
            channels,
            sequence: 0,
            clock: 0,
            tmp: tmp.to_path_buf(),
            path: path.to_path_buf(),
        })
    }

    /// Appends one trial's messages; its clock starts where the previous trial's ended.
    pub fn write_trial(&mut self, messages: &[LogMessage], slots: u64) -> Result<()> {
        for m in messages {
            let Some(&channel_id) = self.channels.get(&m.topic) else {
                continue;
            };
            self.sequence = self.sequence.wrapping_add(1);
            let time = (self.clock + m.slot) * STEP_NS;
            self.writer.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id,
                    sequence: self.sequence,
                    log_time: time,
                    publish_time: time,
                },
                &m.json,
            )?;
        }
        self.clock += slots;
        Ok(())
    }

    /// Drops the log unfinished and removes its temporary file: `path` is left as it was.
    pub fn abandon(self) {
        let tmp = self.tmp.clone();
        drop(self);
        std::fs::remove_file(tmp).ok();
    }

    /// Writes the summary section and footer, then renames the file to its real name. On
    /// failure the temporary file is removed and `path` is left as it was.
    pub fn finish(mut self) -> Result<PathBuf> {
        let metadata = mcap::records::Metadata {
            name: METADATA_NAME.into(),
            metadata: std::mem::take(&mut self.metadata),
        };
        let finished = self
            .writer
            .write_metadata(&metadata)
            .context("writing the log's metadata")
            .and_then(|()| self.writer.finish().context("finishing the MCAP log"));
        drop(self.writer);
        let renamed = finished.and_then(|_| {
            crate::sync_closed(&self.tmp)
                .with_context(|| format!("syncing {}", self.tmp.display()))?;
            std::fs::rename(&self.tmp, &self.path)
                .with_context(|| format!("renaming to {}", self.path.display()))
        });
        match renamed {
            Ok(()) => Ok(self.path),
            Err(e) => {
                std::fs::remove_file(&self.tmp).ok();
                Err(e)
            }
        }
    }
}
