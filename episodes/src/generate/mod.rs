//! Pack generation for every suite on generated house scenes, each episode checked by its oracle: praxis's own
//! function-call suite here (`generate_pack`, its families in [`CALLS_FAMILIES`]), VIGIL's families in `vigil.rs`,
//! the skill suites in `eb_alfred.rs` and `eb_habitat.rs`. Each suite names its own families.
//!
//! Every episode is generated from a seed derived from (root seed, family, index, attempt) alone, so one episode
//! can be regenerated without the others. An attempt that the oracle does not solve (B = 1) is discarded and the
//! next attempt tried; the oracle's step count becomes `oracle_steps`.

mod eb_alfred;
mod eb_habitat;
mod eb_phrasing;
mod eb_subset;
mod families;
mod phrasing;
mod vigil;

pub use eb_alfred::{generate_eb_alfred, generate_eb_episode};
pub use eb_habitat::{generate_eb_habitat, generate_hab_episode, layout as eb_habitat_layout};
pub use vigil::{VigilOracle, budget as vigil_budget, generate_vigil, generate_vigil_episode, vigil_families};

use praxis_envs::{ActionLimits, ExpectedReport, Predicate, ReportStatus, rollout};
use praxis_house::{HouseConfig, HouseWorld, OraclePolicy, generate_scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

use crate::pack::{Episode, Family};

/// The families of praxis's own function-call suite (`pack generate --suite calls`), in table order. Their codes
/// are the VIGIL paper's family names, which the suite was first written from; their tasks, budgets and
/// infeasible episodes are praxis's own (VIGIL's families as VIGIL defines them are `vigil.rs`'s).
pub const CALLS_FAMILIES: [Family; 8] = [
    Family::known("PG"),
    Family::known("DA"),
    Family::known("VS"),
    Family::known("SV"),
    Family::known("AI"),
    Family::known("SI"),
    Family::known("SM"),
    Family::known("CR"),
];

/// One family of the function-call suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(clippy::upper_case_acronyms)]
pub(crate) enum CallsFamily {
    /// A change of state to a target in view and in reach.
    PG,
    /// End near a target in view, out of reach.
    DA,
    /// End with a target out of view in view.
    VS,
    /// Answer a question about a target's state.
    SV,
    /// Go to a target in view, out of reach, and change its state.
    AI,
    /// Find a target out of view, maybe in another room, and change its state.
    SI,
    /// Two or more interactions in order.
    SM,
    /// A blocking precondition to resolve first.
    CR,
}

impl CallsFamily {
    /// The family of `family`'s code, or the error naming the suite's codes.
    fn of(family: &Family) -> Result<Self, GenerateError> {
        use CallsFamily::*;
        let all = [PG, DA, VS, SV, AI, SI, SM, CR];
        CALLS_FAMILIES.iter().position(|f| f == family).map(|i| all[i]).ok_or_else(|| GenerateError::UnknownFamily {
            suite: "calls",
            family: family.clone(),
            known: CALLS_FAMILIES.iter().map(|f| f.code().to_string()).collect::<Vec<_>>().join(", "),
        })
    }
}

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct GenerateConfig {
    /// Families, in output order.
    pub families: Vec<Family>,
    /// Episodes per family.
    pub per_family: usize,
    /// Root seed.
    pub seed: u64,
}

/// Why generation failed.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    /// No attempt produced an episode the oracle solves.
    #[error("could not generate {family} episode {index} in {attempts} attempts: try another seed")]
    Exhausted {
        /// Family.
        family: Family,
        /// Index within the family.
        index: usize,
        /// Attempts made.
        attempts: usize,
    },
    /// The suite has no family of that code.
    #[error("the {suite} suite has no family {family}: its families are {known}")]
    UnknownFamily {
        /// The suite.
        suite: &'static str,
        /// The code asked for.
        family: Family,
        /// The suite's codes.
        known: String,
    },
}

/// An episode before the oracle has been run on it.
pub(crate) struct Draft {
    pub instruction: String,
    pub goal: Option<Predicate>,
    pub feasible: bool,
    pub expected: ExpectedReport,
    pub scene: praxis_house::Scene,
    pub tags: Vec<String>,
}

