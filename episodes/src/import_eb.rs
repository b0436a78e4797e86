//! `praxis pack import-eb`: EmbodiedBench's episode lists made into a pack of external episodes (see
//! [`crate::external`]), and the check every such episode passes when a pack is read.

use std::path::Path;

use praxis_envs::{ExpectedReport, Predicate, ReportStatus};
use praxis_house::Scene;
use praxis_house::skills::SkillSet;
use serde_json::Value;

use crate::external::{EbEpisode, EbSuite, External};
use crate::pack::{Episode, Family, Interface};

/// One of the six subsets of EmbodiedBench's high-level suites: praxis's family code for it, its column title in
/// the seed report's table, and its name in each suite's splits.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EbSubset {
    /// The family code packs write (`COMMON`).
    pub family: Family,
    /// Its column in the seed report's table (`Common sense`).
    pub title: &'static str,
    /// Its name in EB-ALFRED.
    pub alfred: &'static str,
    /// Its name in EB-Habitat.
    pub habitat: &'static str,
}

impl EbSubset {
    /// Its name in `suite`'s splits.
    pub fn name(&self, suite: EbSuite) -> &'static str {
        match suite {
            EbSuite::Alfred => self.alfred,
            EbSuite::Habitat => self.habitat,
        }
    }

    /// The subset whose family code is `family`.
    pub fn of(family: &Family) -> Option<&'static EbSubset> {
        EB_SUBSETS.iter().find(|s| s.family == *family)
    }
}

/// EmbodiedBench's six subsets, in the seed report's column order.
pub static EB_SUBSETS: [EbSubset; 6] = {
    [
        EbSubset { family: Family::known("BASE"), title: "Base", alfred: "base", habitat: "base" },
        EbSubset {
            family: Family::known("COMMON"),
            title: "Common sense",
            alfred: "common_sense",
            habitat: "common_sense",
        },
        EbSubset {
            family: Family::known("COMPLEX"),
            title: "Complex",
            alfred: "complex_instruction",
            habitat: "complex_instruction",
        },
        EbSubset {
            family: Family::known("SPATIAL"),
            title: "Spatial",
            alfred: "spatial",
            habitat: "spatial_relationship",
        },
        EbSubset {
            family: Family::known("VISUAL"),
            title: "Visual",
            alfred: "visual_appearance",
            habitat: "visual_appearance",
        },
        EbSubset { family: Family::known("LONG"), title: "Long", alfred: "long_horizon", habitat: "long_horizon" },
    ]
};

/// The six subsets' family codes, in the seed report's order.
pub fn eb_families() -> Vec<Family> {
    EB_SUBSETS.iter().map(|s| s.family.clone()).collect()
}

/// The interface EmbodiedBench's episodes are asked in: its numbered skills and JSON plans.
pub const SKILLS: Interface = Interface::known("skills");

/// `suite`'s subsets in EmbodiedBench's order, with praxis's family for each.
pub fn subsets(suite: EbSuite) -> [(&'static str, Family); 6] {
    std::array::from_fn(|i| (EB_SUBSETS[i].name(suite), EB_SUBSETS[i].family.clone()))
}

/// EmbodiedBench's budgets: 30 environment steps, 10 invalid actions in total.
const EB_MAX_STEPS: u32 = 30;
const EB_MAX_INVALID: u32 = 10;

/// Why a splits file cannot be imported. Each names the place and the fix.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// The file is not JSON.
    #[error("{path}: not JSON ({reason}): a splits file is one object, subset name -> list of episodes")]
    NotJson {
        /// The file.
        path: String,
        /// The parser's message.
        reason: String,
    },
    /// Something in it does not fit.
    #[error("{path}: {at}: {reason}")]
    Entry {
        /// The file.
        path: String,
        /// Where (`base[3]`).
        at: String,
        /// What is wrong, and the fix.
        reason: String,
    },
}

