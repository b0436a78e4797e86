//! Command-line arguments.

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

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
    },
    /// Recompute every episode's W, B, outcome and Score from the MCAP recordings alone; exit 1 on any disagreement
    /// with results.jsonl.
    Rescore {
        /// The run directory.
        run_dir: PathBuf,
    },
    /// Print a run's per-family table from its results.jsonl: a run still going, stopped or finished.
    Summary {
        /// The run directory (or its results.jsonl).
        run_dir: PathBuf,
    },
    /// Compare two runs of the same pack episode by episode (two checkpoints, prompts or servers): per family, W and
    /// B of each, B − A, and an exact McNemar test on the episodes where they disagree.
    Compare {
        /// Run A: a run directory (or its results.jsonl).
        a: PathBuf,
        /// Run B: a run directory (or its results.jsonl).
        b: PathBuf,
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
    /// Serve a fake OpenAI-compatible model on 127.0.0.1 (for demos and benchmarks; it runs no model).
    ServeFake(ServeFakeArgs),
    /// Measure a backend's step + world_state time at 640x480 (the built-in world unless --env), or model runs.
    Bench {
        /// Steps to time.
        #[arg(long, default_value_t = 2000)]
        steps: usize,
        /// The backend: house, mujoco, or py:module:Class (py:praxis_sims.testing:NullEnv isolates the bridge).
        #[arg(long, default_value = "house")]
        env: String,
        /// The pack whose scenes are stepped.
        #[arg(long, default_value = "episodes/packs/house-mini.jsonl")]
        pack: PathBuf,
        /// Instead, measure whole model runs against the fake server at these concurrencies (comma-separated).
        #[arg(long)]
        model_concurrency: Option<String>,
        /// The fake server's fixed latency for --model-concurrency, milliseconds.
        #[arg(long, default_value_t = 200)]
        latency_ms: u64,
        /// What --model-concurrency runs record per episode: none, mcap or mcap+rerun (to measure its cost).
        #[arg(long, default_value = "none")]
        record: String,
        /// Run the fake server as a child process, so the CPU per step measured is the runtime's alone.
        #[arg(long)]
        external_fake: bool,
    },
}

/// Pack subcommands.
#[derive(Debug, Subcommand)]
pub enum PackCommand {
    /// Generate a pack of episodes on the built-in house world (each checked by the oracle).
    Generate {
        /// The pack file to write (`NAME.jsonl`; the manifest goes beside it).
        #[arg(long, short)]
        out: PathBuf,
        /// Families, comma-separated codes (PG,DA,VS,SV,AI,SI,SM,CR) or `all`.
        #[arg(long, default_value = "all")]
        families: String,
        /// Episodes per family.
        #[arg(long, default_value_t = 25)]
        per_family: usize,
        /// Root seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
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

/// Built-in policies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PolicyArg {
    /// The privileged planner.
    Oracle,
    /// Seeded random actions.
    Random,
}

/// `praxis run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The pack file.
    pub pack: PathBuf,
    /// A built-in policy instead of a model.
    #[arg(long, value_enum)]
    pub policy: Option<PolicyArg>,
    /// The run directory (default: runs/PACK-POLICY-UNIXTIME).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads for policy runs (default: the number of cores).
    #[arg(long)]
    pub workers: Option<usize>,
    /// The backend: house (built in), mujoco, ai2thor, or py:package.module:Class (the last three need the
    /// `python` feature).
    #[arg(long, default_value = "house")]
    pub env: String,
    /// Only these families (comma-separated codes).
    #[arg(long)]
    pub families: Option<String>,
    /// A TOML run config; flags given on the command line override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The model server's base URL, including /v1 (as OpenAI clients take it).
    #[arg(long)]
    pub model_url: Option<String>,
    /// The served model name.
    #[arg(long)]
    pub model: Option<String>,
    /// Server dialect: vllm, sglang, llamacpp, ollama, openai.
    #[arg(long)]
    pub profile: Option<String>,
    /// Episodes in flight at once.
    #[arg(long)]
    pub concurrency: Option<usize>,
    /// Continue the run in --out: finished episodes are skipped.
    #[arg(long)]
    pub resume: bool,
    /// Re-run only the errored episodes of the run in --out.
    #[arg(long)]
    pub retry_errored: bool,
    /// What the model sees: image, text or both.
    #[arg(long)]
    pub observation: Option<String>,
    /// Tell the model whether each action worked (VIGIL's default is no feedback).
    #[arg(long)]
    pub feedback: bool,
    /// Previous frames sent besides the current one.
    #[arg(long)]
    pub history_frames: Option<usize>,
    /// Frame encoding: jpeg or png.
    #[arg(long)]
    pub image_format: Option<String>,
    /// Send no tool schema; read calls from the reply text.
    #[arg(long)]
    pub no_tools: bool,
    /// Execute every call of a reply in order (multi-action plans).
    #[arg(long)]
    pub plan: bool,
    /// Sampling temperature.
    #[arg(long)]
    pub temperature: Option<f64>,
    /// Nucleus sampling.
    #[arg(long)]
    pub top_p: Option<f64>,
    /// Top-k.
    #[arg(long)]
    pub top_k: Option<u32>,
    /// Completion token cap.
    #[arg(long)]
    pub max_tokens: Option<u32>,
    /// Turn thinking off (chat_template_kwargs.enable_thinking = false).
    #[arg(long)]
    pub no_thinking: bool,
    /// Per-request timeout, seconds.
    #[arg(long)]
    pub timeout_secs: Option<f64>,
    /// Retries for transient server failures.
    #[arg(long)]
    pub max_retries: Option<u32>,
    /// Stop the run after this many episodes in a row end errored, as when the server goes down (default 8; 0:
    /// never). What finished is kept; --retry-errored continues.
    #[arg(long)]
    pub stop_after_errored: Option<u32>,
    /// When such a stop comes with a server that does not answer, wait for it (up to this many seconds in all), then
    /// re-run the errored episodes and go on (default 0: stop at once). For unattended runs whose server restarts.
    #[arg(long, value_name = "SECS")]
    pub wait_for_server_secs: Option<u64>,
    /// What to record per episode: none, mcap or mcap+rerun (default mcap; files in OUT/episodes/).
    #[arg(long)]
    pub record: Option<String>,
    /// Keep recorded frames smaller than the model's: SCALE:QUALITY, e.g. 2:70 (half size, JPEG 70). The hash
    /// recorded is still of the frame the model saw.
    #[arg(long)]
    pub log_frames: Option<String>,
    /// Shorthand for --record mcap+rerun: a Rerun .rrd beside each MCAP, written while running.
    #[arg(long, conflicts_with = "record")]
    pub rerun: bool,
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
}
