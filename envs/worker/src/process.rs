//! praxis's side of one worker process: starting it, sending requests, pairing replies, and telling its death.
//!
//! A reader thread per worker reads its replies and hands each to the call waiting for it. When the socket
//! closes, the worker is gone: the thread reaps it, kills what is left of its process group, and fails every call
//! waiting and every call after with the cause (the signal or exit status, and the last lines the worker wrote).

use std::collections::{BTreeMap, VecDeque};
use std::ffi::OsString;
use std::io::{BufRead, BufReader};
use std::os::fd::OwnedFd;
use std::os::unix::net::UnixStream;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use praxis_envs::EnvError;

use crate::wire::{self, Envelope, PROTOCOL, Reply, Request};

/// How a worker is started: `program args...`, with `envs` added to praxis's environment.
#[derive(Debug, Clone)]
pub struct WorkerCommand {
    /// The executable (praxis itself, `praxis env-worker`, unless told otherwise).
    pub program: PathBuf,
    /// Its arguments.
    pub args: Vec<OsString>,
    /// Environment variables set for it.
    pub envs: Vec<(OsString, OsString)>,
    /// The memory limit the worker sets itself, MiB, for the cause of a death (its flag is in `args`).
    pub memory_mb: Option<u64>,
    /// How long one step may take: past it praxis kills the worker's process group (its simulator included), and
    /// the step, with every other call waiting on the worker, fails naming the timeout. `None`: no limit.
    pub step_timeout: Option<Duration>,
}

/// Lines of a worker's output kept for the cause of its death.
const TAIL_LINES: usize = 20;
/// How long a worker has to say hello, and to exit once asked.
const HELLO_TIMEOUT: Duration = Duration::from_secs(60);
const SHUTDOWN_GRACE: Duration = Duration::from_secs(10);

type Waiter = Sender<Result<Reply, String>>;

/// What the reader thread and the callers share.
struct Shared {
    child: Mutex<Child>,
    pid: u32,
    /// Calls waiting for their reply, by request number; `None` once the worker is gone.
    pending: Mutex<Option<BTreeMap<u64, Waiter>>>,
    /// Why the worker is gone.
    cause: Mutex<Option<String>>,
    tail: Mutex<VecDeque<String>>,
    /// Set when its output closed, so the cause waits for the last lines.
    tail_done: Mutex<Option<Receiver<()>>>,
    memory_mb: Option<u64>,
    backend: String,
    step_timeout: Option<Duration>,
    /// Set when praxis killed the worker for a step past its timeout: what the cause says instead of the signal.
    timed_out: Mutex<Option<String>>,
}

