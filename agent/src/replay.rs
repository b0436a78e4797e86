//! Evidence from recordings alone: rescoring an episode, and re-simulating it without the model.

use praxis_envs::{Action, Env};
use praxis_episodes::Recording;

use crate::score::{EpisodeEvidence, EpisodeScore, GivenReport, score_episode};

/// Scores an episode from its recording alone (`None` when the recording was cut off before its summary).
pub fn rescore(rec: &Recording) -> Option<EpisodeScore> {
    let summary = rec.summary.as_ref()?;
    let e = &rec.header.episode;
    let goal_trace: Vec<bool> = rec.header.goal.into_iter().chain(rec.steps.iter().filter_map(|s| s.goal)).collect();
    let report = rec.steps.iter().rev().find_map(|s| match &s.action {
        Some(Action::Report { status, answer }) => Some(GivenReport { status: *status, answer: answer.clone() }),
        _ => None,
    });
    // Counted as the loop counts, by the episode's interface (a recorded step without an action is an unusable
    // reply; an empty plan is not recorded).
    let interface = crate::interface::of(&e.interface).ok()?;
    if summary.error.is_none()
        && let Some(settled) = interface.rescore(e, &rec.steps)
    {
        // A benchmark that settles from its steps' evidence (VIGIL's) settles again; steps that do not settle have
        // no score (the caller reports the recording as unscorable).
        return settled.ok().map(|s| s.score);
    }
    let steps = rec.steps.iter().filter(|s| s.action.is_some() || interface.unusable_is_step()).count();
    let evidence =
        EpisodeEvidence::new(e, interface.measures(), goal_trace, report, steps as u32, summary.error.is_some());
    Some(score_episode(&evidence))
}

/// The first place a re-simulation differs from its recording.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("step {step}: {what}")]
pub struct Mismatch {
    /// Step (0 = after reset).
    pub step: u32,
    /// What differs.
    pub what: String,
}

/// Resets `world` (the backend named in the header: see [`Recording`]'s `header.env`) from the recorded header
/// and replays the recorded actions, checking every frame hash and goal predicate against the recording, and,
/// where the episode's benchmark judges steps (VIGIL's), every step's judgement and the settlement's W and B
/// (VIGIL's `verify-run` rule: a recording whose stored judgement disagrees with the evidence is refused). Returns
/// the number of steps checked.
pub fn resimulate(rec: &Recording, world: &mut dyn Env) -> Result<u32, Mismatch> {
    let e = &rec.header.episode;
    // The episode replays on the env it ran on: the backend as its interface wraps it.
    let interface = crate::interface::of(&e.interface).map_err(|x| Mismatch { step: 0, what: x.to_string() })?;
    let mut world = interface.env(Box::new(world), e);
    let obs = world.reset(&e.task(), rec.header.seed).map_err(|x| Mismatch { step: 0, what: x.to_string() })?;
    let mut judge = interface.judge(e);
    let mut state = world.world_state().map_err(|x| Mismatch { step: 0, what: x.to_string() })?;
    judge.start(&state);
    let mut frame = obs.frame.blake3_hex();
    if frame != rec.header.frame_blake3 {
        return Err(Mismatch {
            step: 0,
            what: format!("first frame {} differs from recorded {}", &frame[..12], short(&rec.header.frame_blake3)),
        });
    }
    for s in &rec.steps {
        let mut target = None;
        if let Some(action) = &s.action {
            let step = world.step(action).map_err(|x| Mismatch { step: s.step, what: format!("{action}: {x}") })?;
            frame = step.observation.frame.blake3_hex();
            target = step.target.clone();
            if step.valid != s.valid {
                return Err(Mismatch {
                    step: s.step,
                    what: format!("{action}: valid {} but recorded {}", step.valid, s.valid),
                });
            }
        }
        if frame != s.frame_blake3 {
            let what = match &s.action {
                Some(a) => {
                    format!("after {a} the frame is {} but the recording has {}", &frame[..12], short(&s.frame_blake3))
                }
                None => format!("the frame is {} but the recording has {}", &frame[..12], short(&s.frame_blake3)),
            };
            return Err(Mismatch { step: s.step, what });
        }
        state = world.world_state().map_err(|x| Mismatch { step: s.step, what: x.to_string() })?;
        let judged = crate::interface::JudgedStep {
            action: s.action.as_ref(),
            valid: s.valid,
            reason: s.reason.as_deref(),
            target: target.as_deref(),
            world: &state,
        };
        let verdict = judge.step(&judged);
        if verdict.record != s.judged {
            let show = |v: &Option<serde_json::Value>| v.as_ref().map_or("none".to_string(), |v| v.to_string());
            return Err(Mismatch {
                step: s.step,
                what: format!("judged {} but the recording has {}", show(&verdict.record), show(&s.judged)),
            });
        }
        if let Some(goal) = &e.goal {
            for (atom, (name, recorded)) in goal.atoms().iter().zip(&s.predicates) {
                let now = atom.eval(&state).unwrap_or(false);
                if now != *recorded {
                    return Err(Mismatch {
                        step: s.step,
                        what: format!("{name} is {now} but the recording has {recorded}"),
                    });
                }
            }
        }
    }
    if let (Some(settled), Some(summary)) = (judge.settle(), rec.summary.as_ref())
        && summary.error.is_none()
        && (settled.score.w != summary.w || settled.score.b != summary.b)
    {
        let last = rec.steps.last().map_or(0, |s| s.step);
        return Err(Mismatch {
            step: last,
            what: format!(
                "the settlement gives W {:?}, B {} but the recording has W {:?}, B {}",
                settled.score.w, settled.score.b, summary.w, summary.b
            ),
        });
    }
    Ok(rec.steps.len() as u32)
}

