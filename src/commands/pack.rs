//! `praxis pack generate | import-eb | validate | show`.

use std::process::ExitCode;

use anyhow::{Context, Result};
use praxis_episodes::pack::GeneratorInfo;
use praxis_episodes::{GenerateConfig, generate_pack, read_pack, validate, write_pack};

use crate::cli::{EbSuiteArg, PackCommand, Suite};

pub fn run(command: PackCommand) -> Result<ExitCode> {
    match command {
        PackCommand::Generate { out, suite, families, per_family, seed } => {
            let episodes = match suite {
                Suite::Vigil => {
                    let known = praxis_episodes::generate::vigil_families();
                    let families = super::parse_families(&families, &known)?.unwrap_or(known);
                    praxis_episodes::generate::generate_vigil(seed, &families, per_family)?
                }
                Suite::Calls => {
                    let known = praxis_episodes::generate::CALLS_FAMILIES.to_vec();
                    let families = super::parse_families(&families, &known)?.unwrap_or(known);
                    generate_pack(&GenerateConfig { families, per_family, seed })?
                }
                Suite::EbAlfred => praxis_episodes::generate::generate_eb_alfred(seed, per_family)?,
                Suite::EbHabitat => praxis_episodes::generate::generate_eb_habitat(seed, per_family)?,
            };
            let name =
                out.file_stem().map(|s| s.to_string_lossy().into_owned()).context("the pack path needs a file name")?;
            let info = GeneratorInfo { seed, per_family, praxis_version: env!("CARGO_PKG_VERSION").to_string() };
            let manifest = write_pack(&out, &name, &episodes, Some(info))?;
            println!("wrote {} episodes to {} (sha256 {})", manifest.episodes, out.display(), manifest.sha256);
            Ok(ExitCode::SUCCESS)
        }
        PackCommand::ImportEb { splits, suite, out } => {
            let suite = match suite {
                EbSuiteArg::Alfred => praxis_episodes::EbSuite::Alfred,
                EbSuiteArg::Habitat => praxis_episodes::EbSuite::Habitat,
            };
            let (episodes, skipped) = praxis_episodes::import_eb(&splits, suite)?;
            if !skipped.is_empty() {
                println!("skipped (no subset of EB-{}): {}", suite.as_str(), skipped.join(", "));
            }
            let name =
                out.file_stem().map(|s| s.to_string_lossy().into_owned()).context("the pack path needs a file name")?;
            let manifest = write_pack(&out, &name, &episodes, None)?;
            for (family, n) in &manifest.per_family {
                println!("  {family}: {n} episodes");
            }
            println!("wrote {} episodes to {} (sha256 {})", manifest.episodes, out.display(), manifest.sha256);
            Ok(ExitCode::SUCCESS)
        }
        PackCommand::ImportVigil { vigil_root, pack, families, out } => {
            let known = praxis_episodes::generate::vigil_families();
            let families = super::parse_families(&families, &known)?;
            let episodes =
                praxis_episodes::import_vigil::import_vigil(&vigil_root, pack.as_deref(), families.as_deref())?;
            anyhow::ensure!(!episodes.is_empty(), "no episode of VIGIL's pack is of the families asked for");
            let name =
                out.file_stem().map(|s| s.to_string_lossy().into_owned()).context("the pack path needs a file name")?;
            let manifest = write_pack(&out, &name, &episodes, None)?;
            for (family, n) in &manifest.per_family {
                println!("  {family}: {n} episodes");
            }
            let houses = episodes
                .iter()
                .filter(|e| matches!(&e.external, Some(praxis_episodes::External::Vigil(r)) if r.house_file.is_some()))
                .count();
            println!(
                "wrote {} of VIGIL's episodes ({houses} with a ProcTHOR house) to {} (sha256 {})",
                manifest.episodes,
                out.display(),
                manifest.sha256
            );
            Ok(ExitCode::SUCCESS)
        }
        PackCommand::Validate { pack } => {
            let loaded = read_pack(&pack)?;
            let problems = validate(&loaded);
            for p in &problems {
                println!("{}:{}: {}: {}", pack.display(), p.line, p.episode, p.reason);
            }
            if problems.is_empty() {
                println!(
                    "{}: {} episodes, valid (sha256 {})",
                    pack.display(),
                    loaded.episodes.len(),
                    loaded.manifest.sha256
                );
                Ok(ExitCode::SUCCESS)
            } else {
                println!("{} problem(s)", problems.len());
                Ok(ExitCode::from(1))
            }
        }
        PackCommand::Show { pack, episode } => {
            let loaded = read_pack(&pack)?;
            match episode {
                Some(id) => {
                    let e = loaded
                        .episodes
                        .iter()
                        .find(|e| e.id == id)
                        .with_context(|| format!("no episode {id:?} in {}", pack.display()))?;
                    println!("{} ({}){}", e.id, e.family.code(), if e.feasible { "" } else { ", infeasible" });
                    println!("instruction: {}", e.instruction);
                    println!("goal: {}", e.goal.as_ref().map_or("none".to_string(), |g| g.to_string()));
                    println!("expected report: {}", serde_json::to_string(&e.expected_report)?);
                    // The budget as the episode's interface counts it (a skill interface's steps are skills).
                    let budget = praxis_agent::interface::of(&e.interface)?.budget(e);
                    let invalid = budget.max_invalid.or(e.max_invalid);
                    let invalid = invalid.map(|n| format!(", {n} invalid actions")).unwrap_or_default();
                    println!("budget: {} steps{invalid} (oracle {})", budget.max_steps, e.oracle_steps);
                    println!("tags: {}", e.tags.join(", "));
                    if let Some(external) = &e.external {
                        // Another harness's episode: its world and its skill list are its env's, known at reset.
                        println!("external: {}", serde_json::to_string(external)?);
                        return Ok(ExitCode::SUCCESS);
                    }
                    let rooms: Vec<&str> = e.scene.rooms.iter().map(|r| r.name.as_str()).collect();
                    println!("rooms: {}", rooms.join(", "));
                    let objects: Vec<&str> = e.scene.objects.iter().map(|o| o.id.as_str()).collect();
                    println!("objects ({}): {}", objects.len(), objects.join(", "));
                    if e.interface == praxis_episodes::import_eb::SKILLS {
                        // The numbered list the model is shown, one `id: name` a line.
                        let skills = praxis_house::skills::skills_of(&e.scene, e.skill_set);
                        println!("skills ({}):", skills.len());
                        for (id, s) in skills.iter().enumerate() {
                            println!("  {id}: {s}");
                        }
                    }
                }
                None => {
                    let m = &loaded.manifest;
                    println!("{} v{}: {} episodes, sha256 {}", m.name, m.version, m.episodes, m.sha256);
                    for (family, n) in &m.per_family {
                        let infeasible =
                            loaded.episodes.iter().filter(|e| e.family.code() == family && !e.feasible).count();
                        println!("  {family}: {n} episodes ({infeasible} infeasible)");
                    }
                    for e in loaded.episodes.iter().take(8) {
                        println!("  {}: {}", e.id, e.instruction);
                    }
                }
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
