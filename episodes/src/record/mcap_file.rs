//! The MCAP sink and reader.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use base64::Engine;
use mcap::records::MessageHeader;
use serde::Serialize;
use serde_json::{Value, json};

use super::types::{EpisodeHeader, RecordedStep, Recording, RecordingSummary};
use super::{RecordError, RecordingSink};

const IMAGE_SCHEMA: &str = r#"{"title":"foxglove.CompressedImage","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0}}},"frame_id":{"type":"string"},"data":{"type":"string","contentEncoding":"base64"},"format":{"type":"string"}}}"#;

/// Topics, with a JSON Schema title each.
const TOPICS: &[(&str, &str)] = &[
    ("/episode/header", "praxis.EpisodeHeader"),
    ("/camera/image", "foxglove.CompressedImage"),
    ("/agent/action", "praxis.Action"),
    ("/model/request", "praxis.ModelRequest"),
    ("/model/reply", "praxis.ModelReply"),
    ("/world/predicates", "praxis.Predicates"),
    ("/episode/summary", "praxis.EpisodeSummary"),
];

/// A turn's token ids (`--record-tokens`); its channel is added when first written.
const TOKENS_TOPIC: &str = "/model/tokens";

/// Writes one episode to an MCAP file.
pub struct McapRecorder {
    path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: BTreeMap<&'static str, u16>,
    sequence: u32,
}

impl McapRecorder {
    /// Creates the file and its channels.
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Io { path: path.to_path_buf(), source })?;
        let mcap_err = |e: mcap::McapError| RecordError::Mcap { path: path.to_path_buf(), message: e.to_string() };
        let mut writer =
            mcap::WriteOptions::new().compression(None).profile("").create(BufWriter::new(file)).map_err(mcap_err)?;
        let mut channels = BTreeMap::new();
        for (topic, schema_name) in TOPICS {
            let schema = if *schema_name == "foxglove.CompressedImage" {
                IMAGE_SCHEMA.to_string()
            } else {
                json!({"title": schema_name, "type": "object"}).to_string()
            };
            let schema_id = writer.add_schema(schema_name, "jsonschema", schema.as_bytes()).map_err(mcap_err)?;
            let id = writer.add_channel(schema_id, topic, "json", &BTreeMap::new()).map_err(mcap_err)?;
            channels.insert(*topic, id);
        }
        Ok(Self { path: path.to_path_buf(), writer: Some(writer), channels, sequence: 0 })
    }

    /// The `/model/tokens` channel, added the first time a turn has tokens: a recording without them keeps the
    /// bytes it had before the channel existed.
    fn tokens_channel(&mut self) -> Result<(), RecordError> {
        if self.channels.contains_key(TOKENS_TOPIC) {
            return Ok(());
        }
        let path = self.path.clone();
        let mcap_err = |e: mcap::McapError| RecordError::Mcap { path: path.clone(), message: e.to_string() };
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| RecordError::Mcap { path: path.clone(), message: "already finished".into() })?;
        let schema = json!({"title": "praxis.TurnTokens", "type": "object"}).to_string();
        let schema_id = writer.add_schema("praxis.TurnTokens", "jsonschema", schema.as_bytes()).map_err(mcap_err)?;
        let id = writer.add_channel(schema_id, TOKENS_TOPIC, "json", &BTreeMap::new()).map_err(mcap_err)?;
        self.channels.insert(TOKENS_TOPIC, id);
        Ok(())
    }

    fn write(&mut self, topic: &'static str, step: u32, message: &impl Serialize) -> Result<(), RecordError> {
        let data = serde_json::to_vec(message).map_err(|e| RecordError::Message {
            path: self.path.clone(),
            topic: topic.into(),
            step: u64::from(step),
            message: e.to_string(),
        })?;
        let channel_id = self.channels.get(topic).copied().unwrap_or(0);
        let time = u64::from(step) * 1_000_000_000;
        self.sequence += 1;
        let header = MessageHeader { channel_id, sequence: self.sequence, log_time: time, publish_time: time };
        let path = self.path.clone();
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| RecordError::Mcap { path: path.clone(), message: "already finished".into() })?;
        writer.write_to_known_channel(&header, &data).map_err(|e| RecordError::Mcap { path, message: e.to_string() })
    }

    fn image(&mut self, step: u32, bytes: &[u8], format: &str) -> Result<(), RecordError> {
        let msg = json!({
            "timestamp": {"sec": step, "nsec": 0},
            "frame_id": "camera",
            "data": base64::engine::general_purpose::STANDARD.encode(bytes),
            "format": format,
        });
        self.write("/camera/image", step, &msg)
    }

    fn flush(&mut self) -> Result<(), RecordError> {
        let path = self.path.clone();
        if let Some(w) = self.writer.as_mut() {
            w.flush().map_err(|e| RecordError::Mcap { path, message: e.to_string() })?;
        }
        Ok(())
    }
}

