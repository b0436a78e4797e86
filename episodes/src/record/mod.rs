//! Episode recordings: one MCAP file per episode, written as the episode runs, read back as typed values.
//!
//! [`RecordingSink`] is the seam the loop writes through; [`McapRecorder`] is the real sink. Channels (JSON
//! messages, each with a JSON Schema; the camera as `foxglove.CompressedImage` so Foxglove shows it):
//! `/episode/header` (the whole episode: pack, id, family, instruction, goal, expected report, scene, seed),
//! `/camera/image`, `/agent/action`, `/model/request`, `/model/reply`, `/world/predicates`, `/episode/summary`, and
//! `/model/tokens` (a turn's token ids, added at the first turn that has them, so other recordings keep their bytes).
//! Log times are the step index in seconds, so a recording's bytes do not depend on the wall clock. The file
//! is flushed (its chunk closed) after every step, so a killed run leaves a file readable up to its last step.

mod mcap_file;
mod mode;
#[cfg(feature = "rerun")]
mod rerun_file;
mod tokens;
mod types;

pub use mcap_file::{McapRecorder, read_recording, recording_from_bytes};
pub use mode::{RecordMode, Tee};
#[cfg(feature = "rerun")]
pub use rerun_file::{RerunRecorder, write_rrd};
pub use tokens::{ImageRef, PrefixCheck, RecordedMessage, RecordedPart, TurnTokens};
pub use types::{EpisodeHeader, ModelExchange, RecordedStep, Recording, RecordingSummary, SkillStep};

/// Why a recording cannot be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// File system trouble.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The MCAP layer failed.
    #[error("{path}: MCAP: {message}")]
    Mcap {
        /// The file.
        path: std::path::PathBuf,
        /// What failed.
        message: String,
    },
    /// The Rerun SDK failed.
    #[error("{path}: Rerun: {message}")]
    Rerun {
        /// The file.
        path: std::path::PathBuf,
        /// What failed.
        message: String,
    },
    /// An episode id that cannot be a file name (packs are checked when read; this is the last guard).
    #[error("episode id {id:?} {why}")]
    Name {
        /// The id.
        id: String,
        /// The rule it breaks.
        why: crate::names::NameError,
    },
    /// Rerun recording was asked for, but this build has no Rerun support.
    #[error("recording as mcap+rerun needs Rerun support: rebuild with `cargo build --features rerun`")]
    RerunNotBuilt,
    /// A message does not match its schema.
    #[error("{path}: message on {topic} at step {step}: {message}")]
    Message {
        /// The file.
        path: std::path::PathBuf,
        /// The channel.
        topic: String,
        /// Step (log time in seconds).
        step: u64,
        /// What is wrong.
        message: String,
    },
}

/// Where a running episode's record goes.
///
/// Called from the episode's own task, in order: `header` once, then `step` per step, then `finish`. An error
/// ends recording for that episode (the loop reports it once and goes on without the recording); it never ends
/// the episode.
pub trait RecordingSink: Send {
    /// The episode header, before the first step, with the first view encoded as `format` (`jpeg` or `png`).
    fn header(&mut self, header: &EpisodeHeader, frame: &[u8], format: &str) -> Result<(), RecordError>;
    /// One step, with the frame after it (already encoded).
    fn step(&mut self, step: &RecordedStep, frame: &[u8], format: &str) -> Result<(), RecordError>;
    /// The summary; closes the file.
    fn finish(&mut self, summary: &RecordingSummary) -> Result<(), RecordError>;
}
