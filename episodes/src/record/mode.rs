//! What a run records (`--record none|mcap|mcap+rerun`) and the fan-out sink behind `mcap+rerun`.

use std::path::Path;

use super::types::{EpisodeHeader, RecordedStep, RecordingSummary};
use super::{McapRecorder, RecordError, RecordingSink};

/// What a run keeps of each episode beyond its results row and step trace.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum RecordMode {
    /// Nothing more.
    #[serde(rename = "none")]
    None,
    /// `episodes/<id>.mcap`.
    #[default]
    #[serde(rename = "mcap")]
    Mcap,
    /// `episodes/<id>.mcap` and `episodes/<id>.rrd`, both written as the episode runs.
    #[cfg_attr(feature = "clap", value(name = "mcap+rerun", alias = "rerun"))]
    #[serde(rename = "mcap+rerun", alias = "rerun")]
    McapRerun,
}

impl RecordMode {
    /// Parses `none`, `mcap` or `mcap+rerun`.
    pub fn parse(text: &str) -> Option<Self> {
        praxis_envs::variant_name::from_variant_name(text)
    }

    /// The name `parse` reads.
    pub fn as_str(self) -> &'static str {
        praxis_envs::variant_name::variant_name(&self)
    }

    /// Fails at once, before a run starts, when this build cannot record in this mode.
    pub fn check_available(self) -> Result<(), RecordError> {
        if self == Self::McapRerun && !cfg!(feature = "rerun") {
            return Err(RecordError::RerunNotBuilt);
        }
        Ok(())
    }

    /// Opens the sinks for one episode in `dir` (which must exist); `None` when nothing is recorded.
    pub fn open(self, dir: &Path, episode_id: &str) -> Result<Option<Box<dyn RecordingSink>>, RecordError> {
        let file = |ext: &str| {
            crate::names::file_in(dir, episode_id, ext)
                .map_err(|why| RecordError::Name { id: episode_id.to_string(), why })
        };
        let mcap = || McapRecorder::create(&file("mcap")?);
        match self {
            Self::None => Ok(None),
            Self::Mcap => Ok(Some(Box::new(mcap()?))),
            Self::McapRerun => {
                #[cfg(feature = "rerun")]
                {
                    let rrd = super::RerunRecorder::create(&file("rrd")?, episode_id)?;
                    Ok(Some(Box::new(Tee(vec![Box::new(mcap()?), Box::new(rrd)]))))
                }
                #[cfg(not(feature = "rerun"))]
                {
                    let _ = mcap;
                    Err(RecordError::RerunNotBuilt)
                }
            }
        }
    }
}

/// Writes every call to each sink in turn; the first error stops the call (and, in the loop, the recording).
pub struct Tee(pub Vec<Box<dyn RecordingSink>>);

impl RecordingSink for Tee {
    fn header(&mut self, header: &EpisodeHeader, frame: &[u8], format: &str) -> Result<(), RecordError> {
        self.0.iter_mut().try_for_each(|s| s.header(header, frame, format))
    }

    fn step(&mut self, step: &RecordedStep, frame: &[u8], format: &str) -> Result<(), RecordError> {
        self.0.iter_mut().try_for_each(|s| s.step(step, frame, format))
    }

    fn finish(&mut self, summary: &RecordingSummary) -> Result<(), RecordError> {
        self.0.iter_mut().try_for_each(|s| s.finish(summary))
    }
}
