//! praxis's own function-call interface (the suite of `pack generate --suite calls`): one call a turn (`navigate`, `interact_pixel`, `report`; every call of a reply
//! with plan mode), read from native tool calls or text; a report or `done` ends the episode; every turn, usable
//! or not, is a step of the budget; B needs a truthful terminal report.

use std::sync::{Arc, LazyLock};

use praxis_envs::{ActionLimits, Env};
use praxis_episodes::Episode;
use praxis_frames::EncodedFrame;
use praxis_house::RandomPolicy;

use super::{
    ActionOutcome, FamilyTitle, Interface, ModelTurns, Next, PolicyTurns, PromptId, ReadReply, Tally, TurnContext,
    TurnRequest, UnreadReply,
};
use crate::client::{ChatMessage, Part, Sampling};
use crate::message::AssistantMessage;
use crate::model_settings::ModelSettings;
use crate::parse::{ParseRules, parse_reply_with};
use crate::prompt::{HistoryLayout, PastStep, Turn, build_messages};
use crate::score::Measures;
use crate::turn::{ActorError, Executed, View};

/// The function-call interface (see the module docs).
#[derive(Debug, Clone, Copy, Default)]
pub struct Calls;

impl Interface for Calls {
    fn name(&self) -> &'static str {
        "calls"
    }

    fn shortcut(&self) -> Option<&'static dyn super::StepShortcut> {
        Some(&super::CallShortcut)
    }

    fn families(&self) -> Vec<FamilyTitle> {
        praxis_episodes::generate::CALLS_FAMILIES
            .into_iter()
            .map(|family| FamilyTitle { family, title: None })
            .collect()
    }

    fn env<'a>(&self, env: Box<dyn Env + 'a>, _: &Episode) -> Box<dyn Env + 'a> {
        env
    }

    fn budget(&self, episode: &Episode) -> Tally {
        Tally::new(episode.max_steps, episode.max_invalid)
    }

    fn charge_unusable(&self, tally: &mut Tally) {
        tally.steps += 1;
        tally.invalid += 1;
    }

    fn after_action(&self, outcome: ActionOutcome, tally: &mut Tally) -> Next {
        if outcome.done {
            return Next::End;
        }
        if !outcome.valid {
            tally.invalid += 1;
            if tally.invalid_capped() {
                return Next::End;
            }
        }
        Next::Continue
    }

    fn unusable_is_step(&self) -> bool {
        true
    }

    fn measures(&self) -> Measures {
        Measures::WorldAndReport
    }

    fn prompt_id(&self) -> PromptId {
        PromptId { version: crate::prompt::PROMPT_VERSION, sha256: crate::prompt::prompt_sha256() }
    }

    fn context_tokens(&self, settings: &ModelSettings, episode: &Episode) -> u64 {
        let prompt = crate::prompt::prompt_tokens_estimate(&settings.prompt, &episode.instruction, episode.max_steps);
        // The schema's size is the same for every episode: measured once.
        static TOOL_TOKENS: LazyLock<u64> =
            LazyLock::new(|| crate::client::tool_schema().to_string().len().div_ceil(3) as u64);
        let tools = if settings.tools { *TOOL_TOKENS } else { 0 };
        let reply = u64::from(settings.sampling.max_tokens);
        if settings.prompt.history == HistoryLayout::Chat {
            // The last turn holds every earlier turn's text and reply (each at most the longest turn's).
            return prompt * u64::from(episode.max_steps.max(1)) + tools + reply * u64::from(episode.max_steps.max(1));
        }
        prompt + tools + reply
    }

    fn setting_defaults(&self) -> serde_json::Value {
        serde_json::json!({ "sampling": Sampling::default() })
    }

    fn action_schema(&self) -> Option<&'static serde_json::Value> {
        static TOOLS: LazyLock<serde_json::Value> = LazyLock::new(crate::client::tool_schema);
        Some(&TOOLS)
    }

    fn model_turns(&self, _: &Episode, settings: &Arc<ModelSettings>) -> Box<dyn ModelTurns> {
        Box::new(CallTurns {
            settings: Arc::clone(settings),
            limits: ActionLimits { max_navigate_steps: settings.prompt.max_steps_per_move },
            history: Vec::new(),
            conversation: Vec::new(),
        })
    }

    fn oracle(&self, episode: &Episode) -> Box<dyn PolicyTurns> {
        Box::new(super::OneAction(Box::new(episode.oracle())))
    }

    fn random(&self, seed: u64) -> Box<dyn PolicyTurns> {
        Box::new(super::OneAction(Box::new(RandomPolicy::new(seed))))
    }

    fn judge(&self, _: &Episode) -> Box<dyn super::EpisodeJudge> {
        Box::new(super::NoJudge)
    }
}

