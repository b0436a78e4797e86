//! Command-line arguments.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::settings::RunFlags;

/// Run a vision-language model as an embodied agent in closed loop, and score what it did.
#[derive(Debug, Parser)]
#[command(name = "praxis", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Generate, validate or inspect episode packs.
    Pack {
        /// What to do with packs.
        #[command(subcommand)]
        command: PackCommand,
    },
    /// Run a pack and score it.
    Run(Box<RunArgs>),
    /// Render an episode's first view to PNG, with its text description.
    Render {
        /// The pack.
        pack: PathBuf,
        /// Episode id.
        #[arg(long)]
        episode: String,
        /// Output folder.
        #[arg(long, default_value = "renders")]
        out: PathBuf,
        /// Category text on the frame (off: ID-nolabels.png).
        #[arg(long, value_enum, default_value = "on")]
        labels: crate::config::Labels,
    },
    /// Recompute every episode's W, B, outcome and Score from the MCAP recordings alone; exit 1 on any disagreement
    /// with results.jsonl.
    Rescore {
        /// The run directory.
        run_dir: PathBuf,
    },
    /// Read a run directory VIGIL wrote (traces/, scores/, aggregate_score.json), settle every trace again by
    /// VIGIL's rules as praxis holds them, and list every difference from VIGIL's own files; exit 1 on any.
    ImportVigilRun {
        /// The run directory.
        dir: PathBuf,
        /// A praxis run directory to make of it: results.jsonl and the summaries (for praxis summary and
        /// compare), and under vigil/ praxis's settlement in VIGIL's layout with the differences found.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Join the shards of a sharded run (praxis run --shard) into its run directory: results in pack order, the
    /// manifest, the summaries recomputed from every episode. Exit 3 naming the shards still missing.
    Merge {
        /// The run directory the shards share.
        run_dir: PathBuf,
    },
    /// Write a run as the files trainers read.
    Export {
        /// What to export.
        #[command(subcommand)]
        what: ExportCommand,
    },
    /// Print a run's per-family table from its results.jsonl: a run still going, stopped or finished.
    Summary {
        /// The run directory (or its results.jsonl).
        run_dir: PathBuf,
        /// `table`: praxis's table. A benchmark's layout, written under --out: `embodiedbench`, a skill run's
        /// figures as EmbodiedBench's evaluators write them (per subset `SUBSET/results/episode_N_final_res.json`
        /// and `SUBSET/summary.json`, every key's mean as its summarize_result.py computes it); `vigil`, a VIGIL run's
        /// `aggregate_score.json`, `scores/<id>.score.json` and, for recorded episodes, `traces/<id>.json`.
        #[arg(long, default_value = "table")]
        format: String,
        /// Where a layout is written (default: RUN_DIR/FORMAT).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Compare two runs of the same pack episode by episode (two checkpoints, prompts or servers): per family, W and
    /// B of each, run 2 − run 1, and an exact McNemar test on the episodes where they disagree.
    Compare {
        /// Run 1: a run directory (or its results.jsonl).
        run_1: PathBuf,
        /// Run 2: a run directory (or its results.jsonl).
        run_2: PathBuf,
        /// Also write the two runs' chart side by side (W, B, report accuracy per family, 95 % intervals) here.
        #[arg(long, value_name = "FILE.svg")]
        svg: Option<PathBuf>,
        /// Print the comparison as JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also list, per family, the episodes whose B differs between the runs (the ones worth replaying).
        #[arg(long)]
        episodes: bool,
    },
    /// Check a recorded episode: with --resim, replay its actions in a fresh world and compare every frame and
    /// predicate.
    Replay {
        /// The episode's MCAP file.
        recording: PathBuf,
        /// Re-simulate and compare.
        #[arg(long)]
        resim: bool,
        /// Re-simulate and write each step's frame to this folder as PNG, with the click drawn on it.
        #[arg(long)]
        png: Option<PathBuf>,
        /// Write a Rerun recording (.rrd) of the episode here (needs the `rerun` feature).
        #[arg(short = 'o', long = "out")]
        rrd: Option<PathBuf>,
        /// Open the .rrd in the Rerun viewer when `rerun` is on PATH (never required).
        #[arg(long, requires = "rrd")]
        spawn: bool,
        /// The backend to re-simulate on (default: the one named in the recording's header).
        #[arg(long)]
        env: Option<String>,
    },
    /// Serve a pack's episodes to trainers over OpenEnv's protocol (reset, step, state on a WebSocket at /ws):
    /// each client plays episodes through praxis run's loop, shown the request a model would be sent.
    Serve(Box<ServeArgs>),
    /// Serve a fake OpenAI-compatible model on 127.0.0.1 (for demos and benchmarks; it runs no model).
    ServeFake(ServeFakeArgs),
    /// Check a backend against the env contract (determinism, resets, hostile actions, skills, the report) over a
    /// pack's episodes, the first of each family unless --episodes; exit 1 naming what does not conform.
    CheckEnv(CheckEnvArgs),
    /// A worker process holding Python envs for a run, a server or a bench (--env-workers): started by praxis
    /// itself, with its socket as stdin.
    #[command(hide = true)]
    EnvWorker(EnvWorkerArgs),
    /// Measure a backend's step + world_state time at 640x480 (the built-in world unless --env), or model runs.
    Bench {
        /// Steps to time.
        #[arg(long, default_value_t = 2000)]
        steps: usize,
        /// The backend: house, mujoco, or py:module:Class (py:praxis_sims.testing:NullEnv isolates the bridge).
        #[arg(long, default_value = "house")]
        env: String,
        /// The pack whose scenes are stepped.
        #[arg(long, default_value = "episodes/packs/calls-mini.jsonl")]
        pack: PathBuf,
        /// Instead, measure whole model runs against the fake server at these concurrencies (comma-separated).
        #[arg(long)]
        model_concurrency: Option<String>,
        /// The fake server's fixed latency for --model-concurrency, milliseconds.
        #[arg(long, default_value_t = 200)]
        latency_ms: u64,
        /// What --model-concurrency runs record per episode (to measure its cost).
        #[arg(long, value_enum, default_value = "none")]
        record: praxis_episodes::record::RecordMode,
        /// Run the fake server as a child process, so the CPU per step measured is the runtime's alone.
        #[arg(long)]
        external_fake: bool,
        /// Instead, the throughput of 1, 2, ... N envs stepped at once, in process and each in a worker process
        /// (a Python backend's scaling over cores).
        #[arg(long, value_name = "N", conflicts_with = "model_concurrency")]
        env_workers: Option<usize>,
    },
}

/// `praxis check-env`.
#[derive(Debug, clap::Args)]
pub struct CheckEnvArgs {
    /// The pack whose episodes are checked.
    pub pack: PathBuf,
    /// The backend: house, mujoco or py:package.module:Class.
    #[arg(long, default_value = "house")]
    pub env: String,
    /// Keyword arguments for a Python backend's constructor, a JSON object.
    #[arg(long, value_name = "JSON")]
    pub env_args: Option<String>,
    /// Only these episodes (comma-separated ids).
    #[arg(long)]
    pub episodes: Option<String>,
}

/// `praxis env-worker`: what its parent passes it.
#[derive(Debug, clap::Args)]
pub struct EnvWorkerArgs {
    /// The backend its envs are.
    #[arg(long)]
    pub env: String,
    /// Their constructor's keyword arguments, a JSON object.
    #[arg(long)]
    pub env_args: Option<String>,
    /// The Python whose packages they import.
    #[arg(long)]
    pub env_python: Option<PathBuf>,
    /// The worker's address-space limit, MiB.
    #[arg(long)]
    pub memory_mb: Option<u64>,
    /// Category text on the frames.
    #[arg(long, value_enum, default_value = "on")]
    pub labels: crate::config::Labels,
}

/// What `praxis export` writes.
#[derive(Debug, clap::Subcommand)]
pub enum ExportCommand {
    /// Every model turn of a run made with --record-tokens, as the token ids and logprobs the server gave, never
    /// tokenised again: praxis's JSONL (one episode a line; turns, images by hash, rewards B, W, progress, each
    /// step's validity, and the whole episode as one sequence with its loss mask when its turns extend each other),
    /// TRL's or verifiers' rows, or chat transcripts for SFT. Frames are written once each into FILE's stem +
    /// `.frames/`, from the run's recordings.
    Rollouts(ExportRolloutsArgs),
}

/// `praxis export rollouts`.
#[derive(Debug, clap::Args)]
pub struct ExportRolloutsArgs {
    /// The run directory.
    pub run: PathBuf,
    /// The layout.
    #[arg(long, value_enum, default_value = "jsonl")]
    pub format: praxis_export::ExportFormat,
    /// The file written.
    #[arg(long)]
    pub out: PathBuf,
    /// Only these families (comma-separated codes, or all).
    #[arg(long)]
    pub families: Option<String>,
    /// Only these outcomes (comma-separated: verified_success, correct_abstention, unsupported_commitment,
    /// post_attainment_drift, missed_execution, errored; default every one but errored, and for `messages` the
    /// B = 1 episodes).
    #[arg(long)]
    pub outcomes: Option<String>,
    /// The reward each row carries.
    #[arg(long, value_enum, default_value = "b")]
    pub reward: praxis_export::RewardChoice,
    /// Write no frame files (images keep their hashes).
    #[arg(long)]
    pub no_frames: bool,
}

/// A generator's suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Suite {
    /// VIGIL's eight families as VIGIL defines them (its interface, conditions, templates and budgets) on
    /// praxis's house scenes.
    Vigil,
    /// praxis's own function-call families (the function-call interface's suite: changes of state, searches,
    /// questions answered yes or no, infeasible episodes), under VIGIL's family codes.
    Calls,
    /// EB-ALFRED-like: base, common sense, complex, spatial, visual, long horizon; skills and JSON plans.
    EbAlfred,
    /// EB-Habitat-like: the same six subsets, receptacle-centred rearrangement skills on one house layout.
    EbHabitat,
}

