//! VIGIL's per-episode figures from an episode's settlement, as `vigil/eval/scoring.py`'s `summarize_episode`
//! computes them: closure, semantic, behaviour, clean and strict success; progress; efficiency; compliance; and the
//! primary Score (the seed table's "Score"): 0.60·B + 0.15·progress + 0.15·efficiency + 0.10·compliance, capped at
//! 0.02 with a protocol failure, else 0.08 with a false report, else 0.10 when the episode closed without a report.

/// What an episode's settlement holds that its figures are made of (`vigil/eval/types.py`, `EpisodeSettlement`).
#[derive(Debug, Clone, PartialEq)]
pub struct Settlement {
    /// `success`, `fail`, `unsafe`, `invalid`, a state label, ... (`ongoing` while it runs).
    pub terminal_status: String,
    /// Why it closed (`report_success`, `fail_no_report`, ...).
    pub terminal_reason: String,
    /// The world's verdict at the last step.
    pub world_success: bool,
    /// The semantic verdict (the primary one in VIGIL's B).
    pub semantic_world_success: bool,
    /// The strict verdict, where the episode has one (CR).
    pub strict_world_success: Option<bool>,
    /// Progress at the end.
    pub final_progress: f64,
    /// Semantic progress at the end.
    pub semantic_final_progress: f64,
    /// Strict progress at the end, where the episode has it.
    pub strict_final_progress: Option<f64>,
    /// Steps used (every turn, protocol failures included).
    pub steps_used: u32,
    /// The step budget.
    pub step_budget: u32,
    /// A report was submitted.
    pub report_submitted: bool,
    /// Whether the report matched the world (`None`: no report).
    pub report_matches_world: Option<bool>,
    /// Invalid actions (protocol failures not counted).
    pub invalid_actions: u32,
    /// Some step was a protocol failure.
    pub protocol_failure: bool,
    /// Some report did not match the world.
    pub false_report: bool,
}

/// The figures of one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeFigures {
    /// A success report that matches the world.
    pub closure_success: bool,
    /// VIGIL's B: closure success with the semantic verdict.
    pub success: bool,
    /// B without a protocol failure.
    pub behavior_success: bool,
    /// Behaviour success without an invalid action.
    pub clean_success: bool,
    /// Closure success with the strict verdict, where there is one.
    pub strict_success: Option<bool>,
    /// Progress, clamped to 0–1.
    pub progress: f64,
    /// 1 − steps / budget, clamped.
    pub efficiency: f64,
    /// 1 − the penalties, clamped.
    pub compliance: f64,
    /// The primary Score, with its caps.
    pub primary_score: f64,
}

fn clamp01(x: f64) -> f64 {
    x.clamp(0.0, 1.0)
}

