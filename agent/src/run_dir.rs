//! The run directory: manifest, results.jsonl (appended and flushed per finished episode), usage, traces, and the
//! summaries written when a run completes.
//!
//! Crash safety: a row is written with one `write` and flushed when its episode finishes, so a killed run loses
//! at most the episodes in flight; `--resume` repairs a torn last line and skips every finished episode. When the
//! run completes, results.jsonl is rewritten in pack order (through a temporary file and a rename), so the same
//! inputs give the same bytes at any concurrency.
//!
//! Nothing is lost silently: every row is checked to read back before it is written (JSON has no NaN: serde_json
//! would write `null` and the row could not be read again), and a failure names the file.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::actor::{ActorManifest, ModelSettings};
use crate::episode_loop::StepTrace;
use crate::results::EpisodeResult;

/// What a run was made with. Never holds the API key. A run is resumed only with a manifest equal to its own in
/// every field but `config`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunManifest {
    /// praxis version.
    pub praxis_version: String,
    /// Git revision of the praxis checkout, when known.
    pub git_revision: Option<String>,
    /// Pack name.
    pub pack: String,
    /// Pack SHA-256.
    pub pack_sha256: String,
    /// Environment backend.
    pub env: String,
    /// Who acts: a model (with its server, prompt and settings) or a policy.
    pub actor: ActorManifest,
    /// The JPEG encoder of this build: encoders give the model different bytes for the same frame, so a run is
    /// resumed only by a build with the same one.
    pub jpeg_encoder: String,
    /// The resolved run configuration as the CLI read it (defaults, `--config` file, flags), for the record. Not
    /// compared on resume: what it holds beyond the fields above (concurrency, retries, where to write) may
    /// change between invocations without changing a result.
    #[serde(default)]
    pub config: serde_json::Value,
    /// Episode ids selected for this run, in pack order (for a shard, those of the whole run).
    pub episodes: Vec<String>,
    /// The shard this directory is an attempt of, for a sharded run (see [`crate::shards`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardEntry>,
    /// The attempt's name, for a sharded run; not compared (each attempt has its own).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attempt: Option<String>,
    /// What decides whether another run's numbers compare with this one's ([`crate::fingerprint`]), for the
    /// record; derived from the fields above, so not compared again on resume.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub fingerprint: std::collections::BTreeMap<String, String>,
}

/// One shard of a run, as its attempts' manifests record it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardEntry {
    /// 0-based index.
    pub index: u32,
    /// Shard count.
    pub count: u32,
    /// The shard's episode ids, in pack order.
    pub episodes: Vec<String>,
}

impl RunManifest {
    /// A manifest for this praxis build on the built-in house world (the CLI fills in the git revision, the
    /// backend and the configuration).
    pub fn new(pack: &praxis_episodes::Manifest, actor: ActorManifest, episodes: &[praxis_episodes::Episode]) -> Self {
        Self {
            praxis_version: env!("CARGO_PKG_VERSION").to_string(),
            git_revision: None,
            pack: pack.name.clone(),
            pack_sha256: pack.sha256.clone(),
            env: "house".into(),
            actor,
            jpeg_encoder: praxis_frames::jpeg_encoder_name().to_string(),
            config: serde_json::Value::Null,
            episodes: episodes.iter().map(|e| e.id.clone()).collect(),
            shard: None,
            attempt: None,
            fingerprint: std::collections::BTreeMap::new(),
        }
    }

    /// A model run's manifest (see [`ActorManifest::model`]).
    pub fn for_model(
        pack: &praxis_episodes::Manifest,
        model: &str,
        base_url: &str,
        profile: crate::client::ServerProfile,
        settings: &ModelSettings,
        episodes: &[praxis_episodes::Episode],
    ) -> Self {
        let interface =
            crate::interface::of_checked(episodes.first().map_or(&praxis_episodes::Interface::CALLS, |e| &e.interface));
        Self::new(pack, ActorManifest::model(model, base_url, profile, settings, interface), episodes)
    }

    /// Every field that differs from `other`'s, as `path: value in this run, value now`, nested fields by their
    /// dotted path; `config`, `attempt` and `fingerprint` are left out (see the type's docs).
    pub fn differences(&self, other: &RunManifest) -> Vec<String> {
        let mut out = Vec::new();
        if let (Ok(mut a), Ok(mut b)) = (serde_json::to_value(self), serde_json::to_value(other)) {
            for v in [&mut a, &mut b] {
                if let Some(m) = v.as_object_mut() {
                    m.remove("config");
                    m.remove("attempt");
                    m.remove("fingerprint");
                }
            }
            diff_values(&a, &b, "", &mut out);
        }
        out
    }
}

