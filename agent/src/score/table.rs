//! The per-family table printed after a run and written to summary.md.

use std::fmt::Write;

use super::{FamilyStats, Measures, Outcome, Summary};

/// The summary's family codes in their suite's order (each interface's families, as
/// [`crate::interface::family_rank`] ranks them); a code no suite has comes after, sorted.
pub fn family_order(summary: &Summary) -> Vec<&str> {
    let rank = |code: &str| crate::interface::family_rank(code).unwrap_or(usize::MAX);
    let mut codes: Vec<&str> = summary.families.keys().map(String::as_str).collect();
    codes.sort_by_key(|c| (rank(c), *c));
    codes
}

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

/// A Markdown table of what `measures` says the run measures: the seed report's skill-suite layout
/// ([`suite_table`]), or one row per family (in its suite's order) and one for all, with W, B, report accuracy
/// (`report`), SPL-B (`SPL-B`, efficiency-weighted B), outcome counts, invalid-action rate and mean steps.
/// Outcome columns: VS verified_success, CA correct_abstention, UC unsupported_commitment, PD
/// post_attainment_drift, ME missed_execution, ERR errored.
pub fn summary_table(summary: &Summary, measures: Measures) -> String {
    if measures == Measures::SuccessAndProgress {
        return suite_table(summary);
    }
    let mut out = String::new();
    out.push_str(
        "| fam  |   n |     W |     B | report | SPL-B |   VS |   CA |   UC |   PD |   ME |  ERR | invalid | steps |\n",
    );
    out.push_str(
        "|------|----:|------:|------:|-------:|------:|-----:|-----:|-----:|-----:|-----:|-----:|--------:|------:|\n",
    );
    for name in family_order(summary) {
        out.push_str(&row(name, &summary.families[name]));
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

/// The seed report's layout for a run of a skill suite: one column per subset in its order after the average (Avg
/// pools every episode, which is the subsets' mean when they are the same size), with success rate (B: the goal
/// reached, no report needed), its Wilson 95 % interval, mean progress, skills, planner calls and invalid actions.
pub fn suite_table(summary: &Summary) -> String {
    let mut columns: Vec<(String, &FamilyStats)> = vec![("Avg".to_string(), &summary.overall)];
    for code in family_order(summary) {
        columns.push((crate::interface::family_title(code), &summary.families[code]));
    }
    let mut out = String::new();
    let header: Vec<String> = columns.iter().map(|(n, _)| format!("{n:>12}")).collect();
    let _ = writeln!(out, "| {:<15} |{}|", "skill suite", header.join("|"));
    let _ = writeln!(out, "|-----------------|{}|", vec!["-----------:"; columns.len()].join("|"));
    let line = |out: &mut String, name: &str, cell: &dyn Fn(&FamilyStats) -> String| {
        let cells: Vec<String> = columns.iter().map(|(_, s)| format!("{:>12}", cell(s))).collect();
        let _ = writeln!(out, "| {name:<15} |{}|", cells.join("|"));
    };
    let rated = |s: &FamilyStats| s.b.n > 0;
    line(&mut out, "SR", &|s| if rated(s) { format!("{:.3}", s.b.value) } else { "n/a".into() });
    line(&mut out, "SR 95 % CI", &|s| format!("{:.2}-{:.2}", s.b.ci95[0], s.b.ci95[1]));
    let mean = |v: Option<f64>, digits: usize| v.map_or_else(|| "n/a".to_string(), |v| format!("{v:.digits$}"));
    line(&mut out, "progress", &|s| mean(s.mean_progress, 3));
    line(&mut out, "skills", &|s| if rated(s) { format!("{:.1}", s.mean_steps) } else { "n/a".into() });
    line(&mut out, "planner calls", &|s| mean(s.mean_planner_calls, 1));
    line(&mut out, "invalid actions", &|s| mean(s.mean_invalid, 2));
    line(&mut out, "episodes", &|s| s.episodes.to_string());
    line(&mut out, "errored", &|s| s.errored.to_string());
    let b = &summary.overall.b;
    let _ = writeln!(
        out,
        "\nSR = {:.3} [{:.3}, {:.3}] over {} episodes (Wilson 95 %): the goal held after a skill, within 30 skills and \
         10 invalid actions",
        b.value, b.ci95[0], b.ci95[1], b.n
    );
    out
}
