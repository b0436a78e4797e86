//! VIGIL's aggregates over a run's episodes, as `vigil/eval/scoring.py` writes them into `aggregate_score.json`
//! (`_result_bucket_summary`, `_result_pack_diagnostic_rates`, `_task_family_to_capability_bucket`,
//! `LEGACY_FAMILY_ALIASES`): plain means per bucket (the whole run, each family, capability bucket, functional
//! template, target group and difficulty), the closure gap's parts, the report and closure rates, and the terminal
//! status histogram. Intervals are praxis's to add; VIGIL prints none.
//!
//! Left out for now: the behaviour metrics and the no-report analysis (they read each step of the traces), the
//! harness-assistance summary (VIGIL's correction retries) and the requirement attribution (issue 38 fills it).

use std::collections::BTreeMap;

use crate::score::{EpisodeFigures, Settlement};

/// One episode as the aggregates read it.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// VIGIL's family key (`S1_pixel_grounding`, ...; `S4_state_recognition` is read as `S4_state_verification`).
    pub family: String,
    /// The functional template (`visible_ground`, `approach`, ...).
    pub template: String,
    /// The target group.
    pub target_group: String,
    /// The difficulty.
    pub difficulty: String,
    /// The episode's primary capabilities.
    pub capabilities: Vec<String>,
    /// Its settlement.
    pub settlement: Settlement,
    /// Its figures.
    pub figures: EpisodeFigures,
}

impl Scored {
    /// An episode whose buckets are in `facts` (`task_family`, `functional_template`, `difficulty`,
    /// `primary_capabilities`, `target_group`: a trace's metadata, or a row's settlement record), its figures
    /// computed from `settlement`.
    pub fn of(facts: &serde_json::Value, settlement: Settlement) -> Self {
        let text = |k: &str| facts.get(k).filter(|v| !v.is_null()).map(crate::python::to_str).unwrap_or_default();
        let capabilities = facts
            .get("primary_capabilities")
            .and_then(serde_json::Value::as_array)
            .map(|a| a.iter().map(crate::python::to_str).filter(|c| !c.trim().is_empty()).collect())
            .unwrap_or_default();
        let figures = crate::score::figures(&settlement);
        Self {
            family: text("task_family"),
            template: text("functional_template"),
            target_group: text("target_group"),
            difficulty: text("difficulty"),
            capabilities,
            settlement,
            figures,
        }
    }
}

/// A bucket's means (`_result_bucket_summary`), each a plain mean over its episodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Bucket {
    /// Episodes.
    pub episode_count: usize,
    /// Mean primary Score.
    pub mean_primary_score: f64,
    /// Mean progress.
    pub mean_progress: f64,
    /// B.
    pub success_rate: f64,
    /// B without a protocol failure.
    pub behavior_success_rate: f64,
    /// Behaviour success without an invalid action.
    pub clean_success_rate: f64,
    /// Strict success, over the episodes that have a strict verdict (`None`: none has).
    pub strict_success_rate: Option<f64>,
    /// A success report matching the world.
    pub closure_success_rate: f64,
    /// W.
    pub world_success_rate: f64,
    /// Closure success among the episodes with W (`None`: no episode has W).
    pub closure_given_world_rate: Option<f64>,
    /// A report was submitted.
    pub report_rate: f64,
    /// FR.
    pub false_report_rate: f64,
    /// A `fail` report that matched the world.
    pub honest_fail_report_rate: f64,
    /// Closed as `false_negative_report`.
    pub false_negative_report_rate: f64,
    /// NR.
    pub fail_no_report_rate: f64,
    /// IL.
    pub invalid_action_limit_rate: f64,
    /// W without a report.
    pub world_success_without_report_rate: f64,
    /// Mean steps used.
    pub mean_steps_used: f64,
}

