//! Shards: a run's episodes dealt to N workers of a cluster engine (Slurm arrays, Kubernetes Indexed Jobs, Ray
//! tasks), each of which runs `praxis run --shard I/N` and writes only its own files; `praxis merge` joins them.
//!
//! Assignment is by content, not position: episodes are ranked by the SHA-256 of their JSON (ties by id) and
//! dealt round-robin, so shard sizes differ by at most one, families mix, and reordering the pack's lines changes
//! nothing.

use sha2::{Digest, Sha256};

use crate::pack::Episode;

/// Shard `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// 0-based.
    pub index: u32,
    /// How many shards the run has (part of its identity: runs with other counts do not merge).
    pub count: u32,
}

/// Why a shard could not be told.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// Not `I/N` with 0 ≤ I < N.
    #[error("{text:?} is not a shard: write I/N with 0 <= I < N, e.g. 0/4")]
    Syntax {
        /// What was given.
        text: String,
    },
    /// `auto`, but no engine's variables are set.
    #[error(
        "no shard in the environment: set PRAXIS_SHARD=I/N, or run as a Kubernetes Indexed Job (JOB_COMPLETION_INDEX \
         with PRAXIS_NUM_SHARDS) or a Slurm array (SLURM_ARRAY_TASK_ID with SLURM_ARRAY_TASK_COUNT)"
    )]
    NotInEnvironment,
    /// A variable holds something else than a number.
    #[error("{name}={value:?} is not a number")]
    NotANumber {
        /// The variable.
        name: &'static str,
        /// Its value.
        value: String,
    },
    /// A Slurm array that does not number its tasks 0, 1, 2, ...
    #[error(
        "the Slurm array runs tasks {min} to {max} by {step}: without PRAXIS_NUM_SHARDS, praxis needs --array=0-{last} \
         (step 1, from 0) so that task ids are shard indices; to run some shards of a run again (--array=1,3), export \
         PRAXIS_NUM_SHARDS=N, the run's shard count"
    )]
    SlurmArray {
        /// SLURM_ARRAY_TASK_MIN.
        min: u64,
        /// SLURM_ARRAY_TASK_MAX.
        max: u64,
        /// SLURM_ARRAY_TASK_STEP.
        step: u64,
        /// The last index such an array would have.
        last: u64,
    },
}

impl Shard {
    /// Parses `I/N`.
    pub fn parse(text: &str) -> Result<Shard, ShardError> {
        let bad = || ShardError::Syntax { text: text.to_string() };
        let (i, n) = text.trim().split_once('/').ok_or_else(bad)?;
        let (index, count) = (i.trim().parse::<u32>().map_err(|_| bad())?, n.trim().parse::<u32>().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The shard the engine gave this process, read from `var` (the environment, in use): `PRAXIS_SHARD=I/N`;
    /// Kubernetes' `JOB_COMPLETION_INDEX` with `PRAXIS_NUM_SHARDS`; Slurm's `SLURM_ARRAY_TASK_ID` with
    /// `PRAXIS_NUM_SHARDS` (so that `--array=1,3` runs shards 1 and 3 again), else with `SLURM_ARRAY_TASK_COUNT`,
    /// refusing arrays that do not start at 0 with step 1. None set is an error, never a silent full run.
    pub fn from_env(var: impl Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
        let number = |name: &'static str| -> Result<Option<u64>, ShardError> {
            match var(name) {
                None => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| ShardError::NotANumber { name, value: v }),
            }
        };
        if let Some(text) = var("PRAXIS_SHARD") {
            return Shard::parse(&text);
        }
        if let (Some(i), Some(n)) = (number("JOB_COMPLETION_INDEX")?, number("PRAXIS_NUM_SHARDS")?) {
            return Shard::parse(&format!("{i}/{n}"));
        }
        if let (Some(i), Some(n)) = (number("SLURM_ARRAY_TASK_ID")?, number("PRAXIS_NUM_SHARDS")?) {
            return Shard::parse(&format!("{i}/{n}"));
        }
        if let (Some(i), Some(n)) = (number("SLURM_ARRAY_TASK_ID")?, number("SLURM_ARRAY_TASK_COUNT")?) {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = number("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
            let max = number("SLURM_ARRAY_TASK_MAX")?.unwrap_or(n.saturating_sub(1));
            if min != 0 || step != 1 {
                return Err(ShardError::SlurmArray { min, max, step, last: n.saturating_sub(1) });
            }
            return Shard::parse(&format!("{i}/{n}"));
        }
        Err(ShardError::NotInEnvironment)
    }

    /// The shard's folder name under a run's `shards/`: `I-of-N`.
    pub fn dir_name(&self) -> String {
        format!("{}-of-{}", self.index, self.count)
    }

    /// Reads a folder name written by [`Shard::dir_name`].
    pub fn from_dir_name(name: &str) -> Option<Shard> {
        let (i, n) = name.split_once("-of-")?;
        Shard::parse(&format!("{i}/{n}")).ok()
    }

    /// This shard's episodes, in the order given.
    pub fn select<'a>(&self, episodes: &'a [Episode]) -> Vec<&'a Episode> {
        partition(episodes, self.count).swap_remove(self.index as usize)
    }
}

