//! The runner: many episodes of one actor (a model or a policy) in flight, results written as each finishes.
//!
//! Up to `concurrency` episodes run at once, each with its own world; simulator work goes to the env threads
//! (see [`crate::env_threads`]), so the async threads only wait on HTTP. The runner draws nothing: it tells a
//! [`RunWatcher`] how the run stands as each episode finishes, and the CLI presents that. Each episode's seed comes from the pack
//! name and episode id alone, so results do not depend on concurrency or order. A fatal model error stops the
//! run at once; everything finished so far is already on disk and a resumed run continues from there.
//!
//! Two checks keep an outage from being scored as a run: before any episode starts, the actor is checked (a model
//! server is asked whether it answers, [`Actor::check`]) and one env is made; and once `stop_after_errored`
//! episodes in a row end errored (a server that went down mid-run fails every episode the same way after its
//! retries), the run stops. The errored rows are kept, episodes still in flight are not written, and a retry of
//! the errored episodes continues (or, with `wait_for_server_secs`, the same invocation waits for the server and
//! continues that way itself).

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use praxis_envs::EnvFactory;
use praxis_episodes::{Episode, episode_seed};
use tokio::sync::Semaphore;
use tokio::task::JoinSet;

use crate::actor::Actor;
use crate::client::ModelError;
use crate::env_pool::{EnvPool, EnvStartError};
use crate::env_threads::EnvCalls;
use crate::episode_loop::{FinishedEpisode, Recorder, run_episode};
use crate::results::EpisodeResult;
use crate::run_dir::{Reuse, RunDir, RunDirError, RunManifest, UsageRow};
use praxis_episodes::record::RecordMode;

/// How a run goes.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Episodes in flight at once.
    pub concurrency: usize,
    /// Continue an existing run directory.
    pub resume: bool,
    /// Re-run only the errored episodes of an existing run.
    pub retry_errored: bool,
    /// Write a new run into an existing directory that is not a praxis run (refused otherwise).
    pub foreign_dir: bool,
    /// Told of the run's progress as each episode finishes (`None`: nobody watches).
    pub watcher: Option<Watcher>,
    /// What to record of each episode under `episodes/` in the run directory.
    pub record: RecordMode,
    /// The backend episodes run on (envs are made as needed and reused across episodes).
    pub env: EnvFactory,
    /// Frames in recordings: as the model saw them (`None`), or downscaled and re-encoded.
    pub log_frames: Option<crate::episode_loop::LogFrames>,
    /// Stop the run once this many episodes in a row have ended errored; 0 never stops.
    pub stop_after_errored: u32,
    /// When such a streak comes with a server that does not answer, wait for it to answer again, then re-run the
    /// errored episodes and go on, waiting this long in all; 0 stops at once.
    pub wait_for_server_secs: u64,
    /// Threads that run env calls (see [`crate::env_threads`]); unused for envs with threads of their own.
    pub env_threads: usize,
    /// The most envs alive at once (`None`: as many as episodes in flight). Episodes beyond it wait for a free env,
    /// so a model's concurrency cannot start more simulator processes than the machine holds.
    pub env_pool: Option<usize>,
    /// Stop once the run's model calls (those already in the directory included) have used this many tokens.
    pub max_total_tokens: Option<u64>,
}

/// Whoever watches a run (a progress bar, a log): told as it goes, from the runner's task. It only presents:
/// nothing it does changes the run.
pub trait RunWatcher: Send + Sync {
    /// A pass over the episodes starts.
    fn started(&self, progress: &RunProgress);
    /// An episode finished (and is written).
    fn finished(&self, progress: &RunProgress);
    /// The pass ended.
    fn ended(&self);
}

/// A shared [`RunWatcher`].
#[derive(Clone)]
pub struct Watcher(pub Arc<dyn RunWatcher>);

impl std::fmt::Debug for Watcher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Watcher")
    }
}

/// Where a pass over a run's episodes stands.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunProgress {
    /// Episodes of the run.
    pub total: usize,
    /// Episodes finished, those done before this pass included.
    pub done: usize,
    /// Episodes done before this pass.
    pub skipped: usize,
    /// Episodes of this pass that ended errored.
    pub errored: usize,
    /// World completions and feasible episodes rated, in this pass.
    pub w: (usize, usize),
    /// Benchmark successes and episodes rated (not errored), in this pass.
    pub b: (usize, usize),
    /// Steps taken in this pass.
    pub steps: u64,
    /// Seconds since the pass started.
    pub elapsed_secs: f64,
}