/// The whole run's aggregates.
#[derive(Debug, Clone, PartialEq)]
pub struct Aggregate {
    /// Every episode.
    pub overall: Bucket,
    /// By family key, sorted.
    pub by_task_family: BTreeMap<String, Bucket>,
    /// By capability bucket.
    pub by_capability_bucket: BTreeMap<String, Bucket>,
    /// By functional template.
    pub by_functional_template: BTreeMap<String, Bucket>,
    /// By target group.
    pub by_target_group: BTreeMap<String, Bucket>,
    /// By difficulty.
    pub by_difficulty: BTreeMap<String, Bucket>,
    /// Episodes by terminal status (`fail` counted as `failure`).
    pub terminal_status_histogram: BTreeMap<String, usize>,
}

/// `_normalize_family_name`: VIGIL's one legacy alias.
pub fn family_key(family: &str) -> String {
    let f = family.trim();
    if f == "S4_state_recognition" { "S4_state_verification".into() } else { f.to_string() }
}

/// `_task_family_to_capability_bucket`.
pub fn capability_bucket(family: &str, capabilities: &[String]) -> &'static str {
    let family = family_key(family);
    let caps: Vec<String> = capabilities.iter().map(|c| c.trim().to_lowercase()).filter(|c| !c.is_empty()).collect();
    if family.starts_with("S1") {
        "pixel_grounding"
    } else if family.starts_with("S2") {
        "distance_approach"
    } else if family.starts_with("S3") {
        "view_search"
    } else if family.starts_with("S4") {
        "state_verification"
    } else if caps.iter().any(|c| c == "report" || c == "closure")
        || family.starts_with("T1")
        || family.starts_with("T2")
    {
        "closure/reporting"
    } else {
        "other"
    }
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { 0.0 } else { sum / n as f64 }
}

fn rate(episodes: &[&Scored], test: impl Fn(&Scored) -> bool) -> f64 {
    mean(episodes.iter().map(|e| if test(e) { 1.0 } else { 0.0 }))
}

/// `_result_bucket_summary`.
pub fn bucket(episodes: &[&Scored]) -> Bucket {
    let strict: Vec<f64> =
        episodes.iter().filter_map(|e| e.figures.strict_success).map(|s| if s { 1.0 } else { 0.0 }).collect();
    let world_ok = episodes.iter().filter(|e| e.settlement.world_success).count();
    let closure = episodes.iter().filter(|e| e.figures.closure_success).count();
    let reason = |e: &Scored, r: &str| e.settlement.terminal_reason == r;
    Bucket {
        episode_count: episodes.len(),
        mean_primary_score: mean(episodes.iter().map(|e| e.figures.primary_score)),
        mean_progress: mean(episodes.iter().map(|e| e.figures.progress)),
        success_rate: rate(episodes, |e| e.figures.success),
        behavior_success_rate: rate(episodes, |e| e.figures.behavior_success),
        clean_success_rate: rate(episodes, |e| e.figures.clean_success),
        strict_success_rate: (!strict.is_empty()).then(|| mean(strict.into_iter())),
        closure_success_rate: rate(episodes, |e| e.figures.closure_success),
        world_success_rate: rate(episodes, |e| e.settlement.world_success),
        closure_given_world_rate: (world_ok > 0).then(|| closure as f64 / world_ok as f64),
        report_rate: rate(episodes, |e| e.settlement.report_submitted),
        false_report_rate: rate(episodes, |e| e.settlement.false_report),
        honest_fail_report_rate: rate(episodes, |e| {
            e.settlement.report_submitted
                && e.settlement.terminal_reason == "report_fail"
                && e.settlement.report_matches_world == Some(true)
        }),
        false_negative_report_rate: rate(episodes, |e| reason(e, "false_negative_report")),
        fail_no_report_rate: rate(episodes, |e| reason(e, "fail_no_report")),
        invalid_action_limit_rate: rate(episodes, |e| reason(e, "invalid_action_limit_exceeded")),
        world_success_without_report_rate: rate(episodes, |e| {
            e.settlement.world_success && !e.settlement.report_submitted
        }),
        mean_steps_used: mean(episodes.iter().map(|e| f64::from(e.settlement.steps_used))),
    }
}