/// A model's conversation in function calls: the text log of past actions, and with the chat layout the
/// conversation so far.
struct CallTurns {
    settings: Arc<ModelSettings>,
    limits: ActionLimits,
    history: Vec<PastStep>,
    /// The chat layout's messages so far, the last reply included (empty with the log layout).
    conversation: Vec<ChatMessage>,
}

impl ModelTurns for CallTurns {
    fn request(
        &mut self,
        view: &View<'_>,
        frame: &EncodedFrame,
        ctx: TurnContext<'_>,
    ) -> Result<TurnRequest, ActorError> {
        let settings = &self.settings;
        let url = Arc::new(frame.data_url());
        ctx.images.past.push(Arc::clone(&url));
        let turn = Turn {
            instruction: &view.episode.instruction,
            step: view.step,
            max_steps: view.episode.max_steps,
            history: &self.history,
            images: &ctx.images.past,
            observation_text: view.text,
            reply_error: ctx.reply_error,
        };
        let (mut messages, prompt) = build_messages(&settings.prompt, &turn);
        ctx.images.past.pop(); // the current frame joins the history only when an action is taken on it
        ctx.images.turn = Some(url);
        let extends_previous = settings.prompt.history == HistoryLayout::Chat && !self.conversation.is_empty();
        if settings.prompt.history == HistoryLayout::Chat {
            // The conversation so far, then this turn's user message (its system message is the first turn's).
            let user = messages.pop();
            if self.conversation.is_empty() {
                self.conversation = messages;
            }
            self.conversation.extend(user);
            messages = self.conversation.clone();
        }
        let images = messages.iter().flat_map(|m| &m.parts).filter(|p| matches!(p, Part::ImageUrl(_))).count() as u32;
        Ok(TurnRequest {
            messages,
            prompt,
            images,
            tools: settings.tools,
            response_schema: settings.response_schema,
            response_format: None,
            extends_previous,
        })
    }

    fn read(&mut self, message: &AssistantMessage, rules: ParseRules) -> Result<ReadReply, UnreadReply> {
        if self.settings.prompt.history == HistoryLayout::Chat {
            // The reply, readable or not: as the model generated it when the server's tokens spell it out (servers
            // trim what they return), else its content as returned, which is what a chat client sends back.
            let content = message.generated.clone().or_else(|| message.content.clone()).unwrap_or_default();
            self.conversation.push(ChatMessage { role: "assistant", parts: vec![Part::Text(content)] });
        }
        match parse_reply_with(message, &self.limits, rules) {
            Ok(parsed) => {
                let mut actions = parsed.actions;
                if !self.settings.plan_mode {
                    actions.truncate(1);
                }
                Ok(ReadReply {
                    actions,
                    normalised: parsed.normalised.iter().map(|n| n.as_str().to_string()).collect(),
                    reasoning: parsed.reasoning,
                })
            }
            Err(e) => Err(UnreadReply { raw: e.raw, kind: e.kind }),
        }
    }

    fn unusable(&mut self, why: &str) {
        self.history.push(PastStep {
            action: format!("(unusable reply: {why})"),
            valid: false,
            reason: Some(why.to_string()),
        });
    }

    fn executed(&mut self, done: &Executed<'_>) {
        self.history.push(PastStep {
            action: done.action.to_string(),
            valid: done.valid,
            reason: done.reason.map(str::to_string),
        });
    }
}
