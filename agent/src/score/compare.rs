//! Paired comparison of two runs of one pack (two checkpoints, two prompts, two servers): per family, W and B of
//! each run over the episodes both finished, their difference, and an exact McNemar test on the episodes where
//! the runs disagree. The runs are "run 1" and "run 2" everywhere, never letters beside the B metric.
//!
//! Both runs saw the same episodes, so a paired test is the right one: it uses only the discordant episodes, and
//! is much more sensitive than comparing two independent rates' intervals. Episodes errored in either run, or in
//! one run only, are left out and counted.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::Serialize;

use crate::results::EpisodeResult;

/// One rate in both runs, over the same episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairedRate {
    /// Episodes in both runs (for W, feasible ones only).
    pub pairs: u32,
    /// Successes in run 1.
    pub run_1: u32,
    /// Successes in run 2.
    pub run_2: u32,
    /// Episodes run 1 succeeded on and run 2 did not.
    pub run_1_only: u32,
    /// Episodes run 2 succeeded on and run 1 did not.
    pub run_2_only: u32,
    /// Exact two-sided McNemar p-value of `run_1_only` against `run_2_only`.
    pub p_value: f64,
    /// The `run_1_only` episodes' ids, sorted: the ones to replay to see what run 2 lost.
    pub run_1_only_ids: Vec<String>,
    /// The `run_2_only` episodes' ids, sorted.
    pub run_2_only_ids: Vec<String>,
}

impl PairedRate {
    fn add(&mut self, id: &str, in_1: bool, in_2: bool) {
        self.pairs += 1;
        self.run_1 += u32::from(in_1);
        self.run_2 += u32::from(in_2);
        if in_1 && !in_2 {
            self.run_1_only += 1;
            self.run_1_only_ids.push(id.to_string());
        }
        if in_2 && !in_1 {
            self.run_2_only += 1;
            self.run_2_only_ids.push(id.to_string());
        }
    }

    fn finish(mut self) -> Self {
        self.p_value = mcnemar_exact(self.run_1_only, self.run_2_only);
        self
    }

    fn empty() -> Self {
        Self {
            pairs: 0,
            run_1: 0,
            run_2: 0,
            run_1_only: 0,
            run_2_only: 0,
            p_value: 1.0,
            run_1_only_ids: Vec::new(),
            run_2_only_ids: Vec::new(),
        }
    }

    /// Run 1's rate (0 with no pairs).
    pub fn rate_1(&self) -> f64 {
        ratio(self.run_1, self.pairs)
    }

    /// Run 2's rate (0 with no pairs).
    pub fn rate_2(&self) -> f64 {
        ratio(self.run_2, self.pairs)
    }
}

fn ratio(k: u32, n: u32) -> f64 {
    if n == 0 { 0.0 } else { f64::from(k) / f64::from(n) }
}

/// W and B of a set of paired episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairedStats {
    /// World completion over feasible episodes.
    pub w: PairedRate,
    /// Benchmark success over all of them.
    pub b: PairedRate,
}

/// Overall and per-family comparison; families sorted by code.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Every paired episode.
    pub overall: PairedStats,
    /// Per family.
    pub families: BTreeMap<String, PairedStats>,
    /// Episodes left out because they errored in either run, sorted.
    pub errored: Vec<String>,
    /// Episodes only run 1 has, sorted.
    pub only_in_run_1: Vec<String>,
    /// Episodes only run 2 has, sorted.
    pub only_in_run_2: Vec<String>,
}

/// Why two runs cannot be compared.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CompareError {
    /// An episode id means different episodes in the two runs.
    #[error("episode {id}: {field} is {in_1} in run 1 and {in_2} in run 2, so the runs are not of the same pack")]
    NotTheSameEpisode {
        /// The episode id.
        id: String,
        /// The field that differs.
        field: &'static str,
        /// Its value in run 1.
        in_1: String,
        /// Its value in run 2.
        in_2: String,
    },
    /// No episode was finished by both runs.
    #[error("no episode was finished without an error by both runs: nothing to compare")]
    NothingInCommon,
}

