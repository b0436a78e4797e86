//! `praxis bench`: step cost of a backend (the built-in world by default; `--env mujoco`, or a Python test double
//! to isolate the bridge), or whole model runs against the fake server. Build with --release for real figures.

use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use anyhow::Result;
use praxis_envs::{Action, Direction, Env, EnvError};
use praxis_episodes::read_pack;
use praxis_episodes::record::RecordMode;
use praxis_house::HouseConfig;

pub fn run(steps: usize, pack: &Path, env: &str) -> Result<ExitCode> {
    anyhow::ensure!(steps > 0, "--steps must be at least 1");
    let loaded = read_pack(pack)?;
    anyhow::ensure!(!loaded.episodes.is_empty(), "{} holds no episodes to step", pack.display());
    let factory = super::envs::factory(env, None, &super::envs::EnvSetup::in_process())?;
    let mut world = factory.make()?;
    let mut parts = Parts::default();
    let mut done = 0;
    let mut episode = 0;
    while done < steps {
        let e = &loaded.episodes[episode % loaded.episodes.len()];
        episode += 1;
        let t = Instant::now();
        world.reset(&e.task(), 0)?;
        parts.reset_us.push(micros(t));
        // Turns always change the view, so every timed step renders a new frame (the worst case a model sees).
        for i in 0..24 {
            let action = if i % 4 == 3 {
                Action::Navigate { direction: Direction::Forward, steps: 1 }
            } else {
                Action::Navigate { direction: Direction::TurnLeft, steps: 1 }
            };
            let t = Instant::now();
            let step = world.step(&action)?;
            let _state = world.world_state()?;
            parts.env_us.push(micros(t));
            parts.time_model_side(&step.observation.frame, &e.instruction);
            done += 1;
            if done >= steps {
                break;
            }
        }
    }
    println!(
        "{env}, {} steps of a 640x480 frame ({}build, JPEG by {}); medians, us:",
        parts.env_us.len(),
        if cfg!(debug_assertions) { "debug " } else { "release " },
        praxis_frames::jpeg_encoder_name()
    );
    let rows = [
        ("env step + world_state", &mut parts.env_us),
        ("JPEG q85 4:2:0", &mut parts.jpeg_us),
        ("BLAKE3 of the frame", &mut parts.hash_us),
        ("data URL (base64)", &mut parts.url_us),
        ("request body (JSON)", &mut parts.body_us),
    ];
    let mut total = 0.0;
    for (name, times) in rows {
        let (Some(median), Some(p90), Some(p99)) =
            (percentile(times, 0.5), percentile(times, 0.9), percentile(times, 0.99))
        else {
            println!("  {name:<24} (no frames to time)");
            continue;
        };
        total += median;
        println!("  {name:<24} median {median:>6.0}  p90 {p90:>6.0}  p99 {p99:>6.0}");
    }
    let env_median = percentile(&mut parts.env_us, 0.5).unwrap_or(f64::NAN);
    println!("  {:<24} {total:>13.0}  ({:.0} steps/s of env alone at its median)", "sum of medians", 1e6 / env_median);
    let reset = percentile(&mut parts.reset_us, 0.5).unwrap_or(0.0);
    println!("  {:<24} median {reset:>6.0}  (once per episode, not in the sum)", "env reset");
    Ok(ExitCode::SUCCESS)
}

/// `--env-workers N`: throughput of 1, 2, ... N envs stepped at once, each on its own thread, in praxis's process
/// and each in a worker process of its own, with each figure's ratio to one env's. The schedule is `run`'s; envs
/// are made before the clock starts.
pub fn run_workers(steps: usize, pack: &Path, env: &str, max_workers: usize) -> Result<ExitCode> {
    anyhow::ensure!(steps > 0, "--steps must be at least 1");
    anyhow::ensure!(max_workers > 0, "--env-workers must be at least 1 for a scaling bench");
    anyhow::ensure!(env != "house", "--env-workers measures Python backends: give --env mujoco or py:module:Class");
    let loaded = read_pack(pack)?;
    anyhow::ensure!(!loaded.episodes.is_empty(), "{} holds no episodes to step", pack.display());
    let tasks: Vec<praxis_envs::Task> = loaded.episodes.iter().map(|e| e.task()).collect();
    println!(
        "{env}: {steps} steps per env (reset every 24), envs stepped at once; {}build; LP_NUM_THREADS={}",
        if cfg!(debug_assertions) { "debug " } else { "release " },
        std::env::var("LP_NUM_THREADS").unwrap_or_else(|_| "unset".into())
    );
    println!("  {:<8} {:>22} {:>22}", "envs", "in process, steps/s", "workers, steps/s");
    let mut base: [Option<f64>; 2] = [None, None];
    for n in 1..=max_workers {
        let mut row = Vec::new();
        for (i, workers) in [0, n].into_iter().enumerate() {
            let setup = super::envs::EnvSetup { workers, ..super::envs::EnvSetup::in_process() };
            let factory = super::envs::factory(env, None, &setup)?;
            let rate = throughput(&factory, n, steps, &tasks)?;
            let ratio = rate / *base[i].get_or_insert(rate);
            row.push(format!("{rate:>10.1} ({ratio:>4.2}x)"));
        }
        println!("  {n:<8} {:>22} {:>22}", row[0], row[1]);
    }
    Ok(ExitCode::SUCCESS)
}