/// [`RunOptions::stop_after_errored`]'s default: more than a few unlucky episodes, fewer than a pack's worth.
pub const STOP_AFTER_ERRORED: u32 = 8;

impl RunOptions {
    /// One episode at a time on `env`: a fresh run, no watcher, nothing recorded, frames logged as sent,
    /// stopping after [`STOP_AFTER_ERRORED`] errored episodes in a row without waiting for the server.
    pub fn new(env: EnvFactory) -> Self {
        Self {
            concurrency: 1,
            resume: false,
            retry_errored: false,
            foreign_dir: false,
            watcher: None,
            record: RecordMode::None,
            env,
            log_frames: None,
            stop_after_errored: STOP_AFTER_ERRORED,
            max_total_tokens: None,
            env_threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            wait_for_server_secs: 0,
            env_pool: None,
        }
    }
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// An episode names an interface praxis has none of (checked before any episode runs).
    #[error(transparent)]
    Interface(#[from] crate::interface::EpisodeInterfaceError),
    /// The run directory cannot be used.
    #[error(transparent)]
    Dir(#[from] RunDirError),
    /// The backend could not start (checked once, before any episode runs).
    #[error(transparent)]
    Env(#[from] EnvStartError),
    /// The model server did not pass the check made before any episode started.
    #[error("{0}\nno episode was started")]
    Server(ModelError),
    /// The run's model calls have used the tokens it may use.
    #[error(
        "the run's model calls have used {spent} tokens, at or past its cap of {cap}\n{done} finished episode(s) \
         are saved in {dir}; the episodes in flight were stopped and are not written"
    )]
    TokenCap {
        /// Tokens used (prompt and completion, every episode in the directory).
        spent: u64,
        /// The cap.
        cap: u64,
        /// Episodes finished in this pass.
        done: usize,
        /// The run directory.
        dir: String,
    },
    /// Episodes kept ending errored: the server (or the backend) has stopped working.
    #[error(
        "{in_a_row} episodes in a row ended errored; the last: {last}\n{done} finished episode(s) are saved in \
         {dir}, {errored} of them errored; once the cause is fixed, run the errored episodes again"
    )]
    ErroredInARow {
        /// The streak that stopped the run.
        in_a_row: u32,
        /// The last episode's error.
        last: String,
        /// Episodes finished, errored ones included.
        done: usize,
        /// Errored episodes among them.
        errored: usize,
        /// The run directory.
        dir: String,
    },
    /// The model server refused in a way retries cannot fix.
    #[error("{error}\n{done} finished episode(s) are saved in {dir}; fix the problem, then resume the run")]
    Fatal {
        /// The server's refusal.
        error: ModelError,
        /// Episodes finished.
        done: usize,
        /// The run directory.
        dir: String,
    },
}

/// A finished run.
#[derive(Debug)]
pub struct RunReport {
    /// Results in pack order.
    pub results: Vec<EpisodeResult>,
    /// Usage in pack order.
    pub usage: Vec<UsageRow>,
    /// Episodes skipped because they were already done.
    pub skipped: usize,
    /// Wall time of this invocation, seconds.
    pub wall_secs: f64,
    /// Steps taken in this invocation.
    pub steps: u64,
}

/// Runs `episodes` with `actor` on `options.env`, writing into `dir`.
///
/// With `wait_for_server_secs`, an outage is waited out: when episodes stop on a streak of errors and the server
/// does not answer [`Actor::check`], the server is asked again every few seconds; once it answers, the run
/// continues as a retry of the errored episodes would (they run again, then the rest). A streak while the server
/// answers is not an outage the check can see, and stops the run as without waiting.
pub async fn run_pack<A: Actor>(
    actor: Arc<A>,
    pack_name: &str,
    episodes: &[Episode],
    manifest: &RunManifest,
    dir: &Path,
    options: &RunOptions,
) -> Result<RunReport, RunError> {
    let started = Instant::now();
    crate::interface::check(episodes)?;
    // Envs are pooled across episodes and rounds: a Python backend's env is a thread with a renderer, worth
    // reusing. One is made up front, and the server checked, before the run directory is: a backend that cannot
    // start or a server that does not answer stops the run with no episode marked errored and nothing on disk, so
    // the same command works once the cause is fixed.
    let pool = Arc::new(EnvPool::new(options.env.clone()));
    let calls = Arc::new(pool.calls(options.env_threads)?);
    if !episodes.is_empty() {
        pool.warm().await?;
        actor.check().await.map_err(RunError::Server)?;
    }
    let run = RunInputs { actor, pack_name, episodes, manifest, dir, pool, calls };
    let (mut options, mut first_skipped, mut earlier_steps) = (options.clone(), None, 0u64);
    let mut wait_left_secs = options.wait_for_server_secs;
    loop {
        match run_round(&run, &options).await? {
            Round::Finished(mut report) => {
                report.skipped = first_skipped.unwrap_or(report.skipped);
                report.steps += earlier_steps;
                report.wall_secs = started.elapsed().as_secs_f64();
                return Ok(report);
            }
            Round::Outage { error, skipped, steps } => {
                first_skipped.get_or_insert(skipped);
                earlier_steps += steps;
                // The budget is for the whole invocation, so a server that keeps falling over ends the run.
                let waited = Instant::now();
                wait_for_server(run.actor.as_ref(), wait_left_secs, error).await?;
                wait_left_secs = wait_left_secs.saturating_sub(waited.elapsed().as_secs().max(1));
                options.resume = true;
                options.retry_errored = true;
            }
        }
    }
}