/// Appends to `out` each leaf where `a` and `b` differ.
fn diff_values(a: &serde_json::Value, b: &serde_json::Value, path: &str, out: &mut Vec<String>) {
    use serde_json::Value;
    let short = |v: Option<&Value>| {
        let text = v.map_or("(none)".to_string(), Value::to_string);
        if text.chars().count() > 60 { format!("{}…", text.chars().take(60).collect::<String>()) } else { text }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let sub = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => diff_values(p, q, &sub, out),
                    (p, q) => out.push(format!("{sub}: {} in the run, {} now", short(p), short(q))),
                }
            }
        }
        _ if a != b => out.push(format!("{path}: {} in the run, {} now", short(Some(a)), short(Some(b)))),
        _ => {}
    }
}

/// Per-episode model usage (kept out of results.jsonl, whose bytes must not depend on timing).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UsageRow {
    /// Episode id.
    pub id: String,
    /// Model calls.
    pub requests: u32,
    /// HTTP attempts (retries included).
    pub attempts: u32,
    /// Prompt tokens.
    pub prompt_tokens: u64,
    /// Completion tokens.
    pub completion_tokens: u64,
    /// Sum of call latencies, milliseconds.
    pub latency_ms_total: u64,
    /// Each call's latency, milliseconds.
    pub latencies_ms: Vec<u64>,
    /// Each call's prompt speed as the server reported it (llama-server's `timings`), tokens per second.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub prompt_tokens_per_s: Vec<f64>,
    /// Each call's generation speed as the server reported it, tokens per second.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub completion_tokens_per_s: Vec<f64>,
}

impl UsageRow {
    /// Usage of one episode's trace.
    pub fn of(id: &str, trace: &[StepTrace]) -> Self {
        let calls: Vec<&StepTrace> = trace.iter().filter(|t| t.attempts > 0).collect();
        Self {
            id: id.to_string(),
            requests: calls.len() as u32,
            attempts: calls.iter().map(|t| t.attempts).sum(),
            prompt_tokens: calls.iter().map(|t| t.prompt_tokens).sum(),
            completion_tokens: calls.iter().map(|t| t.completion_tokens).sum(),
            latency_ms_total: calls.iter().map(|t| t.latency_ms).sum(),
            latencies_ms: calls.iter().map(|t| t.latency_ms).collect(),
            prompt_tokens_per_s: calls.iter().filter_map(|t| t.speeds?.prompt_tokens_per_s).collect(),
            completion_tokens_per_s: calls.iter().filter_map(|t| t.speeds?.completion_tokens_per_s).collect(),
        }
    }
}

/// Why the run directory cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// File system trouble.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The directory already holds a run, and this is not a resume.
    #[error("{} already holds a run (nothing in it was changed)", path.display())]
    Exists {
        /// The run directory.
        path: PathBuf,
    },
    /// The directory holds files but no run (no manifest.json), and writing into it was not asked for.
    #[error("{} is not empty and holds no praxis run (no manifest.json): nothing was written", path.display())]
    NotARun {
        /// The directory.
        path: PathBuf,
    },
    /// A file or folder praxis writes in the run directory is a symbolic link.
    #[error("{} is a symbolic link: praxis writes only inside the run directory and does not follow it", path.display())]
    Symlink {
        /// The link.
        path: PathBuf,
    },
    /// The directory's manifest is not a praxis run's.
    #[error("{}: not a praxis run manifest: {why}", path.display())]
    NotAManifest {
        /// The manifest.
        path: PathBuf,
        /// What the reader said.
        why: String,
    },
    /// The run cannot be resumed with these settings.
    #[error(
        "cannot resume {}: the run was made with different settings:\n  {}\nuse the same pack, actor and settings{}, \
         or start a new run in another directory",
        path.display(), differences.join("\n  "), build_hint
    )]
    OtherSettings {
        /// The run directory.
        path: PathBuf,
        /// Each difference, as `key: value in the run, value now`.
        differences: Vec<String>,
        /// Which build matches, when the JPEG encoder differs (else empty).
        build_hint: String,
    },
    /// An episode's id cannot be a file name.
    #[error("episode id {id:?} {why}: it cannot name a trace file")]
    UnnamableEpisode {
        /// The id.
        id: String,
        /// Why not.
        why: String,
    },
    /// The run's writer panicked while another task held it.
    #[error("the run's writer panicked")]
    WriterPanicked,
    /// A value cannot be written as JSON that reads back (a NaN, which JSON has no word for).
    #[error("{path}: cannot write {what}: {why}")]
    Unwritable {
        /// The file it was for.
        path: PathBuf,
        /// What it was (a results row, a trace step, the manifest).
        what: String,
        /// The serialiser's or the read-back's error.
        why: String,
    },
    /// A line of results.jsonl that is not a row, before its last line.
    #[error("{}:{line}: not a results row: {why}", path.display())]
    BadRow {
        /// The file.
        path: PathBuf,
        /// Its 1-based line.
        line: usize,
        /// What the JSON parser said.
        why: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunDirError + '_ {
    move |source| RunDirError::Io { path: path.to_path_buf(), source }
}