/// Steps per second of `n` envs of `factory`, each stepping `steps` times on its own thread.
fn throughput(factory: &praxis_envs::EnvFactory, n: usize, steps: usize, tasks: &[praxis_envs::Task]) -> Result<f64> {
    let envs = (0..n).map(|_| factory.make()).collect::<Result<Vec<_>, _>>()?;
    let start = Arc::new(std::sync::Barrier::new(n + 1));
    let threads: Vec<_> = envs
        .into_iter()
        .enumerate()
        .map(|(k, mut world)| {
            let (start, tasks) = (start.clone(), tasks.to_vec());
            std::thread::spawn(move || -> Result<(), EnvError> {
                start.wait();
                let mut episode = k;
                let mut done = 0;
                while done < steps {
                    world.reset(&tasks[episode % tasks.len()], 0)?;
                    episode += n;
                    for i in 0..24.min(steps - done) {
                        let direction = if i % 4 == 3 { Direction::Forward } else { Direction::TurnLeft };
                        world.step(&Action::Navigate { direction, steps: 1 })?;
                        world.world_state()?;
                        done += 1;
                    }
                }
                Ok(())
            })
        })
        .collect();
    start.wait();
    let t = Instant::now();
    for thread in threads {
        thread.join().map_err(|_| anyhow::anyhow!("a bench thread panicked"))??;
    }
    Ok((n * steps) as f64 / t.elapsed().as_secs_f64())
}

/// The `p` quantile of `times` (sorted in place), nearest rank below; `None` when empty.
fn percentile(times: &mut [f64], p: f64) -> Option<f64> {
    times.sort_by(f64::total_cmp);
    times.get(((times.len().max(1) - 1) as f64 * p) as usize).copied()
}

fn micros(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e6
}

/// Per-step times of what the model loop does with each frame besides stepping the env.
#[derive(Default)]
struct Parts {
    reset_us: Vec<f64>,
    env_us: Vec<f64>,
    jpeg_us: Vec<f64>,
    hash_us: Vec<f64>,
    url_us: Vec<f64>,
    body_us: Vec<f64>,
}

impl Parts {
    fn time_model_side(&mut self, frame: &praxis_envs::Frame, instruction: &str) {
        use praxis_agent::client::{ChatMessage, ChatRequest, Part, Sampling, ServerProfile};
        use praxis_frames::{ImageFormat, encode_frame};
        let t = Instant::now();
        let encoded = encode_frame(frame, ImageFormat::Jpeg);
        self.jpeg_us.push(micros(t));
        let t = Instant::now();
        std::hint::black_box(frame.blake3_hex());
        self.hash_us.push(micros(t));
        let Ok(encoded) = encoded else { return };
        let t = Instant::now();
        let url = encoded.data_url();
        self.url_us.push(micros(t));
        let request = ChatRequest {
            messages: vec![ChatMessage {
                role: "user",
                parts: vec![Part::ImageUrl(url.into()), Part::Text(instruction.into())],
            }],
            tools: true,
            response_schema: false,
            plan_format: None,
            sampling: Sampling::default(),
            seed: 0,
            episode_id: String::new(),
            step: 1,
            record_tokens: false,
        };
        let t = Instant::now();
        std::hint::black_box(ServerProfile::Vllm.body_bytes("bench", &request).map(|b| b.len()).unwrap_or(0));
        self.body_us.push(micros(t));
    }
}

/// An env that adds the CPU time its calling thread spends in `reset`, `step` and `world_state` to a shared
/// counter, so a whole run's CPU can be split into the env's part and the runtime's (prompting, encoding, HTTP).
struct CpuTimedEnv {
    inner: Box<dyn Env>,
    cpu_ns: Arc<AtomicU64>,
}

impl CpuTimedEnv {
    /// A factory of `inner`'s envs, each adding to `cpu_ns`.
    fn factory(inner: praxis_envs::EnvFactory, cpu_ns: Arc<AtomicU64>) -> praxis_envs::EnvFactory {
        let (name, own_threads) = (inner.name().to_string(), inner.has_own_threads());
        let factory = praxis_envs::EnvFactory::new(&name, move || {
            Ok(Box::new(CpuTimedEnv { inner: inner.make()?, cpu_ns: cpu_ns.clone() }) as Box<dyn Env>)
        });
        if own_threads { factory.with_own_threads() } else { factory }
    }