/// Returns once the server answers again, or `error` when it answered at once (the streak was not an outage)
/// or did not within `wait_secs`.
async fn wait_for_server<A: Actor>(actor: &A, wait_secs: u64, error: RunError) -> Result<(), RunError> {
    if wait_secs == 0 || actor.check().await.is_ok() {
        return Err(error);
    }
    let waited = Instant::now();
    let budget = Duration::from_secs(wait_secs);
    // A few seconds between checks (each check retries on its own); short budgets poll faster.
    let poll = (budget / 10).clamp(Duration::from_millis(10), Duration::from_secs(5));
    if let RunError::ErroredInARow { in_a_row, last, .. } = &error {
        tracing::warn!(
            "{in_a_row} episodes in a row ended errored (the last: {last}) and the model server does not answer: \
             waiting up to {wait_secs} s for it"
        );
    }
    loop {
        if waited.elapsed() >= budget {
            return Err(error);
        }
        tokio::time::sleep(poll).await;
        if actor.check().await.is_ok() {
            let secs = waited.elapsed().as_secs();
            tracing::warn!("the model server answers again after {secs} s: re-running the errored episodes");
            return Ok(());
        }
    }
}

/// How one pass over the episodes left ended.
enum Round {
    Finished(RunReport),
    /// Stopped on a streak of errored episodes ([`RunError::ErroredInARow`]).
    Outage {
        error: RunError,
        skipped: usize,
        steps: u64,
    },
}

/// What every round of a run shares.
struct RunInputs<'a, A> {
    actor: Arc<A>,
    pack_name: &'a str,
    episodes: &'a [Episode],
    manifest: &'a RunManifest,
    dir: &'a Path,
    pool: Arc<EnvPool>,
    calls: Arc<EnvCalls>,
}

async fn run_round<A: Actor>(run: &RunInputs<'_, A>, options: &RunOptions) -> Result<Round, RunError> {
    let started = Instant::now();
    let (episodes, dir) = (run.episodes, run.dir);
    let (mut run_dir, existing) = RunDir::open(
        dir,
        run.manifest,
        Reuse {
            resume: options.resume || options.retry_errored,
            retry_errored: options.retry_errored,
            foreign_dir: options.foreign_dir,
        },
    )?;
    if existing.repaired {
        tracing::warn!("repaired a torn last line in {}", dir.display());
    }
    let mut todo: Vec<Episode> = episodes.iter().filter(|e| !existing.results.contains_key(&e.id)).cloned().collect();
    let skipped = episodes.len() - todo.len();
    let mut tally = RoundTally {
        // Tokens already used by the episodes in the directory count against the cap: a resume does not reset it.
        spent: existing.usage.values().map(|u| u.prompt_tokens + u.completion_tokens).sum(),
        progress: RunProgress { total: episodes.len(), done: skipped, skipped, ..RunProgress::default() },
        ..RoundTally::default()
    };
    if let Some(cap) = options.max_total_tokens.filter(|cap| tally.spent >= *cap && !todo.is_empty()) {
        todo.clear();
        tally.stop = Some(Stop::TokenCap { cap });
    }
    let watcher = options.watcher.as_ref().map(|w| w.0.as_ref());
    if let Some(w) = watcher {
        w.started(&tally.progress);
    }
    let mut tasks = spawn_episodes(run, options, todo)?;
    // Errored rows already in the directory (a plain --resume keeps them) count in the stop message's total.
    let errored_before = existing.results.values().filter(|r| r.error.is_some()).count();
    while let Some(joined) = tasks.join_next().await {
        let finished = match joined {
            Ok(finished) => finished,
            Err(e) if e.is_cancelled() => continue,
            Err(e) => {
                // A panicked episode task writes no row, so --resume runs it again.
                tracing::error!("an episode task failed and was not recorded: {e}");
                continue;
            }
        };
        let taken = tally.take(finished, &mut run_dir, options)?;
        if taken.abort {
            tasks.abort_all();
        }
        if !taken.counted {
            continue;
        }
        tally.progress.elapsed_secs = started.elapsed().as_secs_f64();
        if let Some(w) = watcher {
            w.finished(&tally.progress);
        }
    }
    if let Some(w) = watcher {
        w.ended();
    }
    let (progress, dir_text) = (&tally.progress, dir.display().to_string());
    match tally.stop {
        Some(Stop::Fatal(error)) => return Err(RunError::Fatal { error, done: progress.done, dir: dir_text }),
        Some(Stop::TokenCap { cap }) => {
            return Err(RunError::TokenCap { spent: tally.spent, cap, done: progress.done, dir: dir_text });
        }
        Some(Stop::ErroredInARow { in_a_row, last }) => {
            let errored = errored_before + progress.errored;
            let error = RunError::ErroredInARow { in_a_row, last, done: progress.done, errored, dir: dir_text };
            return Ok(Round::Outage { error, skipped, steps: progress.steps });
        }
        None => {}
    }
    let ids: Vec<String> = episodes.iter().map(|e| e.id.clone()).collect();
    let (results, usage) = run_dir.finalise(&ids)?;
    let wall_secs = started.elapsed().as_secs_f64();
    Ok(Round::Finished(RunReport { results, usage, skipped, wall_secs, steps: progress.steps }))
}

