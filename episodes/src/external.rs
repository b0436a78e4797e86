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
    /// An episode of VIGIL's own, in the user's VIGIL checkout (see [`crate::import_vigil`]).
    Vigil(VigilEpisode),
}

/// Where an episode is in a VIGIL checkout, and the hashes of the files it runs from: a run refuses an install
/// whose files no longer match them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VigilEpisode {
    /// VIGIL's data directory the pack was imported from (absolute): `episodes/` and `scenes/` are under it.
    pub data_root: String,
    /// The VIGIL pack it was taken from (its `pack_id`).
    pub pack_id: String,
    /// The episode file, relative to `data_root` (`episodes/<id>/episode.json`).
    pub episode_file: String,
    /// The episode file's SHA-256.
    pub episode_sha256: String,
    /// For a ProcTHOR episode whose house is a file of its own: that file, relative to `data_root`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub house_file: Option<String>,
    /// The house file's SHA-256.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub house_sha256: Option<String>,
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