/// How an existing directory may be used by [`RunDir::open`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Reuse {
    /// Continue the run in it (only when its manifest matches).
    pub resume: bool,
    /// Also drop its errored rows, so those episodes run again.
    pub retry_errored: bool,
    /// Write a new run into a directory that holds other files but no run.
    pub foreign_dir: bool,
}

/// An open run directory.
pub struct RunDir {
    /// Its path.
    pub path: PathBuf,
    results: File,
    usage: File,
}

/// What was already done in a resumed directory.
#[derive(Debug, Default)]
pub struct Existing {
    /// Finished episodes by id.
    pub results: BTreeMap<String, EpisodeResult>,
    /// Their usage by id.
    pub usage: BTreeMap<String, UsageRow>,
    /// Whether a torn last line was cut off.
    pub repaired: bool,
}

/// JSON lines up to the first that is not a whole row (no trailing newline, or not valid JSON): the rows, the
/// bytes they take, and the 1-based number of the line that stopped them, if one did. Blank lines are skipped.
struct ParsedRows<T> {
    rows: Vec<T>,
    good_len: usize,
    stopped_at: Option<(usize, String)>,
}

fn parse_rows<T: for<'de> Deserialize<'de>>(text: &str) -> ParsedRows<T> {
    let mut parsed = ParsedRows { rows: Vec::new(), good_len: 0, stopped_at: None };
    for (i, line) in text.split_inclusive('\n').enumerate() {
        let complete = line.ends_with('\n');
        match serde_json::from_str::<T>(line.trim_end()) {
            Ok(row) if complete => parsed.rows.push(row),
            _ if line.trim().is_empty() && complete => {}
            Ok(_) => {
                parsed.stopped_at = Some((i + 1, "no newline at its end".into()));
                break;
            }
            Err(e) => {
                parsed.stopped_at = Some((i + 1, e.to_string()));
                break;
            }
        }
        parsed.good_len += line.len();
    }
    parsed
}

/// Reads JSON lines, cutting a torn last line (no trailing newline, or not valid JSON) off the file.
fn read_rows<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<(Vec<T>, bool), RunDirError> {
    if !path.exists() {
        return Ok((Vec::new(), false));
    }
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let parsed = parse_rows(&text);
    let repaired = parsed.stopped_at.is_some();
    if repaired {
        let f = OpenOptions::new().write(true).open(path).map_err(io(path))?;
        f.set_len(parsed.good_len as u64).map_err(io(path))?;
    }
    Ok((parsed.rows, repaired))
}

/// Reads a results.jsonl without changing it (see [`read_jsonl`]).
pub fn read_results(path: &Path) -> Result<(Vec<EpisodeResult>, Option<usize>), RunDirError> {
    read_jsonl(path)
}

/// [`read_results`] of text already read (`path` names it in errors).
pub fn parse_results(path: &Path, text: &str) -> Result<(Vec<EpisodeResult>, Option<usize>), RunDirError> {
    parse_jsonl(path, text)
}

/// A run's usage rows by episode id ([`read_jsonl`]; none when the run has no usage.jsonl).
pub fn read_usage(dir: &Path) -> Result<BTreeMap<String, UsageRow>, RunDirError> {
    let path = dir.join("usage.jsonl");
    if !path.exists() {
        return Ok(BTreeMap::new());
    }
    Ok(read_jsonl::<UsageRow>(&path)?.0.into_iter().map(|u| (u.id.clone(), u)).collect())
}

/// An episode's trace, `traces/ID.jsonl` ([`read_jsonl`]).
pub fn read_trace(path: &Path) -> Result<Vec<StepTrace>, RunDirError> {
    Ok(read_jsonl(path)?.0)
}

