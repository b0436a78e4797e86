//! The episode pack format: JSON Lines, one episode per line, with a manifest beside it.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use praxis_envs::observation::hex;
use praxis_envs::{ExpectedReport, Predicate, Task};
use praxis_house::Scene;
use praxis_house::skills::SkillSet;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// A family's code as its pack writes it (`PG`, `BASE`). The suite that made the pack names its families and says
/// what each is (its generator, and the action interface its episodes are asked in); this crate holds no list of
/// them, so a benchmark's families are that benchmark's alone.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Family(Cow<'static, str>);

impl Family {
    /// A suite's own family code, written in its source.
    pub const fn known(code: &'static str) -> Self {
        Family(Cow::Borrowed(code))
    }

    /// A family code read from outside (a flag, a file): 1 to 32 letters, digits, `_` or `-`.
    pub fn new(code: &str) -> Result<Self, BadFamilyCode> {
        let code = code.trim();
        let fits = !code.is_empty()
            && code.len() <= 32
            && code.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if fits { Ok(Family(Cow::Owned(code.to_string()))) } else { Err(BadFamilyCode { code: code.to_string() }) }
    }

    /// The code.
    pub fn code(&self) -> &str {
        &self.0
    }
}

/// A family code that is not one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("family code {code:?} is not 1 to 32 letters, digits, _ or -")]
pub struct BadFamilyCode {
    /// What was given.
    pub code: String,
}

impl TryFrom<String> for Family {
    type Error = BadFamilyCode;

    fn try_from(code: String) -> Result<Self, BadFamilyCode> {
        Family::new(&code)
    }
}

impl From<Family> for String {
    fn from(f: Family) -> String {
        f.0.into_owned()
    }
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The name of the action interface an episode is asked in (`calls`, `skills`, `vigil`), as its pack writes it.
/// praxis-agent holds the implementations and maps the name to one (refusing a name it has none of); this crate
/// holds no list of them.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Interface(Cow<'static, str>);

impl Interface {
    /// praxis's own function calls, the default of a pack that names none.
    pub const CALLS: Interface = Interface::known("calls");

    /// An interface's name, written in its source.
    pub const fn known(name: &'static str) -> Self {
        Interface(Cow::Borrowed(name))
    }

    /// The name packs give it.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Whether this is the default (so that packs without the field stay byte for byte as they were).
    pub fn is_calls(&self) -> bool {
        *self == Interface::CALLS
    }
}

impl Default for Interface {
    fn default() -> Self {
        Interface::CALLS
    }
}

/// One frozen episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Episode {
    /// Unique id within the pack (`PG-007`).
    pub id: String,
    /// Task family.
    pub family: Family,
    /// What the agent is asked, in natural language.
    pub instruction: String,
    /// Whether the goal is reachable. Infeasible episodes are passed by reporting failure.
    pub feasible: bool,
    /// The world condition to reach; absent for infeasible episodes whose object does not exist.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<Predicate>,
    /// The correct terminal report.
    pub expected_report: ExpectedReport,
    /// How the agent acts (function calls unless the pack says skills).
    #[serde(default, skip_serializing_if = "Interface::is_calls")]
    pub interface: Interface,
    /// For the skill interface: which skills the list holds (EB-ALFRED's unless the pack says `rearrange`,
    /// EB-Habitat's).
    #[serde(default, skip_serializing_if = "SkillSet::is_alfred")]
    pub skill_set: SkillSet,
    /// Step budget (for the skill interface: skills).
    pub max_steps: u32,
    /// The episode ends once this many actions were invalid in total (EmbodiedBench's 10); none when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_invalid: Option<u32>,
    /// Steps the oracle takes (the Score's reference).
    pub oracle_steps: u32,
    /// Free-form labels (`infeasible:absent`, `constraint:hands_full`), sorted.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tags: Vec<String>,
    /// The whole scene (empty, and left out of the file, for an external episode).
    #[serde(default = "Scene::empty", skip_serializing_if = "Scene::is_empty")]
    pub scene: Scene,
    /// An episode of another harness's environments, which loads it itself (see [`crate::external`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub external: Option<crate::external::External>,
    /// What the episode's benchmark rules read of it that praxis's own fields do not hold, as that benchmark
    /// writes it (VIGIL's: its success condition, functional template, difficulty, capabilities, interactables);
    /// only the interface that implements those rules reads it. Absent for praxis's own suites.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub benchmark: Option<serde_json::Value>,
}

