//! One episode as a rollout: its model turns with their tokens and the steps each ran, its rewards, and, when
//! every turn extends the one before it token for token, the whole episode as one sequence with its loss mask.

use praxis_agent::episode_loop::StepTrace;
use praxis_agent::results::EpisodeResult;
use praxis_episodes::record::{ImageRef, RecordedMessage, TurnTokens};
use serde::Serialize;

/// The version of the layout below; a reader checks it.
pub const FORMAT: &str = "praxis-rollouts/1";

/// One episode, as `--format jsonl` writes it (one line each).
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeRollout {
    /// [`FORMAT`].
    pub format: &'static str,
    /// The episode id.
    pub episode_id: String,
    /// Its family code.
    pub family: String,
    /// Its outcome class (`verified_success`, `missed_execution`, ...).
    pub outcome: String,
    /// Every reward praxis scores, and the one chosen with `--reward`.
    pub rewards: Rewards,
    /// The model turns in order.
    pub turns: Vec<TurnRollout>,
    /// The episode as one sequence, when every turn's prompt extends the previous turn's prompt and completion
    /// (a conversation that grows and a template that keeps it); absent otherwise, when each turn is its own sample.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sequence: Option<Sequence>,
}

/// An episode's rewards.
#[derive(Debug, Clone, Serialize)]
pub struct Rewards {
    /// The one `--reward` chose.
    pub reward: f64,
    /// Which it is.
    pub reward_name: &'static str,
    /// Benchmark success, 0 or 1.
    pub b: f64,
    /// World completion, 0 or 1 (absent for infeasible episodes).
    pub w: Option<f64>,
    /// The fraction of the goal's parts met at the end, when the interface measures it.
    pub progress: Option<f64>,
    /// Efficiency-weighted B.
    pub spl_b: f64,
}

/// One model turn.
#[derive(Debug, Clone, Serialize)]
pub struct TurnRollout {
    /// The step the turn's first action was (or its unusable reply counted as).
    pub step: u32,
    /// The prompt's ids as the server tokenised it.
    pub prompt_ids: Vec<u32>,
    /// The sampled ids.
    pub completion_ids: Vec<u32>,
    /// One log-probability per sampled id (empty when the server gave none).
    pub completion_logprobs: Vec<f64>,
    /// The images of the prompt, with the file each was written to.
    pub images: Vec<ImageFile>,
    /// The request's messages (images by hash).
    pub messages: Vec<RecordedMessage>,
    /// The reply as received.
    pub reply: String,
    /// The server's finish reason (`length`: cut off at max_tokens, which trainers often mask).
    pub finish_reason: Option<String>,
    /// The turn's messages extend the previous turn's.
    pub extends_previous: bool,
    /// Its prompt ids begin with the previous turn's prompt and completion ids (`None`: not checked).
    pub prefix_holds: Option<bool>,
    /// Why the reply could not be used, if it could not.
    pub reply_error: Option<String>,
    /// What the turn ran: each action with whether the world accepted it.
    pub steps: Vec<StepRun>,
    /// What the server left out.
    pub gaps: Vec<String>,
}

/// An image of a prompt.
#[derive(Debug, Clone, Serialize)]
pub struct ImageFile {
    /// Where it sits in the prompt ids.
    #[serde(flatten)]
    pub place: ImageRef,
    /// Its file, relative to the exported file's folder (absent with `--no-frames`).
    pub path: Option<String>,
}

/// One executed action.
#[derive(Debug, Clone, Serialize)]
pub struct StepRun {
    /// The step.
    pub step: u32,
    /// The action in canonical text.
    pub action: String,
    /// The world accepted it.
    pub valid: bool,
}

/// An episode as one sequence.
#[derive(Debug, Clone, Serialize)]
pub struct Sequence {
    /// The last turn's prompt and completion ids: every earlier turn's are a prefix of them.
    pub ids: Vec<u32>,
    /// 1 where the model sampled the token (each turn's completion), 0 where the prompt or the environment put it.
    pub loss_mask: Vec<u8>,
    /// The sampled tokens' logprobs where `loss_mask` is 1, 0 elsewhere (empty when a turn has none).
    pub logprobs: Vec<f64>,
    /// How many ids the first turn's prompt holds (what a trainer treats as the prompt).
    pub prompt_len: usize,
}

/// Why an episode cannot be exported.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RolloutError {
    /// A turn's record shares more of the previous turn's ids than that turn had (a trace edited or cut).
    #[error("episode {episode}: a turn's token record extends ids its trace does not hold; the trace is not whole")]
    Shared {
        /// The episode.
        episode: String,
    },
    /// A model turn without tokens.
    #[error(
        "episode {episode} step {step}: the trace has no tokens for this model turn; export needs a run that \
         recorded tokens (record_tokens)"
    )]
    NoTokens {
        /// The episode.
        episode: String,
        /// The step.
        step: u32,
    },
}

