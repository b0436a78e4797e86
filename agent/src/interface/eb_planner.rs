//! The skill interface's turns under EmbodiedBench's own protocol ([`crate::eb_protocol`]): the request its
//! planner builds and the reading its planner applies, in place of praxis's skill prompt and plan parser. Budgets,
//! what follows a skill and scoring stay the skill interface's (its rules are EmbodiedBench's already).

use std::sync::Arc;

use praxis_envs::Action;
use praxis_episodes::Episode;
use praxis_episodes::external::{EbSuite, External};
use praxis_frames::EncodedFrame;
use praxis_house::skills::SkillSet;
use serde_json::Value;

use super::{ModelTurns, ReadReply, TurnContext, TurnRequest, UnreadReply};
use crate::client::{ChatMessage, Part};
use crate::eb_protocol::{EbReading, EmbodiedBench, PlannerTurn, read_reply};
use crate::message::AssistantMessage;
use crate::parse::{ParseRules, PlanErrorKind, ReplyErrorKind};
use crate::turn::{ActorError, Executed, View};

/// An episode's turns under EmbodiedBench's planner.
pub struct EbPlannerTurns {
    protocol: Arc<EmbodiedBench>,
    suite: EbSuite,
    subset: String,
    names: Vec<String>,
    history: Vec<(u32, String)>,
    format: Option<Arc<Value>>,
    /// With `chat_history`: every message so far, the replies included.
    messages: Vec<ChatMessage>,
    /// With `multistep`: the frames the executed skills were run on (data URLs as the client labels them).
    frames: Vec<Arc<String>>,
}

impl EbPlannerTurns {
    /// The turns of `episode`: its suite and subset say which system prompt and examples the planner takes.
    pub fn new(protocol: Arc<EmbodiedBench>, episode: &Episode) -> Self {
        let (suite, subset) = match &episode.external {
            Some(External::Embodiedbench(r)) => (r.suite, r.eval_set.clone()),
            // A skill episode is praxis's own or EmbodiedBench's (pack validation refuses another harness's).
            _ => {
                let suite = match episode.skill_set {
                    SkillSet::Rearrange => EbSuite::Habitat,
                    _ => EbSuite::Alfred,
                };
                let subset = crate::score::embodiedbench::eb_subset(suite, &episode.family).unwrap_or("base");
                (suite, subset.to_string())
            }
        };
        let format = protocol.response_format().map(Arc::new);
        Self {
            protocol,
            suite,
            subset,
            names: Vec::new(),
            history: Vec::new(),
            format,
            messages: Vec::new(),
            frames: Vec::new(),
        }
    }

    /// `frame`'s data URL as the client sends it.
    fn url(&self, frame: &EncodedFrame) -> Result<Arc<String>, ActorError> {
        if frame.mime != "image/png" {
            return Err(ActorError::Episode(crate::turn::EpisodeFault::NotPng { mime: frame.mime.to_string() }));
        }
        let mut url = frame.data_url();
        if self.protocol.client.relabels_as_jpeg() {
            // Its convert_format_2gemini: the same PNG bytes, labelled JPEG.
            url.replace_range(.."data:image/png".len(), "data:image/jpeg");
        }
        Ok(Arc::new(url))
    }
}

impl ModelTurns for EbPlannerTurns {
    fn request(
        &mut self,
        view: &View<'_>,
        frame: &EncodedFrame,
        _ctx: TurnContext<'_>,
    ) -> Result<TurnRequest, ActorError> {
        if self.names.is_empty() {
            self.names = view.skills.to_vec();
        }
        let turn = PlannerTurn {
            suite: self.suite.as_str(),
            subset: &self.subset,
            actions: &self.names,
            instruction: &view.episode.instruction,
            history: &self.history,
        };
        let mut text = self
            .protocol
            .prompts
            .prompt(&turn)
            .map_err(|e| ActorError::Episode(crate::turn::EpisodeFault::Planner { message: e.0 }))?;
        if let Some(template) = self.protocol.template() {
            text.push_str(template);
        }
        // Its get_message: text alone; or the text, then the frames of the last `multistep` steps; or the frame,
        // then the text.
        let options = &self.protocol.options;
        let parts = if options.language_only {
            vec![Part::TypedText(text.clone())]
        } else if options.multistep > 0 {
            let keep = (options.multistep as usize).saturating_sub(1);
            let earlier = &self.frames[self.frames.len().saturating_sub(keep)..];
            let mut parts = vec![Part::TypedText(text.clone())];
            parts.extend(earlier.iter().cloned().map(Part::ImageUrl));
            parts.push(Part::ImageUrl(self.url(frame)?));
            parts
        } else {
            vec![Part::ImageUrl(self.url(frame)?), Part::TypedText(text.clone())]
        };
        let images = parts.iter().filter(|p| matches!(p, Part::ImageUrl(_))).count() as u32;
        let message = ChatMessage { role: "user", parts };
        let extends_previous = options.chat_history && !self.messages.is_empty();
        let messages = if options.chat_history {
            self.messages.push(message);
            self.messages.clone()
        } else {
            vec![message]
        };
        Ok(TurnRequest {
            extends_previous,
            images,
            messages,
            prompt: text,
            tools: false,
            response_schema: false,
            response_format: self.format.clone(),
        })
    }

    fn read(&mut self, message: &AssistantMessage, _rules: ParseRules) -> Result<ReadReply, UnreadReply> {
        // Its client reads `choices[0].message.content` alone (tool calls and reasoning fields are not content).
        let content = message.content.as_deref();
        let raw = content.unwrap_or_default().to_string();
        if self.protocol.options.chat_history {
            // Its planner keeps every reply, readable or not, as its client returned it.
            let kept = crate::eb_protocol::client_text(&raw, self.protocol.client);
            self.messages.push(ChatMessage { role: "assistant", parts: vec![Part::TypedText(kept)] });
        }
        match read_reply(content, self.names.len(), self.protocol.client) {
            EbReading::Plan(ids) => Ok(ReadReply {
                actions: ids.into_iter().map(|id| Action::Skill { id }).collect(),
                normalised: Vec::new(),
                reasoning: message.reasoning_field().map(str::to_string),
            }),
            EbReading::Empty => Ok(ReadReply { actions: Vec::new(), normalised: Vec::new(), reasoning: None }),
            EbReading::Invalid { why, json_error } => {
                let plan = if json_error {
                    PlanErrorKind::NotEmbodiedBenchJson { why }
                } else {
                    PlanErrorKind::FirstIdOutOfRange { why }
                };
                Err(UnreadReply { raw, kind: ReplyErrorKind::BadPlan { plan } })
            }
        }
    }

    fn unusable(&mut self, _why: &str) {
        // Its planner adds nothing to the history for a reply it could not use.
    }

    fn executed(&mut self, done: &Executed<'_>) {
        let Action::Skill { id } = done.action else { return };
        self.history.push((*id, done.feedback.unwrap_or_default().to_string()));
        if self.protocol.options.multistep > 0
            && let Some(frame) = done.acted_on
            && let Ok(url) = self.url(frame)
        {
            self.frames.push(url);
        }
    }
}
