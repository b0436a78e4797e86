//! A run as the files trainers read (`praxis export rollouts`). A run made with `--record-tokens` keeps every model
//! turn's prompt and completion token ids and logprobs as the server gave them; this crate writes them out, never
//! tokenising text again: praxis's own documented JSONL ([`rollout::EpisodeRollout`], one episode a line, with a
//! loss mask over the whole episode when its turns extend each other token for token), the layouts TRL and
//! verifiers take, and chat transcripts for SFT ([`layouts`]). Images go by the BLAKE3 of their bytes, written once
//! each into a folder beside the file from the run's recordings.
//!
//! It reads a run directory and writes one file and its frames; it runs no episode.

pub mod layouts;
pub mod rollout;

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;
use std::path::{Path, PathBuf};

use praxis_agent::episode_loop::StepTrace;
use praxis_agent::results::EpisodeResult;
use praxis_agent::score::Outcome;
use praxis_episodes::Family;
use praxis_episodes::record::{ImageRef, RecordError};

pub use rollout::{EpisodeRollout, RewardChoice, RolloutError};

/// The layout written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum ExportFormat {
    /// praxis's own: one episode a line, every turn's ids, logprobs and images, the rewards, the sequence and mask.
    Jsonl,
    /// TRL: prompt-completion rows with images and its rollout keys (prompt_ids, completion_ids, logprobs, env_mask).
    Trl,
    /// verifiers: its rollout rows with its processed outputs' ids and masks.
    Verifiers,
    /// Chat transcripts with their images for SFT (B = 1 episodes unless outcomes are given).
    Messages,
}

/// What to export.
#[derive(Debug, Clone)]
pub struct ExportOptions {
    /// The layout.
    pub format: ExportFormat,
    /// The file written (its frames go in a folder beside it, named for it with `.frames`).
    pub out: PathBuf,
    /// Only these families (`None`: all).
    pub families: Option<Vec<Family>>,
    /// Only these outcomes (`None`: every outcome but errored; B = 1 ones for `messages`).
    pub outcomes: Option<Vec<Outcome>>,
    /// The reward each row carries.
    pub reward: RewardChoice,
    /// Write no frames (images keep their hashes, without files).
    pub no_frames: bool,
}

/// What was written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ExportReport {
    /// Episodes exported.
    pub episodes: usize,
    /// Of them, those written as one sequence.
    pub sequences: usize,
    /// Rows written.
    pub rows: usize,
    /// Frame files written.
    pub frames: usize,
    /// Episodes the filters left out.
    pub left_out: usize,
}

/// Why a run cannot be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// A file cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A file of the run cannot be read (a trace line that is not a step, say).
    #[error(transparent)]
    Run(praxis_agent::run_dir::RunDirError),
    /// An episode id that cannot name a file.
    #[error("episode id {0:?} cannot name a trace file")]
    Name(String),
    /// An episode has no tokens.
    #[error(transparent)]
    Rollout(#[from] RolloutError),
    /// A recording cannot be read.
    #[error("the recording of episode {episode}: {source}")]
    Recording {
        /// The episode.
        episode: String,
        /// The error.
        source: RecordError,
    },
    /// An image the prompt sent is not among the recording's frames.
    #[error(
        "episode {episode}: image {blake3} of its prompts is not in {recording}{why}\nfix: record the run as \
         MCAP with frames as the model saw them (record = mcap, no log_frames), or export without frames"
    )]
    MissingFrame {
        /// The episode.
        episode: String,
        /// The image's hash.
        blake3: String,
        /// The recording looked in.
        recording: PathBuf,
        /// What is wrong with it.
        why: &'static str,
    },
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> ExportError + '_ {
    move |source| ExportError::Io { path: path.to_path_buf(), source }
}

