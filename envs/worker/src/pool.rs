//! [`WorkerPool`]: N worker processes, and the [`EnvFactory`] that opens each new env in the least loaded one.

use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};

use praxis_envs::{Env, EnvError, EnvFactory};

use crate::env::WorkerEnv;
use crate::process::{Worker, WorkerCommand};

/// Worker processes of one backend. An env opens in the worker with the fewest envs open (so with as many workers
/// as envs in flight, each env has a process to itself and a crash costs one episode); a worker that died is
/// replaced by a fresh one when its slot is next chosen. Dropping the pool (and the last env) shuts the workers
/// down and reaps them.
pub struct WorkerPool {
    command: WorkerCommand,
    backend: String,
    slots: Mutex<Vec<Option<Arc<Worker>>>>,
}

impl WorkerPool {
    /// A pool of `workers` (at least 1) processes started by `command` when first needed, for `backend`.
    pub fn new(command: WorkerCommand, backend: &str, workers: usize) -> Arc<Self> {
        Arc::new(Self {
            command,
            backend: backend.to_string(),
            slots: Mutex::new((0..workers.max(1)).map(|_| None).collect()),
        })
    }

    /// The factory runners and servers take: each env it makes lives in one of the pool's workers.
    pub fn factory(self: &Arc<Self>) -> EnvFactory {
        let pool = self.clone();
        EnvFactory::new(&self.backend, move || pool.open().map(|e| Box::new(e) as Box<dyn Env>)).with_own_threads()
    }

    /// A new env in the least loaded worker (started, or restarted, if need be).
    pub fn open(&self) -> Result<WorkerEnv, EnvError> {
        let worker = {
            let mut slots = self.slots.lock().map_err(|_| EnvError::Backend {
                backend: self.backend.clone(),
                message: "the worker pool's lock was poisoned by a panic".into(),
            })?;
            let load = |s: &Option<Arc<Worker>>| match s {
                Some(w) if !w.is_gone() => w.live.load(Ordering::Relaxed),
                _ => 0,
            };
            let Some(index) = (0..slots.len()).min_by_key(|&i| (load(&slots[i]), i)) else {
                return Err(EnvError::Backend { backend: self.backend.clone(), message: "no env workers".into() });
            };
            let worker = match &slots[index] {
                Some(w) if !w.is_gone() => w.clone(),
                _ => {
                    let fresh = Arc::new(Worker::start(&self.command, &self.backend)?);
                    slots[index] = Some(fresh.clone());
                    fresh
                }
            };
            // Counted under the lock, so envs opened at once spread over the workers.
            worker.live.fetch_add(1, Ordering::Relaxed);
            worker
        };
        WorkerEnv::open(worker)
    }

    /// The process ids of the workers running now, in slot order (for tests and logs).
    pub fn pids(&self) -> Vec<u32> {
        self.slots
            .lock()
            .map(|s| s.iter().flatten().filter(|w| !w.is_gone()).map(|w| w.pid()).collect())
            .unwrap_or_default()
    }
}