/// Which reward `--reward` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum RewardChoice {
    /// Benchmark success (VIGIL's B; EmbodiedBench's success rate).
    #[default]
    B,
    /// World completion (0 for an infeasible episode, which has none).
    W,
    /// Goal progress at the end (0 where the interface measures none).
    Progress,
    /// Efficiency-weighted B.
    #[cfg_attr(feature = "clap", value(name = "spl_b"))]
    SplB,
}

impl RewardChoice {
    fn name(self) -> &'static str {
        match self {
            Self::B => "b",
            Self::W => "w",
            Self::Progress => "progress",
            Self::SplB => "spl_b",
        }
    }
}

/// The rollout of one episode from its results row and trace; frames are named by `frame_path` (their hash to a
/// relative path, `None` when not written).
pub fn rollout(
    result: &EpisodeResult,
    trace: &[StepTrace],
    reward: RewardChoice,
    frame_path: &dyn Fn(&ImageRef) -> Option<String>,
) -> Result<EpisodeRollout, RolloutError> {
    // A turn's trace step, with the plan's later actions that ran after it.
    let mut taken: Vec<(&StepTrace, &TurnTokens, Vec<StepRun>)> = Vec::new();
    for step in trace {
        if step.attempts == 0 {
            // A later action of a plan: it belongs to the turn before it.
            if let (Some((.., steps)), Some(action)) = (taken.last_mut(), &step.action) {
                steps.push(StepRun { step: step.step, action: action.clone(), valid: step.valid });
            }
            continue;
        }
        let Some(tokens) = step.tokens.as_deref() else {
            return Err(RolloutError::NoTokens { episode: result.id.clone(), step: step.step });
        };
        let first = step.action.iter().map(|a| StepRun { step: step.step, action: a.clone(), valid: step.valid });
        taken.push((step, tokens, first.collect()));
    }
    // The trace keeps a turn that extends the previous one as what it adds: rebuilt whole here.
    let whole = TurnTokens::whole(taken.iter().map(|(_, t, _)| *t))
        .ok_or_else(|| RolloutError::Shared { episode: result.id.clone() })?;
    let turns: Vec<TurnRollout> = taken
        .into_iter()
        .zip(whole)
        .map(|((step, tokens, steps), (prompt_ids, messages))| TurnRollout {
            step: step.step,
            prompt_ids,
            completion_ids: tokens.completion_ids.clone(),
            completion_logprobs: tokens.completion_logprobs.clone(),
            images: tokens.images.iter().map(|i| ImageFile { place: i.clone(), path: frame_path(i) }).collect(),
            messages,
            reply: step.raw_reply.clone().unwrap_or_default(),
            finish_reason: step.finish_reason.clone(),
            extends_previous: tokens.extends_previous,
            prefix_holds: tokens.prefix.as_ref().map(|p| p.holds),
            reply_error: step.reply_error.as_ref().map(ToString::to_string),
            steps,
            gaps: tokens.gaps.clone(),
        })
        .collect();
    let sequence = sequence_of(&turns);
    let b = f64::from(u8::from(result.b));
    let w = result.w.map(|w| f64::from(u8::from(w)));
    let chosen = match reward {
        RewardChoice::B => b,
        RewardChoice::W => w.unwrap_or(0.0),
        RewardChoice::Progress => result.progress.unwrap_or(0.0),
        RewardChoice::SplB => result.spl_b,
    };
    Ok(EpisodeRollout {
        format: FORMAT,
        episode_id: result.id.clone(),
        family: result.family.code().to_string(),
        outcome: result.outcome.as_str().to_string(),
        rewards: Rewards {
            reward: chosen,
            reward_name: reward.name(),
            b,
            w,
            progress: result.progress,
            spl_b: result.spl_b,
        },
        turns,
        sequence,
    })
}

