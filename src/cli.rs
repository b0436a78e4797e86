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
    Run(RunArgs),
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
    /// Measure the built-in world: render + step time at 640x480.
    Bench {
        /// Steps to time.
        #[arg(long, default_value_t = 2000)]
        steps: usize,
        /// The pack whose scenes are stepped.
        #[arg(long, default_value = "episodes/packs/house-mini.jsonl")]
        pack: PathBuf,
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
    /// Only these families (comma-separated codes).
    #[arg(long)]
    pub families: Option<String>,
}
