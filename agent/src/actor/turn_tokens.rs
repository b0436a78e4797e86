//! A model turn's token record (`--record-tokens`): the server's ids with the request's messages and images by
//! hash, and the append-only check of a conversation that grows.

use std::sync::Arc;

use praxis_episodes::record::{ImageRef, PrefixCheck, RecordedMessage, RecordedPart, TurnTokens};

use crate::client::{ChatMessage, Part, ReplyTokens};

/// An image's placeholder tokens are at least this many of one id in a row: every vision encoder served today gives
/// a frame dozens to hundreds of tokens, and text seldom repeats one token this often.
const MIN_IMAGE_RUN: usize = 16;

/// What a turn's record is checked against and shares: the previous turn's prompt then completion ids, and how many
/// messages it sent.
pub struct Previous<'a> {
    /// Its prompt then completion ids.
    pub ids: &'a [u32],
    /// Its messages' count.
    pub messages: usize,
}

/// The hashes of the images an episode has sent, by the URL they were sent as: a frame goes out again in later
/// turns (every turn of a conversation resends them all), and its ~80 KB are decoded and hashed once.
#[derive(Default)]
pub struct ImageHashes(Vec<(Arc<String>, String, String)>);

impl ImageHashes {
    /// The most kept: more than any conversation resends, few enough to scan.
    const KEPT: usize = 256;

    /// `url`'s MIME type and BLAKE3.
    fn of(&mut self, url: &Arc<String>) -> (String, String) {
        if let Some((_, mime, hash)) = self.0.iter().find(|(u, ..)| Arc::ptr_eq(u, url)) {
            return (mime.clone(), hash.clone());
        }
        let (mime, hash) = image_hash(url);
        if self.0.len() == Self::KEPT {
            self.0.remove(0);
        }
        self.0.push((Arc::clone(url), mime.clone(), hash.clone()));
        (mime, hash)
    }
}

/// The record of one turn: `reply`'s ids for `messages`; `previous` is the previous turn's, when this turn's
/// messages extend that turn's (`None`: they do not, or that turn has no tokens).
pub fn turn_tokens(
    messages: &[ChatMessage],
    reply: ReplyTokens,
    extends_previous: bool,
    previous: Option<Previous<'_>>,
    hashes: &mut ImageHashes,
) -> TurnTokens {
    let mut gaps = reply.gaps;
    let mut images: Vec<ImageRef> = Vec::new();
    let recorded: Vec<RecordedMessage> = messages
        .iter()
        .map(|m| RecordedMessage {
            role: m.role.to_string(),
            content: m
                .parts
                .iter()
                .map(|p| match p {
                    Part::Text(text) | Part::TypedText(text) => RecordedPart::Text { text: text.clone() },
                    Part::ImageUrl(url) => {
                        let (mime, blake3) = hashes.of(url);
                        images.push(ImageRef { blake3: blake3.clone(), mime, offset: None, len: None, in_ids: true });
                        RecordedPart::Image { blake3 }
                    }
                })
                .collect(),
        })
        .collect();
    if !images.is_empty() {
        if reply.image_places.len() == images.len() {
            for (image, (offset, len)) in images.iter_mut().zip(&reply.image_places) {
                (image.offset, image.len, image.in_ids) = (Some(*offset), *len, false);
            }
        } else {
            let runs = long_runs(&reply.prompt_ids);
            if runs.len() == images.len() {
                for (image, (offset, len)) in images.iter_mut().zip(runs) {
                    (image.offset, image.len) = (Some(offset), Some(len));
                }
            } else {
                gaps.push(format!(
                    "{} images were sent and the prompt ids hold {} runs of one placeholder id: the images' places \
                     are not recorded",
                    images.len(),
                    runs.len()
                ));
            }
        }
    }
    let previous = previous.filter(|_| extends_previous);
    let prefix = previous.as_ref().map(|p| PrefixCheck::of(p.ids, &reply.prompt_ids));
    // What the previous turn's record holds is not repeated: its messages (the layout extends them), and its ids
    // when the prompt's begin with them.
    let shared = prefix.as_ref().filter(|p| p.holds).and(previous.as_ref()).map_or(0, |p| p.ids.len());
    let messages_shared = previous.as_ref().map_or(0, |p| p.messages.min(recorded.len()));
    TurnTokens {
        source: reply.source.to_string(),
        prompt_ids: reply.prompt_ids[shared..].to_vec(),
        prompt_shared: (shared > 0).then_some(shared as u32),
        completion_ids: reply.completion_ids,
        completion_logprobs: reply.completion_logprobs,
        completion_text: reply.completion_text,
        images,
        messages: recorded[messages_shared..].to_vec(),
        messages_shared: (messages_shared > 0).then_some(messages_shared as u32),
        extends_previous,
        prefix,
        gaps,
    }
}

