//! Sharded runs on a shared file system: each shard writes only under `RUN_DIR/shards/I-of-N/`, each attempt of
//! a shard only under its own `attempts/ATTEMPT/` (a whole run directory), and a shard is complete once its
//! marker `complete.json` exists, created last and never overwritten. [`merge`] joins the shards into `RUN_DIR`.
//!
//! A restarted shard resumes: the episodes earlier attempts finished without an error are not run again, so
//! resubmitting a whole array costs nothing for the shards that are done, and two attempts of one shard (a
//! requeue racing its original) never write the same file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use praxis_episodes::shard::{Shard, array_spec};

use crate::results::EpisodeResult;
use crate::run_dir::{RunDirError, RunManifest, UsageRow, read_results, write_manifest, write_rows};

/// Where one shard of a run writes.
#[derive(Debug, Clone)]
pub struct ShardDir {
    /// The run directory all shards share.
    pub root: PathBuf,
    /// Which shard.
    pub shard: Shard,
}

/// The marker a complete shard leaves.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Completion {
    /// The shard.
    pub shard: Shard,
    /// The attempt that completed it.
    pub attempt: String,
    /// Episodes of the shard.
    pub episodes: usize,
}

/// Why a sharded run or a merge cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum ShardsError {
    /// Reading or writing a shard's files.
    #[error(transparent)]
    Dir(#[from] RunDirError),
    /// A shard's files disagree with this run (another pack, other settings, another shard count).
    #[error("{path}: {why}", path = path.display())]
    Mismatch {
        /// The shard or attempt directory.
        path: PathBuf,
        /// What differs.
        why: String,
    },
    /// Shards have not completed.
    #[error(
        "{} of {count} shards are not complete: {} (sbatch --array={} with PRAXIS_NUM_SHARDS={count}); their \
         episodes: {}",
        missing.len(),
        missing.iter().map(|i| format!("{i}-of-{count}")).collect::<Vec<_>>().join(", "),
        array_spec(missing),
        if episodes.is_empty() { "unknown (no attempt of them has started)".to_string() } else { episodes.join(" ") }
    )]
    Incomplete {
        /// The shard count.
        count: u32,
        /// Missing shard indices.
        missing: Vec<u32>,
        /// Episode ids of the missing shards that are known (from their attempts' manifests).
        episodes: Vec<String>,
    },
    /// No shard at all.
    #[error("{} has no shards/ to merge", path.display())]
    NoShards {
        /// The run directory.
        path: PathBuf,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ShardsError + '_ {
    move |source| ShardsError::Dir(RunDirError::Io { path: path.to_path_buf(), source })
}

impl ShardDir {
    /// `RUN_DIR/shards/I-of-N`.
    pub fn dir(&self) -> PathBuf {
        self.root.join("shards").join(self.shard.dir_name())
    }

    /// An attempt's run directory.
    pub fn attempt_dir(&self, attempt: &str) -> PathBuf {
        self.dir().join("attempts").join(attempt)
    }

    fn marker(&self) -> PathBuf {
        self.dir().join("complete.json")
    }

    /// The completion marker, if the shard is complete.
    pub fn completion(&self) -> Result<Option<Completion>, ShardsError> {
        let path = self.marker();
        if !path.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| ShardsError::Mismatch { path, why: format!("not a completion marker: {e}") })
    }

    /// What earlier attempts finished without an error, after checking each was made with `manifest`'s settings
    /// (all but the attempt's own name and the configuration).
    pub fn earlier(&self, manifest: &RunManifest) -> Result<BTreeMap<String, EpisodeResult>, ShardsError> {
        let mut done = BTreeMap::new();
        for (dir, theirs) in attempts(&self.dir())? {
            let differing = theirs.differences(manifest);
            if !differing.is_empty() {
                return Err(ShardsError::Mismatch {
                    path: dir,
                    why: format!("an earlier attempt was made with other settings:\n  {}", differing.join("\n  ")),
                });
            }
            for r in finished_rows(&dir)? {
                if r.error.is_none() {
                    done.entry(r.id.clone()).or_insert(r);
                }
            }
        }
        Ok(done)
    }

    /// Marks the shard complete: the marker is written in the attempt's directory, then linked into place, which
    /// fails rather than replace a marker another attempt made first.
    pub fn complete(&self, attempt: &str, episodes: usize) -> Result<(), ShardsError> {
        let marker = Completion { shard: self.shard, attempt: attempt.to_string(), episodes };
        let tmp = self.attempt_dir(attempt).join("complete.json");
        let text = serde_json::to_string_pretty(&marker)
            .map_err(|e| ShardsError::Mismatch { path: tmp.clone(), why: format!("cannot write the marker: {e}") })?;
        std::fs::write(&tmp, text + "\n").map_err(io(&tmp))?;
        match std::fs::hard_link(&tmp, self.marker()) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(()), // another attempt completed it
            Err(e) => Err(io(&self.marker())(e)),
        }
    }
}