/// Pack subcommands.
#[derive(Debug, Subcommand)]
pub enum PackCommand {
    /// Generate a pack of episodes on the built-in house world (each checked by the oracle).
    Generate {
        /// The pack file to write (`NAME.jsonl`; the manifest goes beside it).
        #[arg(long, short)]
        out: PathBuf,
        /// Which suite: VIGIL's families, praxis's function-call families, or an EmbodiedBench-like skill suite.
        #[arg(long, value_enum, default_value = "vigil")]
        suite: Suite,
        /// Families, comma-separated codes (PG,DA,VS,SV,AI,SI,SM,CR) or `all` (the VIGIL and calls suites only).
        #[arg(long, default_value = "all")]
        families: String,
        /// Episodes per family.
        #[arg(long, default_value_t = 25)]
        per_family: usize,
        /// Root seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Make a pack of EmbodiedBench's own episodes from its splits file (subset -> episodes), to run with
    /// `--env py:praxis_sims.embodiedbench:EBAlfred` (or `:EBHabitat`): each episode keeps its subset and index.
    ImportEb {
        /// The splits file (EB-ALFRED: `embodiedbench/envs/eb_alfred/data/splits/splits.json`).
        splits: PathBuf,
        /// Which suite the file lists.
        #[arg(long, value_enum)]
        suite: EbSuiteArg,
        /// The pack file to write (`NAME.jsonl`; the manifest goes beside it).
        #[arg(long, short)]
        out: PathBuf,
    },
    /// Make a pack of VIGIL's own episodes from a VIGIL checkout: references to each episode's files with their
    /// SHA-256, in VIGIL's pack order, checked as VIGIL's runner finds them (to run with VIGIL's env, issue 37).
    ImportVigil {
        /// The VIGIL checkout (or its data directory).
        vigil_root: PathBuf,
        /// VIGIL's pack file (default: its canonical pack, data/benchmark/packs/mixed_mainline_manual_revised_1000_v2.json).
        #[arg(long)]
        pack: Option<PathBuf>,
        /// Only these families (comma-separated codes: PG, DA, VS, SV, AI, SI, SM, CR; or all).
        #[arg(long, default_value = "all")]
        families: String,
        /// The pack file to write (`NAME.jsonl`; the manifest goes beside it).
        #[arg(long, short)]
        out: PathBuf,
    },
    /// Check a pack: schema, unique ids, known objects, budgets, feasibility flags.
    Validate {
        /// The pack file.
        pack: PathBuf,
    },
    /// Summarise a pack, or print one episode.
    Show {
        /// The pack file.
        pack: PathBuf,
        /// Print this episode in full.
        #[arg(long)]
        episode: Option<String>,
    },
}

/// EmbodiedBench's suites, for `praxis pack import-eb`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EbSuiteArg {
    /// EB-ALFRED.
    Alfred,
    /// EB-Habitat.
    Habitat,
}

