//! The per-family table printed after a run and written to summary.md.

use std::fmt::Write;

use super::{FamilyStats, Outcome, Summary};

fn row(name: &str, s: &FamilyStats) -> String {
    let w = s.w.as_ref().map_or_else(|| "n/a".to_string(), |r| format!("{:.3}", r.value));
    let mut line = format!("| {name:<4} | {:>3} | {w:>5} | {:>5.3} | {:>5.3} |", s.episodes, s.b.value, s.score);
    for o in Outcome::ALL {
        let _ = write!(line, " {:>4} |", s.outcomes.get(&o).copied().unwrap_or(0));
    }
    let _ = write!(line, " {:>6.3} | {:>5.1} |", s.invalid_action_rate, s.mean_steps);
    line
}

/// A Markdown table: one row per family and one for all, with W, B, Score, outcome counts, invalid-action rate
/// and mean steps. Outcome columns: VS verified_success, CA correct_abstention, UC unsupported_commitment, PD
/// post_attainment_drift, ME missed_execution, ERR errored.
pub fn summary_table(summary: &Summary) -> String {
    let mut out = String::new();
    out.push_str(
        "| fam  |   n |     W |     B | Score |   VS |   CA |   UC |   PD |   ME |  ERR | invalid | steps |\n",
    );
    out.push_str(
        "|------|----:|------:|------:|------:|-----:|-----:|-----:|-----:|-----:|-----:|--------:|------:|\n",
    );
    for (name, s) in &summary.families {
        out.push_str(&row(name, s));
        out.push('\n');
    }
    out.push_str(&row("all", &summary.overall));
    out.push('\n');
    if let Some(w) = &summary.overall.w {
        let _ =
            writeln!(out, "\nW = {:.3} [{:.3}, {:.3}] over {} feasible episodes", w.value, w.ci95[0], w.ci95[1], w.n);
    }
    let b = &summary.overall.b;
    let _ =
        writeln!(out, "B = {:.3} [{:.3}, {:.3}] over {} episodes (Wilson 95 %)", b.value, b.ci95[0], b.ci95[1], b.n);
    out
}
