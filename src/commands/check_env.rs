//! `praxis check-env PACK --env BACKEND`: the conformance check every backend passes (`praxis_envs::check_env`),
//! run on a backend of the user's (or one of praxis's) over a pack's episodes, as the runs' own interface wraps it.
//! A function-call episode of a house scene replays the oracle's own actions on the backend; any other episode
//! replays the first skills of its list.

use std::process::ExitCode;

use anyhow::Result;
use praxis_envs::{Action, Env, check_env, rollout};
use praxis_episodes::Episode;

use super::envs::{EnvSetup, factory};
use crate::cli::CheckEnvArgs;

/// The seed every check runs with (the check compares two runs of one seed, so any one serves).
const SEED: u64 = 3;

pub fn run(args: &CheckEnvArgs) -> Result<ExitCode> {
    let pack = super::load_valid_pack(&args.pack)?;
    let mut episodes: Vec<&Episode> = match &args.episodes {
        Some(ids) => {
            let ids: Vec<&str> = ids.split(',').map(str::trim).collect();
            if let Some(missing) = ids.iter().find(|id| !pack.episodes.iter().any(|e| e.id == **id)) {
                anyhow::bail!("{}: no episode {missing}", args.pack.display());
            }
            pack.episodes.iter().filter(|e| ids.contains(&e.id.as_str())).collect()
        }
        // The first episode of each family, in pack order.
        None => {
            let mut first = Vec::new();
            for e in &pack.episodes {
                if !first.iter().any(|f: &&Episode| f.family == e.family) {
                    first.push(e);
                }
            }
            first
        }
    };
    episodes.sort_by(|a, b| a.id.cmp(&b.id));
    let setup = EnvSetup { labels: true, ..EnvSetup::in_process() };
    let made = factory(&args.env, args.env_args.as_deref(), &setup)?;
    let mut failed = 0;
    for episode in &episodes {
        let interface = praxis_agent::interface::of(&episode.interface)?;
        let mut make = || made.make().map(|env| interface.env(env, episode));
        let actions = match oracle_actions(&mut make, episode) {
            Ok(a) => a,
            Err(e) => {
                failed += 1;
                println!("{}: the backend could not be made or reset: {e}", episode.id);
                continue;
            }
        };
        match check_env(&mut make, &episode.task(), SEED, &actions) {
            Ok(r) => println!(
                "{}: conforms ({} actions replayed, {} of them valid; {} hostile; {} skills)",
                episode.id, r.replayed_steps, r.valid_steps, r.hostile_steps, r.skill_steps
            ),
            Err(e) => {
                failed += 1;
                println!("{}: does not conform: {e}", episode.id);
            }
        }
    }
    println!("check-env {}: {} of {} episodes conform", args.env, episodes.len() - failed, episodes.len());
    Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// What the check replays: the oracle's actions on this backend (its clicks name this backend's pixels; VIGIL's
/// oracle for an episode of VIGIL's, which grounds and labels), without its final report (the check sends its own);
/// for skill episodes, the first three skills.
fn oracle_actions(
    make: &mut dyn FnMut() -> Result<Box<dyn Env>, praxis_envs::EnvError>,
    episode: &Episode,
) -> Result<Vec<Action>, praxis_envs::EnvError> {
    if episode.interface == praxis_episodes::import_eb::SKILLS || episode.external.is_some() {
        return Ok((0..3).map(|id| Action::Skill { id }).collect());
    }
    let mut env = make()?;
    let mut oracle: Box<dyn praxis_envs::Policy> = match praxis_episodes::generate::VigilOracle::new(episode) {
        Some(vigil) => Box::new(vigil),
        None => Box::new(episode.oracle()),
    };
    let run = rollout(env.as_mut(), oracle.as_mut(), &episode.task(), SEED, episode.goal.as_ref(), episode.max_steps);
    let mut actions: Vec<Action> = run.steps.into_iter().map(|s| s.action).collect();
    if matches!(actions.last(), Some(Action::Report { .. })) {
        actions.pop();
    }
    Ok(actions)
}
