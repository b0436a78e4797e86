//! VIGIL's judge behind the loop's seam: praxis-vigil's [`Referee`] told of every step, its settlement as the row's
//! figures and record, and an episode settled again from its recorded judgements (VIGIL's `settle_trace`).

use praxis_envs::WorldState;
use praxis_episodes::Episode;
use praxis_episodes::record::RecordedStep;
use praxis_vigil::{Referee, SeenStep};

use crate::interface::{EpisodeJudge, JudgedStep, Settled, StepVerdict};
use crate::score::{EpisodeScore, Outcome};

/// The judge of `episode`.
pub(super) fn judge_of(episode: &Episode) -> VigilJudge {
    let facts = episode.benchmark.clone().unwrap_or(serde_json::Value::Null);
    let family = praxis_vigil::verdict::task_family(episode.family.code());
    VigilJudge {
        referee: Referee::new(family, &facts, episode.max_steps, episode.max_invalid.unwrap_or(0)),
        oracle_steps: episode.oracle_steps,
        task_family: family.to_string(),
        facts,
    }
}

/// Each recorded step as VIGIL's trace has it; with the frame's size, a click's point in its pixels (VIGIL's
/// release mode), else in praxis's 0–1000 points.
pub(super) fn calls_of(steps: &[RecordedStep], frame: Option<[u32; 2]>) -> Vec<praxis_vigil::trace::TraceCall> {
    let call = |a: &praxis_envs::Action| match frame {
        Some([w, h]) => praxis_vigil::on_praxis::call_in_pixels(a, w, h),
        None => praxis_vigil::on_praxis::call_of(a),
    };
    steps.iter().map(|s| (s.action.as_ref().and_then(call), s.judged.clone().unwrap_or_default())).collect()
}

/// `episode` settled again from its recorded steps, as VIGIL's scorer settles a trace.
pub(super) fn rescore(episode: &Episode, steps: &[RecordedStep]) -> Result<Settled, crate::interface::Unsettled> {
    let trace = praxis_vigil::trace::trace_of(&episode.id, episode.max_steps, &calls_of(steps, None));
    let (s, _) = praxis_vigil::trace::parse_trace(&trace)
        .and_then(|t| praxis_vigil::trace::settle_trace(&t))
        .map_err(|e| crate::interface::Unsettled { cause: Box::new(e) })?;
    let facts = episode.benchmark.clone().unwrap_or(serde_json::Value::Null);
    Ok(settled_of(&s, praxis_vigil::verdict::task_family(episode.family.code()), &facts, episode.oracle_steps))
}

/// praxis-vigil's referee behind the loop's judge seam.
pub(super) struct VigilJudge {
    referee: Referee,
    oracle_steps: u32,
    /// VIGIL's family name of the episode, and its facts, for the settlement's record.
    task_family: String,
    facts: serde_json::Value,
}

impl EpisodeJudge for VigilJudge {
    fn start(&mut self, world: &WorldState) {
        self.referee.start(world);
    }

    fn step(&mut self, step: &JudgedStep<'_>) -> StepVerdict {
        let seen = SeenStep {
            action: step.action,
            valid: step.valid,
            reason: step.reason,
            target: step.target,
            world: step.world,
        };
        let judgement = self.referee.step(&seen);
        StepVerdict {
            record: Some(praxis_vigil::referee::judgement_json(&judgement)),
            closes: judgement.status != "ongoing",
        }
    }

    fn settle(&mut self) -> Option<Settled> {
        let (s, _) = self.referee.settle();
        Some(settled_of(&s, &self.task_family, &self.facts, self.oracle_steps))
    }
}

/// The results row of an episode VIGIL ran and settled (`praxis import-vigil-run`): its id, praxis's family code,
/// VIGIL's settlement and buckets. praxis's SPL-B needs praxis's oracle, which VIGIL's episodes have none of: the
/// row's oracle steps and SPL-B are 0.
pub fn imported_row(
    id: &str,
    family: praxis_episodes::Family,
    scored: &praxis_vigil::aggregate::Scored,
) -> crate::results::EpisodeResult {
    let s = &scored.settlement;
    let facts = serde_json::json!({
        "functional_template": scored.template,
        "difficulty": scored.difficulty,
        "primary_capabilities": scored.capabilities,
        "target_group": scored.target_group,
    });
    let settled = settled_of(s, &scored.family, &facts, 0);
    let report = s.report_submitted.then(|| crate::score::GivenReport {
        status: if s.terminal_status == "success" {
            praxis_envs::ReportStatus::Success
        } else {
            praxis_envs::ReportStatus::Failure
        },
        answer: None,
    });
    crate::results::EpisodeResult {
        id: id.to_string(),
        family,
        feasible: true,
        w: settled.score.w,
        b: settled.score.b,
        outcome: settled.score.outcome,
        report_correct: settled.score.report_correct,
        spl_b: 0.0,
        steps: s.steps_used,
        invalid_actions: s.invalid_actions,
        oracle_steps: 0,
        attained_ever: settled.score.attained_ever,
        report,
        error: None,
        progress: Some(s.final_progress),
        planner_calls: None,
        ended_by: None,
        settlement: Some(settled.record),
    }
}

/// An episode's row figures and record from VIGIL's settlement.
fn settled_of(
    s: &praxis_vigil::Settlement,
    task_family: &str,
    facts: &serde_json::Value,
    oracle_steps: u32,
) -> Settled {
    let f = praxis_vigil::figures(s);
    // A false claim of success, or a wrong state label, is a commitment the world does not support.
    let committed = matches!(s.terminal_reason.as_str(), "false_success_report" | "report_mismatch");
    let outcome = if f.success {
        Outcome::VerifiedSuccess
    } else if committed {
        Outcome::UnsupportedCommitment
    } else if s.final_progress >= 1.0 {
        Outcome::PostAttainmentDrift
    } else {
        Outcome::MissedExecution
    };
    let efficiency = if s.steps_used == 0 { 1.0 } else { (f64::from(oracle_steps) / f64::from(s.steps_used)).min(1.0) };
    let score = EpisodeScore {
        w: Some(s.semantic_world_success),
        attained_ever: s.final_progress >= 1.0,
        b: f.success,
        outcome,
        report_correct: s.report_matches_world == Some(true),
        spl_b: if f.success { efficiency } else { 0.0 },
    };
    let record = praxis_vigil::referee::settlement_json(s, &f, task_family, facts);
    Settled { score, record }
}
