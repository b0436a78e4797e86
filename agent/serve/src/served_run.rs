//! A served run's directory: the same files as `praxis run`'s (manifest, results, usage, traces, recordings), one
//! row per play, written as each play ends, so `praxis summary`, `rescore` and `replay` read it as they read a run.
//!
//! Trainers play an episode many times; each play is a row of its own. The first play of an episode keeps the
//! episode's id, later ones are `ID.play2`, `ID.play3`, ... (the row's, the trace's and the recording file's
//! name; the recording's header and the env keep the episode's own id).
//! A play the client left unfinished (it reset, closed, went idle, or the server stopped) is written errored with
//! the reason, so nothing played is lost and nothing unfinished is scored.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use praxis_agent::episode_loop::FinishedEpisode;
use praxis_agent::results::EpisodeResult;
use praxis_agent::run_dir::{Reuse, RunDir, RunDirError, RunManifest, UsageRow};

/// The run directory of one `praxis serve`.
pub struct ServedRun {
    dir: PathBuf,
    run_dir: RunDir,
    /// Plays started per episode id.
    plays: BTreeMap<String, u32>,
    /// Each play's id with its order key (the episode's place in the pack, the play's number).
    order: Vec<((usize, u32), String)>,
}

impl ServedRun {
    /// Makes the run directory `dir` (refused when it already holds a run, as `praxis run` refuses one).
    pub fn create(dir: &Path, manifest: &RunManifest) -> Result<Self, RunDirError> {
        let reuse = Reuse { resume: false, retry_errored: false, foreign_dir: false };
        let (run_dir, _) = RunDir::open(dir, manifest, reuse)?;
        Ok(Self { dir: dir.to_path_buf(), run_dir, plays: BTreeMap::new(), order: Vec::new() })
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// A new play of episode `id`, the `index`-th of the pack: its id.
    pub fn start_play(&mut self, id: &str, index: usize) -> String {
        let n = self.plays.entry(id.to_string()).or_insert(0);
        *n += 1;
        let play = if *n == 1 { id.to_string() } else { format!("{id}.play{n}") };
        self.order.push(((index, *n), play.clone()));
        play
    }

    /// Writes a finished play (its row, usage and trace).
    pub fn write(&mut self, finished: &FinishedEpisode) -> Result<(), RunDirError> {
        let usage = UsageRow::of(&finished.result.id, &finished.trace);
        self.run_dir.write_episode(&finished.result, &usage, &finished.trace)
    }

    /// Rewrites the rows in pack order, each episode's plays in order; returns them.
    pub fn finalise(&mut self) -> Result<Vec<EpisodeResult>, RunDirError> {
        self.order.sort();
        let ids: Vec<String> = self.order.iter().map(|(_, id)| id.clone()).collect();
        Ok(self.run_dir.finalise(&ids)?.0)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use praxis_agent::actor::ActorManifest;

    #[test]
    fn replays_get_ids_of_their_own_and_rows_come_back_in_pack_order() {
        let dir = tempfile::tempdir().unwrap();
        let manifest = RunManifest {
            praxis_version: "test".into(),
            git_revision: None,
            pack: "p".into(),
            pack_sha256: "0".into(),
            env: "house".into(),
            actor: ActorManifest::Policy { policy: "served".into() },
            jpeg_encoder: "x".into(),
            config: serde_json::Value::Null,
            episodes: vec!["A".into(), "B".into()],
            shard: None,
            attempt: None,
            fingerprint: Default::default(),
        };
        let mut run = ServedRun::create(&dir.path().join("run"), &manifest).unwrap();
        assert_eq!(run.start_play("B", 1), "B");
        assert_eq!(run.start_play("A", 0), "A");
        assert_eq!(run.start_play("B", 1), "B.play2");
        assert_eq!(run.start_play("B", 1), "B.play3");
        assert!(ServedRun::create(&dir.path().join("run"), &manifest).is_err(), "an existing run is not reused");
        run.order.sort();
        let order: Vec<&str> = run.order.iter().map(|(_, id)| id.as_str()).collect();
        assert_eq!(order, ["A", "B", "B.play2", "B.play3"]);
    }
}