/// `praxis run`: what to run and how. Every setting is also a key of the `--config` file (see
/// [`crate::config::RunConfig`]); flags given here override the file.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The pack file.
    pub pack: PathBuf,
    /// A TOML run config; flags given on the command line override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Continue the run in --out: finished episodes are skipped (refused for a run made with other settings).
    #[arg(long)]
    pub resume: bool,
    /// Re-run only the errored episodes of the run in --out.
    #[arg(long)]
    pub retry_errored: bool,
    /// Write a new run into --out even though it holds other files and no praxis run (refused otherwise).
    #[arg(long)]
    pub reuse_dir: bool,
    /// Run shard I of N (I/N, 0 <= I < N) of the pack into --out/shards/I-of-N/, or `auto`: from PRAXIS_SHARD,
    /// a Kubernetes Indexed Job (JOB_COMPLETION_INDEX, PRAXIS_NUM_SHARDS) or a Slurm array (SLURM_ARRAY_TASK_ID,
    /// SLURM_ARRAY_TASK_COUNT). A complete shard exits 0 at once; a restarted one resumes. Join with praxis merge.
    #[arg(long, value_name = "I/N|auto")]
    pub shard: Option<String>,
    /// The settings.
    #[command(flatten)]
    pub settings: RunFlags,
}