    fn timed<T>(cpu_ns: &AtomicU64, f: impl FnOnce() -> T) -> T {
        let start = thread_cpu_ns();
        let out = f();
        cpu_ns.fetch_add(thread_cpu_ns().saturating_sub(start), Ordering::Relaxed);
        out
    }
}

impl Env for CpuTimedEnv {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn reset(&mut self, task: &praxis_envs::Task, seed: u64) -> Result<praxis_envs::Observation, EnvError> {
        Self::timed(&self.cpu_ns, || self.inner.reset(task, seed))
    }

    fn step(&mut self, action: &Action) -> Result<praxis_envs::Step, EnvError> {
        Self::timed(&self.cpu_ns, || self.inner.step(action))
    }

    fn world_state(&self) -> Result<praxis_envs::WorldState, EnvError> {
        Self::timed(&self.cpu_ns, || self.inner.world_state())
    }
}

/// The calling thread's CPU time, nanoseconds.
fn thread_cpu_ns() -> u64 {
    clock_ns(rustix::time::ClockId::ThreadCPUTime)
}

/// This process's CPU time (user + system, every thread), seconds: the same clock family as [`thread_cpu_ns`],
/// so the env's share can be taken from it.
fn cpu_secs() -> Option<f64> {
    Some(clock_ns(rustix::time::ClockId::ProcessCPUTime) as f64 / 1e9)
}

fn clock_ns(clock: rustix::time::ClockId) -> u64 {
    let t = rustix::time::clock_gettime(clock);
    (t.tv_sec as u64).saturating_mul(1_000_000_000).saturating_add(t.tv_nsec as u64)
}

/// CPU time of another process (the out-of-process fake server), seconds, from /proc/PID/stat (Linux).
fn cpu_secs_of(pid: &str) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let after = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = after.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0) // USER_HZ is 100 on Linux
}

