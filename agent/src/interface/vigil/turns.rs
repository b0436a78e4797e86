//! A model's side of one VIGIL episode: each request in VIGIL's layout (system prompt; the last 20 parsed turns as
//! text; the current frame's metadata, its guidance paragraph and the frame) and each reply read by VIGIL's parser
//! and validation, a failure of either being a protocol failure; where the options ask for them, VIGIL's correction
//! retries within the turn (`vigil/agent/model.py`): a reply holding no JSON object asked again up to
//! `protocol_retry_limit` times, then one that echoes the frame's metadata up to `observation_echo_retry_limit`.

use std::collections::VecDeque;
use std::sync::Arc;

use praxis_frames::EncodedFrame;
use praxis_vigil::prompt;
use praxis_vigil::prompt::corrections;

use super::JSON_MODE;
use super::options::VigilOptions;
use crate::client::{ChatMessage, Part};
use crate::interface::{ModelTurns, ReadReply, TurnContext, TurnRequest, UnreadReply};
use crate::message::AssistantMessage;
use crate::parse::{ParseRules, ReplyErrorKind, raw_text};
use crate::turn::{ActorError, EpisodeFault, Executed, View};
use crate::vigil_protocol::{TextsError, VigilTexts};

/// A model's side of one VIGIL episode: the turns kept for the history and the previous step's action.
pub(super) struct VigilTurns {
    instruction: String,
    options: VigilOptions,
    /// VIGIL's own text, from its install (`None`: praxis's wording).
    texts: Option<Arc<dyn VigilTexts>>,
    /// The episode's system prompt, once built.
    system: Option<String>,
    /// This turn's correction retries so far.
    retries: Retries,
    /// The last turns whose reply parsed: each turn's frame metadata and the canonical JSON of what it asked.
    history: VecDeque<(String, String)>,
    /// The previous step's action as the next frame's metadata gives it (`None` after a reply that did not parse).
    previous_action: Option<String>,
    /// This turn's frame size.
    frame: (u32, u32),
    /// This turn's frame text as the history keeps it (metadata only).
    frame_text: String,
}

impl VigilTurns {
    /// The turns of an episode asked `instruction` with `options`.
    pub(super) fn new(instruction: &str, options: VigilOptions, texts: Option<Arc<dyn VigilTexts>>) -> Self {
        Self {
            instruction: instruction.to_string(),
            options,
            texts,
            system: None,
            retries: Retries::default(),
            history: VecDeque::new(),
            previous_action: None,
            frame: (0, 0),
            frame_text: String::new(),
        }
    }
}

impl ModelTurns for VigilTurns {
    fn request(
        &mut self,
        view: &View<'_>,
        frame: &EncodedFrame,
        _: TurnContext<'_>,
    ) -> Result<TurnRequest, ActorError> {
        self.frame = (view.frame_size[0], view.frame_size[1]);
        self.retries = Retries::default();
        // VIGIL numbers frames from 0: the first turn's frame is `step_0`.
        let step_index = view.step.saturating_sub(1);
        let previous = self.previous_action.as_deref();
        let (system, current) = match &self.texts {
            None => {
                self.frame_text = prompt::frame_text(step_index, previous, self.frame, self.options.mode);
                let system = prompt::system_prompt(&self.instruction, self.options.coord_hint);
                (system, prompt::current_text(&self.frame_text))
            }
            Some(texts) => {
                let failed = |e: TextsError| {
                    ActorError::Episode(EpisodeFault::InstalledPrompt { whose: "VIGIL", message: e.message })
                };
                let system = match &self.system {
                    Some(s) => s.clone(),
                    None => texts.system_prompt(&self.instruction).map_err(failed)?,
                };
                self.system = Some(system.clone());
                self.frame_text = texts.observation_text(step_index, previous, self.frame, false).map_err(failed)?;
                (system, texts.observation_text(step_index, previous, self.frame, true).map_err(failed)?)
            }
        };
        let mut text = vec![system.clone()];
        let mut messages = vec![ChatMessage { role: "system", parts: vec![Part::Text(system)] }];
        for (user, assistant) in &self.history {
            messages.push(ChatMessage { role: "user", parts: vec![Part::Text(user.clone())] });
            messages.push(ChatMessage { role: "assistant", parts: vec![Part::Text(assistant.clone())] });
            text.extend([user.clone(), assistant.clone()]);
        }
        text.push(current.clone());
        let url = Arc::new(frame.data_url());
        messages.push(ChatMessage { role: "user", parts: vec![Part::Text(current), Part::ImageUrl(url)] });
        Ok(TurnRequest {
            messages,
            prompt: text.join("\n\n"),
            images: 1,
            tools: false,
            response_schema: false,
            response_format: self.options.json_mode.then(|| Arc::clone(&JSON_MODE)),
            extends_previous: false,
        })
    }

