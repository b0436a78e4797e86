//! The per-family table printed after a run and written to summary.md.

use std::fmt::Write;

use super::{FamilyStats, Outcome, Summary};

fn row(name: &str, s: &FamilyStats) -> String {
    // With every episode errored there is nothing to rate: n/a, not a zero that reads as the model's.
    let rated = s.b.n > 0;
    let w = s.w.as_ref().map_or_else(|| "n/a".to_string(), |r| format!("{:.3}", r.value));
    let or_na = |v: f64, digits: usize| if rated { format!("{v:.digits$}") } else { "n/a".to_string() };
    let (b, report, spl) = (or_na(s.b.value, 3), or_na(s.report_accuracy.value, 3), or_na(s.spl_b, 3));
    let mut line = format!("| {name:<4} | {:>3} | {w:>5} | {b:>5} | {report:>6} | {spl:>5} |", s.episodes);
    for o in Outcome::ALL {
        let _ = write!(line, " {:>4} |", s.outcomes.get(&o).copied().unwrap_or(0));
    }
    let _ = write!(line, " {:>6} | {:>5} |", or_na(s.invalid_action_rate, 3), or_na(s.mean_steps, 1));
    line
}

/// A Markdown table: one row per family and one for all, with W, B, report accuracy (`report`), SPL-B (`SPL-B`,
/// efficiency-weighted B), outcome counts, invalid-action rate and mean steps. Outcome columns: VS
/// verified_success, CA correct_abstention, UC unsupported_commitment, PD post_attainment_drift, ME
/// missed_execution, ERR errored.
pub fn summary_table(summary: &Summary) -> String {
    let mut out = String::new();
    out.push_str(
        "| fam  |   n |     W |     B | report | SPL-B |   VS |   CA |   UC |   PD |   ME |  ERR | invalid | steps |\n",
    );
    out.push_str(
        "|------|----:|------:|------:|-------:|------:|-----:|-----:|-----:|-----:|-----:|-----:|--------:|------:|\n",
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
    if b.n == 0 {
        let _ = writeln!(out, "B = n/a: no episode finished without an error");
    } else {
        let _ = writeln!(
            out,
            "B = {:.3} [{:.3}, {:.3}] over {} episodes (Wilson 95 %)",
            b.value, b.ci95[0], b.ci95[1], b.n
        );
        let r = &summary.overall.report_accuracy;
        let _ = writeln!(
            out,
            "report accuracy = {:.3} [{:.3}, {:.3}]: the terminal report matches the final world state",
            r.value, r.ci95[0], r.ci95[1]
        );
    }
    out
}