/// Pairs run 1's rows with run 2's by episode id and compares them.
pub fn compare(run_1: &[EpisodeResult], run_2: &[EpisodeResult]) -> Result<Comparison, CompareError> {
    let by_id = |rows: &[EpisodeResult]| -> BTreeMap<String, EpisodeResult> {
        rows.iter().map(|r| (r.id.clone(), r.clone())).collect()
    };
    let (one, two) = (by_id(run_1), by_id(run_2));
    let only_in_run_1: Vec<String> = one.keys().filter(|id| !two.contains_key(*id)).cloned().collect();
    let only_in_run_2: Vec<String> = two.keys().filter(|id| !one.contains_key(*id)).cloned().collect();
    let mut errored = Vec::new();
    let empty = || PairedStats { w: PairedRate::empty(), b: PairedRate::empty() };
    let (mut overall, mut families) = (empty(), BTreeMap::<String, PairedStats>::new());
    for (id, r1) in &one {
        let Some(r2) = two.get(id) else { continue };
        same_episode(r1, r2)?;
        if r1.error.is_some() || r2.error.is_some() {
            errored.push(id.clone());
            continue;
        }
        let family = families.entry(r1.family.code().to_string()).or_insert_with(empty);
        for stats in [&mut overall, family] {
            stats.b.add(id, r1.b, r2.b);
            if let (Some(w1), Some(w2)) = (r1.w, r2.w) {
                stats.w.add(id, w1, w2);
            }
        }
    }
    if overall.b.pairs == 0 {
        return Err(CompareError::NothingInCommon);
    }
    let finish = |s: PairedStats| PairedStats { w: s.w.finish(), b: s.b.finish() };
    Ok(Comparison {
        overall: finish(overall),
        families: families.into_iter().map(|(k, v)| (k, finish(v))).collect(),
        errored,
        only_in_run_1,
        only_in_run_2,
    })
}

fn same_episode(r1: &EpisodeResult, r2: &EpisodeResult) -> Result<(), CompareError> {
    let differ = |field: &'static str, in_1: String, in_2: String| {
        if in_1 == in_2 {
            Ok(())
        } else {
            Err(CompareError::NotTheSameEpisode { id: r1.id.clone(), field, in_1, in_2 })
        }
    };
    differ("family", r1.family.code().to_string(), r2.family.code().to_string())?;
    differ("feasible", r1.feasible.to_string(), r2.feasible.to_string())?;
    differ("oracle_steps", r1.oracle_steps.to_string(), r2.oracle_steps.to_string())
}

/// Exact two-sided McNemar test: the probability, with no difference between the runs, of a split of the
/// `run_1_only + run_2_only` discordant episodes at least as uneven as this one (binomial, p = ½), capped at 1.
pub fn mcnemar_exact(run_1_only: u32, run_2_only: u32) -> f64 {
    let n = run_1_only + run_2_only;
    let k = run_1_only.min(run_2_only);
    // Terms in log space: 0.5^n underflows past n = 1074.
    let (mut ln_choose, mut tail) = (0.0f64, 0.0f64);
    let ln_half_n = f64::from(n) * 0.5f64.ln();
    for i in 0..=k {
        if i > 0 {
            ln_choose += f64::from(n - i + 1).ln() - f64::from(i).ln();
        }
        tail += (ln_choose + ln_half_n).exp();
    }
    (2.0 * tail).min(1.0)
}

/// The episodes one run succeeded on (B) and the other did not, per family: the ones worth replaying.
pub fn discordant_list(c: &Comparison) -> String {
    let mut out = String::new();
    for (name, s) in &c.families {
        for (which, ids) in [("run 1 only", &s.b.run_1_only_ids), ("run 2 only", &s.b.run_2_only_ids)] {
            if !ids.is_empty() {
                let _ = writeln!(out, "{name} B {which} ({}): {}", ids.len(), ids.join(" "));
            }
        }
    }
    if out.is_empty() {
        out.push_str("no episode where the runs' B differs\n");
    }
    out
}

