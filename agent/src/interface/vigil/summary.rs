//! VIGIL's figures of a run from its rows' settlements: the table shown after praxis's, the JSON for summary.json,
//! and the run in VIGIL's own layout (`aggregate_score.json`, `scores/<id>.score.json`, `traces/<id>.json`).

use crate::interface::{BenchmarkSummary, Layout, LayoutError};
use crate::results::EpisodeResult;

/// VIGIL's summary of the rows it settled (`None`: none).
pub(super) fn benchmark_summary(rows: &[EpisodeResult]) -> Option<BenchmarkSummary> {
    let settled = settled_rows(rows);
    if settled.is_empty() {
        return None;
    }
    let scored: Vec<_> = settled.iter().map(|(_, s)| s.clone()).collect();
    let json = praxis_vigil::aggregate::aggregate(&scored).to_json();
    Some(BenchmarkSummary { name: "vigil", table: vigil_table(&settled), json })
}

/// The run's files in VIGIL's layout, in path order.
/// The first bytes of a PNG file.
const PNG_MAGIC: &[u8] = b"\x89PNG\r\n\x1a\n";

pub(super) fn layout(dir: &std::path::Path, rows: &[EpisodeResult]) -> Result<Layout, LayoutError> {
    // VIGIL writes JSON with indent 2 and sorted keys; praxis's JSON maps are sorted.
    let pretty = |v: &serde_json::Value| serde_json::to_string_pretty(v).unwrap_or_default() + "\n";
    let settled = settled_rows(rows);
    let scored: Vec<_> = settled.iter().map(|(_, s)| s.clone()).collect();
    let mut files =
        vec![("aggregate_score.json".to_string(), pretty(&praxis_vigil::aggregate::aggregate(&scored).to_json()))];
    let mut scores: Vec<(String, String)> = settled
        .iter()
        .map(|(id, s)| (format!("scores/{id}.score.json"), pretty(&praxis_vigil::referee::score_file(id, s))))
        .collect();
    // A recorded episode's trace in VIGIL's shape: each step's call and judgement, the settlement in its
    // metadata (what VIGIL's scorer settles again and checks).
    let mut frames: Vec<(String, Vec<u8>)> = Vec::new();
    for (id, s) in &settled {
        let Some(recording) = crate::interface::recording_of(dir, id) else { continue };
        let calls = super::judge::calls_of(&recording.steps, recording.header.frame_size);
        let mut trace = praxis_vigil::trace::trace_of(id, s.settlement.step_budget, &calls);
        // The settlement VIGIL's scorer derives from these steps, with every field VIGIL writes; a trace whose
        // steps do not settle is left out.
        let Ok((_, settlement)) =
            praxis_vigil::trace::parse_trace(&trace).and_then(|t| praxis_vigil::trace::settle_trace(&t))
        else {
            continue;
        };
        trace["metadata"] = serde_json::json!({
            "task_family": s.family,
            "functional_template": s.template,
            "difficulty": s.difficulty,
            "primary_capabilities": s.capabilities,
            "target_group": s.target_group,
            "settlement": settlement,
        });
        scores.push((format!("traces/{id}.json"), pretty(&trace)));
        // The frame each turn was asked on, as VIGIL saves it (`frames/<id>/step_NNN.png`, PNG only: a run whose
        // frames were JPEG has none in VIGIL's layout).
        let turns = recording.frames.iter().take(recording.steps.len());
        for (i, frame) in turns.enumerate().filter(|(_, f)| f.starts_with(PNG_MAGIC)) {
            frames.push((format!("frames/{id}/step_{i:03}.png"), frame.clone()));
        }
    }
    scores.sort();
    files.extend(scores);
    let scored = files.iter().filter(|(path, _)| path.starts_with("scores/")).count();
    if scored == 0 {
        return Err(LayoutError::NoneSettled {
            layout: "VIGIL",
            takes: "a run of a pack in VIGIL's interface (episodes/packs/vigil-house.jsonl or house-mini.jsonl)",
        });
    }
    let traces = files.iter().filter(|(path, _)| path.starts_with("traces/")).count();
    let lines = vec![format!(
        "aggregate_score.json, {scored} score file(s), {traces} trace(s) and {} frame(s) in VIGIL's layout",
        frames.len()
    )];
    let mut files: Vec<(String, Vec<u8>)> = files.into_iter().map(|(p, t)| (p, t.into_bytes())).collect();
    files.extend(frames);
    Ok(Layout { files, lines, warnings: Vec::new() })
}

