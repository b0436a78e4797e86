//! The values of the run settings that are praxis's own types: labels, worker counts, protocols (a preset's pins are
//! its benchmark's interface's; applying them is resolution's, `config.rs`).

use anyhow::Result;
use serde::{Deserialize, Serialize};

/// Whether frames carry category text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Labels {
    /// Each visible object's category above it, and the held object's name.
    #[default]
    On,
    /// No text: objects told apart by sight alone.
    Off,
}

/// How many worker processes Python backends run in: `auto`, or a number (0: in praxis's own process).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EnvWorkers {
    /// One per env in flight, up to the number of cores.
    #[default]
    Auto,
    /// This many (0: none, envs in process).
    Count(usize),
}

impl EnvWorkers {
    /// The number of workers for `envs_in_flight` envs on `cores` cores.
    pub fn resolve(self, envs_in_flight: usize, cores: usize) -> usize {
        match self {
            Self::Auto => envs_in_flight.clamp(1, cores.max(1)),
            Self::Count(n) => n,
        }
    }
}

impl std::str::FromStr for EnvWorkers {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(Self::Auto),
            _ => s.parse().map(Self::Count).map_err(|_| {
                anyhow::anyhow!(
                    "env workers {s:?}: give a number of worker processes (0 runs Python envs in praxis's own \
                     process) or auto"
                )
            }),
        }
    }
}

impl Serialize for EnvWorkers {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Self::Auto => s.serialize_str("auto"),
            Self::Count(n) => s.serialize_u64(*n as u64),
        }
    }
}

impl<'de> Deserialize<'de> for EnvWorkers {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Given {
            Count(usize),
            Word(String),
        }
        match Given::deserialize(d)? {
            Given::Count(n) => Ok(Self::Count(n)),
            Given::Word(w) => w.parse().map_err(serde::de::Error::custom),
        }
    }
}

/// Whose prompt text a run uses: praxis's own, or the installed benchmark's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ProtocolName {
    /// praxis's own.
    #[default]
    Praxis,
    /// The installed EmbodiedBench's planner.
    Embodiedbench,
    /// The installed VIGIL's prompt text.
    Vigil,
}