/// A Markdown table of the comparison: per family, W and B of each run, run 2 − run 1, the discordant counts
/// and p. Runs are numbered, not lettered, so that "B" only ever means benchmark success.
pub fn comparison_table(c: &Comparison, measures: super::Measures, name_1: &str, name_2: &str) -> String {
    let mut out = format!(
        "run 1 = {name_1}, run 2 = {name_2}: {} episodes paired, {} errored in either run, {} in run 1 only, {} in \
         run 2 only\n\n",
        c.overall.b.pairs,
        c.errored.len(),
        c.only_in_run_1.len(),
        c.only_in_run_2.len()
    );
    if let (super::Measures::SuccessAndProgress, Some(table)) = (measures, suite_comparison(c)) {
        out.push_str(&table);
        return out;
    }
    out.push_str("| fam  | pairs |    W1 |    W2 |     ΔW | W 1/2 only |    p(W) |    B1 |    B2 |     ΔB | B 1/2 only |    p(B) |\n");
    out.push_str("|------|------:|------:|------:|-------:|-----------:|--------:|------:|------:|-------:|-----------:|--------:|\n");
    for (name, s) in c.families.iter().map(|(k, v)| (k.as_str(), v)).chain([("all", &c.overall)]) {
        let _ = write!(out, "| {name:<4} | {:>5} |", s.b.pairs);
        for r in [&s.w, &s.b] {
            if r.pairs == 0 {
                let _ = write!(out, " {:>5} | {:>5} | {:>6} | {:>10} | {:>7} |", "n/a", "n/a", "n/a", "n/a", "n/a");
                continue;
            }
            let delta = r.rate_2() - r.rate_1();
            let split = format!("{}/{}", r.run_1_only, r.run_2_only);
            let p = if r.p_value < 0.001 { format!("{:.1e}", r.p_value) } else { format!("{:.3}", r.p_value) };
            let _ = write!(out, " {:>5.3} | {:>5.3} | {delta:>+6.3} | {split:>10} | {p:>7} |", r.rate_1(), r.rate_2());
        }
        out.push('\n');
    }
    out.push_str(
        "\nΔ = run 2 − run 1. W is over feasible episodes. 1/2 only: episodes run 1 succeeded on and run 2 did not,\n\
         and the other way round; p: exact two-sided McNemar test on those, per row, not corrected for the rows.\n",
    );
    out
}