impl RecordingSink for McapRecorder {
    fn header(&mut self, header: &EpisodeHeader, frame: &[u8], format: &str) -> Result<(), RecordError> {
        self.write("/episode/header", 0, header)?;
        self.image(0, frame, format)?;
        self.write(
            "/world/predicates",
            0,
            &json!({"step": 0, "predicates": header.predicates, "goal": header.goal, "agent": header.agent}),
        )?;
        self.flush()
    }

    fn step(&mut self, step: &RecordedStep, frame: &[u8], format: &str) -> Result<(), RecordError> {
        let s = step.step;
        if let Some(m) = &step.model {
            self.write("/model/request", s, &json!({"step": s, "text": m.request_text, "images": (0..m.images).map(|i| format!("image:{i}")).collect::<Vec<_>>()}))?;
            self.write("/model/reply", s, &json!({"step": s, "raw": m.raw_reply, "reasoning": m.reasoning, "finish_reason": m.finish_reason, "reply_error": m.reply_error}))?;
            if let Some(tokens) = &m.tokens {
                self.tokens_channel()?;
                self.write(TOKENS_TOPIC, s, tokens)?;
            }
        }
        let mut action = json!({"step": s, "action": step.action, "text": step.action.as_ref().map(|a| a.to_string()), "valid": step.valid, "reason": step.reason, "frame_blake3": step.frame_blake3});
        if let Some(skill) = &step.skill {
            action["skill"] = json!(skill); // only on skill steps: a function-call recording's bytes stay as they were
        }
        if let Some(judged) = &step.judged {
            action["judged"] = judged.clone(); // only where a benchmark judges steps, for the same reason
        }
        self.write("/agent/action", s, &action)?;
        self.write(
            "/world/predicates",
            s,
            &json!({"step": s, "predicates": step.predicates, "goal": step.goal, "agent": step.agent}),
        )?;
        self.image(s, frame, format)?;
        self.flush()
    }

    fn finish(&mut self, summary: &RecordingSummary) -> Result<(), RecordError> {
        let last = self.sequence;
        self.write("/episode/summary", last, summary)?;
        let path = self.path.clone();
        if let Some(mut w) = self.writer.take() {
            w.finish().map_err(|e| RecordError::Mcap { path, message: e.to_string() })?;
        }
        Ok(())
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        // A recorder dropped without `finish` (an aborted episode) still closes its file cleanly.
        if let Some(mut w) = self.writer.take() {
            let _ = w.finish();
        }
    }
}

/// Reads a recording back. A file cut short (the process died) yields every step up to its last full one.
pub fn read_recording(path: &Path) -> Result<Recording, RecordError> {
    let bytes = std::fs::read(path).map_err(|source| RecordError::Io { path: path.to_path_buf(), source })?;
    recording_from_bytes(path, &bytes)
}

/// [`read_recording`] of bytes already read (`path` names them in errors).
///
/// The file's chunk structure is checked first: the mcap crate (0.26, the newest) panics, or in a release build
/// wraps a length and reads on past the chunk, when a record inside a chunk claims more bytes than the chunk has
/// (found by this crate's fuzz tests). A panic the check does not foresee is caught and reported as an error.
pub fn recording_from_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, RecordError> {
    let malformed = |message: String| RecordError::Mcap { path: path.to_path_buf(), message };
    check_chunks(bytes).map_err(malformed)?;
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| parse_recording(path, bytes)))
        .map_err(|_| malformed("the MCAP reader failed on a malformed file".into()))?
}

/// Walks the top-level records and, inside each chunk, the records it holds: every length must fit in what holds
/// it. A record cut off at the end of the file is allowed (a recording whose process was killed ends that way).
fn check_chunks(bytes: &[u8]) -> Result<(), String> {
    const MAGIC: usize = 8;
    const CHUNK: u8 = 0x06;
    let u64_at = |b: &[u8], at: usize| b.get(at..at + 8).map(|s| u64::from_le_bytes(s.try_into().unwrap_or([0; 8])));
    let u32_at = |b: &[u8], at: usize| b.get(at..at + 4).map(|s| u32::from_le_bytes(s.try_into().unwrap_or([0; 4])));
    let mut pos = MAGIC;
    while pos + 9 <= bytes.len() {
        let opcode = bytes[pos];
        let Some(len) = u64_at(bytes, pos + 1) else { break };
        let Some(body) = usize::try_from(len).ok().and_then(|l| bytes.get(pos + 9..(pos + 9).checked_add(l)?)) else {
            break; // cut off: the reader stops there too
        };
        if opcode == CHUNK {
            // start time, end time, uncompressed size (8 each), uncompressed CRC (4), compression (string), records.
            let bad = |what: &str| format!("the chunk at byte {pos} {what}");
            let clen = u32_at(body, 28).ok_or_else(|| bad("is too short"))? as usize;
            let compression = body.get(32..32 + clen).ok_or_else(|| bad("has a compression name past its end"))?;
            if !compression.is_empty() {
                return Err(bad("is compressed: praxis writes and reads uncompressed recordings"));
            }
            let rlen = u64_at(body, 32 + clen).ok_or_else(|| bad("is too short"))?;
            let records = usize::try_from(rlen)
                .ok()
                .and_then(|r| body.get(40 + clen..(40 + clen).checked_add(r)?))
                .ok_or_else(|| bad("claims more records than it holds"))?;
            let mut at = 0;
            while at < records.len() {
                let inner = u64_at(records, at + 1).ok_or_else(|| bad("ends inside a record's header"))?;
                let fits = usize::try_from(inner).ok().is_some_and(|l| l <= records.len() - at - 9);
                if !fits {
                    return Err(bad(&format!("holds a record at offset {at} that runs past the chunk")));
                }
                at += 9 + inner as usize;
            }
        }
        pos += 9 + body.len();
    }
    Ok(())
}