/// Starts every episode of `todo` as a task: each waits for its slot (and its env slot), takes an env from the
/// pool, runs, and gives a surviving env back.
fn spawn_episodes<A: Actor>(
    run: &RunInputs<'_, A>,
    options: &RunOptions,
    todo: Vec<Episode>,
) -> Result<JoinSet<FinishedEpisode>, RunError> {
    let limit = Arc::new(Semaphore::new(options.concurrency.max(1)));
    // An env is taken with a slot and goes back to the pool (or is dropped, after an env error) before the slot is
    // given back, so no more than `env_pool` envs are ever alive.
    let env_slots = options.env_pool.map(|n| Arc::new(Semaphore::new(n.max(1))));
    let recordings = run.dir.join("episodes");
    if options.record != RecordMode::None {
        std::fs::create_dir_all(&recordings).map_err(|source| RunDirError::Io { path: recordings.clone(), source })?;
    }
    let frame_format = run.actor.frame_format();
    let mut tasks = JoinSet::new();
    for episode in todo {
        let (actor, limit, calls, env_slots) = (run.actor.clone(), limit.clone(), run.calls.clone(), env_slots.clone());
        let pool = run.pool.clone();
        let seed = episode_seed(run.pack_name, &episode.id);
        let (record_mode, recordings, log_frames) = (options.record, recordings.clone(), options.log_frames);
        let (pack, pack_sha256) = (run.pack_name.to_string(), run.manifest.pack_sha256.clone());
        tasks.spawn(async move {
            let _permit = limit.acquire_owned().await.ok();
            let _env_slot = match env_slots {
                Some(slots) => slots.acquire_owned().await.ok(),
                None => None,
            };
            let env = pool.take().await;
            let recorder = Recorder::open(record_mode, &recordings, &episode.id, (&pack, &pack_sha256), log_frames)
                .map(|r| Recorder { env_made_with: pool.factory().made_with().cloned(), ..r });
            let mut episode_actor = actor.start(&episode, seed);
            let (env, finished) =
                run_episode(&mut episode_actor, frame_format, &calls, env, &episode, seed, recorder).await;
            if let Some(env) = env {
                pool.put(env);
            }
            finished
        });
    }
    Ok(tasks)
}

/// What a round has counted of its finished episodes, and why it is stopping, if it is. Once a stop is set the rest
/// are aborted, but episodes that finished meanwhile are still written: their work is done and --resume would only
/// repeat it.
#[derive(Default)]
struct RoundTally {
    progress: RunProgress,
    /// Tokens the run's model calls have used, across resumes.
    spent: u64,
    /// Errored episodes in a row.
    in_a_row: u32,
    /// A chat template that rewrites history is said once a run; every turn's check is in its trace.
    rewrite_said: bool,
    stop: Option<Stop>,
}

