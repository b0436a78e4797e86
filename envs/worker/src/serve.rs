//! The worker's side: `praxis env-worker` calls [`serve`] with the factory of the one backend it was started for,
//! and answers praxis over the socket it was given as its stdin until praxis says stop or goes.
//!
//! Each env the worker opens runs on a thread of its own (a Python env's calls then release the GIL to each other
//! as they do in process); the main thread only reads requests and hands them on, so it sees praxis go at once,
//! whatever an env is doing. praxis gone without a `Shutdown` (killed, crashed) ends the worker's whole process
//! group at once, with any simulator processes the backend started (AI2-THOR's Unity), since nothing is left to
//! report to.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufReader;
use std::os::fd::{AsFd, OwnedFd};
use std::os::unix::fs::FileTypeExt;
use std::os::unix::net::UnixStream;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use praxis_envs::{Env, EnvError, EnvFactory, Observation};

use crate::frames::FrameWriter;
use crate::wire::{self, Envelope, PROTOCOL, Reply, Request, WireObservation, WireStep};

/// Why a worker could not serve.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// Its stdin is not the socket praxis gives it.
    #[error(
        "praxis env-worker is started by praxis itself (a run, a server or a bench with env workers) and speaks over \
         the socket on its stdin; it is not run by hand"
    )]
    NotStartedByPraxis,
    /// Setting up the process failed.
    #[error("setting up the env worker: {0}")]
    Setup(#[source] std::io::Error),
    /// The channel broke mid-message, or carried something else.
    #[error(transparent)]
    Wire(#[from] wire::WireFault),
}

/// What a worker process is limited to.
#[derive(Debug, Clone, Copy, Default)]
pub struct Limits {
    /// The address space the worker may use, MiB (`RLIMIT_AS`): an allocation beyond it fails inside the backend
    /// (Python's `MemoryError`) instead of the machine's OOM killer choosing a process.
    pub memory_mb: Option<u64>,
}

type Writer = Arc<Mutex<UnixStream>>;

/// Serves `factory`'s envs to the praxis that started this process, until it sends `Shutdown` (then `Ok`) or goes
/// (then the process group is killed, and this does not return).
pub fn serve(factory: EnvFactory, limits: Limits) -> Result<(), ServeError> {
    let socket = take_stdin()?;
    if let Some(mb) = limits.memory_mb {
        let bytes = mb.saturating_mul(1 << 20);
        let limit = rustix::process::Rlimit { current: Some(bytes), maximum: Some(bytes) };
        rustix::process::setrlimit(rustix::process::Resource::As, limit).map_err(|e| ServeError::Setup(e.into()))?;
    }
    let writer: Writer = Arc::new(Mutex::new(socket.try_clone().map_err(ServeError::Setup)?));
    send(&writer, 0, Reply::Hello { protocol: PROTOCOL, praxis_version: env!("CARGO_PKG_VERSION").into() });
    let mut input = BufReader::new(socket);
    let mut envs: BTreeMap<u32, (Sender<Envelope<Request>>, JoinHandle<()>)> = BTreeMap::new();
    let mut next_env = 0u32;
    loop {
        let message = match wire::read_message::<Request>(&mut input) {
            Ok(Some(message)) => message,
            // praxis is gone (its end closed with no Shutdown) or speaks nonsense: nobody is left to answer.
            Ok(None) | Err(wire::WireFault::Io(_)) => end_process_group(),
            Err(e) => return Err(e.into()),
        };
        let seq = message.seq;
        let env = match &message.body {
            Request::Open => {
                let (id, (tx, rx)) = (next_env, channel());
                next_env += 1;
                let (factory, writer) = (factory.clone(), writer.clone());
                let thread = std::thread::Builder::new()
                    .name(format!("env-{id}"))
                    .spawn(move || env_thread(id, seq, &factory, &rx, &writer))
                    .map_err(ServeError::Setup)?;
                envs.insert(id, (tx, thread));
                continue;
            }
            Request::Close { env } => {
                if let Some((tx, thread)) = envs.remove(env) {
                    drop(tx);
                    // Joined off this thread: a slow close() must not hold up the other envs' requests.
                    std::thread::spawn(move || thread.join());
                }
                continue;
            }
            Request::Shutdown => break,
            Request::FramesInline { env }
            | Request::Reset { env, .. }
            | Request::Step { env, .. }
            | Request::WorldState { env } => *env,
        };
        let delivered = envs.get(&env).is_some_and(|(tx, _)| tx.send(message).is_ok());
        if !delivered {
            let message = format!("the worker has no env {env} (closed, or never opened)");
            let error = EnvError::Backend { backend: factory.name().into(), message };
            send(&writer, seq, Reply::Error(error.into()));
        }
    }
    for (_, (tx, thread)) in std::mem::take(&mut envs) {
        drop(tx);
        let _ = thread.join();
    }
    Ok(())
}

/// The socket praxis passed as stdin, moved off fd 0 (which becomes `/dev/null`), so neither the backend's own
/// reads of stdin nor the processes it starts can touch the channel.
fn take_stdin() -> Result<UnixStream, ServeError> {
    let stdin = std::io::stdin();
    let fd: OwnedFd = stdin.as_fd().try_clone_to_owned().map_err(ServeError::Setup)?;
    let file = File::from(fd);
    let is_socket = file.metadata().map(|m| m.file_type().is_socket()).unwrap_or(false);
    if !is_socket {
        return Err(ServeError::NotStartedByPraxis);
    }
    let null = File::open("/dev/null").map_err(ServeError::Setup)?;
    rustix::stdio::dup2_stdin(&null).map_err(|e| ServeError::Setup(e.into()))?;
    Ok(UnixStream::from(OwnedFd::from(file)))
}

/// Kills this process's group (this worker and whatever its backend started) and does not return.
fn end_process_group() -> ! {
    let _ = rustix::process::kill_current_process_group(rustix::process::Signal::KILL);
    // Not a group leader (started by hand under another group): the worker alone.
    std::process::exit(1)
}

fn send(writer: &Writer, seq: u64, body: Reply) {
    if let Ok(mut w) = writer.lock() {
        // A failed write means praxis is gone; the main thread sees it on its next read.
        let _ = wire::write_message(&mut *w, &Envelope { seq, body });
    }
}

/// One env's life: made, then its requests answered in order until praxis closes it.
fn env_thread(id: u32, seq: u64, factory: &EnvFactory, requests: &Receiver<Envelope<Request>>, writer: &Writer) {
    let mut env = match factory.make() {
        Ok(env) => env,
        Err(e) => return send(writer, seq, Reply::Error(e.into())),
    };
    let mut frames = FrameWriter::new();
    let opened = Reply::Opened {
        env: id,
        name: env.name().to_string(),
        runs_skills: env.runs_skills(),
        frames_fd: frames.as_ref().map(FrameWriter::fd),
    };
    send(writer, seq, opened);
    while let Ok(Envelope { seq, body }) = requests.recv() {
        let reply = match body {
            Request::FramesInline { .. } => {
                if let Some(f) = frames.as_mut() {
                    f.set_inline();
                }
                continue;
            }
            Request::Reset { task, seed, .. } => match env.reset(&task, seed) {
                Ok(o) => Reply::Observation {
                    observation: wire_observation(o, frames.as_mut()),
                    skill_names: env.skill_names(),
                },
                Err(e) => Reply::Error(e.into()),
            },
            Request::Step { action, .. } => match env.step(&action) {
                Ok(s) => Reply::Step(WireStep {
                    observation: wire_observation(s.observation, frames.as_mut()),
                    valid: s.valid,
                    reason: s.reason,
                    done: s.done,
                    moves: s.moves,
                    feedback: s.feedback,
                    target: s.target,
                }),
                Err(e) => Reply::Error(e.into()),
            },
            Request::WorldState { .. } => match env.world_state() {
                Ok(w) => Reply::World(w),
                Err(e) => Reply::Error(e.into()),
            },
            Request::Open | Request::Close { .. } | Request::Shutdown => continue,
        };
        send(writer, seq, reply);
    }
}

fn wire_observation(o: Observation, frames: Option<&mut FrameWriter>) -> WireObservation {
    let (width, height) = (o.frame.width, o.frame.height);
    // The env's own buffer when nothing else holds it (a Python env's always is), else a copy.
    let rgb = Arc::try_unwrap(o.frame.rgb).unwrap_or_else(|shared| shared.as_ref().clone());
    let pixels = match frames {
        Some(f) => f.put(rgb),
        None => crate::frames::Pixels::Inline(rgb),
    };
    WireObservation { width, height, pixels, text: o.text, step_index: o.step_index }
}