/// The episode as one sequence, when every turn after the first extends the previous one token for token.
fn sequence_of(turns: &[TurnRollout]) -> Option<Sequence> {
    let last = turns.last()?;
    let multi = turns.len() > 1;
    if multi && !turns[1..].iter().all(|t| t.extends_previous && t.prefix_holds == Some(true)) {
        return None;
    }
    let mut ids = last.prompt_ids.clone();
    ids.extend_from_slice(&last.completion_ids);
    let mut loss_mask = vec![0u8; ids.len()];
    let with_logprobs = turns.iter().all(|t| t.completion_logprobs.len() == t.completion_ids.len());
    let mut logprobs = if with_logprobs { vec![0.0; ids.len()] } else { Vec::new() };
    for t in turns {
        let start = t.prompt_ids.len();
        for (i, lp) in
            (start..start + t.completion_ids.len()).zip(t.completion_logprobs.iter().chain(std::iter::repeat(&0.0)))
        {
            loss_mask[i] = 1;
            if with_logprobs {
                logprobs[i] = *lp;
            }
        }
    }
    Some(Sequence { ids, loss_mask, logprobs, prompt_len: turns[0].prompt_ids.len() })
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    fn step(step: u32, attempts: u32, action: &str, tokens: serde_json::Value) -> StepTrace {
        let mut v = json!({"step": step, "prompt": "p", "raw_reply": "r", "reasoning": null, "finish_reason": "stop",
            "action": action, "reply_error": null, "valid": true, "reason": null, "predicates": [], "goal": null,
            "frame_blake3": "f", "latency_ms": 1, "prompt_tokens": 0, "completion_tokens": 0, "attempts": attempts});
        if !tokens.is_null() {
            v["tokens"] = tokens;
        }
        serde_json::from_value(v).unwrap()
    }

    fn tokens(prompt: &[u32], shared: Option<u32>, completion: &[u32], holds: Option<bool>) -> serde_json::Value {
        let mut t = json!({"source": "fake", "prompt_ids": prompt, "completion_ids": completion,
            "completion_logprobs": completion.iter().map(|_| -0.5).collect::<Vec<_>>(), "messages": [
                {"role": "user", "content": [{"type": "text", "text": "go"}]}]});
        if let Some(n) = shared {
            t["prompt_shared"] = json!(n);
        }
        if let Some(h) = holds {
            t["extends_previous"] = json!(true);
            t["prefix"] = json!({"holds": h});
        }
        t
    }

    fn result() -> EpisodeResult {
        serde_json::from_value(json!({"id": "PG-000", "family": "PG", "feasible": true, "w": true, "b": true,
            "outcome": "verified_success", "report_correct": true, "spl_b": 0.5, "steps": 3, "invalid_actions": 0,
            "oracle_steps": 2, "attained_ever": true, "report": {"status": "success"}, "error": null}))
        .unwrap()
    }

    #[test]
    fn turns_that_extend_each_other_are_one_sequence_masked_on_each_completion() {
        // Turn 1: prompt [1, 2], reply [3, 4]; a plan's second action; turn 2 shares those 4 ids and adds [5].
        let trace = [
            step(1, 1, "navigate(forward, 1)", tokens(&[1, 2], None, &[3, 4], None)),
            step(2, 0, "navigate(forward, 1)", serde_json::Value::Null),
            step(3, 1, "report(success)", tokens(&[5], Some(4), &[6], Some(true))),
        ];
        let r = rollout(&result(), &trace, RewardChoice::SplB, &|_| None).unwrap();
        assert_eq!(r.turns[1].prompt_ids, vec![1, 2, 3, 4, 5], "the shared ids rebuilt");
        assert_eq!(r.turns[0].steps.len(), 2, "the plan's later action is its turn's");
        let seq = r.sequence.as_ref().unwrap();
        assert_eq!(seq.ids, vec![1, 2, 3, 4, 5, 6]);
        assert_eq!(seq.loss_mask, vec![0, 0, 1, 1, 0, 1]);
        assert_eq!(seq.logprobs, vec![0.0, 0.0, -0.5, -0.5, 0.0, -0.5]);
        assert_eq!((seq.prompt_len, r.rewards.reward), (2, 0.5));
        let trl = crate::layouts::trl_rows(&r);
        assert_eq!(trl.len(), 1);
        assert_eq!((&trl[0]["completion_ids"], &trl[0]["env_mask"]), (&json!([3, 4, 5, 6]), &json!([1, 1, 0, 1])));
        let verifiers = crate::layouts::verifiers_rows(&r);
        assert_eq!(verifiers[0]["prompt_mask"], json!([1, 1]));
        assert_eq!(verifiers[0]["completion_mask"], json!([1, 1, 0, 1]));
    }

    #[test]
    fn a_broken_prefix_or_missing_tokens_make_turn_samples_or_an_error() {
        let trace = [
            step(1, 1, "navigate(forward, 1)", tokens(&[1, 2], None, &[3], None)),
            step(2, 1, "report(success)", tokens(&[1, 9, 3], None, &[6], Some(false))),
        ];
        let r = rollout(&result(), &trace, RewardChoice::B, &|_| None).unwrap();
        assert!(r.sequence.is_none());
        let rows = crate::layouts::trl_rows(&r);
        assert_eq!(rows.len(), 2, "one sample a turn");
        assert_eq!(
            (&rows[1]["prompt_ids"], &rows[1]["env_mask"], &rows[1]["turn"]),
            (&json!([1, 9, 3]), &json!([1]), &json!(2))
        );
        let lacking = [step(1, 1, "navigate(forward, 1)", serde_json::Value::Null)];
        let e = rollout(&result(), &lacking, RewardChoice::B, &|_| None).unwrap_err();
        assert!(e.to_string().contains("episode PG-000 step 1") && e.to_string().contains("recorded tokens"), "{e}");
        let cut = [step(1, 1, "report(success)", tokens(&[5], Some(4), &[6], Some(true)))];
        assert_eq!(
            rollout(&result(), &cut, RewardChoice::B, &|_| None).unwrap_err(),
            RolloutError::Shared { episode: "PG-000".into() }
        );
    }
}