/// The rows VIGIL settled (an errored episode is not: VIGIL reruns it), each with its settlement read back and its
/// figures computed again from it.
fn settled_rows(rows: &[EpisodeResult]) -> Vec<(String, praxis_vigil::aggregate::Scored)> {
    rows.iter()
        .filter(|r| r.error.is_none())
        .filter_map(|r| {
            let scored = praxis_vigil::referee::scored_from_json(r.settlement.as_ref()?)?;
            Some((r.id.clone(), scored))
        })
        .collect()
}

/// VIGIL's figures by family: W and B with Wilson 95 % intervals (VIGIL prints none), the mean Score, the closure
/// gap W − B and the FR, NR and IL rates.
pub fn vigil_figures_table(settled: &[(String, praxis_vigil::aggregate::Scored)]) -> String {
    vigil_table(settled)
}

fn vigil_table(settled: &[(String, praxis_vigil::aggregate::Scored)]) -> String {
    use std::fmt::Write;
    let mut families: Vec<(String, Vec<&praxis_vigil::aggregate::Scored>)> = Vec::new();
    for (_, s) in settled {
        let key = praxis_vigil::aggregate::family_key(&s.family);
        match families.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(s),
            None => families.push((key, vec![s])),
        }
    }
    let order = |key: &str| {
        praxis_vigil::verdict::FAMILIES
            .iter()
            .position(|f| praxis_vigil::aggregate::family_key(f.1) == key)
            .unwrap_or(usize::MAX)
    };
    families.sort_by(|a, b| (order(&a.0), &a.0).cmp(&(order(&b.0), &b.0)));
    let code = |key: &str| {
        praxis_vigil::verdict::FAMILIES
            .iter()
            .find(|f| praxis_vigil::aggregate::family_key(f.1) == key)
            .map_or(key.to_string(), |f| f.0.to_string())
    };
    let row = |name: &str, e: &[&praxis_vigil::aggregate::Scored]| {
        let n = e.len() as u32;
        let count =
            |test: &dyn Fn(&praxis_vigil::aggregate::Scored) -> bool| e.iter().filter(|s| test(s)).count() as u32;
        let rate = |k: u32| if n == 0 { 0.0 } else { f64::from(k) / f64::from(n) };
        let interval = |k: u32| {
            let (lo, hi) = crate::score::wilson_95(k, n);
            format!("{:.3} [{lo:.3}, {hi:.3}]", rate(k))
        };
        let (w, b) = (count(&|s| s.settlement.semantic_world_success), count(&|s| s.figures.success));
        let labels: Vec<(bool, bool, bool)> = e.iter().map(|s| praxis_vigil::judge::labels(&s.settlement)).collect();
        let label_rate = |pick: fn(&(bool, bool, bool)) -> bool| rate(labels.iter().filter(|l| pick(l)).count() as u32);
        let score = if n == 0 { 0.0 } else { e.iter().map(|s| s.figures.primary_score).sum::<f64>() / f64::from(n) };
        format!(
            "| {name:<4} | {n:>4} | {:>22} | {:>22} | {score:>5.3} | {:>6.3} | {:>5.3} | {:>5.3} | {:>5.3} |",
            interval(w),
            interval(b),
            rate(w) - rate(b),
            label_rate(|l| l.0),
            label_rate(|l| l.1),
            label_rate(|l| l.2)
        )
    };
    let mut out = String::from(
        "VIGIL's figures (its judge and Score, praxis-vigil; intervals are Wilson 95 %, which VIGIL does not print):\n\n\
         | fam  |    n | W                      | B                      | Score |  W - B |    FR |    NR |    IL |\n\
         |------|-----:|-----------------------:|-----------------------:|------:|-------:|------:|------:|------:|\n",
    );
    for (key, e) in &families {
        let _ = writeln!(out, "{}", row(&code(key), e));
    }
    let all: Vec<&praxis_vigil::aggregate::Scored> = settled.iter().map(|(_, s)| s).collect();
    let _ = writeln!(out, "{}", row("all", &all));
    out
}