/// Reads an EmbodiedBench splits file (`{"base": [{"task", "repeat_idx", "instruction"}, ...], ...}`, as
/// EB-ALFRED's `data/splits/splits.json`; for EB-Habitat the same shape, one entry per dataset episode in order,
/// each with its `instruction`) and makes one episode per entry: id `eb-<suite>-<subset>-<index>`, the subset's
/// family, the skill interface, EmbodiedBench's budgets, goal `task_success`. Subsets come in EmbodiedBench's
/// order, entries in file order; keys that are no subset of the suite (EB-ALFRED's file has others) are skipped
/// and returned by name, so the caller can say so.
pub fn import_eb(path: &Path, suite: EbSuite) -> Result<(Vec<Episode>, Vec<String>), ImportError> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| ImportError::Io { path: shown.clone(), source })?;
    let root: Value = serde_json::from_slice(&bytes)
        .map_err(|e| ImportError::NotJson { path: shown.clone(), reason: e.to_string() })?;
    let Some(map) = root.as_object() else {
        return Err(ImportError::NotJson { path: shown, reason: "the top level is not an object".into() });
    };
    let subsets = subsets(suite);
    let known: Vec<&str> = subsets.iter().map(|(s, _)| *s).collect();
    let skipped: Vec<String> = map.keys().filter(|k| !known.contains(&k.as_str())).cloned().collect();
    if skipped.len() == map.len() {
        return Err(ImportError::Entry {
            path: shown,
            at: "top level".into(),
            reason: format!("no subset of EB-{} here: expected some of {}", suite.as_str(), known.join(", ")),
        });
    }
    let mut episodes = Vec::new();
    for (subset, family) in subsets {
        let Some(list) = map.get(subset) else { continue };
        let entry_error = |at: String, reason: String| ImportError::Entry { path: shown.clone(), at, reason };
        let Some(list) = list.as_array() else {
            return Err(entry_error(subset.to_string(), "must be a list of episodes".into()));
        };
        for (index, entry) in list.iter().enumerate() {
            let at = format!("{subset}[{index}]");
            let instruction = entry.get("instruction").and_then(Value::as_str).map(str::trim).unwrap_or_default();
            if instruction.is_empty() {
                return Err(entry_error(
                    at,
                    "has no \"instruction\": each entry needs the episode's instruction (praxis packs are frozen, \
                     the prompt is built from the pack)"
                        .into(),
                ));
            }
            if suite == EbSuite::Alfred && (entry.get("task").and_then(Value::as_str).is_none()) {
                return Err(entry_error(at, "has no \"task\" (the ALFRED trial path EB-ALFRED loads)".into()));
            }
            let index = u32::try_from(index).map_err(|_| entry_error(at.clone(), "too many entries".into()))?;
            let reference = EbEpisode { suite, eval_set: subset.to_string(), index, entry: entry.clone() };
            episodes.push(external_episode(reference, family.clone(), instruction));
        }
    }
    Ok((episodes, skipped))
}

fn external_episode(reference: EbEpisode, family: Family, instruction: &str) -> Episode {
    Episode {
        id: format!("eb-{}-{}-{:04}", reference.suite.as_str(), reference.eval_set, reference.index),
        family,
        instruction: instruction.to_string(),
        feasible: true,
        goal: Some(Predicate::TaskSuccess),
        expected_report: ExpectedReport { status: ReportStatus::Success, answer: None },
        interface: SKILLS,
        // The prompt's rules are the suite's: EB-Habitat's skills are receptacle-centred.
        skill_set: match reference.suite {
            EbSuite::Alfred => SkillSet::Alfred,
            EbSuite::Habitat => SkillSet::Rearrange,
        },
        max_steps: EB_MAX_STEPS,
        max_invalid: Some(EB_MAX_INVALID),
        oracle_steps: 1,
        tags: vec![format!("embodiedbench:{}", reference.suite.as_str())],
        scene: Scene::empty(),
        external: Some(External::Embodiedbench(reference)),
        benchmark: None,
    }
}

/// What is wrong with an external episode (empty when nothing): a reference that fits its suite, the skill
/// interface, and the backend's verdict as the goal.
pub fn check_external(e: &Episode, external: &External) -> Vec<String> {
    let mut out = Vec::new();
    let External::Embodiedbench(r) = external else {
        return crate::import_vigil::check_external(e, external);
    };
    if !subsets(r.suite).iter().any(|(s, _)| *s == r.eval_set) {
        let names: Vec<&str> = subsets(r.suite).iter().map(|(s, _)| *s).collect();
        out.push(format!(
            "external.embodiedbench.eval_set {:?} is no subset of EB-{} (one of {})",
            r.eval_set,
            r.suite.as_str(),
            names.join(", ")
        ));
    }
    if e.interface != SKILLS {
        out.push("an EmbodiedBench episode acts through skills: set \"interface\": \"skills\"".into());
    }
    if e.goal != Some(Predicate::TaskSuccess) {
        out.push(
            "an EmbodiedBench episode's goal is EmbodiedBench's own verdict: set \"goal\": \"task_success\"".into(),
        );
    }
    if !e.scene.is_empty() {
        out.push("an EmbodiedBench episode has no house scene: leave \"scene\" out".into());
    }
    out
}