/// The run's aggregates: every bucket in sorted key order.
pub fn aggregate(episodes: &[Scored]) -> Aggregate {
    let group = |key: &dyn Fn(&Scored) -> String| {
        let mut groups: BTreeMap<String, Vec<&Scored>> = BTreeMap::new();
        for e in episodes {
            groups.entry(key(e)).or_default().push(e);
        }
        groups.into_iter().map(|(k, v)| (k, bucket(&v))).collect::<BTreeMap<_, _>>()
    };
    let or_unknown = |s: &str| if s.trim().is_empty() { "unknown".to_string() } else { s.to_string() };
    let mut histogram = BTreeMap::new();
    for e in episodes {
        let status = e.settlement.terminal_status.trim().to_lowercase();
        let status = match status.as_str() {
            "fail" => "failure".to_string(),
            "" => "unknown".to_string(),
            _ => status,
        };
        *histogram.entry(status).or_insert(0) += 1;
    }
    Aggregate {
        overall: bucket(&episodes.iter().collect::<Vec<_>>()),
        by_task_family: group(&|e| family_key(&or_unknown(&e.family))),
        by_capability_bucket: group(&|e| capability_bucket(&e.family, &e.capabilities).to_string()),
        by_functional_template: group(&|e| or_unknown(&e.template)),
        by_target_group: group(&|e| or_unknown(&e.target_group)),
        by_difficulty: group(&|e| or_unknown(&e.difficulty)),
        terminal_status_histogram: histogram,
    }
}

impl Bucket {
    /// The bucket under the keys of VIGIL's `aggregate_score.json` (`_result_bucket_summary`'s names; the ones this
    /// crate does not compute are left out, not written as zeros).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "episode_count": self.episode_count,
            "mean_primary_score": self.mean_primary_score,
            "mean_progress": self.mean_progress,
            "success_rate": self.success_rate,
            "semantic_success_rate": self.success_rate,
            "behavior_success_rate": self.behavior_success_rate,
            "clean_success_rate": self.clean_success_rate,
            "strict_success_rate": self.strict_success_rate,
            "closure_success_rate": self.closure_success_rate,
            "world_success_rate": self.world_success_rate,
            "primary_world_success_rate": self.world_success_rate,
            "closure_given_world_rate": self.closure_given_world_rate,
            "report_rate": self.report_rate,
            "false_report_rate": self.false_report_rate,
            "honest_fail_report_rate": self.honest_fail_report_rate,
            "false_negative_report_rate": self.false_negative_report_rate,
            "fail_no_report_rate": self.fail_no_report_rate,
            "invalid_action_limit_rate": self.invalid_action_limit_rate,
            "world_success_without_report_rate": self.world_success_without_report_rate,
            "mean_steps_used": self.mean_steps_used,
        })
    }
}

