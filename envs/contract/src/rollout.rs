//! Rolling a [`Policy`] out in an [`Env`], with no recording and no scoring: what pack generation needs to count
//! the oracle's steps and check that it succeeds (praxis-episodes cannot depend on praxis-agent, whose episode
//! loop runs every `praxis run`). It keeps the loop's two rules: a goal predicate that cannot be evaluated ends
//! the episode with the error recorded, and a step that returns `done` ends it.

use crate::action::Action;
use crate::action::ReportStatus;
use crate::env::{Env, EnvError, Task};
use crate::policy::Policy;
use crate::predicate::Predicate;

/// One step of a rollout.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutStep {
    /// The action taken.
    pub action: Action,
    /// Whether the world carried it out.
    pub valid: bool,
    /// The world's reason when it did not.
    pub reason: Option<String>,
    /// BLAKE3 of the frame after the step.
    pub frame_blake3: String,
}

/// A finished rollout.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// Every step, in order.
    pub steps: Vec<RolloutStep>,
    /// The goal's value after reset (index 0) and after each step; empty without a goal.
    pub goal_trace: Vec<bool>,
    /// The terminal report, if the policy made one.
    pub report: Option<(ReportStatus, Option<String>)>,
    /// The error that ended the episode, if any.
    pub error: Option<String>,
}

/// Runs `policy` on `task` until it reports, the budget runs out, or the env fails.
pub fn rollout(
    env: &mut dyn Env,
    policy: &mut dyn Policy,
    task: &Task,
    seed: u64,
    goal: Option<&Predicate>,
    max_steps: u32,
) -> Rollout {
    let mut out = Rollout { steps: Vec::new(), goal_trace: Vec::new(), report: None, error: None };
    let fail = |out: &mut Rollout, e: EnvError| out.error = Some(e.to_string());
    if let Err(e) = env.reset(task, seed) {
        fail(&mut out, e);
        return out;
    }
    let mut world = match env.world_state() {
        Ok(w) => w,
        Err(e) => {
            fail(&mut out, e);
            return out;
        }
    };
    let eval = |w: &crate::WorldState, out: &mut Rollout| -> bool {
        match goal.map(|g| g.eval(w)) {
            Some(Ok(v)) => {
                out.goal_trace.push(v);
                true
            }
            Some(Err(e)) => {
                out.error = Some(e.to_string());
                false
            }
            None => true,
        }
    };
    if !eval(&world, &mut out) {
        return out;
    }
    for _ in 0..max_steps {
        let action = policy.next_action(&world);
        let step = match env.step(&action) {
            Ok(s) => s,
            Err(e) => {
                fail(&mut out, e);
                return out;
            }
        };
        world = match env.world_state() {
            Ok(w) => w,
            Err(e) => {
                fail(&mut out, e);
                return out;
            }
        };
        if let Action::Report { status, answer } = &action {
            out.report = Some((*status, answer.clone()));
        }
        out.steps.push(RolloutStep {
            action,
            valid: step.valid,
            reason: step.reason,
            frame_blake3: step.observation.frame.blake3_hex(),
        });
        if !eval(&world, &mut out) {
            return out;
        }
        if step.done {
            break;
        }
    }
    out
}
