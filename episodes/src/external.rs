//! Episodes of another harness's environments, which load and judge them themselves: EmbodiedBench's
//! EB-ALFRED and EB-Habitat. Such an episode carries a reference ([`External`]) instead of a house scene, and its
//! goal is `task_success`: the backend's own verdict. [`crate::import_eb`] turns EmbodiedBench's episode lists
//! into such a pack.
//!
//! EmbodiedBench takes a subset's episodes in order and addresses them by position, so a reference is the subset
//! (`eval_set`) and the position (`index`) in it, plus the list's own entry kept as it was (the ALFRED task path and
//! annotation index), so a reader can find the episode without EmbodiedBench at hand.

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The harness an external episode belongs to, with where it is in that harness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum External {
    /// An EmbodiedBench episode (`--env py:praxis_sims.embodiedbench:EBAlfred` or `:EBHabitat` runs it).
    Embodiedbench(EbEpisode),
}

/// Where an episode is in EmbodiedBench.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EbEpisode {
    /// Which suite.
    pub suite: EbSuite,
    /// EmbodiedBench's subset name (`base`, `common_sense`, ..., `spatial` in EB-ALFRED, `spatial_relationship` in
    /// EB-Habitat).
    pub eval_set: String,
    /// The episode's position in the subset's list, from 0.
    pub index: u32,
    /// The list's entry as it was (EB-ALFRED: `task`, `repeat_idx`, `instruction`).
    #[serde(default, skip_serializing_if = "Value::is_null")]
    pub entry: Value,
}

/// EmbodiedBench's two high-level suites.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EbSuite {
    /// EB-ALFRED (AI2-THOR).
    Alfred,
    /// EB-Habitat (Habitat 0.3).
    Habitat,
}

impl EbSuite {
    /// Parses `alfred` or `habitat`.
    pub fn parse(text: &str) -> Option<Self> {
        praxis_envs::variant_name::from_variant_name(text)
    }

    /// `alfred` or `habitat`.
    pub fn as_str(self) -> &'static str {
        praxis_envs::variant_name::variant_name(&self)
    }
}
