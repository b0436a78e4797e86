//! `check_env`: the conformance suite every backend must pass (Gymnasium's `check_env`, for praxis).

use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::action::{Action, Direction, ReportStatus, Verb};
use crate::env::{Env, EnvError, Task};
use crate::observation::Observation;

/// A way the backend breaks the contract.
#[derive(Debug, thiserror::Error)]
pub enum ConformanceError {
    /// The backend panicked.
    #[error("{stage}: the backend panicked: {message}")]
    Panicked {
        /// What was being done.
        stage: String,
        /// The panic payload, when it is text.
        message: String,
    },
    /// The backend returned an error where it must not.
    #[error("{stage}: {source}")]
    Env {
        /// What was being done.
        stage: String,
        /// The error.
        source: EnvError,
    },
    /// Two runs of the same inputs differ.
    #[error("not deterministic at step {step}: {what} differs between two runs of the same task, seed and actions")]
    Nondeterministic {
        /// Step index (0 = after reset).
        step: usize,
        /// What differs.
        what: String,
    },
    /// An observation is malformed.
    #[error("step {step}: bad observation: {what}")]
    BadObservation {
        /// Step index.
        step: usize,
        /// What is wrong.
        what: String,
    },
    /// The world state contradicts itself.
    #[error("step {step}: inconsistent world state: {what}")]
    Inconsistent {
        /// Step index.
        step: usize,
        /// What is wrong.
        what: String,
    },
}

/// What `check_env` exercised.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConformanceReport {
    /// Actions replayed twice for the determinism check.
    pub replayed_steps: usize,
    /// Malformed or impossible actions sent.
    pub hostile_steps: usize,
    /// Skills sent: one past the list, and the first where the backend runs skills.
    pub skill_steps: usize,
    /// Of the replayed actions, how many the world accepted.
    pub valid_steps: usize,
}

fn guard<T>(stage: &str, f: impl FnOnce() -> Result<T, EnvError>) -> Result<T, ConformanceError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(source)) => Err(ConformanceError::Env { stage: stage.to_string(), source }),
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "non-text panic".to_string());
            Err(ConformanceError::Panicked { stage: stage.to_string(), message })
        }
    }
}

/// Checks a frame is well formed and, where `counts` (a backend whose steps are single actions), that its step index
/// is `step`: a skill backend's step is a skill, which may take many moves, so its indices are its own.
fn check_observation(obs: &Observation, step: usize, counts: bool) -> Result<(), ConformanceError> {
    let f = &obs.frame;
    let expected = f.width as usize * f.height as usize * 3;
    if f.width == 0 || f.height == 0 || f.rgb.len() != expected {
        return Err(ConformanceError::BadObservation {
            step,
            what: format!("frame is {}x{} with {} bytes, expected {expected}", f.width, f.height, f.rgb.len()),
        });
    }
    if counts && obs.step_index as usize != step {
        return Err(ConformanceError::BadObservation {
            step,
            what: format!("step_index is {}, expected {step}", obs.step_index),
        });
    }
    Ok(())
}

fn check_state(env: &dyn Env, step: usize) -> Result<String, ConformanceError> {
    let state = guard(&format!("world_state after step {step}"), || env.world_state())?;
    for (id, o) in &state.objects {
        for other in [&o.inside, &o.on].into_iter().flatten() {
            if !state.objects.contains_key(other) {
                return Err(ConformanceError::Inconsistent { step, what: format!("{id} rests in/on unknown {other}") });
            }
        }
    }
    if let Some(held) = &state.held
        && !state.objects.contains_key(held)
    {
        return Err(ConformanceError::Inconsistent { step, what: format!("holds unknown object {held}") });
    }
    for id in &state.seen {
        if !state.objects.contains_key(id) {
            return Err(ConformanceError::Inconsistent { step, what: format!("seen lists unknown object {id}") });
        }
    }
    serde_json::to_string(&state)
        .map_err(|e| ConformanceError::Inconsistent { step, what: format!("world state does not serialise: {e}") })
}