    fn read(&mut self, message: &AssistantMessage, _: ParseRules) -> Result<ReadReply, UnreadReply> {
        let raw = raw_text(message);
        let protocol = |why: String| UnreadReply { raw: raw.clone(), kind: ReplyErrorKind::Protocol { message: why } };
        // VIGIL reads the reply's text only: a native tool call is no reply.
        let text = message.content.clone().unwrap_or_default();
        let parsed = match praxis_vigil::parse_reply(&text) {
            Ok(parsed) => parsed,
            Err(e) => {
                self.previous_action = None;
                let why = if text.trim().is_empty() && !message.tool_calls.is_empty() {
                    format!("{e}: native tool calls are not read, the reply's text is")
                } else {
                    e.to_string()
                };
                return Err(protocol(why));
            }
        };
        // A reply that parsed is the step's action and joins the history, whether or not it then passes
        // validation (`vigil/agent/model.py`, `vigil/eval/runner.py`).
        self.previous_action = Some(prompt::previous_action(&parsed));
        self.history.push_back((self.frame_text.clone(), prompt::canonical_payload(&parsed)));
        while self.history.len() > prompt::HISTORY_TURNS {
            self.history.pop_front();
        }
        let action =
            praxis_vigil::validate(&parsed.skill_name, &parsed.arguments).map_err(|e| protocol(e.to_string()))?;
        let action = praxis_vigil::on_praxis::to_praxis(&action, self.options.mode, self.frame.0, self.frame.1)
            .map_err(|e| protocol(e.to_string()))?;
        Ok(ReadReply {
            actions: vec![action],
            normalised: parsed.coerced_from.iter().map(|alias| format!("alias:{alias}")).collect(),
            reasoning: message.reasoning_field().map(str::to_string),
        })
    }

    fn correction(&mut self, reply: &AssistantMessage) -> Option<Vec<ChatMessage>> {
        let text = reply.content.clone().unwrap_or_default();
        let payload = praxis_vigil::extract_payload(&text);
        let r = &mut self.retries;
        if !r.echoing {
            match &payload {
                // Every protocol retry is spent, or none was asked for: this reply is the turn's.
                Err(_) if r.protocol >= self.options.protocol_retries => return None,
                Err(_) => {
                    let nudge = if r.protocol == 0 { corrections::PROTOCOL_FIRST } else { corrections::PROTOCOL_AGAIN };
                    r.protocol += 1;
                    return Some(pair(corrections::OMITTED, nudge));
                }
                Ok(_) => r.echoing = true,
            }
        }
        // Echo retries: only while the reply reads and is an echo; an unreadable one ends them.
        let payload = payload.ok()?;
        if r.echo >= self.options.echo_retries || !praxis_vigil::looks_like_observation_echo(&payload) {
            return None;
        }
        let nudge = if r.echo == 0 { corrections::ECHO_FIRST } else { corrections::ECHO_AGAIN };
        r.echo += 1;
        Some(pair(&praxis_vigil::canonical_payload_text(&payload), nudge))
    }

    fn unusable(&mut self, _: &str) {
        // No feedback: the model is not told why its reply was refused.
    }

    fn executed(&mut self, _: &Executed<'_>) {
        // No feedback on whether an action worked; the next frame shows it.
    }
}

/// A turn's correction retries so far.
#[derive(Debug, Default)]
struct Retries {
    protocol: u32,
    echo: u32,
    /// The protocol retries are over (a reply read): echo retries now.
    echoing: bool,
}

/// The two messages a correction retry sends after the turn's request: what stands for the reply, and the nudge.
fn pair(assistant: &str, nudge: &str) -> Vec<ChatMessage> {
    vec![
        ChatMessage { role: "assistant", parts: vec![Part::Text(assistant.to_string())] },
        ChatMessage { role: "user", parts: vec![Part::Text(nudge.to_string())] },
    ]
}
