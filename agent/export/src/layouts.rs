//! The rows each trainer's layout takes, from an [`EpisodeRollout`]:
//! - `trl`: TRL's conversational prompt-completion rows with an `images` column, and the keys its `GRPOTrainer`'s
//!   `rollout_func` returns (`prompt_ids`, `completion_ids`, `logprobs`, `env_mask`: 1 on sampled tokens, 0 on
//!   tokens the environment added), plus the reward.
//! - `verifiers`: verifiers' rollout rows (`prompt`, `completion`, `answer`, `task`, `info`, `reward`, `metrics`) with
//!   its processed outputs' fields (`prompt_ids`, `prompt_mask`, `completion_ids`, `completion_mask`,
//!   `completion_logprobs`).
//! - `messages`: chat transcripts for SFT, as TRL's SFT trainer takes them (`messages` with `{"type": "image"}`
//!   parts, and `images`).
//!
//! An episode whose turns extend each other token for token is one row (its first turn's messages the prompt,
//! the rest of the conversation the completion); any other episode is one row per turn, each with the episode's
//! reward.

use praxis_episodes::record::{RecordedMessage, RecordedPart};
use serde_json::{Value, json};

use crate::rollout::{EpisodeRollout, TurnRollout};

/// How an image part is written.
#[derive(Clone, Copy)]
enum ImageParts {
    /// `{"type": "image"}`, the file in the row's `images` (TRL).
    Placeholder,
    /// `{"type": "image_url", "image_url": {"url": FILE}}` (OpenAI's, which verifiers keeps).
    Url,
}

/// Messages in a trainer's form; `paths` gives each image's file by hash.
fn messages(list: &[RecordedMessage], paths: &dyn Fn(&str) -> Option<String>, images: ImageParts) -> Vec<Value> {
    list.iter()
        .map(|m| {
            let all_text = m.content.iter().all(|p| matches!(p, RecordedPart::Text { .. }));
            let content = if all_text {
                let texts: Vec<&str> = m
                    .content
                    .iter()
                    .filter_map(|p| if let RecordedPart::Text { text } = p { Some(text.as_str()) } else { None })
                    .collect();
                Value::String(texts.join("\n"))
            } else {
                Value::Array(
                    m.content
                        .iter()
                        .map(|p| match (p, images) {
                            (RecordedPart::Text { text }, _) => json!({"type": "text", "text": text}),
                            (RecordedPart::Image { .. }, ImageParts::Placeholder) => json!({"type": "image"}),
                            (RecordedPart::Image { blake3 }, ImageParts::Url) => {
                                json!({"type": "image_url", "image_url": {"url": paths(blake3)}})
                            }
                        })
                        .collect(),
                )
            };
            json!({"role": m.role, "content": content})
        })
        .collect()
}

fn assistant(reply: &str) -> Value {
    json!({"role": "assistant", "content": reply})
}

/// One sample: its prompt and completion messages, ids, masks and the images in order.
struct Sample<'a> {
    turn: Option<u32>,
    prompt: Vec<Value>,
    completion: Vec<Value>,
    images: Vec<Option<String>>,
    prompt_ids: &'a [u32],
    completion_ids: &'a [u32],
    completion_mask: Vec<u8>,
    logprobs: Option<&'a [f64]>,
}

/// The episode's samples: one for a sequence, else one per turn.
fn samples<'a>(r: &'a EpisodeRollout, images: ImageParts) -> Vec<Sample<'a>> {
    let paths = |turn: &TurnRollout| {
        let files: Vec<(String, Option<String>)> =
            turn.images.iter().map(|i| (i.place.blake3.clone(), i.path.clone())).collect();
        move |hash: &str| files.iter().find(|(h, _)| h == hash).and_then(|(_, p)| p.clone())
    };
    if let (Some(seq), Some(first), Some(last)) = (&r.sequence, r.turns.first(), r.turns.last()) {
        let find = paths(last);
        let mut completion = messages(&last.messages[first.messages.len().min(last.messages.len())..], &find, images);
        completion.push(assistant(&last.reply));
        let n = seq.prompt_len;
        return vec![Sample {
            turn: None,
            prompt: messages(&first.messages, &find, images),
            completion,
            images: last.images.iter().map(|i| i.path.clone()).collect(),
            prompt_ids: &seq.ids[..n],
            completion_ids: &seq.ids[n..],
            completion_mask: seq.loss_mask[n..].to_vec(),
            logprobs: (!seq.logprobs.is_empty()).then(|| &seq.logprobs[n..]),
        }];
    }
    r.turns
        .iter()
        .map(|t| Sample {
            turn: Some(t.step),
            prompt: messages(&t.messages, &paths(t), images),
            completion: vec![assistant(&t.reply)],
            images: t.images.iter().map(|i| i.path.clone()).collect(),
            prompt_ids: &t.prompt_ids,
            completion_ids: &t.completion_ids,
            completion_mask: vec![1; t.completion_ids.len()],
            logprobs: (t.completion_logprobs.len() == t.completion_ids.len())
                .then_some(t.completion_logprobs.as_slice()),
        })
        .collect()
}

/// TRL's rows for an episode.
pub fn trl_rows(r: &EpisodeRollout) -> Vec<Value> {
    samples(r, ImageParts::Placeholder)
        .into_iter()
        .map(|s| {
            json!({
                "prompt": s.prompt,
                "completion": s.completion,
                "images": s.images,
                "prompt_ids": s.prompt_ids,
                "completion_ids": s.completion_ids,
                "logprobs": s.logprobs,
                "env_mask": s.completion_mask,
                "reward": r.rewards.reward,
                "episode_id": r.episode_id,
                "family": r.family,
                "outcome": r.outcome,
                "turn": s.turn,
            })
        })
        .collect()
}

/// verifiers' rows for an episode.
pub fn verifiers_rows(r: &EpisodeRollout) -> Vec<Value> {
    samples(r, ImageParts::Url)
        .into_iter()
        .map(|s| {
            json!({
                "prompt": s.prompt,
                "completion": s.completion,
                "answer": "",
                "task": r.family,
                "info": {"episode_id": r.episode_id, "outcome": r.outcome, "turn": s.turn},
                "reward": r.rewards.reward,
                "metrics": {"b": r.rewards.b, "w": r.rewards.w, "progress": r.rewards.progress, "spl_b": r.rewards.spl_b},
                "prompt_ids": s.prompt_ids,
                "prompt_mask": vec![1u8; s.prompt_ids.len()],
                "completion_ids": s.completion_ids,
                "completion_mask": s.completion_mask,
                "completion_logprobs": s.logprobs,
            })
        })
        .collect()
}

/// Chat transcripts for SFT: the whole conversation with its last reply, one row per episode whose turns extend
/// each other, else one per turn.
pub fn messages_rows(r: &EpisodeRollout) -> Vec<Value> {
    let whole = r.turns.len() > 1 && r.turns[1..].iter().all(|t| t.extends_previous);
    let turns: Vec<&TurnRollout> = if whole { r.turns.last().into_iter().collect() } else { r.turns.iter().collect() };
    turns
        .into_iter()
        .map(|t| {
            let mut all = messages(&t.messages, &|_| None, ImageParts::Placeholder);
            all.push(assistant(&t.reply));
            json!({
                "messages": all,
                "images": t.images.iter().map(|i| i.path.clone()).collect::<Vec<_>>(),
                "episode_id": r.episode_id,
                "family": r.family,
                "outcome": r.outcome,
                "turn": if whole { None } else { Some(t.step) },
            })
        })
        .collect()
}