/// One run: (frame hash, validity, world-state JSON) after reset and after each action.
fn run(
    env: &mut dyn Env,
    task: &Task,
    seed: u64,
    actions: &[Action],
) -> Result<Vec<(String, bool, String)>, ConformanceError> {
    let obs = guard("reset", || env.reset(task, seed))?;
    let counts = !env.runs_skills();
    check_observation(&obs, 0, counts)?;
    let mut trace = vec![(obs.frame.blake3_hex(), true, check_state(env, 0)?)];
    for (i, action) in actions.iter().enumerate() {
        let step = guard(&format!("step {} ({action})", i + 1), || env.step(action))?;
        check_observation(&step.observation, i + 1, counts)?;
        trace.push((step.observation.frame.blake3_hex(), step.valid, check_state(env, i + 1)?));
        if step.done {
            break;
        }
    }
    Ok(trace)
}

/// Actions no well-behaved caller sends, and actions that are well formed but usually impossible.
pub fn hostile_actions() -> Vec<Action> {
    let mut out = vec![
        Action::Navigate { direction: Direction::Forward, steps: 0 },
        Action::Navigate { direction: Direction::Forward, steps: 1_000 },
        Action::Navigate { direction: Direction::LookUp, steps: 5 },
        Action::Navigate { direction: Direction::LookDown, steps: 5 },
        Action::InteractPixel { verb: Verb::Pick, x: f64::NAN, y: 500.0 },
        Action::InteractPixel { verb: Verb::Pick, x: 500.0, y: f64::INFINITY },
        Action::InteractPixel { verb: Verb::Place, x: -5.0, y: 5_000.0 },
        Action::InteractPixel { verb: Verb::Place, x: 500.0, y: 500.0 },
    ];
    for verb in Verb::ALL {
        for (x, y) in [(0.0, 0.0), (1000.0, 1000.0), (1000.0, 0.0), (0.0, 1000.0), (500.0, 500.0)] {
            out.push(Action::InteractPixel { verb, x, y });
        }
    }
    for _ in 0..30 {
        out.push(Action::Navigate { direction: Direction::Forward, steps: 5 });
    }
    out
}

