//! Where simulator calls run: a fixed pool of OS threads taking env calls from one queue, first come first
//! served ([`EnvCalls::Pool`]), or tokio's blocking pool for envs that have threads of their own
//! ([`EnvCalls::Blocking`]).
//!
//! Why not tokio's blocking pool for everything: `spawn_blocking` starts a thread per call whenever none is idle,
//! so 256 episodes in flight put up to 256 threads on 2 cores, time-sliced together. A burst of calls then
//! finishes together, its model requests leave together, and the cores idle while the whole burst waits on the
//! model. With as many threads as cores, calls finish one after another, their requests spread out, and the next
//! calls arrive while the queue is still busy (`praxis bench --model-concurrency 256 --latency-ms 200`: 0.92-0.94
//! of the CPU bound with `spawn_blocking`, 0.98-0.99 with the pool; PERFORMANCE.md). A call's env is moved to the
//! thread that runs it and back, so any thread can run any env.
//!
//! Envs on threads of their own (the Python bridge's) only wait in a call: queueing them behind a pool the size
//! of the cores would cap how many simulators work at once, so their calls go to tokio's blocking pool.
//!
//! Failure rules: a call that panics loses its env (`None`, as a panicked `spawn_blocking` task does) and the
//! thread goes on with the next call.

use std::panic::{AssertUnwindSafe, catch_unwind};

use praxis_envs::Env;

type Job = Box<dyn FnOnce() + Send>;

/// How a run makes env calls.
pub enum EnvCalls {
    /// A pool of threads (see [`EnvThreads`]).
    Pool(EnvThreads),
    /// tokio's blocking pool, one thread per call in flight: for envs with threads of their own.
    Blocking,
}

impl EnvCalls {
    /// Runs `f` on `env` and hands both back; `None` when the call panicked (the env is then gone).
    pub async fn run<T: Send + 'static>(
        &self,
        env: Box<dyn Env>,
        f: impl FnOnce(&mut dyn Env) -> T + Send + 'static,
    ) -> Option<(Box<dyn Env>, T)> {
        let call = move || {
            let mut env = env;
            let out = f(env.as_mut());
            (env, out)
        };
        match self {
            Self::Pool(pool) => pool.run(call).await,
            Self::Blocking => tokio::task::spawn_blocking(call).await.ok(),
        }
    }
}

/// A fixed number of threads (`praxis-env-N`) running calls from one queue in the order they were made. Dropping
/// it lets the threads finish the calls already queued and exit.
pub struct EnvThreads {
    jobs: Option<crossbeam_channel::Sender<Job>>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl EnvThreads {
    /// `threads` threads (at least one).
    pub fn new(threads: usize) -> std::io::Result<Self> {
        let (jobs, queue) = crossbeam_channel::unbounded::<Job>();
        let threads = (0..threads.max(1))
            .map(|i| {
                let queue = queue.clone();
                std::thread::Builder::new().name(format!("praxis-env-{i}")).spawn(move || {
                    for job in queue {
                        job();
                    }
                })
            })
            .collect::<std::io::Result<Vec<_>>>()?;
        Ok(Self { jobs: Some(jobs), threads })
    }

    /// The number of threads.
    pub fn len(&self) -> usize {
        self.threads.len()
    }

    /// Whether there are none (never: [`EnvThreads::new`] makes at least one).
    pub fn is_empty(&self) -> bool {
        self.threads.is_empty()
    }

    async fn run<T: Send + 'static>(&self, call: impl FnOnce() -> T + Send + 'static) -> Option<T> {
        let (done, result) = tokio::sync::oneshot::channel();
        let job: Job = Box::new(move || {
            // The receiver may be gone (the episode was aborted): the result is then dropped here.
            let _ = done.send(catch_unwind(AssertUnwindSafe(call)).ok());
        });
        self.jobs.as_ref()?.send(job).ok()?;
        result.await.ok().flatten()
    }
}

impl Drop for EnvThreads {
    fn drop(&mut self) {
        self.jobs = None; // closes the queue: each thread exits once it is empty
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
#[path = "env_threads_tests.rs"]
mod tests;
