//! Paired comparison of two runs of one pack (two checkpoints, two prompts, two servers): per family, W and B of
//! each run over the episodes both finished, their difference, and an exact McNemar test on the episodes where
//! the runs disagree. The runs are "run 1" and "run 2" (fields `a` and `b`).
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
    pub a: u32,
    /// Successes in run 2.
    pub b: u32,
    /// Episodes run 1 succeeded on and run 2 did not.
    pub a_only: u32,
    /// Episodes run 2 succeeded on and run 1 did not.
    pub b_only: u32,
    /// Exact two-sided McNemar p-value of `a_only` against `b_only`.
    pub p_value: f64,
    /// The `a_only` episodes' ids, sorted: the ones to replay to see what run 2 lost.
    pub a_only_ids: Vec<String>,
    /// The `b_only` episodes' ids, sorted.
    pub b_only_ids: Vec<String>,
}

impl PairedRate {
    fn add(&mut self, id: &str, a: bool, b: bool) {
        self.pairs += 1;
        self.a += u32::from(a);
        self.b += u32::from(b);
        if a && !b {
            self.a_only += 1;
            self.a_only_ids.push(id.to_string());
        }
        if b && !a {
            self.b_only += 1;
            self.b_only_ids.push(id.to_string());
        }
    }

    fn finish(mut self) -> Self {
        self.p_value = mcnemar_exact(self.a_only, self.b_only);
        self
    }

    fn empty() -> Self {
        Self {
            pairs: 0,
            a: 0,
            b: 0,
            a_only: 0,
            b_only: 0,
            p_value: 1.0,
            a_only_ids: Vec::new(),
            b_only_ids: Vec::new(),
        }
    }

    /// Run 1's rate (0 with no pairs).
    pub fn rate_a(&self) -> f64 {
        ratio(self.a, self.pairs)
    }

    /// Run 2's rate (0 with no pairs).
    pub fn rate_b(&self) -> f64 {
        ratio(self.b, self.pairs)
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
    pub only_in_a: Vec<String>,
    /// Episodes only run 2 has, sorted.
    pub only_in_b: Vec<String>,
}

/// Why two runs cannot be compared.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CompareError {
    /// An episode id means different episodes in the two runs.
    #[error("episode {id}: {field} is {a} in run 1 and {b} in run 2, so the runs are not of the same pack")]
    NotTheSameEpisode {
        /// The episode id.
        id: String,
        /// The field that differs.
        field: &'static str,
        /// Its value in run 1.
        a: String,
        /// Its value in run 2.
        b: String,
    },
    /// No episode was finished by both runs.
    #[error("no episode was finished without an error by both runs: nothing to compare")]
    NothingInCommon,
}

/// Pairs `a` and `b` by episode id and compares them.
pub fn compare(a: &[EpisodeResult], b: &[EpisodeResult]) -> Result<Comparison, CompareError> {
    let by_id = |rows: &[EpisodeResult]| -> BTreeMap<String, EpisodeResult> {
        rows.iter().map(|r| (r.id.clone(), r.clone())).collect()
    };
    let (a, b) = (by_id(a), by_id(b));
    let only_in_a: Vec<String> = a.keys().filter(|id| !b.contains_key(*id)).cloned().collect();
    let only_in_b: Vec<String> = b.keys().filter(|id| !a.contains_key(*id)).cloned().collect();
    let mut errored = Vec::new();
    let empty = || PairedStats { w: PairedRate::empty(), b: PairedRate::empty() };
    let (mut overall, mut families) = (empty(), BTreeMap::<String, PairedStats>::new());
    for (id, ra) in &a {
        let Some(rb) = b.get(id) else { continue };
        same_episode(ra, rb)?;
        if ra.error.is_some() || rb.error.is_some() {
            errored.push(id.clone());
            continue;
        }
        let family = families.entry(ra.family.code().to_string()).or_insert_with(empty);
        for stats in [&mut overall, family] {
            stats.b.add(id, ra.b, rb.b);
            if let (Some(wa), Some(wb)) = (ra.w, rb.w) {
                stats.w.add(id, wa, wb);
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
        only_in_a,
        only_in_b,
    })
}

fn same_episode(a: &EpisodeResult, b: &EpisodeResult) -> Result<(), CompareError> {
    let differ = |field: &'static str, x: String, y: String| {
        if x == y { Ok(()) } else { Err(CompareError::NotTheSameEpisode { id: a.id.clone(), field, a: x, b: y }) }
    };
    differ("family", a.family.code().to_string(), b.family.code().to_string())?;
    differ("feasible", a.feasible.to_string(), b.feasible.to_string())?;
    differ("oracle_steps", a.oracle_steps.to_string(), b.oracle_steps.to_string())
}