/// Each attempt directory under a shard's `attempts/` with its manifest, sorted by name.
fn attempts(shard_dir: &Path) -> Result<Vec<(PathBuf, RunManifest)>, ShardsError> {
    let dir = shard_dir.join("attempts");
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    let mut names: Vec<PathBuf> =
        std::fs::read_dir(&dir).map_err(io(&dir))?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    names.sort();
    for path in names {
        let mpath = path.join("manifest.json");
        if !mpath.exists() {
            continue; // an attempt killed before its manifest was written has nothing
        }
        let text = std::fs::read_to_string(&mpath).map_err(io(&mpath))?;
        let manifest: RunManifest = serde_json::from_str(&text)
            .map_err(|e| ShardsError::Mismatch { path: mpath.clone(), why: format!("not a run manifest: {e}") })?;
        out.push((path, manifest));
    }
    Ok(out)
}

/// The whole rows of an attempt's results.jsonl (a row being written when the attempt died is left out).
fn finished_rows(dir: &Path) -> Result<Vec<EpisodeResult>, ShardsError> {
    let path = dir.join("results.jsonl");
    if !path.exists() {
        return Ok(Vec::new());
    }
    Ok(read_results(&path)?.0)
}

/// An attempt's usage rows by episode id.
fn usage_rows(dir: &Path) -> Result<BTreeMap<String, UsageRow>, ShardsError> {
    Ok(crate::run_dir::read_usage(dir)?)
}

/// What a merge wrote.
#[derive(Debug)]
pub struct Merged {
    /// The merged manifest (its `shard` empty, its `config` listing the shards and the attempt of each episode).
    pub manifest: RunManifest,
    /// Results in the run's episode order.
    pub results: Vec<EpisodeResult>,
    /// Usage rows, in the same order.
    pub usage: Vec<UsageRow>,
    /// The shard count.
    pub count: u32,
}