impl RoundTally {
    /// Writes `finished` and counts it, unless a fatal error hit it.
    fn take(
        &mut self,
        finished: FinishedEpisode,
        run_dir: &mut RunDir,
        options: &RunOptions,
    ) -> Result<Taken, RunError> {
        if let Some(e) = finished.fatal {
            // The episode the refusal hit is not written either: --resume runs it again.
            let first = self.stop.is_none();
            if first {
                self.stop = Some(Stop::Fatal(e));
            }
            return Ok(Taken { counted: false, abort: first });
        }
        if !self.rewrite_said
            && let Some((step, check)) = first_prefix_break(&finished.trace)
        {
            self.rewrite_said = true;
            tracing::warn!(
                "episode {} step {step}: the prompt's token ids do not begin with the previous turn's prompt and \
                 completion ids (from token {}: expected {:?}, got {:?}); the chat template rewrote the history, or \
                 the reply's text was tokenised again differently, so masks over the episode as one sequence would \
                 be wrong; each turn's check is in its trace (tokens.prefix)",
                finished.result.id,
                check.at.unwrap_or_default(),
                check.expected,
                check.got
            );
        }
        let usage = UsageRow::of(&finished.result.id, &finished.trace);
        run_dir.write_episode(&finished.result, &usage, &finished.trace)?;
        let mut abort = false;
        self.progress.done += 1;
        self.spent += usage.prompt_tokens + usage.completion_tokens;
        if let Some(cap) = options.max_total_tokens.filter(|cap| self.spent >= *cap && self.stop.is_none()) {
            self.stop = Some(Stop::TokenCap { cap });
            abort = true;
        }
        let result = &finished.result;
        match &result.error {
            Some(error) => {
                self.progress.errored += 1;
                self.in_a_row += 1;
                if self.in_a_row == options.stop_after_errored && self.stop.is_none() {
                    self.stop = Some(Stop::ErroredInARow { in_a_row: self.in_a_row, last: error.clone() });
                    abort = true;
                }
            }
            None => self.in_a_row = 0,
        }
        self.progress.steps += u64::from(result.steps);
        if result.error.is_none() {
            // Errored episodes are out of W and B here as in the table.
            self.progress.b.0 += usize::from(result.b);
            self.progress.b.1 += 1;
        }
        if let Some(w) = result.w {
            self.progress.w.0 += usize::from(w);
            self.progress.w.1 += 1;
        }
        Ok(Taken { counted: true, abort })
    }
}

/// What [`RoundTally::take`] did with an episode.
struct Taken {
    /// It was written and counted (not an episode a fatal error hit).
    counted: bool,
    /// The run must stop now: the other episodes are aborted.
    abort: bool,
}

/// Why [`run_pack`] is stopping early.
enum Stop {
    Fatal(ModelError),
    TokenCap { cap: u64 },
    ErroredInARow { in_a_row: u32, last: String },
}

/// Token and latency figures of a run, for summary files.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct UsageSummary {
    /// Model calls.
    pub requests: u64,
    /// HTTP attempts.
    pub attempts: u64,
    /// Prompt tokens.
    pub prompt_tokens: u64,
    /// Completion tokens.
    pub completion_tokens: u64,
    /// Median call latency, milliseconds.
    pub latency_p50_ms: u64,
    /// 90th percentile latency, milliseconds.
    pub latency_p90_ms: u64,
}

/// The first turn of `trace` whose prompt tokens should extend the previous turn's and do not.
pub fn first_prefix_break(
    trace: &[crate::episode_loop::StepTrace],
) -> Option<(u32, &praxis_episodes::record::PrefixCheck)> {
    trace.iter().find_map(|t| {
        let check = t.tokens.as_ref()?.prefix.as_ref()?;
        (!check.holds).then_some((t.step, check))
    })
}

/// Sums usage rows.
pub fn usage_summary(rows: &[UsageRow]) -> UsageSummary {
    let mut lat: Vec<u64> = rows.iter().flat_map(|r| r.latencies_ms.iter().copied()).collect();
    lat.sort_unstable();
    let pct = |p: f64| if lat.is_empty() { 0 } else { lat[((lat.len() - 1) as f64 * p) as usize] };
    UsageSummary {
        requests: rows.iter().map(|r| u64::from(r.requests)).sum(),
        attempts: rows.iter().map(|r| u64::from(r.attempts)).sum(),
        prompt_tokens: rows.iter().map(|r| r.prompt_tokens).sum(),
        completion_tokens: rows.iter().map(|r| r.completion_tokens).sum(),
        latency_p50_ms: pct(0.5),
        latency_p90_ms: pct(0.9),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
#[path = "runner_tests.rs"]
mod tests;
