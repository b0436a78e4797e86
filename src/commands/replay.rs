//! `praxis rescore RUN_DIR` and `praxis replay EPISODE.mcap [--resim]`.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use praxis_agent::replay::{rescore as rescore_one, resimulate};
use praxis_agent::results::EpisodeResult;
use praxis_episodes::read_recording;

pub fn rescore(run_dir: &Path) -> Result<ExitCode> {
    let (_, results) = super::run_files::read_run(run_dir)?;
    let rows: BTreeMap<String, EpisodeResult> = results.into_iter().map(|r| (r.id.clone(), r)).collect();
    let dir = run_dir.join("episodes");
    if !dir.is_dir() {
        bail!("{} has no episodes/ recordings: the run was made with --record none", run_dir.display());
    }
    let mut files: Vec<_> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    let (mut agree, mut disagree, mut incomplete) = (0, 0, 0);
    for f in &files {
        let rec = read_recording(f)?;
        // The row a recording belongs to is the name it was written under: its episode's id in a run, the play's
        // (`ID.play2`, ...) in a served run, whose recordings of one episode share its id in their headers.
        let stem = f.file_stem().map(|s| s.to_string_lossy().into_owned());
        let id = stem.as_ref().unwrap_or(&rec.header.episode.id);
        let Some(score) = rescore_one(&rec) else {
            incomplete += 1;
            println!("{id}: recording cut off before its end (the run was interrupted)");
            continue;
        };
        match rows.get(id) {
            Some(r)
                if r.w == score.w
                    && r.b == score.b
                    && r.outcome == score.outcome
                    && r.report_correct == score.report_correct
                    && r.spl_b == score.spl_b =>
            {
                agree += 1
            }
            Some(r) => {
                disagree += 1;
                println!(
                    "{id}: results.jsonl says W {} B {} {} report correct {} SPL-B {:.3}; the recording gives W {} \
                     B {} {} report correct {} SPL-B {:.3}",
                    w_text(r.w),
                    r.b,
                    r.outcome.as_str(),
                    r.report_correct,
                    r.spl_b,
                    w_text(score.w),
                    score.b,
                    score.outcome.as_str(),
                    score.report_correct,
                    score.spl_b
                );
            }
            None => {
                disagree += 1;
                println!("{id}: recorded but missing from results.jsonl");
            }
        }
    }
    println!("{agree} agree, {disagree} disagree, {incomplete} incomplete, of {} recordings", files.len());
    Ok(if disagree == 0 { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

pub fn replay(
    path: &Path,
    resim: bool,
    png: Option<&Path>,
    rrd: Option<&Path>,
    spawn: bool,
    env: Option<&str>,
) -> Result<ExitCode> {
    let rec = read_recording(path)?;
    let backend = env.unwrap_or(&rec.header.env).to_string();
    let (env_args, labels) = super::envs::made_with_of(rec.header.env_made_with.as_ref());
    // Constructor arguments are the recorded backend's; on another backend only the labels setting carries over.
    let env_args = env_args.filter(|_| backend == rec.header.env);
    let setup = super::envs::EnvSetup { labels, ..super::envs::EnvSetup::in_process() };
    let make_env = || -> Result<Box<dyn praxis_envs::Env>> {
        super::envs::factory(&backend, env_args.as_deref(), &setup)?
            .make()
            .with_context(|| format!("starting the {backend} env to re-simulate"))
    };
    if let Some(out) = rrd {
        write_rrd(&rec, out)?;
        println!("wrote the Rerun recording {}", out.display());
        if spawn {
            spawn_viewer(out);
        }
    }
    if let Some(dir) = png {
        let written = praxis_agent::replay::write_overlay_pngs(&rec, dir, make_env()?.as_mut())?;
        println!("wrote {written} PNG frames to {}", dir.display());
    }
    let e = &rec.header.episode;
    println!("{} ({}): {}", e.id, e.family.code(), e.instruction);
    println!(
        "{} steps recorded, {} frames; summary: {}",
        rec.steps.len(),
        rec.frames.len(),
        rec.summary.as_ref().map_or("none (cut off)".to_string(), |s| format!(
            "W {} B {} {}",
            w_text(s.w),
            s.b,
            s.outcome
        ))
    );
    if !resim && png.is_none() && rrd.is_none() {
        for s in &rec.steps {
            println!(
                "  {:>3} {} {}",
                s.step,
                s.action.as_ref().map_or("(unusable reply)".to_string(), |a| a.to_string()),
                if s.valid { "" } else { "[invalid]" }
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    if !resim {
        return Ok(ExitCode::SUCCESS);
    }
    match resimulate(&rec, make_env()?.as_mut()) {
        Ok(n) => {
            println!(
                "re-simulation matches the recording: {n} steps, every frame hash and predicate, and every judgement \
                 where the benchmark judges steps"
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(m) => {
            println!("re-simulation differs from the recording at {m}");
            Ok(ExitCode::from(1))
        }
    }
}

#[cfg(feature = "rerun")]
fn write_rrd(rec: &praxis_episodes::Recording, out: &Path) -> Result<()> {
    Ok(praxis_episodes::record::write_rrd(rec, out)?)
}

#[cfg(not(feature = "rerun"))]
fn write_rrd(_: &praxis_episodes::Recording, _: &Path) -> Result<()> {
    Err(praxis_episodes::record::RecordError::RerunNotBuilt.into())
}

/// Opens the viewer on the file when `rerun` is on PATH; never required, so a missing viewer is only a note.
fn spawn_viewer(rrd: &Path) {
    match std::process::Command::new("rerun").arg(rrd).spawn() {
        Ok(_) => println!("opened the Rerun viewer"),
        Err(e) => eprintln!("could not start `rerun` ({e}): install it with `pip install rerun-sdk==0.36.3`"),
    }
}

/// W as a person reads it: it is undefined for an infeasible episode, where only the report is scored.
fn w_text(w: Option<bool>) -> String {
    w.map_or("n/a (infeasible)".to_string(), |w| w.to_string())
}