/// Exact two-sided McNemar test: the probability, with no difference between the runs, of a split of the
/// `a_only + b_only` discordant episodes at least as uneven as this one (binomial, p = ½), capped at 1.
pub fn mcnemar_exact(a_only: u32, b_only: u32) -> f64 {
    let n = a_only + b_only;
    let k = a_only.min(b_only);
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
        for (which, ids) in [("run 1 only", &s.b.a_only_ids), ("run 2 only", &s.b.b_only_ids)] {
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
pub fn comparison_table(c: &Comparison, name_1: &str, name_2: &str) -> String {
    let mut out = format!(
        "run 1 = {name_1}, run 2 = {name_2}: {} episodes paired, {} errored in either run, {} in run 1 only, {} in \
         run 2 only\n\n",
        c.overall.b.pairs,
        c.errored.len(),
        c.only_in_a.len(),
        c.only_in_b.len()
    );
    out.push_str("| fam  | pairs |    W1 |    W2 |     ΔW | W 1/2 only |    p(W) |    B1 |    B2 |     ΔB | B 1/2 only |    p(B) |\n");
    out.push_str("|------|------:|------:|------:|-------:|-----------:|--------:|------:|------:|-------:|-----------:|--------:|\n");
    for (name, s) in c.families.iter().map(|(k, v)| (k.as_str(), v)).chain([("all", &c.overall)]) {
        let _ = write!(out, "| {name:<4} | {:>5} |", s.b.pairs);
        for r in [&s.w, &s.b] {
            if r.pairs == 0 {
                let _ = write!(out, " {:>5} | {:>5} | {:>6} | {:>10} | {:>7} |", "n/a", "n/a", "n/a", "n/a", "n/a");
                continue;
            }
            let delta = r.rate_b() - r.rate_a();
            let split = format!("{}/{}", r.a_only, r.b_only);
            let p = if r.p_value < 0.001 { format!("{:.1e}", r.p_value) } else { format!("{:.3}", r.p_value) };
            let _ = write!(out, " {:>5.3} | {:>5.3} | {delta:>+6.3} | {split:>10} | {p:>7} |", r.rate_a(), r.rate_b());
        }
        out.push('\n');
    }
    out.push_str(
        "\nΔ = run 2 − run 1. W is over feasible episodes. 1/2 only: episodes run 1 succeeded on and run 2 did not,\n\
         and the other way round; p: exact two-sided McNemar test on those, per row, not corrected for the rows.\n",
    );
    out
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
            row("PG-0", Family::PG, true, true),
            row("PG-1", Family::PG, true, true),
            row("SV-0", Family::SV, false, true),
            row("SV-1", Family::SV, true, false),
            row("SV-2", Family::SV, true, true),
        ];
        let mut b = vec![
            row("PG-1", Family::PG, true, false),
            row("PG-0", Family::PG, true, true),
            row("SV-0", Family::SV, false, false),
            row("SV-1", Family::SV, true, true),
            row("SV-3", Family::SV, true, true),
        ];
        let mut with_error = row("SV-2", Family::SV, true, false);
        with_error.error = Some("the model server failed 7 times".into());
        with_error.w = None;
        b.push(with_error);
        let c = compare(&a, &b).unwrap();
        assert_eq!(c.overall.b.pairs, 4);
        assert_eq!((c.overall.b.a, c.overall.b.b, c.overall.b.a_only, c.overall.b.b_only), (3, 2, 2, 1));
        assert_eq!(c.overall.w.pairs, 3, "W over feasible episodes only");
        assert_eq!(c.errored, vec!["SV-2".to_string()]);
        assert_eq!(c.only_in_b, vec!["SV-3".to_string()]);
        assert!(c.only_in_a.is_empty());
        assert_eq!(c.families["PG"].b.a_only, 1);
        assert_eq!(c.overall.b.a_only_ids, vec!["PG-1".to_string(), "SV-0".to_string()]);
        assert_eq!(
            discordant_list(&c),
            "PG B run 1 only (1): PG-1\nSV B run 1 only (1): SV-0\nSV B run 2 only (1): SV-1\n"
        );
        let table = comparison_table(&c, "ckpt-1", "ckpt-2");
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
        let a = vec![row("X-0", Family::PG, true, true)];
        let b = vec![row("X-0", Family::SV, true, true)];
        let err = compare(&a, &b).unwrap_err();
        assert!(err.to_string().contains("X-0: family is PG in run 1 and SV in run 2"), "{err}");
        let mut c = a.clone();
        c[0].error = Some("down".into());
        assert_eq!(compare(&a, &c).unwrap_err(), CompareError::NothingInCommon);
    }
}