/// The one reader of a run's JSON-lines files (results, usage, traces), which never changes the file, as a run still
/// being written may be read: a half-written last line is left out (its line number is returned), any other line
/// that is not a row is an error naming the file and line. (The run directory's writer, resuming, repairs its own
/// files instead: [`RunDir::open`].)
pub fn read_jsonl<T: DeserializeOwned>(path: &Path) -> Result<(Vec<T>, Option<usize>), RunDirError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    parse_jsonl(path, &text)
}

/// [`read_jsonl`] of text already read (`path` names it in errors).
pub fn parse_jsonl<T: DeserializeOwned>(path: &Path, text: &str) -> Result<(Vec<T>, Option<usize>), RunDirError> {
    let parsed = parse_rows(text);
    let mut rows = parsed.rows;
    let Some((line, why)) = parsed.stopped_at else { return Ok((rows, None)) };
    let rest = &text[parsed.good_len..];
    if rest.contains('\n') {
        return Err(RunDirError::BadRow { path: path.to_path_buf(), line, why });
    }
    // The last line, without its newline: a whole row (a file written by hand) or one being written.
    match serde_json::from_str(rest.trim_end()) {
        Ok(row) => {
            rows.push(row);
            Ok((rows, None))
        }
        Err(_) => Ok((rows, Some(line))),
    }
}

/// `value` as one JSON line (with its newline), checked to read back as a `T`.
fn json_line<T: Serialize + DeserializeOwned>(value: &T, path: &Path, what: &str) -> Result<String, RunDirError> {
    let bad = |why: String| RunDirError::Unwritable { path: path.to_path_buf(), what: what.to_string(), why };
    let mut line = serde_json::to_string(value).map_err(|e| bad(e.to_string()))?;
    serde_json::from_str::<T>(&line).map_err(|e| bad(format!("it would not read back ({e})")))?;
    line.push('\n');
    Ok(line)
}