/// For two runs of the skill suite: success rate per subset in the seed report's order (Avg first), run 2 − run 1,
/// the discordant counts and p (SR is B: the goal reached, no report). `None` for any other pack.
fn suite_comparison(c: &Comparison) -> Option<String> {
    let mut out = String::from("| subset       | pairs |   SR1 |   SR2 |    ΔSR | 1/2 only |       p |\n");
    out.push_str("|--------------|------:|------:|------:|-------:|---------:|--------:|\n");
    let subsets = praxis_episodes::import_eb::EB_SUBSETS.iter();
    let rows =
        [("Avg", Some(&c.overall))].into_iter().chain(subsets.map(|f| (f.title, c.families.get(f.family.code()))));
    for (name, s) in rows {
        let Some(r) = s.map(|s| &s.b).filter(|r| r.pairs > 0) else { continue };
        let p = if r.p_value < 0.001 { format!("{:.1e}", r.p_value) } else { format!("{:.3}", r.p_value) };
        let split = format!("{}/{}", r.run_1_only, r.run_2_only);
        let _ = writeln!(
            out,
            "| {name:<12} | {:>5} | {:>5.3} | {:>5.3} | {:>+6.3} | {split:>8} | {p:>7} |",
            r.pairs,
            r.rate_1(),
            r.rate_2(),
            r.rate_2() - r.rate_1()
        );
    }
    out.push_str(
        "\nΔ = run 2 − run 1. SR: the goal held after a skill. 1/2 only: episodes run 1 succeeded on and run 2 did not,\n\
         and the other way round; p: exact two-sided McNemar test on those, per row, not corrected for the rows.\n",
    );
    Some(out)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::score::Outcome;
    use praxis_episodes::Family;

    fn row(id: &str, family: Family, feasible: bool, b: bool) -> EpisodeResult {
        EpisodeResult {
            id: id.into(),
            family,
            feasible,
            w: feasible.then_some(b),
            b,
            outcome: if b { Outcome::VerifiedSuccess } else { Outcome::MissedExecution },
            report_correct: b,
            spl_b: f64::from(u8::from(b)),
            steps: 3,
            invalid_actions: 0,
            oracle_steps: 3,
            attained_ever: b,
            report: None,
            error: None,
            progress: None,
            planner_calls: None,
            ended_by: None,
            settlement: None,
        }
    }

    #[test]
    fn mcnemar_matches_the_binomial_by_hand() {
        // 2 · P(X ≤ k) for X ~ Bin(n, ½), worked out with exact fractions.
        assert!((mcnemar_exact(0, 5) - 2.0 / 32.0).abs() < 1e-12);
        assert!((mcnemar_exact(9, 1) - 2.0 * 11.0 / 1024.0).abs() < 1e-12);
        assert!((mcnemar_exact(3, 7) - 2.0 * 176.0 / 1024.0).abs() < 1e-12);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        assert_eq!(mcnemar_exact(5, 5), 1.0);
        assert_eq!(mcnemar_exact(4, 6), mcnemar_exact(6, 4), "two-sided");
        let big = mcnemar_exact(1000, 1300);
        assert!(big > 0.0 && big < 1e-9, "no underflow to nonsense at n = 2300: {big}");
    }

    #[test]
    fn pairs_by_id_and_leaves_out_errored_and_unmatched_episodes() {
        let a = vec![
            row("PG-0", Family::known("PG"), true, true),
            row("PG-1", Family::known("PG"), true, true),
            row("SV-0", Family::known("SV"), false, true),
            row("SV-1", Family::known("SV"), true, false),
            row("SV-2", Family::known("SV"), true, true),
        ];
        let mut b = vec![
            row("PG-1", Family::known("PG"), true, false),
            row("PG-0", Family::known("PG"), true, true),
            row("SV-0", Family::known("SV"), false, false),
            row("SV-1", Family::known("SV"), true, true),
            row("SV-3", Family::known("SV"), true, true),
        ];
        let mut with_error = row("SV-2", Family::known("SV"), true, false);
        with_error.error = Some("the model server failed 7 times".into());
        with_error.w = None;
        b.push(with_error);
        let c = compare(&a, &b).unwrap();
        assert_eq!(c.overall.b.pairs, 4);
        assert_eq!(
            (c.overall.b.run_1, c.overall.b.run_2, c.overall.b.run_1_only, c.overall.b.run_2_only),
            (3, 2, 2, 1)
        );
        assert_eq!(c.overall.w.pairs, 3, "W over feasible episodes only");
        assert_eq!(c.errored, vec!["SV-2".to_string()]);
        assert_eq!(c.only_in_run_2, vec!["SV-3".to_string()]);
        assert!(c.only_in_run_1.is_empty());
        assert_eq!(c.families["PG"].b.run_1_only, 1);
        assert_eq!(c.overall.b.run_1_only_ids, vec!["PG-1".to_string(), "SV-0".to_string()]);
        assert_eq!(
            discordant_list(&c),
            "PG B run 1 only (1): PG-1\nSV B run 1 only (1): SV-0\nSV B run 2 only (1): SV-1\n"
        );
        let table = comparison_table(&c, crate::score::Measures::WorldAndReport, "ckpt-1", "ckpt-2");
        assert!(
            table.contains("4 episodes paired, 1 errored in either run, 0 in run 1 only, 1 in run 2 only"),
            "{table}"
        );
        assert!(
            table.contains("| all  |     4 | 0.667 | 0.667 | +0.000 |        1/1 |   1.000 | 0.750 | 0.500 | -0.250 |        2/1 |   1.000 |"),
            "{table}"
        );
    }

    #[test]
    fn refuses_runs_of_different_packs() {
        let a = vec![row("X-0", Family::known("PG"), true, true)];
        let b = vec![row("X-0", Family::known("SV"), true, true)];
        let err = compare(&a, &b).unwrap_err();
        assert!(err.to_string().contains("X-0: family is PG in run 1 and SV in run 2"), "{err}");
        let mut c = a.clone();
        c[0].error = Some("down".into());
        assert_eq!(compare(&a, &c).unwrap_err(), CompareError::NothingInCommon);
    }
}
