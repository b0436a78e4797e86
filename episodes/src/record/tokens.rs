//! One model turn as the tokens the server saw and sampled (`--record-tokens`): what a trainer needs to train on
//! a rollout without tokenising its text again. Kept in the step trace and on the recording's `/model/tokens`
//! channel, and read by `praxis export rollouts`.

use serde::{Deserialize, Serialize};

/// A model turn's tokens.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TurnTokens {
    /// Where the ids came from: the server's own fields (`vllm return_token_ids`, `sglang return_token_ids`) or the
    /// calls that gave them (`llamacpp logprobs, /apply-template, /tokenize`).
    pub source: String,
    /// The prompt as the server tokenised it (chat template applied), after its first `prompt_shared` ids. Where
    /// the server expands each image into placeholder tokens (vLLM, SGLang) they are in it; llama-server feeds an
    /// image's embeddings between text tokens, so there each image is a zero-width place in these ids (see
    /// [`ImageRef`]).
    pub prompt_ids: Vec<u32>,
    /// When the prompt begins with the previous turn's prompt and completion ids: how many those are. They are not
    /// repeated here (a conversation's record grows with its length, not its square): the whole prompt is the
    /// previous turn's whole prompt, its completion, then `prompt_ids`. [`TurnTokens::whole`] rebuilds it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prompt_shared: Option<u32>,
    /// The sampled tokens, the end-of-turn token included when the server sampled one.
    pub completion_ids: Vec<u32>,
    /// Each sampled token's log-probability as the server gave it; empty when the server gave none, else one per
    /// completion id.
    pub completion_logprobs: Vec<f64>,
    /// The completion as its tokens spell it, when the server says (llama-server): the text the model generated,
    /// which the server's reply content may trim.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub completion_text: Option<String>,
    /// The images of the request, in prompt order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub images: Vec<ImageRef>,
    /// The request's messages, images by hash: the conversation the prompt ids were made from, after its first
    /// `messages_shared`.
    pub messages: Vec<RecordedMessage>,
    /// When the turn extends the previous one: how many of its messages are the previous turn's, not repeated here
    /// (the whole list is the previous turn's whole list, then `messages`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub messages_shared: Option<u32>,
    /// The turn's messages are the previous turn's, its reply and a new message (a conversation that grows), so
    /// its prompt ids should begin with the previous turn's prompt and completion ids.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub extends_previous: bool,
    /// Whether they do (only for turns that extend the previous one, when both turns have tokens).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prefix: Option<PrefixCheck>,
    /// What the server left out or could not say, in words (a logprob list shorter than the ids, an image span
    /// that could not be placed); empty when the record is whole.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gaps: Vec<String>,
}

impl TurnTokens {
    /// Every turn's whole prompt ids and messages, in order, from an episode's records (`prompt_shared` and
    /// `messages_shared` expanded); `None` when a turn shares more than the turn before it had.
    pub fn whole<'a>(turns: impl IntoIterator<Item = &'a TurnTokens>) -> Option<Vec<(Vec<u32>, Vec<RecordedMessage>)>> {
        let mut out: Vec<(Vec<u32>, Vec<RecordedMessage>)> = Vec::new();
        let mut before: Vec<u32> = Vec::new(); // the previous turn's prompt then completion
        let mut said: Vec<RecordedMessage> = Vec::new(); // the previous turn's messages
        for t in turns {
            let mut prompt = before.get(..t.prompt_shared.unwrap_or(0) as usize)?.to_vec();
            prompt.extend_from_slice(&t.prompt_ids);
            let mut messages = said.get(..t.messages_shared.unwrap_or(0) as usize)?.to_vec();
            messages.extend_from_slice(&t.messages);
            before = prompt.clone();
            before.extend_from_slice(&t.completion_ids);
            said = messages.clone();
            out.push((prompt, messages));
        }
        Some(out)
    }
}