/// `praxis serve`: what is served and how. The run settings (`--config` and the flags of praxis run that build the
/// prompt, read replies, pick the backend, families and recordings) are praxis run's; flags that choose who acts
/// or pace a run (`--policy`, `--model-url`, `--concurrency`, ...) are refused, since the client acts.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// The pack file.
    pub pack: PathBuf,
    /// A TOML run config; flags given on the command line override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The address to listen on (127.0.0.1: this machine only; 0.0.0.0 for a cluster's trainers).
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// The port (0 picks a free one; the address is printed on the first line).
    #[arg(long, default_value_t = 8000)]
    pub port: u16,
    /// Sessions open at once, each with its own env; the next client is refused with CAPACITY_REACHED.
    #[arg(long, default_value_t = 64)]
    pub max_sessions: usize,
    /// Close a session after this long without a message (its play written errored as abandoned).
    #[arg(long, default_value_t = 600.0)]
    pub idle_timeout_secs: f64,
    /// The largest message read from a client, bytes.
    #[arg(long, default_value_t = 4 << 20)]
    pub max_message_bytes: usize,
    /// The reward steps return: success (1 at the end when the goal holds), progress (each step's change in the
    /// fraction of the goal's parts met, the first step's from 0: they sum to the final progress), b (VIGIL's B at
    /// the end: the goal and a truthful report).
    #[arg(long, value_enum, default_value = "success")]
    pub reward: praxis_serve::RewardKind,
    /// The run settings.
    #[command(flatten)]
    pub settings: RunFlags,
}

/// `praxis serve-fake`.
#[derive(Debug, clap::Args)]
pub struct ServeFakeArgs {
    /// Answer with the oracle's actions for this pack's episodes.
    #[arg(long)]
    pub pack: Option<PathBuf>,
    /// Reply shape: tool_calls, reasoning_content, hermes, qwen_xml, answer_text, fenced_json.
    #[arg(long, default_value = "tool_calls")]
    pub shape: String,
    /// In the token fields a request asks for, template the conversation as Qwen3's template does: earlier
    /// replies' `<think>` blocks dropped (a history rewrite for the append-only check to find).
    #[arg(long)]
    pub rewrite_history: bool,
    /// Or replay this JSON file of scripted replies ([{"status": 200, "body": {...}, "delay_ms": 0}]), cycling.
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Port on 127.0.0.1 (0 picks one).
    #[arg(long, default_value_t = 8011)]
    pub port: u16,
    /// Latency added to every reply, milliseconds.
    #[arg(long, default_value_t = 0)]
    pub latency_ms: u64,
    /// Fraction of requests that fail (500, 429 or a stall).
    #[arg(long, default_value_t = 0.0)]
    pub fault_rate: f64,
    /// Or answer every chat request with a hostile reply, for testing a client: oversized, endless, drip,
    /// invalid_utf8, wrong_content_type, deep_nesting, nan_arguments, huge_numbers, many_tool_calls.
    #[arg(long, conflicts_with_all = ["pack", "script"])]
    pub hostile: Option<String>,
    /// With --hostile, answer GET /models the same way (the check a run makes before it starts).
    #[arg(long, requires = "hostile")]
    pub hostile_models: bool,
}