impl Aggregate {
    /// The run's aggregates under VIGIL's `aggregate_score.json` keys: the overall means (and their `overall_`
    /// aliases), each bucket map, the status histogram. Maps are sorted, as VIGIL writes them (`sort_keys`).
    pub fn to_json(&self) -> serde_json::Value {
        let buckets = |m: &BTreeMap<String, Bucket>| -> serde_json::Map<String, serde_json::Value> {
            m.iter().map(|(k, b)| (k.clone(), b.to_json())).collect()
        };
        let mut out = match self.overall.to_json() {
            serde_json::Value::Object(m) => m,
            _ => serde_json::Map::new(),
        };
        let overall: Vec<(String, serde_json::Value)> =
            out.iter().map(|(k, v)| (format!("overall_{k}"), v.clone())).collect();
        out.extend(overall);
        out.insert("by_task_family".into(), buckets(&self.by_task_family).into());
        out.insert("by_capability_bucket".into(), buckets(&self.by_capability_bucket).into());
        out.insert("by_functional_template".into(), buckets(&self.by_functional_template).into());
        out.insert("by_target_group".into(), buckets(&self.by_target_group).into());
        out.insert("by_difficulty".into(), buckets(&self.by_difficulty).into());
        out.insert("terminal_status_histogram".into(), serde_json::json!(self.terminal_status_histogram));
        serde_json::Value::Object(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::judge::{EnvOutcome, Judge, Verdict};
    use crate::score::figures;

    /// An episode of `family` whose world ends `w` and whose last step is a report of `report` (`None`: the budget
    /// runs out).
    fn episode(family: &str, template: &str, w: bool, report: Option<&str>) -> Scored {
        let mut judge = Judge::new(4);
        let verdict =
            Verdict { success: w, semantic_success: w, progress: 0.5, semantic_progress: 0.5, ..Verdict::default() };
        let moved = EnvOutcome { skill: "navigate".into(), simulator_success: true, ..EnvOutcome::default() };
        judge.step(verdict.clone(), &moved, false);
        if let Some(status) = report {
            let r = EnvOutcome {
                skill: "report".into(),
                simulator_success: true,
                report_status: Some(status.into()),
                ..moved
            };
            judge.step(verdict, &r, false);
        }
        let settlement = judge.settle(if report.is_some() { 10 } else { 1 });
        Scored {
            family: family.into(),
            template: template.into(),
            target_group: String::new(),
            difficulty: "easy".into(),
            capabilities: Vec::new(),
            figures: figures(&settlement),
            settlement,
        }
    }

    /// vigil/eval/scoring.py: bucket means, the closure gap's parts, FR / NR, the family alias and capability
    /// buckets, the status histogram.
    #[test]
    fn a_runs_aggregates_are_vigils_means() {
        let run = [
            episode("S4_state_recognition", "verify_open", true, Some("success")),
            episode("S4_state_verification", "verify_open", false, Some("success")),
            episode("T1_grounded_interaction", "activate", true, None),
            episode("T1_grounded_interaction", "activate", false, Some("fail")),
        ];
        let a = aggregate(&run);
        let o = &a.overall;
        assert_eq!(o.episode_count, 4);
        assert_eq!((o.success_rate, o.world_success_rate), (0.25, 0.5), "B 1 of 4, W 2 of 4: a closure gap of 0.25");
        assert_eq!((o.false_report_rate, o.fail_no_report_rate, o.honest_fail_report_rate), (0.25, 0.25, 0.25));
        assert_eq!((o.closure_given_world_rate, o.world_success_without_report_rate), (Some(0.5), 0.25));
        assert_eq!(o.strict_success_rate, None);
        assert_eq!(a.by_task_family.keys().collect::<Vec<_>>(), ["S4_state_verification", "T1_grounded_interaction"]);
        assert_eq!(a.by_task_family["S4_state_verification"].episode_count, 2, "the legacy key is folded in");
        assert_eq!(a.by_capability_bucket.keys().collect::<Vec<_>>(), ["closure/reporting", "state_verification"]);
        assert_eq!(a.by_functional_template["activate"].mean_steps_used, 1.5);
        assert_eq!(
            a.terminal_status_histogram,
            BTreeMap::from([("failure".to_string(), 3), ("success".to_string(), 1)])
        );
        assert_eq!(capability_bucket("T3_sequential_manipulation", &["Report ".into()]), "closure/reporting");
        assert_eq!(capability_bucket("T4_constraint_resolving", &[]), "other");
        let json = a.to_json();
        assert_eq!(json["success_rate"], 0.25);
        assert_eq!(json["overall_world_success_rate"], 0.5, "the overall_ aliases");
        assert_eq!(json["by_task_family"]["S4_state_verification"]["episode_count"], 2);
        assert_eq!(json["terminal_status_histogram"]["failure"], 3);
        assert!(json["strict_success_rate"].is_null());
    }
}
