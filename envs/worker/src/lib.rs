//! praxis-env-worker: envs in worker processes, so a simulator that crashes natively (a segfault, an abort, an
//! out-of-memory kill) costs the episodes it was running, not the run, and Python backends use every core instead
//! of one interpreter's.
//!
//! praxis's side is a [`WorkerPool`] of N processes whose [`EnvFactory`](praxis_envs::EnvFactory) makes
//! [`WorkerEnv`]s: each an ordinary [`Env`](praxis_envs::Env) whose calls cross a Unix socket to the env in its
//! worker, with frames through shared memory (a memfd, see [`frames`]). The worker's side is [`serve`]: the CLI's
//! `praxis env-worker` (the same binary, so a backend's conversions are the one code path they are in process)
//! calls it with the factory of its backend. The wire format is [`wire`]'s.
//!
//! Failure rules: a worker's death fails its envs' calls with the signal or exit status and its last lines of
//! output, and the next env opened in its slot starts a fresh worker. Workers never outlive praxis: one whose
//! socket closes without a shutdown kills its process group. Linux-only in what it relies on (memfd, `/proc`,
//! process groups); elsewhere frames go inline.

mod env;
pub mod frames;
mod pool;
mod process;
mod serve;
pub mod wire;

pub use env::WorkerEnv;
pub use pool::WorkerPool;
pub use process::WorkerCommand;
pub use serve::{Limits, ServeError, serve};