/// Whole runs against the fake server (scripted `navigate(turn_left, 1)`, so every step renders a new frame and
/// encodes it as JPEG) at each concurrency; 3 waves of C episodes of 20 steps each.
pub fn run_model(
    levels: &str,
    latency_ms: u64,
    pack: &Path,
    record: RecordMode,
    external_fake: bool,
) -> Result<ExitCode> {
    use praxis_agent::actor::{ActorManifest, ModelActor, ModelSettings};
    use praxis_agent::client::{ClientConfig, OpenAiClient, ServerProfile};
    use praxis_agent::run_dir::RunManifest;
    use praxis_agent::runner::{RunOptions, run_pack};
    use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ScriptedReply};

    let loaded = read_pack(pack)?;
    anyhow::ensure!(!loaded.episodes.is_empty(), "{} holds no episodes to run", pack.display());
    let levels: Vec<usize> = levels.split(',').map(|s| s.trim().parse()).collect::<Result<_, _>>()?;
    let runtime = tokio::runtime::Runtime::new()?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "| C | episodes | steps | wall s | steps/s | ideal C/L | ratio | CPU ms/step | of which env | of which runtime | \
         fake server CPU ms/step | ratio bound on {cores} cores |"
    );
    println!("|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|");
    // The CPU a step costs this runtime at the largest concurrency measured, for the sizing line below.
    let mut last: Option<(usize, f64)> = None;
    for c in levels {
        let episodes: Vec<_> = (0..3 * c)
            .map(|i| {
                let mut e = loaded.episodes[i % loaded.episodes.len()].clone();
                e.id = format!("{}-b{i}", e.id);
                e.max_steps = 20;
                e
            })
            .collect();
        let dir = tempfile_dir()?;
        let env_cpu_ns = Arc::new(AtomicU64::new(0));
        let (steps, wall, cpu, server_cpu) = runtime.block_on(async {
            let replies = vec![ScriptedReply::text("navigate(turn_left, 1)")];
            // Out of process, the fake server's CPU is not billed to the runtime measured here.
            let (_in_process, external, base_url) = if external_fake {
                let child = ExternalFake::start(&replies, latency_ms)?;
                let url = child.base_url.clone();
                (None, Some(child), url)
            } else {
                let server = FakeModelServer::start(
                    FakeMode::Scripted { replies, cycle: true },
                    Faults { rate: 0.0, latency_ms, stall_ms: 0 },
                    0,
                    false,
                )
                .await?;
                let url = server.base_url();
                (Some(server), None, url)
            };
            let mut cc = ClientConfig::new(&base_url, "fake", ServerProfile::Vllm);
            cc.timeout_secs = 60.0;
            let settings = ModelSettings::default();
            let interface = praxis_agent::interface::of_episodes(&episodes)?;
            let identity = ActorManifest::model("fake", &base_url, ServerProfile::Vllm, &settings, interface);
            let actor = Arc::new(ModelActor::new(Arc::new(OpenAiClient::new(cc)?), settings, identity.clone()));
            let manifest = RunManifest::new(&loaded.manifest, identity, &episodes);
            let options = RunOptions {
                concurrency: c,
                record,
                ..RunOptions::new(CpuTimedEnv::factory(
                    praxis_house::env_factory(HouseConfig::default()),
                    env_cpu_ns.clone(),
                ))
            };
            let server_pid = external.as_ref().map(|c| c.child.id().to_string());
            let server_cpu = || server_pid.as_deref().and_then(cpu_secs_of);
            let (cpu0, server0) = (cpu_secs().unwrap_or(0.0), server_cpu());
            let t = Instant::now();
            let report = run_pack(actor, "bench", &episodes, &manifest, &dir, &options).await?;
            let wall = t.elapsed().as_secs_f64();
            let server = server0.zip(server_cpu()).map(|(a, b)| b - a);
            Ok::<_, anyhow::Error>((report.steps, wall, cpu_secs().unwrap_or(0.0) - cpu0, server))
        })?;
        let _ = std::fs::remove_dir_all(&dir);
        let rate = steps as f64 / wall;
        let ideal = c as f64 * 1000.0 / latency_ms.max(1) as f64;
        let per_step_ms = |secs: f64| secs * 1000.0 / steps.max(1) as f64;
        // With every core busy, steps/s cannot exceed cores / (CPU per step, runtime and server together).
        let (server_ms, bound) = match server_cpu {
            Some(s) => {
                let bound = cores as f64 * 1000.0 / (per_step_ms(cpu) + per_step_ms(s)) / ideal;
                (format!("{:.2}", per_step_ms(s)), format!("{:.2}", bound.min(1.0)))
            }
            None => ("(in process)".to_string(), "-".to_string()),
        };
        // The env's share: its reset, step and world_state calls (rendering), timed on the threads that ran them.
        let env_cpu = env_cpu_ns.load(Ordering::Relaxed) as f64 / 1e9;
        println!(
            "| {c} | {} | {steps} | {wall:.1} | {rate:.1} | {ideal:.1} | {:.3} | {:.2} | {:.2} | {:.2} | {server_ms} | \
             {bound} |",
            episodes.len(),
            rate / ideal,
            per_step_ms(cpu),
            per_step_ms(env_cpu),
            per_step_ms(cpu - env_cpu)
        );
        last = Some((c, per_step_ms(cpu)));
    }
    if let Some((c, cpu_ms)) = last.filter(|(_, ms)| *ms > 0.0) {
        // Each core gives 1000 / cpu_ms steps a second; an episode in flight takes a step every latency_ms.
        let feedable = cores as f64 * latency_ms as f64 / cpu_ms;
        println!(
            "\nsizing: this machine's {cores} cores can feed at most about {feedable:.0} episodes in flight at a model latency of \
             {latency_ms} ms ({cpu_ms:.2} ms of CPU per step at C = {c}, the server's CPU not counted). Keep \
             --concurrency at or below that (with S shards on machines like this one, each at or below it); more \
             episodes only queue for the CPU. Latency scales it: at 2 s a step, {:.0}.",
            cores as f64 * 2000.0 / cpu_ms
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn tempfile_dir() -> Result<std::path::PathBuf> {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let dir = std::env::temp_dir().join(format!("praxis-bench-{}-{secs}", std::process::id()));
    Ok(dir)
}

/// `praxis serve-fake` as a child process (killed on drop), replaying `replies` with a fixed latency.
struct ExternalFake {
    child: std::process::Child,
    base_url: String,
    script: std::path::PathBuf,
}

impl ExternalFake {
    fn start(replies: &[praxis_fake_server::ScriptedReply], latency_ms: u64) -> Result<Self> {
        let port = std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
        let script = tempfile_dir()?.with_extension("json");
        std::fs::write(&script, serde_json::to_vec(replies)?)?;
        let child = std::process::Command::new(std::env::current_exe()?)
            .args(["serve-fake", "--port", &port.to_string(), "--latency-ms", &latency_ms.to_string(), "--script"])
            .arg(&script)
            .stderr(std::process::Stdio::null())
            .spawn()?;
        let fake = Self { child, base_url: format!("http://127.0.0.1:{port}/v1"), script };
        for _ in 0..200 {
            if std::net::TcpStream::connect(("127.0.0.1", port)).is_ok() {
                return Ok(fake);
            }
            std::thread::sleep(std::time::Duration::from_millis(25));
        }
        anyhow::bail!("the out-of-process fake server did not start on port {port}")
    }
}

impl Drop for ExternalFake {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.script);
    }
}