/// Runs the conformance suite.
///
/// `make_env` builds a fresh backend; `actions` is a plausible sequence for `task` (an oracle's, say). Checks:
/// frames are well formed and step indices count; two fresh envs given the same task, seed and actions produce
/// identical frames, validities and world states; resetting again reproduces the first frame; hostile actions
/// (NaN pixels, out-of-range steps, walking into walls, acting on nothing) never panic and never error; world
/// states only refer to known objects; skills are taken or refused as [`check_skills`] says; and, for a backend that
/// does not run skills, `report` ends the episode and a further step is `EpisodeOver`.
pub fn check_env(
    make_env: &mut dyn FnMut() -> Result<Box<dyn Env>, EnvError>,
    task: &Task,
    seed: u64,
    actions: &[Action],
) -> Result<ConformanceReport, ConformanceError> {
    let mut a = guard("make_env", &mut *make_env)?;
    let mut b = guard("make_env", &mut *make_env)?;

    if let Ok(Err(EnvError::NotReset)) | Err(_) = catch_unwind(AssertUnwindSafe(|| a.world_state().map(|_| ()))) {
        // NotReset is the right answer; a panic is caught by the next check.
    }
    guard("step before reset", || match a.step(&Action::Navigate { direction: Direction::Forward, steps: 1 }) {
        Err(EnvError::NotReset) | Ok(_) => Ok(()),
        Err(e) => Err(e),
    })?;

    let first = run(a.as_mut(), task, seed, actions)?;
    let second = run(b.as_mut(), task, seed, actions)?;
    for (step, (x, y)) in first.iter().zip(&second).enumerate() {
        if x.0 != y.0 {
            return Err(ConformanceError::Nondeterministic { step, what: "frame".into() });
        }
        if x.1 != y.1 {
            return Err(ConformanceError::Nondeterministic { step, what: "validity".into() });
        }
        if x.2 != y.2 {
            return Err(ConformanceError::Nondeterministic { step, what: "world state".into() });
        }
    }
    if first.len() != second.len() {
        return Err(ConformanceError::Nondeterministic {
            step: first.len().min(second.len()),
            what: "episode length".into(),
        });
    }
    let valid_steps = first.iter().skip(1).filter(|t| t.1).count();

    let again = guard("second reset", || a.reset(task, seed))?;
    if again.frame.blake3_hex() != first[0].0 {
        return Err(ConformanceError::Nondeterministic { step: 0, what: "frame after a second reset".into() });
    }

    let hostile = hostile_actions();
    for (i, action) in hostile.iter().enumerate() {
        let step = guard(&format!("hostile step {} ({action:?})", i + 1), || a.step(action))?;
        check_observation(&step.observation, i + 1, !a.runs_skills())?;
        check_state(a.as_ref(), i + 1)?;
        if step.done {
            return Err(ConformanceError::BadObservation {
                step: i + 1,
                what: "a non-report action ended the episode".into(),
            });
        }
    }

    let skill_steps = check_skills(b.as_mut(), task, seed)?;
    if a.runs_skills() {
        // A skill backend's episodes end by its own `done` or praxis's budgets: it has no report to take.
        return Ok(ConformanceReport {
            replayed_steps: actions.len(),
            hostile_steps: hostile.len(),
            skill_steps,
            valid_steps,
        });
    }

    let end = guard("report", || a.step(&Action::Report { status: ReportStatus::Failure, answer: None }))?;
    if !end.done {
        return Err(ConformanceError::BadObservation {
            step: hostile.len() + 1,
            what: "report did not end the episode".into(),
        });
    }
    let after = catch_unwind(AssertUnwindSafe(|| a.step(&Action::Navigate { direction: Direction::Left, steps: 1 })));
    match after {
        Ok(Err(EnvError::EpisodeOver)) => {}
        Ok(other) => {
            return Err(ConformanceError::BadObservation {
                step: hostile.len() + 2,
                what: format!("a step after report must be EpisodeOver, got {other:?}"),
            });
        }
        Err(_) => {
            return Err(ConformanceError::Panicked { stage: "step after report".into(), message: String::new() });
        }
    }

    Ok(ConformanceReport { replayed_steps: actions.len(), hostile_steps: hostile.len(), skill_steps, valid_steps })
}