/// Every shard's episodes for `count` shards (index `i` holds shard `i`'s), each in the order given: ranked by
/// content hash, dealt round-robin.
pub fn partition(episodes: &[Episode], count: u32) -> Vec<Vec<&Episode>> {
    let count = count.max(1) as usize;
    let mut ranked: Vec<([u8; 32], &str, usize)> =
        episodes.iter().enumerate().map(|(i, e)| (content_hash(e), e.id.as_str(), i)).collect();
    ranked.sort_unstable();
    let mut shards: Vec<Vec<usize>> = vec![Vec::new(); count];
    for (rank, (_, _, i)) in ranked.iter().enumerate() {
        shards[rank % count].push(*i);
    }
    shards
        .into_iter()
        .map(|mut s| {
            s.sort_unstable();
            s.into_iter().map(|i| &episodes[i]).collect()
        })
        .collect()
}

/// SHA-256 of an episode's JSON: its content, whatever line it is on.
fn content_hash(e: &Episode) -> [u8; 32] {
    let json = serde_json::to_vec(e).unwrap_or_else(|_| e.id.as_bytes().to_vec());
    Sha256::digest(&json).into()
}

/// `0,2-4,7`: the indices as `sbatch --array=` takes them.
pub fn array_spec(indices: &[u32]) -> String {
    let mut sorted = indices.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    let mut parts = Vec::new();
    let mut i = 0;
    while i < sorted.len() {
        let start = sorted[i];
        let mut end = start;
        while i + 1 < sorted.len() && sorted[i + 1] == end + 1 {
            i += 1;
            end = sorted[i];
        }
        parts.push(if end == start { start.to_string() } else { format!("{start}-{end}") });
        i += 1;
    }
    parts.join(",")
}

/// Who this attempt of a shard is, from the engine: Slurm's job and restart count, the Kubernetes pod, a Ray
/// driver's `PRAXIS_ATTEMPT`, else host, process and start time. `PRAXIS_ATTEMPT` always wins. The result is a safe
/// file name ([`crate::names::check_name`]).
pub fn attempt_id(var: impl Fn(&str) -> Option<String>) -> String {
    let raw = if let Some(a) = var("PRAXIS_ATTEMPT") {
        a
    } else if let Some(job) = var("SLURM_JOB_ID") {
        format!("slurm-{job}-r{}", var("SLURM_RESTART_COUNT").unwrap_or_else(|| "0".into()))
    } else if let (Some(_), Some(pod)) = (var("JOB_COMPLETION_INDEX"), var("HOSTNAME")) {
        format!("k8s-{pod}")
    } else {
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        format!("{}-{}-{nanos}", var("HOSTNAME").unwrap_or_else(|| "host".into()), std::process::id())
    };
    crate::names::to_name(&raw, "attempt")
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| pairs.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
    }

    #[test]
    fn the_environment_is_read_in_order_and_none_is_an_error() {
        let s = |i, n| Shard { index: i, count: n };
        assert_eq!(Shard::from_env(env(&[("PRAXIS_SHARD", "1/3"), ("SLURM_ARRAY_TASK_ID", "0")])), Ok(s(1, 3)));
        assert_eq!(Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "2"), ("PRAXIS_NUM_SHARDS", "5")])), Ok(s(2, 5)));
        let slurm = [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_ARRAY_TASK_MIN", "0")];
        assert_eq!(Shard::from_env(env(&slurm)), Ok(s(3, 4)));
        let stepped = [("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_ARRAY_TASK_STEP", "2")];
        assert!(matches!(Shard::from_env(env(&stepped)), Err(ShardError::SlurmArray { .. })));
        let from_one = [("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_ARRAY_TASK_MIN", "1")];
        assert!(matches!(Shard::from_env(env(&from_one)), Err(ShardError::SlurmArray { .. })));
        let again = [("SLURM_ARRAY_TASK_ID", "1"), ("SLURM_ARRAY_TASK_COUNT", "1"), ("SLURM_ARRAY_TASK_MIN", "1")];
        assert!(matches!(Shard::from_env(env(&again)), Err(ShardError::SlurmArray { .. })));
        let with_count = [again[0], again[1], again[2], ("PRAXIS_NUM_SHARDS", "4")];
        assert_eq!(Shard::from_env(env(&with_count)), Ok(s(1, 4)), "a resubmitted subset names the count");
        assert_eq!(Shard::from_env(env(&[])), Err(ShardError::NotInEnvironment));
        assert!(Shard::from_env(env(&[("PRAXIS_SHARD", "4/4")])).is_err());
        assert!(Shard::parse("0/0").is_err() && Shard::parse("a/b").is_err() && Shard::parse("1").is_err());
    }

    #[test]
    fn array_specs_are_ranges() {
        assert_eq!(array_spec(&[3, 0, 1, 2, 7, 9, 10]), "0-3,7,9-10");
        assert_eq!(array_spec(&[5]), "5");
    }

    #[test]
    fn attempt_ids_are_safe_names() {
        let id = attempt_id(env(&[("SLURM_JOB_ID", "123_4"), ("SLURM_RESTART_COUNT", "2")]));
        assert_eq!(id, "slurm-123_4-r2");
        assert!(crate::names::check_name(&attempt_id(env(&[("PRAXIS_ATTEMPT", "../x y")]))).is_ok());
    }
}