fn parse_recording(path: &Path, bytes: &[u8]) -> Result<Recording, RecordError> {
    let stream = mcap::MessageStream::new(bytes)
        .map_err(|e| RecordError::Mcap { path: path.to_path_buf(), message: e.to_string() })?;
    let mut header: Option<EpisodeHeader> = None;
    let mut summary = None;
    let mut frames = Vec::new();
    let mut actions: BTreeMap<u64, Value> = BTreeMap::new();
    let mut predicates: BTreeMap<u64, Value> = BTreeMap::new();
    let mut requests: BTreeMap<u64, Value> = BTreeMap::new();
    let mut replies: BTreeMap<u64, Value> = BTreeMap::new();
    let mut tokens: BTreeMap<u64, super::tokens::TurnTokens> = BTreeMap::new();
    for message in stream {
        let Ok(message) = message else { break }; // a torn tail: keep what came before
        let topic = message.channel.topic.clone();
        let step = message.log_time / 1_000_000_000;
        let bad = |e: String| RecordError::Message { path: path.to_path_buf(), topic: topic.clone(), step, message: e };
        let value: Value = serde_json::from_slice(&message.data).map_err(|e| bad(e.to_string()))?;
        match topic.as_str() {
            "/episode/header" => header = Some(serde_json::from_value(value).map_err(|e| bad(e.to_string()))?),
            "/episode/summary" => summary = Some(serde_json::from_value(value).map_err(|e| bad(e.to_string()))?),
            "/camera/image" => {
                let data = value["data"].as_str().ok_or_else(|| bad("image without data".into()))?;
                frames.push(base64::engine::general_purpose::STANDARD.decode(data).map_err(|e| bad(e.to_string()))?);
            }
            "/agent/action" => {
                actions.insert(step, value);
            }
            "/world/predicates" => {
                predicates.insert(step, value);
            }
            "/model/request" => {
                requests.insert(step, value);
            }
            "/model/reply" => {
                replies.insert(step, value);
            }
            TOKENS_TOPIC => {
                tokens.insert(step, serde_json::from_value(value).map_err(|e| bad(e.to_string()))?);
            }
            _ => {}
        }
    }
    let header = header.ok_or_else(|| RecordError::Message {
        path: path.to_path_buf(),
        topic: "/episode/header".into(),
        step: 0,
        message: "missing: this is not a praxis episode recording".into(),
    })?;
    let mut steps = Vec::new();
    for (step, a) in &actions {
        let Some(p) = predicates.get(step) else { break }; // the step's last messages never landed
        let model = requests.get(step).map(|r| super::types::ModelExchange {
            request_text: r["text"].as_str().unwrap_or_default().to_string(),
            images: r["images"].as_array().map_or(0, |a| a.len() as u32),
            raw_reply: replies.get(step).and_then(|v| from_json(&v["raw"])),
            reasoning: replies.get(step).and_then(|v| from_json(&v["reasoning"])),
            finish_reason: replies.get(step).and_then(|v| from_json(&v["finish_reason"])),
            reply_error: replies.get(step).and_then(|v| from_json(&v["reply_error"])),
            tokens: tokens.remove(step).map(Box::new),
        });
        steps.push(RecordedStep {
            step: *step as u32,
            action: from_json(&a["action"]),
            valid: a["valid"].as_bool().unwrap_or(false),
            reason: from_json(&a["reason"]),
            predicates: from_json(&p["predicates"]).unwrap_or_default(),
            goal: from_json(&p["goal"]),
            agent: from_json(&p["agent"]),
            frame_blake3: a["frame_blake3"].as_str().unwrap_or_default().to_string(),
            model,
            skill: from_json(&a["skill"]),
            judged: a.get("judged").filter(|j| !j.is_null()).cloned(),
        });
    }
    Ok(Recording { header, steps, summary, frames })
}

fn from_json<T: serde::de::DeserializeOwned>(v: &Value) -> Option<T> {
    serde_json::from_value(v.clone()).ok()
}