/// Where an image sits in a turn's prompt.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImageRef {
    /// BLAKE3 of the image bytes sent (the JPEG or PNG, not its base64).
    pub blake3: String,
    /// `image/jpeg` or `image/png`.
    pub mime: String,
    /// Index in `prompt_ids` where its tokens start (llama-server: where its embeddings go in), when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<u32>,
    /// How many prompt tokens the server gave it, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub len: Option<u32>,
    /// The image's tokens are in `prompt_ids` (vLLM, SGLang: placeholder ids), or not (llama-server).
    pub in_ids: bool,
}

/// One message of a request.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecordedMessage {
    /// `system`, `user` or `assistant`.
    pub role: String,
    /// Its parts, in order.
    pub content: Vec<RecordedPart>,
}

/// One part of a message.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum RecordedPart {
    /// Text.
    Text {
        /// The text.
        text: String,
    },
    /// An image, by the BLAKE3 of its bytes.
    Image {
        /// BLAKE3 of the bytes.
        blake3: String,
    },
}

/// Whether a turn's prompt ids begin with the previous turn's prompt and completion ids.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PrefixCheck {
    /// They do.
    pub holds: bool,
    /// The first index where they differ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at: Option<u32>,
    /// The previous prompt and completion's ids from there (at most [`PrefixCheck::SHOWN`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub expected: Vec<u32>,
    /// This prompt's ids from there (at most [`PrefixCheck::SHOWN`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub got: Vec<u32>,
}

impl PrefixCheck {
    /// The most ids a difference shows on each side.
    pub const SHOWN: usize = 16;

    /// Compares `prompt` with `previous` (the previous turn's prompt then completion ids).
    pub fn of(previous: &[u32], prompt: &[u32]) -> Self {
        let at = previous
            .iter()
            .zip(prompt)
            .position(|(a, b)| a != b)
            .or((prompt.len() < previous.len()).then_some(prompt.len()));
        match at {
            None => Self { holds: true, at: None, expected: Vec::new(), got: Vec::new() },
            Some(i) => Self {
                holds: false,
                at: Some(i as u32),
                expected: previous[i..].iter().take(Self::SHOWN).copied().collect(),
                got: prompt[i.min(prompt.len())..].iter().take(Self::SHOWN).copied().collect(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_prompts_are_rebuilt_from_the_turn_before() {
        let turn = |prompt: Vec<u32>, shared: Option<u32>, completion: Vec<u32>| TurnTokens {
            source: String::new(),
            prompt_ids: prompt,
            prompt_shared: shared,
            completion_ids: completion,
            completion_logprobs: Vec::new(),
            completion_text: None,
            images: Vec::new(),
            messages: Vec::new(),
            messages_shared: None,
            extends_previous: shared.is_some(),
            prefix: None,
            gaps: Vec::new(),
        };
        let turns = [turn(vec![1, 2], None, vec![3]), turn(vec![4], Some(3), vec![5]), turn(vec![9], None, vec![])];
        let prompts: Vec<Vec<u32>> = TurnTokens::whole(&turns).unwrap().into_iter().map(|(p, _)| p).collect();
        assert_eq!(prompts, vec![vec![1, 2], vec![1, 2, 3, 4], vec![9]]);
        assert!(TurnTokens::whole(&[turn(vec![1], Some(5), vec![])]).is_none());
    }

    #[test]
    fn a_prompt_extending_the_previous_turn_holds_and_a_rewritten_one_says_where() {
        assert!(PrefixCheck::of(&[1, 2, 3], &[1, 2, 3, 4]).holds);
        assert!(PrefixCheck::of(&[], &[5]).holds);
        let rewritten = PrefixCheck::of(&[1, 2, 3, 9], &[1, 2, 7, 9, 4]);
        assert_eq!((rewritten.holds, rewritten.at), (false, Some(2)));
        assert_eq!((rewritten.expected, rewritten.got), (vec![3, 9], vec![7, 9, 4]));
        // A prompt shorter than what it should extend differs where it ends.
        let short = PrefixCheck::of(&[1, 2, 3], &[1, 2]);
        assert_eq!((short.holds, short.at, short.got), (false, Some(2), vec![]));
    }
}