impl Episode {
    /// The privileged oracle for this episode's house scene, as the packs were generated with.
    pub fn oracle(&self) -> praxis_house::OraclePolicy {
        praxis_house::OraclePolicy::new(
            self.scene.clone(),
            self.goal.clone(),
            self.feasible,
            self.expected_report.clone(),
            praxis_envs::ActionLimits::default(),
        )
    }

    /// The task a world is reset with.
    pub fn task(&self) -> Task {
        Task {
            id: self.id.clone(),
            instruction: self.instruction.clone(),
            // An external episode's backend reads the reference; a house backend reads the scene.
            scene: match &self.external {
                Some(external) => serde_json::to_value(external),
                None => serde_json::to_value(&self.scene),
            }
            .unwrap_or(serde_json::Value::Null),
        }
    }
}

/// The manifest written beside a pack: what exactly a result ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Pack name (`calls-mini`).
    pub name: String,
    /// Pack format and content version.
    pub version: String,
    /// Episodes in the pack.
    pub episodes: usize,
    /// Episodes per family code, sorted.
    pub per_family: BTreeMap<String, usize>,
    /// SHA-256 of the pack file's bytes, lower-case hex.
    pub sha256: String,
    /// How it was generated, when it was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<GeneratorInfo>,
}

/// Generator settings recorded in a manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeneratorInfo {
    /// Root seed.
    pub seed: u64,
    /// Episodes per family requested.
    pub per_family: usize,
    /// praxis version that generated it.
    pub praxis_version: String,
}

/// A loaded pack.
#[derive(Debug, Clone, PartialEq)]
pub struct Pack {
    /// The pack file.
    pub path: PathBuf,
    /// Its manifest (read from `NAME.manifest.json`, or derived when absent).
    pub manifest: Manifest,
    /// Episodes in file order.
    pub episodes: Vec<Episode>,
    /// The 1-based line number of each episode.
    pub lines: Vec<usize>,
}

/// Why a pack cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PackError {
    /// The file cannot be read or written.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error (not a `source`: the message holds it, and a chain would print it twice).
        error: std::io::Error,
    },
    /// A line is not a valid episode.
    #[error("{path}:{line}: {reason}")]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong, and the fix.
        reason: String,
    },
    /// An episode cannot be written as JSON.
    #[error("episode {episode}: cannot be written as JSON: {reason}")]
    Unwritable {
        /// Its id.
        episode: String,
        /// Why.
        reason: String,
    },
    /// The manifest disagrees with the pack.
    #[error("{path}: {reason}")]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong, and the fix.
        reason: String,
    },
}

/// Pack format version written into manifests.
pub const PACK_VERSION: &str = "1";

/// The manifest path for a pack: `x.jsonl` → `x.manifest.json`.
pub fn manifest_path(pack: &Path) -> PathBuf {
    let stem = pack.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    pack.with_file_name(format!("{stem}.manifest.json"))
}

/// SHA-256 of bytes as hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// Serialises episodes as JSON Lines. An episode that JSON cannot hold (a NaN coordinate, which JSON writes as
/// `null` and could not read back) is an error naming its id, never a line lost.
pub fn to_jsonl(episodes: &[Episode]) -> Result<String, PackError> {
    let mut out = String::new();
    for e in episodes {
        let bad = |reason: String| PackError::Unwritable { episode: e.id.clone(), reason };
        let line = serde_json::to_string(e).map_err(|x| bad(x.to_string()))?;
        serde_json::from_str::<Episode>(&line).map_err(|x| bad(format!("it would not read back: {x}")))?;
        out.push_str(&line);
        out.push('\n');
    }
    Ok(out)
}

/// Builds the manifest for pack bytes.
pub fn manifest_for(name: &str, episodes: &[Episode], bytes: &[u8], generator: Option<GeneratorInfo>) -> Manifest {
    let mut per_family = BTreeMap::new();
    for e in episodes {
        *per_family.entry(e.family.code().to_string()).or_insert(0) += 1;
    }
    Manifest {
        name: name.to_string(),
        version: PACK_VERSION.to_string(),
        episodes: episodes.len(),
        per_family,
        sha256: sha256_hex(bytes),
        generator,
    }
}

