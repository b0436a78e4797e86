//! `praxis import-vigil-run DIR`: a run directory VIGIL wrote (`traces/`, `scores/`, `aggregate_score.json`; the
//! runner's traces and the converted archives' alike, one schema), each trace settled again by VIGIL's rules as
//! praxis holds them (praxis-vigil's `settle_trace` and Score), and every difference from VIGIL's own score files
//! and aggregate listed. Exit 1 when there is one.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use praxis_vigil::aggregate::Scored;
use praxis_vigil::trace::Trace;
use serde_json::Value;

fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))
}

/// `out` as a praxis run directory of the imported run: its results rows (praxis's figures from VIGIL's
/// settlements, which `praxis summary` and `praxis compare` read), its summaries, and under `vigil/` praxis's
/// settlement of it in VIGIL's layout with the differences found, and under `episodes/` a recording of each episode
/// whose frames VIGIL saved (for `praxis replay`).
fn write_run(
    dir: &Path,
    out: &Path,
    settled: &[(Trace, Scored)],
    aggregate: &Value,
    differences: &[String],
) -> Result<()> {
    let pretty = |v: &Value| serde_json::to_string_pretty(v).map(|t| t + "\n");
    let vigil = out.join("vigil");
    std::fs::create_dir_all(vigil.join("scores")).with_context(|| format!("creating {}", vigil.display()))?;
    std::fs::write(vigil.join("aggregate_score.json"), pretty(aggregate)?)
        .with_context(|| format!("writing {}", vigil.display()))?;
    let mut rows = Vec::new();
    let mut recorded = Vec::new();
    for (trace, s) in settled {
        let id = &trace.episode_id;
        let path = praxis_episodes::file_in(&vigil.join("scores"), id, "score.json")
            .map_err(|why| anyhow::anyhow!("episode id {id:?} cannot name a file: {why}"))?;
        std::fs::write(&path, pretty(&praxis_vigil::referee::score_file(id, s))?)
            .with_context(|| format!("writing {}", path.display()))?;
        match praxis_vigil::verdict::family_code(&s.family).map(praxis_episodes::Family::known) {
            Some(family) => {
                let row = praxis_agent::interface::imported_row(id, family, s);
                recorded.push((trace, row.clone()));
                rows.push(row);
            }
            None => eprintln!("{id}: VIGIL family {:?} is none of VIGIL's eight: left out of the rows", s.family),
        }
    }
    std::fs::write(vigil.join("differences.txt"), differences.join("\n") + "\n")
        .with_context(|| format!("writing {}", vigil.display()))?;
    rows.sort_by(|a, b| a.id.cmp(&b.id));
    let mut lines = String::new();
    for r in &rows {
        lines.push_str(&serde_json::to_string(r)?);
        lines.push('\n');
    }
    std::fs::write(out.join("results.jsonl"), lines).with_context(|| format!("writing {}", out.display()))?;
    let name = dir.file_name().map_or_else(|| "vigil-run".to_string(), |n| n.to_string_lossy().into_owned());
    let ids: Vec<&str> = rows.iter().map(|r| r.id.as_str()).collect();
    let pack = praxis_agent::results::PackId {
        name: format!("vigil:{name}"),
        sha256: praxis_episodes::pack::sha256_hex(ids.join("\n").as_bytes()),
    };
    let header = format!(
        "# {} ({} episodes imported from VIGIL's run {}; SPL-B needs praxis's oracle and is 0 here)",
        pack.name,
        rows.len(),
        dir.display()
    );
    super::publish(out, &pack, &rows, &header, &[])?;
    let recordings = super::import_vigil_frames::write_recordings(dir, out, &recorded, &pack.name)?;
    println!(
        "a praxis run directory of the imported run written to {}, with {recordings} recording(s) of VIGIL's frames",
        out.display()
    );
    Ok(())
}

pub fn run(dir: &Path, out: Option<&Path>) -> Result<ExitCode> {
    let traces_dir = dir.join("traces");
    let mut paths: Vec<PathBuf> = match std::fs::read_dir(&traces_dir) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect(),
        Err(e) => bail!(
            "{}: {e}\nfix: give the directory a VIGIL run wrote (it holds traces/, scores/ and aggregate_score.json)",
            traces_dir.display()
        ),
    };
    paths.sort();
    if paths.is_empty() {
        bail!("{} holds no trace (traces/<id>.json)", traces_dir.display());
    }
    let mut settled: Vec<(Trace, Scored)> = Vec::new();
    let mut differences: Vec<String> = Vec::new();
    let mut unscored: Vec<String> = Vec::new();
    for path in &paths {
        let trace = match praxis_vigil::trace::parse_trace(&read_json(path)?) {
            Ok(t) => t,
            Err(e) => {
                differences.push(format!("{}: {e}", path.display()));
                continue;
            }
        };
        // VIGIL scores only finished traces without an infrastructure error (it reruns the others).
        if let Err(why) = praxis_vigil::trace::validate_completed(&trace) {
            unscored.push(format!("{}: {why}", trace.episode_id));
            continue;
        }
        let settlement = match praxis_vigil::trace::settle_trace(&trace) {
            Ok((s, _)) => s,
            Err(e) => {
                differences.push(format!("{}: {e}", trace.episode_id));
                continue;
            }
        };
        let scored = praxis_vigil::trace::scored(&trace, settlement);
        let ours = praxis_vigil::referee::score_file(&trace.episode_id, &scored);
        let score_path = dir.join("scores").join(format!("{}.score.json", trace.episode_id));
        if score_path.exists() {
            let theirs = read_json(&score_path)?;
            for (key, theirs, ours) in praxis_vigil::referee::score_differences(&ours, &theirs) {
                differences
                    .push(format!("{}: {key} is {theirs} in VIGIL's score file, {ours} by praxis", trace.episode_id));
            }
        }
        settled.push((trace, scored));
    }
    let scored: Vec<Scored> = settled.iter().map(|(_, s)| s.clone()).collect();
    let by_id: Vec<(String, Scored)> = settled.iter().map(|(t, s)| (t.episode_id.clone(), s.clone())).collect();
    let aggregate = praxis_vigil::aggregate::aggregate(&scored).to_json();
    let aggregate_path = dir.join("aggregate_score.json");
    if aggregate_path.exists() {
        let theirs = read_json(&aggregate_path)?;
        for (key, theirs, ours) in praxis_vigil::referee::aggregate_differences(&aggregate, &theirs) {
            differences.push(format!("aggregate_score.json: {key} is {theirs} in VIGIL's, {ours} by praxis"));
        }
    }
    println!("{}: {} trace(s) settled, {} not scored", dir.display(), settled.len(), unscored.len());
    for u in &unscored {
        println!("  not scored (as VIGIL does not score it): {u}");
    }
    println!("\n{}", praxis_agent::interface::vigil_figures_table(&by_id));
    if let Some(out) = out {
        write_run(dir, out, &settled, &aggregate, &differences)?;
    }
    if differences.is_empty() {
        println!("every settlement, score and aggregate agrees with VIGIL's files");
        return Ok(ExitCode::SUCCESS);
    }
    println!("{} difference(s) from VIGIL's files:", differences.len());
    for d in &differences {
        println!("  {d}");
    }
    Ok(ExitCode::from(1))
}