/// Joins the shards of `root` into it: checks every shard is of one run (same pack, actor, settings and count)
/// and complete; takes each episode once (a finished row beats an errored one; among finished ones, the first
/// attempt in name order); writes `results.jsonl` and `usage.jsonl` in the run's episode order, `manifest.json`,
/// and links each episode's trace and recordings into `traces/` and `episodes/`. Merging again writes the same
/// bytes. The summaries are the caller's (they are computed from the rows, never from shard summaries).
pub fn merge(root: &Path) -> Result<Merged, ShardsError> {
    let shards_dir = root.join("shards");
    if !shards_dir.is_dir() {
        return Err(ShardsError::NoShards { path: root.to_path_buf() });
    }
    let mut shards: Vec<(Shard, PathBuf)> = Vec::new();
    for e in std::fs::read_dir(&shards_dir).map_err(io(&shards_dir))? {
        let path = e.map_err(io(&shards_dir))?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let shard = Shard::from_dir_name(&name)
            .ok_or_else(|| ShardsError::Mismatch { path: path.clone(), why: "not a shard folder (I-of-N)".into() })?;
        shards.push((shard, path));
    }
    shards.sort();
    let Some(count) = shards.first().map(|(s, _)| s.count) else {
        return Err(ShardsError::NoShards { path: root.to_path_buf() });
    };
    if let Some((other, path)) = shards.iter().find(|(s, _)| s.count != count) {
        return Err(ShardsError::Mismatch {
            path: path.clone(),
            why: format!("a shard of {} beside shards of {count}: one run has one shard count", other.count),
        });
    }
    // Every attempt's manifest, checked against the first one's.
    let mut reference: Option<RunManifest> = None;
    let mut missing = Vec::new();
    let mut missing_episodes = Vec::new();
    let mut candidates: BTreeMap<String, (EpisodeResult, PathBuf)> = BTreeMap::new();
    for index in 0..count {
        let shard = Shard { index, count };
        let here = ShardDir { root: root.to_path_buf(), shard };
        let found = attempts(&here.dir())?;
        for (dir, manifest) in &found {
            let mut identity = manifest.clone();
            identity.shard = None;
            match &reference {
                None => reference = Some(identity),
                Some(r) => {
                    let differing = r.differences(&identity);
                    if !differing.is_empty() {
                        return Err(ShardsError::Mismatch {
                            path: dir.clone(),
                            why: format!("this shard is of another run:\n  {}", differing.join("\n  ")),
                        });
                    }
                }
            }
        }
        if here.completion()?.is_none() {
            missing.push(index);
            if let Some((_, m)) = found.first() {
                missing_episodes.extend(m.shard.as_ref().map(|s| s.episodes.clone()).unwrap_or_default());
            }
            continue;
        }
        for (dir, _) in &found {
            for r in finished_rows(dir)? {
                let better = match candidates.get(&r.id) {
                    None => true,
                    Some((held, _)) => held.error.is_some() && r.error.is_none(),
                };
                if better {
                    candidates.insert(r.id.clone(), (r, dir.clone()));
                }
            }
        }
    }
    if !missing.is_empty() {
        return Err(ShardsError::Incomplete { count, missing, episodes: missing_episodes });
    }
    let Some(mut manifest) = reference else { return Err(ShardsError::NoShards { path: root.to_path_buf() }) };
    let mut results = Vec::new();
    let mut usage = Vec::new();
    let mut sources = BTreeMap::new();
    // Each attempt's usage.jsonl read once, not once per episode.
    let mut usage_by_attempt: BTreeMap<PathBuf, BTreeMap<String, UsageRow>> = BTreeMap::new();
    for id in &manifest.episodes {
        let Some((row, dir)) = candidates.get(id) else {
            return Err(ShardsError::Mismatch {
                path: root.to_path_buf(),
                why: format!("episode {id} is in no complete shard's results"),
            });
        };
        results.push(row.clone());
        if !usage_by_attempt.contains_key(dir) {
            usage_by_attempt.insert(dir.clone(), usage_rows(dir)?);
        }
        if let Some(u) = usage_by_attempt.get(dir).and_then(|rows| rows.get(id)) {
            usage.push(u.clone());
        }
        link_files(root, dir, id)?;
        sources.insert(id.clone(), dir.strip_prefix(root).unwrap_or(dir).display().to_string());
    }
    manifest.attempt = None;
    manifest.config = serde_json::json!({ "merged": { "shards": count, "episode_sources": sources } });
    write_rows(&root.join("results.jsonl"), results.iter(), "a results row")?;
    write_rows(&root.join("usage.jsonl"), usage.iter(), "a usage row")?;
    write_manifest(&root.join("manifest.json"), &manifest)?;
    Ok(Merged { manifest, results, usage, count })
}

/// Links (or, across file systems, copies) an episode's trace and recordings from an attempt into the run.
fn link_files(root: &Path, from: &Path, id: &str) -> Result<(), ShardsError> {
    for (sub, ext) in [("traces", "jsonl"), ("episodes", "mcap"), ("episodes", "rrd")] {
        let src = praxis_episodes::file_in(&from.join(sub), id, ext).map_err(|why| ShardsError::Mismatch {
            path: from.to_path_buf(),
            why: format!("episode id {id:?} {why}"),
        })?;
        if !src.exists() {
            continue;
        }
        let dir = root.join(sub);
        std::fs::create_dir_all(&dir).map_err(io(&dir))?;
        let dst = dir.join(src.file_name().unwrap_or_default());
        if dst.exists() {
            std::fs::remove_file(&dst).map_err(io(&dst))?;
        }
        if std::fs::hard_link(&src, &dst).is_err() {
            std::fs::copy(&src, &dst).map_err(io(&dst))?;
        }
    }
    Ok(())
}