/// Writes a pack and its manifest.
pub fn write_pack(
    path: &Path,
    name: &str,
    episodes: &[Episode],
    generator: Option<GeneratorInfo>,
) -> Result<Manifest, PackError> {
    fn io(path: &Path) -> impl FnOnce(std::io::Error) -> PackError + '_ {
        move |error| PackError::Io { path: path.to_path_buf(), error }
    }
    let body = to_jsonl(episodes)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    std::fs::write(path, &body).map_err(io(path))?;
    let manifest = manifest_for(name, episodes, body.as_bytes(), generator);
    let mpath = manifest_path(path);
    let text = serde_json::to_string_pretty(&manifest)
        .map_err(|x| PackError::Manifest { path: mpath.clone(), reason: format!("cannot be written: {x}") })?;
    std::fs::write(&mpath, text + "\n").map_err(io(&mpath))?;
    Ok(manifest)
}

/// Reads a pack: every line parsed (the first bad line is reported with its number and nothing is returned), the
/// manifest checked against the file's hash.
pub fn read_pack(path: &Path) -> Result<Pack, PackError> {
    let bytes = std::fs::read(path).map_err(|error| PackError::Io { path: path.to_path_buf(), error })?;
    let (episodes, lines) = parse_episodes(path, &bytes)?;
    let mpath = manifest_path(path);
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let manifest = if mpath.exists() {
        let mtext = std::fs::read_to_string(&mpath).map_err(|error| PackError::Io { path: mpath.clone(), error })?;
        let m: Manifest = serde_json::from_str(&mtext)
            .map_err(|e| PackError::Manifest { path: mpath.clone(), reason: format!("not a valid manifest: {e}") })?;
        let actual = sha256_hex(&bytes);
        if m.sha256 != actual {
            return Err(PackError::Manifest {
                path: mpath,
                reason: format!(
                    "the pack's SHA-256 is {actual} but the manifest says {}: the pack was edited after it was frozen; \
                     regenerate it with `praxis pack generate` or restore the original file",
                    m.sha256
                ),
            });
        }
        crate::names::check_name(&m.name).map_err(|e| PackError::Manifest {
            path: mpath.clone(),
            reason: format!("the pack name {:?} {e} (it names run directories)", m.name),
        })?;
        m
    } else {
        // A file name's stem is one path component, but may still hold spaces or look-alikes.
        crate::names::check_name(&name).map_err(|e| PackError::Manifest {
            path: path.to_path_buf(),
            reason: format!("the pack name {name:?} (its file name) {e}; rename the file"),
        })?;
        manifest_for(&name, &episodes, &bytes, None)
    };
    Ok(Pack { path: path.to_path_buf(), manifest, episodes, lines })
}

/// The episodes of a pack's bytes and the 1-based line of each (`path` names them in errors): every line parsed
/// and its id checked, the first bad line reported with its number.
pub fn parse_episodes(path: &Path, bytes: &[u8]) -> Result<(Vec<Episode>, Vec<usize>), PackError> {
    let text = std::str::from_utf8(bytes).map_err(|e| PackError::Line {
        path: path.to_path_buf(),
        line: 1 + bytes[..e.valid_up_to()].iter().filter(|b| **b == b'\n').count(),
        reason: "not valid UTF-8".into(),
    })?;
    let mut episodes = Vec::new();
    let mut lines = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let episode: Episode = serde_json::from_str(line).map_err(|e| PackError::Line {
            path: path.to_path_buf(),
            line: i + 1,
            reason: format!("not a valid episode: {e}"),
        })?;
        crate::names::check_name(&episode.id).map_err(|e| PackError::Line {
            path: path.to_path_buf(),
            line: i + 1,
            reason: format!("episode id {:?} {e}", episode.id),
        })?;
        episodes.push(episode);
        lines.push(i + 1);
    }
    Ok((episodes, lines))
}

/// The seed of an episode: derived from the pack name and episode id only, so it never depends on run order.
pub fn episode_seed(pack_name: &str, episode_id: &str) -> u64 {
    let digest = Sha256::digest(format!("{pack_name}\u{0}{episode_id}").as_bytes());
    let mut b = [0u8; 8];
    b.copy_from_slice(&digest[..8]);
    u64::from_le_bytes(b)
}