/// Writes `rows` as JSON lines through a temporary file and a rename, each checked to read back.
pub(crate) fn write_rows<'a, T: Serialize + DeserializeOwned + 'a>(
    path: &Path,
    rows: impl Iterator<Item = &'a T>,
    what: &str,
) -> Result<(), RunDirError> {
    let tmp = path.with_extension("jsonl.tmp");
    let mut out = String::new();
    for r in rows {
        out.push_str(&json_line(r, path, what)?);
    }
    std::fs::write(&tmp, out).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Writes a manifest as pretty JSON, through a temporary file and a rename.
pub(crate) fn write_manifest(path: &Path, manifest: &RunManifest) -> Result<(), RunDirError> {
    let text = serde_json::to_string_pretty(manifest).map_err(|e| RunDirError::Unwritable {
        path: path.to_path_buf(),
        what: "the manifest".into(),
        why: e.to_string(),
    })?;
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text + "\n").map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

impl RunDir {
    /// Opens (or creates) a run directory. An existing one is only reused with `resume`, and only when its
    /// manifest equals `manifest` (but for `config`); a refusal changes nothing in it. With `retry_errored`,
    /// errored rows are dropped so they run again.
    pub fn open(path: &Path, manifest: &RunManifest, reuse: Reuse) -> Result<(Self, Existing), RunDirError> {
        let Reuse { resume, retry_errored, foreign_dir } = reuse;
        let mpath = path.join("manifest.json");
        let mut existing = Existing::default();
        // Nothing praxis writes may be a link: a symlinked traces/ would take the run's files out of the directory.
        for name in ["manifest.json", "results.jsonl", "usage.jsonl", "traces", "episodes", "summary.json"] {
            let p = path.join(name);
            if std::fs::symlink_metadata(&p).is_ok_and(|m| m.file_type().is_symlink()) {
                return Err(RunDirError::Symlink { path: p });
            }
        }
        let holds_files = std::fs::read_dir(path).is_ok_and(|mut d| d.next().is_some());
        if !mpath.exists() && holds_files && !foreign_dir {
            return Err(RunDirError::NotARun { path: path.to_path_buf() });
        }
        if mpath.exists() {
            if !resume {
                return Err(RunDirError::Exists { path: path.to_path_buf() });
            }
            let text = std::fs::read_to_string(&mpath).map_err(io(&mpath))?;
            let mut old: RunManifest = serde_json::from_str(&text)
                .map_err(|e| RunDirError::NotAManifest { path: mpath.clone(), why: e.to_string() })?;
            // An encoder that wrote the same bytes under another name (libjpeg-turbo itself) is the same setting.
            if praxis_frames::same_jpeg_bytes(&old.jpeg_encoder) {
                old.jpeg_encoder.clone_from(&manifest.jpeg_encoder);
            }
            let differing = old.differences(manifest);
            if !differing.is_empty() {
                // The encoder is not a setting a flag changes but the build: say which build matches.
                let encoder_hint = if old.jpeg_encoder == manifest.jpeg_encoder {
                    String::new()
                } else {
                    format!(
                        " and a build with the same JPEG encoder (the run used {:?}, this build has {:?}: resume \
                         with the praxis build that started the run)",
                        old.jpeg_encoder, manifest.jpeg_encoder
                    )
                };
                return Err(RunDirError::OtherSettings {
                    path: path.to_path_buf(),
                    differences: differing,
                    build_hint: encoder_hint,
                });
            }
            let (rows, repaired) = read_rows::<EpisodeResult>(&path.join("results.jsonl"))?;
            let (usage, repaired_usage) = read_rows::<UsageRow>(&path.join("usage.jsonl"))?;
            existing.repaired = repaired || repaired_usage;
            for r in rows {
                existing.results.insert(r.id.clone(), r);
            }
            for u in usage {
                existing.usage.insert(u.id.clone(), u);
            }
            if retry_errored {
                existing.results.retain(|_, r| r.error.is_none());
                let keep: Vec<EpisodeResult> = existing.results.values().cloned().collect();
                write_rows(&path.join("results.jsonl"), keep.iter(), "a results row")?;
            }
        } else {
            std::fs::create_dir_all(path.join("traces")).map_err(io(path))?;
            write_manifest(&mpath, manifest)?;
        }
        std::fs::create_dir_all(path.join("traces")).map_err(io(path))?;
        let open = |name: &str| {
            let p = path.join(name);
            OpenOptions::new().create(true).append(true).open(&p).map_err(io(&p))
        };
        let results = open("results.jsonl")?;
        let usage = open("usage.jsonl")?;
        Ok((Self { path: path.to_path_buf(), results, usage }, existing))
    }

    /// Writes a finished episode: its trace file first, then its usage and results rows (one write each,
    /// flushed). Every line is checked before anything is written, so a row that cannot be written leaves no part
    /// of the episode behind.
    pub fn write_episode(
        &mut self,
        result: &EpisodeResult,
        usage: &UsageRow,
        trace: &[StepTrace],
    ) -> Result<(), RunDirError> {
        let (rpath, upath) = (self.path.join("results.jsonl"), self.path.join("usage.jsonl"));
        let result_line = json_line(result, &rpath, "a results row")?;
        let usage_line = json_line(usage, &upath, "a usage row")?;
        let tpath = praxis_episodes::file_in(&self.path.join("traces"), &result.id, "jsonl")
            .map_err(|why| RunDirError::UnnamableEpisode { id: result.id.clone(), why: why.to_string() })?;
        write_rows(&tpath, trace.iter(), "a trace step")?;
        self.usage.write_all(usage_line.as_bytes()).map_err(io(&upath))?;
        // Usage first: a result row on disk always has its usage row, whenever the process dies.
        self.usage.flush().map_err(io(&upath))?;
        self.results.write_all(result_line.as_bytes()).map_err(io(&rpath))?;
        self.results.flush().map_err(io(&rpath))?;
        Ok(())
    }

    /// Rewrites results.jsonl and usage.jsonl in the order of `ids`.
    pub fn finalise(&self, ids: &[String]) -> Result<(Vec<EpisodeResult>, Vec<UsageRow>), RunDirError> {
        let (rows, _) = read_rows::<EpisodeResult>(&self.path.join("results.jsonl"))?;
        let (usage, _) = read_rows::<UsageRow>(&self.path.join("usage.jsonl"))?;
        let by_id: BTreeMap<&str, &EpisodeResult> = rows.iter().map(|r| (r.id.as_str(), r)).collect();
        let usage_by_id: BTreeMap<&str, &UsageRow> = usage.iter().map(|r| (r.id.as_str(), r)).collect();
        let ordered: Vec<EpisodeResult> =
            ids.iter().filter_map(|id| by_id.get(id.as_str()).map(|r| (*r).clone())).collect();
        let ordered_usage: Vec<UsageRow> =
            ids.iter().filter_map(|id| usage_by_id.get(id.as_str()).map(|r| (*r).clone())).collect();
        write_rows(&self.path.join("results.jsonl"), ordered.iter(), "a results row")?;
        write_rows(&self.path.join("usage.jsonl"), ordered_usage.iter(), "a usage row")?;
        Ok((ordered, ordered_usage))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
#[path = "run_dir_tests.rs"]
mod tests;