/// One worker process.
pub struct Worker {
    shared: Arc<Shared>,
    writer: Mutex<UnixStream>,
    next_seq: AtomicU64,
    /// Envs open in it (what the pool balances on).
    pub(crate) live: AtomicUsize,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl Worker {
    /// Starts a worker and waits for its hello.
    pub fn start(command: &WorkerCommand, backend: &str) -> Result<Self, EnvError> {
        let fail = |message: String| EnvError::Backend { backend: backend.to_string(), message };
        let (ours, theirs) = UnixStream::pair().map_err(|e| fail(format!("a socket for the env worker: {e}")))?;
        let (output, output_in) = std::io::pipe().map_err(|e| fail(format!("a pipe for the env worker: {e}")))?;
        let output_err = output_in.try_clone().map_err(|e| fail(format!("a pipe for the env worker: {e}")))?;
        let mut cmd = Command::new(&command.program);
        cmd.args(&command.args)
            .envs(command.envs.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::from(OwnedFd::from(theirs)))
            .stdout(output_in)
            .stderr(output_err)
            // Its own group: a terminal's Ctrl-C reaches praxis alone (which shuts workers down in order), and the
            // group is what is killed when the worker goes, with whatever its backend started.
            .process_group(0);
        let child =
            cmd.spawn().map_err(|e| fail(format!("starting the env worker {}: {e}", command.program.display())))?;
        drop(cmd); // the worker's ends of the socket and pipe: only the worker holds them now
        let pid = child.id();
        let (done_tx, done_rx) = channel();
        let shared = Arc::new(Shared {
            child: Mutex::new(child),
            pid,
            pending: Mutex::new(Some(BTreeMap::new())),
            cause: Mutex::new(None),
            tail: Mutex::new(VecDeque::new()),
            tail_done: Mutex::new(Some(done_rx)),
            memory_mb: command.memory_mb,
            backend: backend.to_string(),
            step_timeout: command.step_timeout,
            timed_out: Mutex::new(None),
        });
        let tail_shared = shared.clone();
        std::thread::Builder::new()
            .name(format!("env-worker-{pid}-output"))
            .spawn(move || keep_tail(&tail_shared, output, &done_tx))
            .map_err(|e| fail(format!("a thread for the env worker's output: {e}")))?;
        let mut input = BufReader::new(ours.try_clone().map_err(|e| fail(e.to_string()))?);
        let _ = input.get_ref().set_read_timeout(Some(HELLO_TIMEOUT));
        let hello = wire::read_message::<Reply>(&mut input);
        let _ = input.get_ref().set_read_timeout(None);
        match hello {
            Ok(Some(Envelope { body: Reply::Hello { protocol, praxis_version }, .. })) if protocol == PROTOCOL => {
                tracing::debug!("env worker {pid} ready (praxis {praxis_version})");
            }
            Ok(Some(Envelope { body: Reply::Hello { protocol, praxis_version }, .. })) => {
                let _ = rustix::process::kill_process_group(pgid(pid), rustix::process::Signal::KILL);
                died(&shared); // reaped, so no zombie stays behind
                return Err(fail(format!(
                    "the env worker {} is praxis {praxis_version}, speaking worker protocol {protocol}; this praxis \
                     speaks {PROTOCOL}: use a worker build of the same praxis version",
                    command.program.display()
                )));
            }
            other => {
                let said = match other {
                    Ok(None) => "its socket closed before it said hello".to_string(),
                    Ok(Some(_)) => "it said something else first".to_string(),
                    Err(e) => e.to_string(),
                };
                return Err(fail(format!("the env worker did not start ({said}): {}", died(&shared))));
            }
        }
        let reader_shared = shared.clone();
        let reader = std::thread::Builder::new()
            .name(format!("env-worker-{pid}"))
            .spawn(move || read_replies(&reader_shared, input))
            .map_err(|e| fail(format!("a thread for the env worker: {e}")))?;
        Ok(Self {
            shared,
            writer: Mutex::new(ours),
            next_seq: AtomicU64::new(1),
            live: AtomicUsize::new(0),
            reader: Some(reader),
        })
    }

    /// The worker's process id.
    pub fn pid(&self) -> u32 {
        self.shared.pid
    }

    /// Its memory limit, MiB, if it has one.
    pub fn memory_mb(&self) -> Option<u64> {
        self.shared.memory_mb
    }

    /// The backend it runs.
    pub fn backend(&self) -> &str {
        &self.shared.backend
    }

    /// Whether the worker is gone.
    pub fn is_gone(&self) -> bool {
        self.shared.pending.lock().map_or(true, |p| p.is_none())
    }

    /// Sends `request` and waits for its reply; the worker's death is an [`EnvError::Backend`] naming its cause.
    pub fn call(&self, request: Request) -> Result<Reply, EnvError> {
        let seq = self.next_seq.fetch_add(1, Ordering::Relaxed);
        let (tx, rx) = channel();
        {
            let Ok(mut pending) = self.shared.pending.lock() else { return Err(self.gone()) };
            let Some(pending) = pending.as_mut() else { return Err(self.gone()) };
            pending.insert(seq, tx);
        }
        let timeout = if matches!(request, Request::Step { .. }) { self.shared.step_timeout } else { None };
        // A failed write means the worker is going: the reader thread fails this call with the cause.
        let _ = self.send(seq, request);
        let received = match timeout {
            Some(limit) => match rx.recv_timeout(limit) {
                Ok(r) => Some(r),
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    // The reader thread then sees the socket close and fails this call with the cause.
                    self.kill_for_timeout(limit);
                    rx.recv().ok()
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => None,
            },
            None => rx.recv().ok(),
        };
        match received {
            Some(Ok(reply)) => Ok(reply),
            Some(Err(cause)) => Err(EnvError::Backend { backend: self.shared.backend.clone(), message: cause }),
            None => Err(self.gone()),
        }
    }

    /// Kills the worker's process group for a step that took longer than `limit`, saying so for the cause.
    fn kill_for_timeout(&self, limit: Duration) {
        if let Ok(mut note) = self.shared.timed_out.lock() {
            note.get_or_insert_with(|| {
                format!(
                    "a step took longer than {} s (the step timeout): praxis killed the env worker (pid {}) and its \
                     process group",
                    limit.as_secs_f64(),
                    self.shared.pid
                )
            });
        }
        let _ = rustix::process::kill_process_group(pgid(self.shared.pid), rustix::process::Signal::KILL);
    }

    /// Sends `request` without waiting (a close).
    pub fn send(&self, seq: u64, request: Request) -> Result<(), wire::WireFault> {
        let mut w = self.writer.lock().map_err(|_| std::io::Error::other("the worker's writer lock was poisoned"))?;
        wire::write_message(&mut *w, &Envelope { seq, body: request })
    }

    fn gone(&self) -> EnvError {
        let cause = self.shared.cause.lock().ok().and_then(|c| c.clone());
        EnvError::Backend {
            backend: self.shared.backend.clone(),
            message: cause.unwrap_or_else(|| format!("the env worker (pid {}) is gone", self.shared.pid)),
        }
    }
}

impl Drop for Worker {
    /// Asks the worker to close its envs and exit, kills its group if it has not within the grace, and reaps it.
    fn drop(&mut self) {
        let _ = self.send(0, Request::Shutdown);
        let deadline = Instant::now() + SHUTDOWN_GRACE;
        loop {
            let exited = self.shared.child.lock().map_or(true, |mut c| !matches!(c.try_wait(), Ok(None)));
            if exited || Instant::now() > deadline {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = rustix::process::kill_process_group(pgid(self.shared.pid), rustix::process::Signal::KILL);
        if let Ok(mut c) = self.shared.child.lock() {
            let _ = c.wait();
        }
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
    }
}

fn pgid(pid: u32) -> rustix::process::Pid {
    rustix::process::Pid::from_raw(pid as i32).unwrap_or(rustix::process::Pid::INIT)
}

/// Hands each reply to its call until the socket closes, then tells every call the worker's death.
fn read_replies(shared: &Arc<Shared>, mut input: BufReader<UnixStream>) {
    loop {
        match wire::read_message::<Reply>(&mut input) {
            Ok(Some(Envelope { seq, body })) => {
                let waiter = shared.pending.lock().ok().and_then(|mut p| p.as_mut()?.remove(&seq));
                if let Some(w) = waiter {
                    let _ = w.send(Ok(body));
                }
            }
            Ok(None) => break,
            Err(e) => {
                // Not the protocol: the worker cannot be trusted with another request.
                if let Ok(mut tail) = shared.tail.lock() {
                    tail.push_back(format!("(praxis: {e})"));
                }
                break;
            }
        }
    }
    let mut cause = died(shared);
    if let Some(note) = shared.timed_out.lock().ok().and_then(|n| n.clone()) {
        // Its signal is praxis's own SIGKILL, not a crash or the OOM killer: the timeout is the cause.
        let said =
            cause.split_once("; its last lines:").map_or(String::new(), |(_, t)| format!("; its last lines:{t}"));
        cause = format!("{note}{said}");
    }
    if let Ok(mut c) = shared.cause.lock() {
        *c = Some(cause.clone());
    }
    let waiting = shared.pending.lock().ok().and_then(|mut p| p.take()).unwrap_or_default();
    for (_, w) in waiting {
        let _ = w.send(Err(cause.clone()));
    }
}

/// Reaps the worker (killing its group if it outlives its socket), and says how it ended and what it said last.
fn died(shared: &Shared) -> String {
    let deadline = Instant::now() + Duration::from_secs(2);
    let status = loop {
        let polled = shared.child.lock().ok().and_then(|mut c| c.try_wait().ok().flatten());
        if let Some(status) = polled {
            break Some(status);
        }
        if Instant::now() > deadline {
            let _ = rustix::process::kill_process_group(pgid(shared.pid), rustix::process::Signal::KILL);
            break shared.child.lock().ok().and_then(|mut c| c.wait().ok());
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    // What the backend started dies with it, and its output closes, so the last lines are all in.
    let _ = rustix::process::kill_process_group(pgid(shared.pid), rustix::process::Signal::KILL);
    if let Some(done) = shared.tail_done.lock().ok().and_then(|mut d| d.take()) {
        let _ = done.recv_timeout(Duration::from_secs(1));
    }
    let tail: Vec<String> = shared.tail.lock().map(|t| t.iter().cloned().collect()).unwrap_or_default();
    describe(shared.pid, status, shared.memory_mb, &tail)
}

/// The cause of a worker's death, for the episode's error.
pub(crate) fn describe(pid: u32, status: Option<ExitStatus>, memory_mb: Option<u64>, tail: &[String]) -> String {
    let how = match status {
        Some(s) => match (s.signal(), s.code()) {
            (Some(sig), _) => format!("was killed by signal {sig} ({})", signal_name(sig)),
            (None, Some(code)) => format!("exited with status {code}"),
            (None, None) => format!("ended ({s})"),
        },
        None => "ended, and its status could not be read".into(),
    };
    let said_memory = tail
        .iter()
        .any(|l| ["MemoryError", "bad_alloc", "out of memory", "memory allocation"].iter().any(|m| l.contains(m)));
    let out_of_memory = said_memory || status.and_then(|s| s.signal()) == Some(9);
    let limit = match memory_mb {
        Some(mb) if out_of_memory => format!(" (its memory limit is {mb} MiB: env_worker_memory_mb)"),
        None if status.and_then(|s| s.signal()) == Some(9) => " (SIGKILL: the system's OOM killer?)".into(),
        _ => String::new(),
    };
    let said = if tail.is_empty() {
        "; it wrote nothing".to_string()
    } else {
        format!("; its last lines:\n    {}", tail.join("\n    "))
    };
    format!("the env worker (pid {pid}) {how}{limit}{said}")
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        4 => "SIGILL",
        6 => "SIGABRT: an abort, or a failed assertion in native code",
        7 => "SIGBUS",
        8 => "SIGFPE",
        9 => "SIGKILL",
        11 => "SIGSEGV: a crash in native code",
        13 => "SIGPIPE",
        15 => "SIGTERM",
        _ => "a signal",
    }
}

/// Keeps the worker's last lines (stdout and stderr, one pipe); each goes to the log at debug level.
fn keep_tail(shared: &Shared, output: std::io::PipeReader, done: &Sender<()>) {
    for line in BufReader::new(output).lines() {
        let Ok(line) = line else { break };
        tracing::debug!(target: "praxis::env_worker", "[{}] {line}", shared.pid);
        if let Ok(mut tail) = shared.tail.lock() {
            if tail.len() == TAIL_LINES {
                tail.pop_front();
            }
            tail.push_back(line);
        }
    }
    let _ = done.send(());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn causes_name_the_signal_the_status_and_the_last_lines() {
        let segv = describe(7, Some(ExitStatus::from_raw(11)), None, &["Fatal Python error".into()]);
        assert!(segv.contains("pid 7") && segv.contains("signal 11 (SIGSEGV"), "{segv}");
        assert!(segv.contains("last lines:\n    Fatal Python error"), "{segv}");
        let exit = describe(7, Some(ExitStatus::from_raw(3 << 8)), Some(512), &[]);
        assert!(exit.contains("exited with status 3; it wrote nothing"), "{exit}");
        let abort = describe(7, Some(ExitStatus::from_raw(6)), Some(512), &[]);
        assert!(!abort.contains("memory limit"), "an abort is not blamed on memory unless it says so: {abort}");
        let oom = describe(7, Some(ExitStatus::from_raw(1 << 8)), Some(512), &["MemoryError".into()]);
        assert!(oom.contains("memory limit is 512 MiB"), "{oom}");
        let killed = describe(7, Some(ExitStatus::from_raw(9)), None, &[]);
        assert!(killed.contains("OOM killer"), "{killed}");
    }
}