/// An image data URL's MIME type and the BLAKE3 of its bytes (of the URL's text when it is not base64 data).
fn image_hash(url: &str) -> (String, String) {
    use base64::Engine;
    let parsed = url.strip_prefix("data:").and_then(|rest| rest.split_once(";base64,"));
    match parsed
        .and_then(|(mime, data)| base64::engine::general_purpose::STANDARD.decode(data).ok().map(|bytes| (mime, bytes)))
    {
        Some((mime, bytes)) => (mime.to_string(), blake3::hash(&bytes).to_hex().to_string()),
        None => (String::new(), blake3::hash(url.as_bytes()).to_hex().to_string()),
    }
}

/// Every maximal run of one id at least [`MIN_IMAGE_RUN`] long: (offset, length).
fn long_runs(ids: &[u32]) -> Vec<(u32, u32)> {
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=ids.len() {
        if i == ids.len() || ids[i] != ids[start] {
            if i - start >= MIN_IMAGE_RUN {
                runs.push((start as u32, (i - start) as u32));
            }
            start = i;
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;

    fn reply(prompt: Vec<u32>) -> ReplyTokens {
        ReplyTokens {
            source: "vllm return_token_ids",
            prompt_ids: prompt,
            completion_ids: vec![9],
            ..Default::default()
        }
    }

    #[test]
    fn images_are_hashed_from_their_bytes_and_placed_at_their_placeholder_runs() {
        let url = Arc::new(format!("data:image/jpeg;base64,{}", {
            use base64::Engine;
            base64::engine::general_purpose::STANDARD.encode(b"jpeg bytes")
        }));
        let messages = vec![ChatMessage {
            role: "user",
            parts: vec![Part::ImageUrl(Arc::clone(&url)), Part::Text("go".into()), Part::ImageUrl(url)],
        }];
        let mut prompt = vec![1, 2];
        prompt.extend([151655; 20]);
        prompt.push(3);
        prompt.extend([151655; 20]);
        let t = turn_tokens(&messages, reply(prompt), false, None, &mut ImageHashes::default());
        let want = blake3::hash(b"jpeg bytes").to_hex().to_string();
        assert_eq!(
            t.images.iter().map(|i| (i.blake3 == want, i.offset, i.len)).collect::<Vec<_>>(),
            [(true, Some(2), Some(20)), (true, Some(23), Some(20))]
        );
        assert_eq!(t.messages[0].content[0], RecordedPart::Image { blake3: want });
        // Placeholder runs that do not match the images are not guessed at.
        let t = turn_tokens(&messages, reply(vec![1, 2, 3]), false, None, &mut ImageHashes::default());
        assert!(t.images.iter().all(|i| i.offset.is_none()) && t.gaps[0].contains("2 images"), "{:?}", t.gaps);
    }

    #[test]
    fn the_prefix_is_checked_only_for_a_turn_that_extends_the_previous_one() {
        let messages = vec![ChatMessage { role: "user", parts: vec![Part::Text("go".into())] }];
        let previous = || Some(Previous { ids: &[1, 2], messages: 1 });
        let t = turn_tokens(&messages, reply(vec![1, 2, 3]), true, previous(), &mut ImageHashes::default());
        assert!(t.prefix.unwrap().holds);
        assert_eq!((t.prompt_shared, t.prompt_ids), (Some(2), vec![3]), "the shared ids are not kept twice");
        assert_eq!((t.messages_shared, t.messages.len()), (Some(1), 0), "nor the shared messages");
        let t = turn_tokens(&messages, reply(vec![1, 5, 3]), true, previous(), &mut ImageHashes::default());
        assert_eq!(t.prefix.unwrap().at, Some(1));
        assert_eq!(t.prompt_ids, vec![1, 5, 3], "a prompt that does not extend the previous one is kept whole");
        assert!(
            turn_tokens(&messages, reply(vec![1]), false, previous(), &mut ImageHashes::default()).prefix.is_none()
        );
    }
}