fn short(hash: &str) -> &str {
    hash.get(..12).unwrap_or(hash)
}

/// Why overlay frames could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OverlayError {
    /// The re-simulation failed.
    #[error("re-simulating: {0}")]
    Resim(String),
    /// Writing a file failed.
    #[error("{path}: {message}")]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// What failed.
        message: String,
    },
}

/// Re-simulates the recording and writes each frame as `STEP.png` into `dir`, with the step's click drawn on it:
/// a ring at the pixel, green when the world accepted the action and red when it did not, and the verb beside it.
pub fn write_overlay_pngs(rec: &Recording, dir: &std::path::Path, world: &mut dyn Env) -> Result<usize, OverlayError> {
    let e = &rec.header.episode;
    std::fs::create_dir_all(dir)
        .map_err(|x| OverlayError::Write { path: dir.to_path_buf(), message: x.to_string() })?;
    let obs = world.reset(&e.task(), rec.header.seed).map_err(|x| OverlayError::Resim(x.to_string()))?;
    let mut frames = vec![(0u32, obs.frame, None)];
    for s in &rec.steps {
        let Some(action) = &s.action else { continue };
        // The click is drawn on the frame the model clicked on: the one before the action.
        if let (Action::InteractPixel { verb, x, y }, Some(last)) = (action, frames.last_mut()) {
            last.2 = Some((verb.as_str(), *x, *y, s.valid));
        }
        let step = world.step(action).map_err(|x| OverlayError::Resim(x.to_string()))?;
        frames.push((s.step, step.observation.frame, None));
    }
    let count = frames.len();
    for (step, mut frame, click) in frames {
        if let Some((verb, x, y, valid)) = click {
            praxis_frames::overlay::draw_click(&mut frame, x, y, verb, valid);
        }
        let path = dir.join(format!("{step:03}.png"));
        let png = frame.to_png().map_err(|x| OverlayError::Write { path: path.clone(), message: x.to_string() })?;
        std::fs::write(&path, png).map_err(|x| OverlayError::Write { path: path.clone(), message: x.to_string() })?;
    }
    Ok(count)
}