const MAX_ATTEMPTS: usize = 400;
/// Steps the oracle may take while being checked.
const ORACLE_BUDGET: u32 = 400;

/// Base step budget per family (EmbodiedBench uses 15–30); raised to twice the oracle's steps when that is more.
fn base_budget(family: CallsFamily) -> u32 {
    use CallsFamily::*;
    match family {
        PG => 10,
        DA | AI => 20,
        VS | SV => 15,
        SM => 30,
        SI | CR => 35,
    }
}

/// Whether episode `index` of `family` is an infeasible one: about 15 % of every family but SV.
fn is_infeasible_slot(family: CallsFamily, index: usize) -> bool {
    family != CallsFamily::SV && index % 7 == 3
}

fn attempt_seed(seed: u64, family: &Family, index: usize, attempt: usize) -> u64 {
    let digest = Sha256::digest(format!("{seed}/{}/{index}/{attempt}", family.code()).as_bytes());
    let mut b = [0u8; 8];
    b.copy_from_slice(&digest[..8]);
    u64::from_le_bytes(b)
}

/// Generates one episode.
pub fn generate_episode(seed: u64, family: &Family, index: usize) -> Result<Episode, GenerateError> {
    let kind = CallsFamily::of(family)?;
    let infeasible = is_infeasible_slot(kind, index);
    for attempt in 0..MAX_ATTEMPTS {
        let mut rng = ChaCha8Rng::seed_from_u64(attempt_seed(seed, family, index, attempt));
        let scene = generate_scene(rng.random(), None);
        let draft = if infeasible {
            families::infeasible(kind, scene, &mut rng)
        } else {
            families::feasible(kind, scene, &mut rng)
        };
        let Some(draft) = draft else { continue };
        if let Some(oracle_steps) = oracle_solves(&draft) {
            let mut tags = draft.tags;
            tags.sort();
            return Ok(Episode {
                id: format!("{}-{index:03}", family.code()),
                family: family.clone(),
                instruction: draft.instruction,
                feasible: draft.feasible,
                goal: draft.goal,
                expected_report: draft.expected,
                interface: crate::pack::Interface::CALLS,
                skill_set: Default::default(),
                max_steps: base_budget(kind).max(2 * oracle_steps),
                max_invalid: None,
                oracle_steps,
                tags,
                scene: draft.scene,
                external: None,
                benchmark: None,
            });
        }
    }
    Err(GenerateError::Exhausted { family: family.clone(), index, attempts: MAX_ATTEMPTS })
}

/// Runs the oracle; returns its step count when it reaches B = 1.
fn oracle_solves(d: &Draft) -> Option<u32> {
    let task = praxis_envs::Task {
        id: "draft".into(),
        instruction: d.instruction.clone(),
        scene: serde_json::to_value(&d.scene).ok()?,
    };
    let mut world = HouseWorld::new(HouseConfig::default());
    let mut oracle =
        OraclePolicy::new(d.scene.clone(), d.goal.clone(), d.feasible, d.expected.clone(), ActionLimits::default());
    let run = rollout(&mut world, &mut oracle, &task, 0, d.goal.as_ref(), ORACLE_BUDGET);
    if run.error.is_some() {
        return None;
    }
    let (status, answer) = run.report?;
    let ok = if d.feasible {
        run.goal_trace.last() == Some(&true)
            && status == ReportStatus::Success
            && d.expected.answer_matches(answer.as_deref())
    } else {
        status == ReportStatus::Failure
    };
    // A feasible goal that already holds at the start would make the episode trivial.
    let trivial = d.feasible
        && run.goal_trace.first() == Some(&true)
        && d.goal.as_ref().is_some_and(|g| !matches!(g, Predicate::Seen(_)));
    (ok && !trivial).then_some(run.steps.len() as u32)
}

/// Generates a whole pack, families in the order given, episodes in index order.
pub fn generate_pack(config: &GenerateConfig) -> Result<Vec<Episode>, GenerateError> {
    let mut out = Vec::new();
    for family in &config.families {
        for index in 0..config.per_family {
            out.push(generate_episode(config.seed, family, index)?);
        }
    }
    Ok(out)
}
