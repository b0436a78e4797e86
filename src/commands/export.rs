//! `praxis export rollouts`: a run as the files trainers read (praxis-export does the work).

use std::process::ExitCode;

use anyhow::Result;
use praxis_agent::score::Outcome;

use crate::cli::{ExportCommand, ExportRolloutsArgs};

pub fn run(command: ExportCommand) -> Result<ExitCode> {
    match command {
        ExportCommand::Rollouts(args) => rollouts(&args),
    }
}

/// The flags that give the export what it lacks (the library says what in words).
fn flags_that_fix(e: &praxis_export::ExportError) -> &'static str {
    use praxis_export::{ExportError, RolloutError};
    match e {
        ExportError::Rollout(RolloutError::NoTokens { .. }) => " (run praxis run with --record-tokens)",
        ExportError::MissingFrame { .. } => " (run with --record mcap and no --log-frames, or export with --no-frames)",
        _ => "",
    }
}

fn rollouts(args: &ExportRolloutsArgs) -> Result<ExitCode> {
    let (dir, rows) = super::run_files::read_run(&args.run)?;
    // Any suite's family, or one of the run's own: a code of none is a typo, refused.
    let suites = praxis_agent::interface::ALL.iter().flat_map(|i| i.families()).map(|f| f.family);
    let mut known: Vec<praxis_episodes::Family> = rows.iter().map(|r| r.family.clone()).chain(suites).collect();
    known.sort();
    known.dedup();
    let families = args.families.as_deref().map(|f| super::parse_families(f, &known)).transpose()?.flatten();
    let outcomes = args.outcomes.as_deref().map(parse_outcomes).transpose()?;
    let options = praxis_export::ExportOptions {
        format: args.format,
        out: args.out.clone(),
        families,
        outcomes,
        reward: args.reward,
        no_frames: args.no_frames,
    };
    let report = praxis_export::export(&dir, &rows, &options).map_err(|e| {
        let flags = flags_that_fix(&e);
        anyhow::Error::new(e).context(format!("exporting {} to {}{flags}", dir.display(), args.out.display()))
    })?;
    let frames = if report.frames > 0 {
        format!(", {} frames in {}", report.frames, praxis_export::frames_dir_of(&args.out).display())
    } else {
        String::new()
    };
    println!(
        "wrote {} rows of {} episodes ({} as one sequence; {} left out by the filters) to {}{frames}",
        report.rows,
        report.episodes,
        report.sequences,
        report.left_out,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn parse_outcomes(text: &str) -> Result<Vec<Outcome>> {
    let names: Vec<&str> = Outcome::ALL.iter().map(|o| o.as_str()).collect();
    text.split(',')
        .map(|name| {
            let name = name.trim();
            praxis_envs::variant_name::from_variant_name::<Outcome>(name)
                .ok_or_else(|| anyhow::anyhow!("unknown outcome {name:?}: use {}", names.join(", ")))
        })
        .collect()
}