/// Skills, on a fresh reset: a backend that runs them lists them, takes the first and refuses an id past its list
/// as an invalid action; one that does not refuses any skill as an invalid action. Never an error or a panic.
fn check_skills(env: &mut dyn Env, task: &Task, seed: u64) -> Result<usize, ConformanceError> {
    guard("reset for the skills", || env.reset(task, seed))?;
    let names = env.skill_names().unwrap_or_default();
    if env.runs_skills() && names.is_empty() {
        return Err(ConformanceError::Inconsistent { step: 0, what: "it runs skills and lists none".into() });
    }
    let past = Action::Skill { id: names.len() as u32 };
    let refused = guard(&format!("{past} (past the list of {})", names.len()), || env.step(&past))?;
    let counts = !env.runs_skills();
    check_observation(&refused.observation, 1, counts)?;
    check_state(env, 1)?;
    if refused.valid {
        return Err(ConformanceError::Inconsistent { step: 1, what: format!("{past} was taken, past its list") });
    }
    if !env.runs_skills() {
        return Ok(1);
    }
    let first = Action::Skill { id: 0 };
    let step = guard(&format!("{first} ({})", names[0]), || env.step(&first))?;
    check_observation(&step.observation, 2, counts)?;
    check_state(env, 2)?;
    Ok(2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Step;
    use crate::observation::Frame;
    use crate::world_state::WorldState;

    /// A one-dimensional test double: the frame's brightness is the position. `flaw` makes it break one rule.
    struct LineEnv {
        pos: i64,
        step: u32,
        reset: bool,
        over: bool,
        flaw: Option<&'static str>,
        calls: u64,
    }

    impl LineEnv {
        fn obs(&self) -> Observation {
            let mut frame = Frame::black(4, 2);
            let mut shade = (self.pos.clamp(0, 200)) as u8;
            if self.flaw == Some("nondeterministic") {
                shade = shade.wrapping_add(self.calls as u8);
            }
            std::sync::Arc::make_mut(&mut frame.rgb).iter_mut().for_each(|b| *b = shade);
            Observation { frame, text: None, step_index: self.step }
        }
    }

    impl Env for LineEnv {
        fn name(&self) -> &str {
            "line"
        }
        fn reset(&mut self, _task: &Task, seed: u64) -> Result<Observation, EnvError> {
            self.pos = (seed % 10) as i64;
            self.step = 0;
            self.reset = true;
            self.over = false;
            Ok(self.obs())
        }
        fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
            if !self.reset {
                return Err(EnvError::NotReset);
            }
            if self.over {
                return Err(EnvError::EpisodeOver);
            }
            self.calls += 1;
            self.step += 1;
            let (valid, done) = match action {
                Action::Navigate { direction: Direction::Forward, steps } if *steps >= 1 && *steps <= 5 => {
                    self.pos += i64::from(*steps);
                    (true, false)
                }
                Action::InteractPixel { x, .. } if self.flaw == Some("panics") && x.is_nan() => panic!("NaN pixel"),
                Action::Report { .. } => {
                    self.over = true;
                    (true, true)
                }
                _ => (false, false),
            };
            Ok(Step {
                observation: self.obs(),
                valid,
                reason: (!valid).then(|| "cannot".to_string()),
                done,
                moves: Vec::new(),
                feedback: None,
                target: None,
            })
        }
        fn world_state(&self) -> Result<WorldState, EnvError> {
            if !self.reset {
                return Err(EnvError::NotReset);
            }
            Ok(WorldState::default())
        }
    }

    fn task() -> Task {
        Task { id: "t".into(), instruction: "walk".into(), scene: serde_json::Value::Null }
    }

    fn make(flaw: Option<&'static str>) -> impl FnMut() -> Result<Box<dyn Env>, EnvError> {
        // The flawed variant carries its call count across instances, so the second run differs from the first.
        let mut made = 0u64;
        move || {
            made += 1;
            let calls = if flaw == Some("nondeterministic") { made * 100 } else { 0 };
            Ok(Box::new(LineEnv { pos: 0, step: 0, reset: false, over: false, flaw, calls }) as Box<dyn Env>)
        }
    }

    #[test]
    fn a_conforming_env_passes() {
        let actions = vec![Action::Navigate { direction: Direction::Forward, steps: 2 }; 3];
        let report = check_env(&mut make(None), &task(), 3, &actions).unwrap();
        assert_eq!(report.replayed_steps, 3);
        assert_eq!(report.valid_steps, 3);
        assert!(report.hostile_steps > 30);
    }

    #[test]
    fn a_panicking_env_fails() {
        let err = check_env(&mut make(Some("panics")), &task(), 3, &[]).unwrap_err();
        assert!(matches!(err, ConformanceError::Panicked { .. }), "{err}");
    }

    #[test]
    fn a_nondeterministic_env_fails() {
        let actions = vec![Action::Navigate { direction: Direction::Forward, steps: 1 }; 3];
        let err = check_env(&mut make(Some("nondeterministic")), &task(), 3, &actions).unwrap_err();
        assert!(matches!(err, ConformanceError::Nondeterministic { .. }), "{err}");
    }
}
