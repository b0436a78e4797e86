//! A model's side of one VIGIL episode: each request in VIGIL's layout (system prompt; the last 20 parsed turns as
//! text; the current frame's metadata, its guidance paragraph and the frame) and each reply read by VIGIL's parser
//! and validation, a failure of either being a protocol failure.

use std::collections::VecDeque;
use std::sync::Arc;

use praxis_frames::EncodedFrame;
use praxis_vigil::coordinates::CoordMode;
use praxis_vigil::prompt;

use super::JSON_MODE;
use crate::client::{ChatMessage, Part};
use crate::interface::{ModelTurns, ReadReply, TurnContext, TurnRequest, UnreadReply};
use crate::message::AssistantMessage;
use crate::parse::{ParseRules, ReplyErrorKind, raw_text};
use crate::turn::{ActorError, Executed, View};

/// A model's side of one VIGIL episode: the turns kept for the history and the previous step's action.
pub(super) struct VigilTurns {
    instruction: String,
    mode: CoordMode,
    /// The last turns whose reply parsed: each turn's frame metadata and the canonical JSON of what it asked.
    history: VecDeque<(String, String)>,
    /// The previous step's action as the next frame's metadata gives it (`None` after a reply that did not parse).
    previous_action: Option<String>,
    /// This turn's frame size.
    frame: (u32, u32),
    /// This turn's frame metadata.
    frame_text: String,
}

impl VigilTurns {
    /// The turns of an episode asked `instruction`, its points in pixels (VIGIL's release mode).
    pub(super) fn new(instruction: &str) -> Self {
        Self {
            instruction: instruction.to_string(),
            mode: CoordMode::Pixel,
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
        // VIGIL numbers frames from 0: the first turn's frame is `step_0`.
        self.frame_text =
            prompt::frame_text(view.step.saturating_sub(1), self.previous_action.as_deref(), self.frame, self.mode);
        let system = prompt::system_prompt(&self.instruction, self.mode);
        let current = prompt::current_text(&self.frame_text);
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
            response_format: Some(Arc::clone(&JSON_MODE)),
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
        let action = praxis_vigil::on_praxis::to_praxis(&action, self.mode, self.frame.0, self.frame.1)
            .map_err(|e| protocol(e.to_string()))?;
        Ok(ReadReply {
            actions: vec![action],
            normalised: parsed.coerced_from.iter().map(|alias| format!("alias:{alias}")).collect(),
            reasoning: message.reasoning_field().map(str::to_string),
        })
    }

    fn unusable(&mut self, _: &str) {
        // No feedback: the model is not told why its reply was refused.
    }

    fn executed(&mut self, _: &Executed<'_>) {
        // No feedback on whether an action worked; the next frame shows it.
    }
}