/// Writes `rows` (a run directory's results) of `dir` as `options` asks.
pub fn export(dir: &Path, rows: &[EpisodeResult], options: &ExportOptions) -> Result<ExportReport, ExportError> {
    let mut chosen: Vec<&EpisodeResult> = rows
        .iter()
        .filter(|r| options.families.as_ref().is_none_or(|f| f.contains(&r.family)))
        .filter(|r| match &options.outcomes {
            Some(o) => o.contains(&r.outcome),
            None if options.format == ExportFormat::Messages => r.b,
            None => r.outcome != Outcome::Errored,
        })
        .collect();
    chosen.sort_by(|a, b| a.id.cmp(&b.id));
    let mut report = ExportReport { left_out: rows.len() - chosen.len(), ..ExportReport::default() };
    let frames_dir = frames_dir_of(&options.out);
    let frames_name = frames_dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let mut written: BTreeSet<String> = BTreeSet::new();
    let tmp = options.out.with_extension("jsonl.partial");
    let mut file = std::io::BufWriter::new(std::fs::File::create(&tmp).map_err(io(&tmp))?);
    for row in chosen {
        let trace = read_trace(dir, &row.id)?;
        let frames = if options.no_frames { BTreeMap::new() } else { needed_frames(dir, &row.id, &trace)? };
        if !frames.is_empty() {
            std::fs::create_dir_all(&frames_dir).map_err(io(&frames_dir))?;
        }
        for (hash, (bytes, ext)) in &frames {
            if written.insert(hash.clone()) {
                let path = frames_dir.join(format!("{hash}.{ext}"));
                std::fs::write(&path, bytes).map_err(io(&path))?;
                report.frames += 1;
            }
        }
        let path_of = |image: &ImageRef| {
            frames.get(&image.blake3).map(|(_, ext)| format!("{frames_name}/{}.{ext}", image.blake3))
        };
        let rollout = rollout::rollout(row, &trace, options.reward, &path_of)?;
        report.episodes += 1;
        report.sequences += usize::from(rollout.sequence.is_some());
        let lines = match options.format {
            ExportFormat::Jsonl => vec![
                serde_json::to_value(&rollout).map_err(|e| ExportError::Io { path: tmp.clone(), source: e.into() })?,
            ],
            ExportFormat::Trl => layouts::trl_rows(&rollout),
            ExportFormat::Verifiers => layouts::verifiers_rows(&rollout),
            ExportFormat::Messages => layouts::messages_rows(&rollout),
        };
        for line in lines {
            serde_json::to_writer(&mut file, &line)
                .map_err(|e| ExportError::Io { path: tmp.clone(), source: e.into() })?;
            file.write_all(b"\n").map_err(io(&tmp))?;
            report.rows += 1;
        }
    }
    file.flush().map_err(io(&tmp))?;
    drop(file);
    std::fs::rename(&tmp, &options.out).map_err(io(&options.out))?;
    Ok(report)
}

/// The folder an export's frames go in: beside `out`, named for it.
pub fn frames_dir_of(out: &Path) -> PathBuf {
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "rollouts".into());
    out.with_file_name(format!("{stem}.frames"))
}

fn read_trace(dir: &Path, id: &str) -> Result<Vec<StepTrace>, ExportError> {
    let path = praxis_episodes::file_in(&dir.join("traces"), id, "jsonl").map_err(|_| ExportError::Name(id.into()))?;
    praxis_agent::run_dir::read_trace(&path).map_err(ExportError::Run)
}

/// The bytes and file extension of every image the episode's prompts sent, by hash, from its recording.
fn needed_frames(
    dir: &Path,
    id: &str,
    trace: &[StepTrace],
) -> Result<BTreeMap<String, (Vec<u8>, &'static str)>, ExportError> {
    let wanted: BTreeSet<&str> = trace
        .iter()
        .filter_map(|t| t.tokens.as_deref())
        .flat_map(|t| t.images.iter().map(|i| i.blake3.as_str()))
        .collect();
    if wanted.is_empty() {
        return Ok(BTreeMap::new());
    }
    let recording =
        praxis_episodes::file_in(&dir.join("episodes"), id, "mcap").map_err(|_| ExportError::Name(id.into()))?;
    let missing = |blake3: &str, why| ExportError::MissingFrame {
        episode: id.to_string(),
        blake3: blake3.to_string(),
        recording: recording.clone(),
        why,
    };
    if !recording.exists() {
        return Err(missing(wanted.first().copied().unwrap_or_default(), " (the run kept no recording)"));
    }
    let rec = praxis_episodes::record::read_recording(&recording)
        .map_err(|source| ExportError::Recording { episode: id.to_string(), source })?;
    let mut found = BTreeMap::new();
    for bytes in rec.frames {
        let hash = blake3::hash(&bytes).to_hex().to_string();
        if wanted.contains(hash.as_str()) {
            let ext = if bytes.starts_with(b"\x89PNG") { "png" } else { "jpg" };
            found.insert(hash, (bytes, ext));
        }
    }
    if let Some(absent) = wanted.iter().find(|h| !found.contains_key(**h)) {
        return Err(missing(absent, " (its frames are not the bytes the model was sent)"));
    }
    Ok(found)
}
