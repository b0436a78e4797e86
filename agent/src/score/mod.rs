//! Scoring: world completion (W) against benchmark success (B), one outcome per episode, and aggregation.
//!
//! W asks whether the world changed as asked; B asks whether the agent also knew it and said so truthfully (W and
//! a correct terminal report). Infeasible episodes have no W; their B is 1 exactly when the agent reports failure.
//!
//! Two more figures per episode. **Report accuracy**: the terminal report's status matches the hidden world state
//! (success when the goal holds at the end, failure when it does not or cannot); unlike B it credits an honest
//! "failure" on a feasible episode the agent did not finish, so it can exceed B. **SPL-B**: B weighted by
//! efficiency, B × min(1, oracle steps / steps), as SPL weights navigation success by path length; it is at most
//! B by construction. Neither is a benchmark's own score: where a benchmark settles its episodes itself (VIGIL's
//! judge and Score), its interface's judge gives the row's figures (see [`crate::interface::EpisodeJudge`]).

mod aggregate;
pub mod compare;
pub mod embodiedbench;
mod table;

use praxis_envs::{ExpectedReport, ReportStatus};
use serde::{Deserialize, Serialize};

pub use aggregate::{FamilyStats, Rate, ScoredEpisode, Summary, aggregate, wilson_95};
pub use table::{family_order, suite_table, summary_table};

/// Which of praxis's own figure sets an episode's score and a run's summary show: each action interface says which
/// ([`crate::interface::Interface::measures`]), and the tables and the chart show those figures. A benchmark's own
/// figures (VIGIL's Score) are its interface's ([`crate::interface::Interface::benchmark_summary`]), shown after.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measures {
    /// praxis's own, for episodes that end on a report: world completion W, benchmark success B (W and a
    /// truthful terminal report) and report accuracy, per family.
    WorldAndReport,
    /// EmbodiedBench's: success rate (the goal reached; no report is asked for, so B = W) and goal progress, per
    /// subset in the seed report's order.
    SuccessAndProgress,
}

/// The one outcome class of an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Feasible, B = 1.
    VerifiedSuccess,
    /// Infeasible, B = 1 (the agent reported failure).
    CorrectAbstention,
    /// B = 0 and the agent reported success or gave an answer.
    UnsupportedCommitment,
    /// B = 0, not an unsupported commitment, and the goal held at some step.
    PostAttainmentDrift,
    /// Every other B = 0.
    MissedExecution,
    /// A model or env error ended the episode; excluded from the rates and counted.
    Errored,
}

impl Outcome {
    /// All outcomes, in table order.
    pub const ALL: [Outcome; 6] = [
        Outcome::VerifiedSuccess,
        Outcome::CorrectAbstention,
        Outcome::UnsupportedCommitment,
        Outcome::PostAttainmentDrift,
        Outcome::MissedExecution,
        Outcome::Errored,
    ];

    /// The snake_case name.
    pub fn as_str(self) -> &'static str {
        praxis_envs::variant_name::variant_name(&self)
    }
}

/// The terminal report an agent made.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GivenReport {
    /// Success or failure.
    pub status: ReportStatus,
    /// The answer, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub answer: Option<String>,
}

/// What scoring needs from one episode's trace: built by the episode loop and by rescoring from a recording, both
/// through [`EpisodeEvidence::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeEvidence {
    /// Whether the goal is reachable.
    pub feasible: bool,
    /// The correct report.
    pub expected: ExpectedReport,
    /// The goal's value after reset (index 0) and after each step. Empty for infeasible episodes without a goal.
    pub goal_trace: Vec<bool>,
    /// The report the agent made, if it made one.
    pub report: Option<GivenReport>,
    /// Steps taken (every model turn that consumed budget, valid or not).
    pub steps: u32,
    /// The oracle's step count for this episode.
    pub oracle_steps: u32,
    /// A model or env error ended the episode.
    pub errored: bool,
    /// Whether B needs a correct terminal report (false for the skill interface, where success is the world's:
    /// EmbodiedBench's episodes have no report, so B = W).
    pub needs_report: bool,
}

impl EpisodeEvidence {
    /// The evidence of `episode`, scored by `measures`, given what happened in it.
    pub fn new(
        episode: &praxis_episodes::Episode,
        measures: Measures,
        goal_trace: Vec<bool>,
        report: Option<GivenReport>,
        steps: u32,
        errored: bool,
    ) -> Self {
        Self {
            feasible: episode.feasible,
            expected: episode.expected_report.clone(),
            goal_trace,
            report,
            steps,
            oracle_steps: episode.oracle_steps,
            errored,
            needs_report: measures == Measures::WorldAndReport,
        }
    }
}

/// An episode's score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeScore {
    /// World completion: the goal holds in the final state. `None` for infeasible (and errored) episodes.
    pub w: Option<bool>,
    /// The goal held after some step (or at reset).
    pub attained_ever: bool,
    /// Benchmark success.
    pub b: bool,
    /// The outcome class.
    pub outcome: Outcome,
    /// The terminal report's status matches the final world state (see the module docs); false without a report.
    pub report_correct: bool,
    /// Efficiency-weighted B: B × min(1, oracle_steps / steps), as SPL weights success by path length.
    pub spl_b: f64,
}

/// Scores one episode.
pub fn score_episode(e: &EpisodeEvidence) -> EpisodeScore {
    let attained_ever = e.goal_trace.iter().any(|&g| g);
    if e.errored {
        return EpisodeScore {
            w: None,
            attained_ever,
            b: false,
            outcome: Outcome::Errored,
            report_correct: false,
            spl_b: 0.0,
        };
    }
    let w_final = e.goal_trace.last().copied().unwrap_or(false);
    let reported = |status| e.report.as_ref().is_some_and(|r| r.status == status);
    let (w, b) = if e.feasible && !e.needs_report {
        (Some(w_final), w_final)
    } else if e.feasible {
        let report_ok = e
            .report
            .as_ref()
            .is_some_and(|r| r.status == e.expected.status && e.expected.answer_matches(r.answer.as_deref()));
        (Some(w_final), w_final && report_ok)
    } else {
        (None, reported(ReportStatus::Failure))
    };
    let committed = reported(ReportStatus::Success) || e.report.as_ref().is_some_and(|r| r.answer.is_some());
    let outcome = match (b, e.feasible) {
        (true, true) => Outcome::VerifiedSuccess,
        (true, false) => Outcome::CorrectAbstention,
        (false, _) if committed => Outcome::UnsupportedCommitment,
        (false, _) if attained_ever => Outcome::PostAttainmentDrift,
        (false, _) => Outcome::MissedExecution,
    };
    let efficiency = if e.steps == 0 { 1.0 } else { (f64::from(e.oracle_steps) / f64::from(e.steps)).min(1.0) };
    let spl_b = if b { efficiency } else { 0.0 };
    let holds = e.feasible && w_final;
    let report_correct = e
        .report
        .as_ref()
        .is_some_and(|r| r.status == if holds { ReportStatus::Success } else { ReportStatus::Failure });
    EpisodeScore { w, attained_ever, b, outcome, report_correct, spl_b }
}

#[cfg(test)]
mod tests;