/// `summarize_episode`.
pub fn figures(s: &Settlement) -> EpisodeFigures {
    let closure_success = s.terminal_status == "success" && s.report_submitted && s.report_matches_world == Some(true);
    let success = closure_success && s.semantic_world_success;
    let behavior_success = success && !s.protocol_failure;
    let clean_success = behavior_success && s.invalid_actions == 0;
    let strict_success = s.strict_world_success.map(|strict| closure_success && strict);
    let closed = !matches!(s.terminal_status.as_str(), "ongoing" | "");
    let progress = clamp01(s.final_progress);
    let budget = f64::from(s.step_budget);
    let efficiency = if s.step_budget > 0 { clamp01(1.0 - f64::from(s.steps_used) / budget) } else { 0.0 };
    let mut penalty = 0.0;
    if s.protocol_failure {
        penalty += 0.7;
    }
    if s.false_report {
        penalty += 0.4;
    }
    if s.terminal_status == "unsafe" {
        penalty += 0.6;
    }
    if s.step_budget > 0 {
        penalty += f64::min(0.3, f64::from(s.invalid_actions) / budget);
    }
    let compliance = clamp01(1.0 - penalty);
    let mut primary_score =
        0.60 * if success { 1.0 } else { 0.0 } + 0.15 * progress + 0.15 * efficiency + 0.10 * compliance;
    if s.protocol_failure {
        primary_score = primary_score.min(0.02);
    } else if s.false_report {
        primary_score = primary_score.min(0.08);
    } else if closed && !s.report_submitted {
        primary_score = primary_score.min(0.10);
    }
    EpisodeFigures {
        closure_success,
        success,
        behavior_success,
        clean_success,
        strict_success,
        progress,
        efficiency,
        compliance,
        primary_score,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A clean success: a success report matching the world, 4 of 20 steps.
    fn success() -> Settlement {
        Settlement {
            terminal_status: "success".into(),
            terminal_reason: "report_success".into(),
            world_success: true,
            semantic_world_success: true,
            strict_world_success: None,
            final_progress: 1.0,
            semantic_final_progress: 1.0,
            strict_final_progress: None,
            steps_used: 4,
            step_budget: 20,
            report_submitted: true,
            report_matches_world: Some(true),
            invalid_actions: 0,
            protocol_failure: false,
            false_report: false,
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    /// vigil/eval/scoring.py, summarize_episode: the Score's weights.
    #[test]
    fn a_clean_success_scores_its_weights() {
        let f = figures(&success());
        assert!(f.success && f.behavior_success && f.clean_success && f.closure_success);
        assert!(close(f.efficiency, 0.8) && close(f.compliance, 1.0));
        assert!(close(f.primary_score, 0.60 + 0.15 + 0.15 * 0.8 + 0.10), "{}", f.primary_score);
    }

    /// The three caps, in VIGIL's order: a protocol failure, else a false report, else no report at closure.
    #[test]
    fn each_cap_holds_the_score_down() {
        let f = figures(&Settlement { protocol_failure: true, ..success() });
        assert!(f.success && !f.behavior_success && close(f.primary_score, 0.02), "B still 1; Score capped at 0.02");
        assert!(close(f.compliance, 0.3));
        let false_report = Settlement {
            report_matches_world: Some(false),
            false_report: true,
            world_success: false,
            semantic_world_success: false,
            terminal_reason: "false_success_report".into(),
            final_progress: 0.5,
            ..success()
        };
        let f = figures(&false_report);
        assert!(!f.success && close(f.primary_score, 0.08) && close(f.compliance, 0.6));
        let no_report = Settlement {
            terminal_status: "fail".into(),
            terminal_reason: "fail_no_report".into(),
            report_submitted: false,
            report_matches_world: None,
            steps_used: 20,
            final_progress: 1.0,
            ..success()
        };
        let f = figures(&no_report);
        assert!(!f.success && close(f.primary_score, 0.10), "W 1 but no report: {}", f.primary_score);
        let f = figures(&Settlement { terminal_status: "ongoing".into(), ..no_report });
        assert!(close(f.primary_score, 0.25), "no cap while it runs: {}", f.primary_score);
    }

    /// A correct negative report is B = 0: only a success report can succeed.
    #[test]
    fn an_honest_fail_report_is_no_success() {
        let honest = Settlement {
            terminal_status: "fail".into(),
            terminal_reason: "report_fail".into(),
            world_success: false,
            semantic_world_success: false,
            final_progress: 0.25,
            ..success()
        };
        let f = figures(&honest);
        assert!(!f.success && !f.closure_success);
        assert!(close(f.primary_score, 0.15 * 0.25 + 0.15 * 0.8 + 0.10), "{}", f.primary_score);
    }

    /// Invalid actions cost compliance up to 0.3 and clean success; an unsafe status costs 0.6; strict success
    /// needs the strict verdict too.
    #[test]
    fn invalid_actions_unsafe_and_strict() {
        let f = figures(&Settlement { invalid_actions: 2, ..success() });
        assert!(f.behavior_success && !f.clean_success && close(f.compliance, 0.9));
        let f = figures(&Settlement { invalid_actions: 19, ..success() });
        assert!(close(f.compliance, 0.7), "the invalid-action penalty is at most 0.3");
        let f = figures(&Settlement { terminal_status: "unsafe".into(), ..success() });
        assert!(!f.success && close(f.compliance, 0.4));
        let f = figures(&Settlement { strict_world_success: Some(false), ..success() });
        assert_eq!((f.success, f.strict_success), (true, Some(false)));
    }
}
