//! How a model is asked and its replies are used: the settings a run gives the model actor, recorded in the
//! manifest, each declared once in [`model_setting_entries!`](crate::model_setting_entries): its doc, key, type,
//! default, home and flag form. This crate makes [`ModelSettings`] and its `Default` from the table; the CLI makes
//! each one's config key, flag and help from the same table, so a new model setting is one entry.

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use crate::eb_protocol::{EmbodiedBench, Protocol};
use crate::prompt::PromptConfig;

/// The navigate step cap, which no run setting changes (the action language's, which the tool schema states).
const MAX_STEPS_PER_MOVE: u32 = praxis_envs::action::MAX_NAVIGATE_STEPS;

/// Every model setting a run exposes, once. Each entry: its doc lines (the field's doc and the flag's help), `KEY:
/// TYPE = DEFAULT`, its home in [`ModelSettings`] (`own`: a field made from this entry, `own("PATH")` with
/// `skip_serializing_if = PATH`; `prompt`: the field of that name in [`PromptConfig`]), and its flag form (`value`,
/// `optional(INNER)`, `switch("doc of the negative")`, `set`, `file`: a config key only).
///
/// It expands to `CALLBACK! { PREFIX... ENTRIES }`, so a caller's own macro reads the entries after its own tokens:
/// this crate's [`ModelSettings`] is made that way, and the CLI's run settings table.
#[macro_export]
macro_rules! model_setting_entries {
    ($callback:ident ! { $($prefix:tt)* }) => {
        $callback! { $($prefix)*
            /// What the model sees.
            observation: $crate::prompt::ObservationMode = $crate::prompt::ObservationMode::Image, prompt, value;
            /// Tell the model whether each action worked, with the world's reason (function-call and skill prompts).
            feedback: bool = false, prompt, switch("Do not tell the model whether each action worked.");
            /// Previous frames sent besides the current one.
            history_frames: usize = 0, prompt, value;
            /// How a function-call prompt shows earlier turns: `log` (each turn one user message listing the
            /// actions so far) or `chat` (one conversation that grows, each reply kept as an assistant message and
            /// each frame in its own message; it needs tools off and no history frames).
            history: $crate::prompt::HistoryLayout = $crate::prompt::HistoryLayout::Log, prompt, value;
            /// Frame encoding for the model (png by default with EmbodiedBench's protocol).
            image_format: $crate::prompt::ImageFormat = $crate::prompt::ImageFormat::Jpeg, prompt, value;
            /// Decoding (the `[sampling]` table; its defaults are the pack's action interface's).
            sampling: $crate::client::Sampling = $crate::client::Sampling::default(), own, file;
            /// Offer the tool schema (off: calls are read from the reply text).
            tools: bool = true, own, switch("Send no tool schema; read calls from the reply text.");
            /// Execute every call of a reply in order (EmbodiedBench-style plans) instead of the first only.
            plan_mode: bool = false, own, file;
            /// End an episode after this many unusable replies in a row.
            max_consecutive_invalid: u32 = 10, own, value;
            /// Read only the strict reply forms: none of the normalisations of unambiguous variants (the call text as
            /// the function name, a verb or direction as the name, a JSON call cut off by its final brackets).
            strict_replies: bool = false, own,
                switch("Read the unambiguous variants too, recording each normalisation in the trace.");
            /// Constrain every reply to one well-formed call: its JSON schema goes out as `response_format`, which
            /// llama.cpp, vLLM and SGLang decode under a grammar (it needs tools off; calls are then read from the
            /// reply text).
            response_schema: bool = false, own, switch("Send no response schema.");
            /// Skill interface: send the plan's JSON schema as `response_format` (as EmbodiedBench does for served
            /// models); off, the plan is read from free text.
            plan_schema: bool = true, own, switch("Skill interface: read the plan from free text, no schema sent.");
            /// End an episode once its model calls have used this many tokens (prompt and completion, as the server
            /// counts them): the turn that reaches it still runs, then the episode ends as it stands (scored, its
            /// row's `ended_by` saying so). A guard against a reply loop.
            max_episode_tokens: Option<u64> = None, own("Option::is_none"), optional(u64, "TOKENS");
            /// Record every model turn's prompt and completion token ids and logprobs as the server gave them (vLLM,
            /// SGLang, llama-server), with the append-only check of a conversation that grows; for `praxis export
            /// rollouts` (not written when off, so other runs' manifests keep their bytes).
            record_tokens: bool = false, own("std::ops::Not::not"), set;
            /// The pack's action interface's own options (the `[interface_options]` table), which that interface
            /// documents, reads and checks; an interface without options refuses any.
            interface_options: serde_json::Map<String, serde_json::Value> = serde_json::Map::new(),
                own("serde_json::Map::is_empty"), file;
        }
    };
}

/// Makes [`ModelSettings`] and its `Default` from the entries, munching them one at a time: an `own` entry becomes a
/// field and its default, a `prompt` entry its default in the prompt's part (a struct's fields cannot come from a
/// macro call, so they are gathered first and the struct written once).
macro_rules! declare_model_settings {
    (@munch [$($fields:tt)*] [$($own:tt)*] [$($prompt:tt)*]) => {
        /// How a model is asked and its replies are used.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct ModelSettings {
            /// Prompt settings.
            pub prompt: PromptConfig,
            $($fields)*
            /// The protocol's record (praxis's own unless EmbodiedBench's or VIGIL's; not written when praxis's).
            #[serde(skip_serializing_if = "Protocol::is_praxis")]
            pub protocol: Protocol,
            /// EmbodiedBench's planner for its protocol (made by the CLI; not serialised, its record is).
            #[serde(skip)]
            pub embodiedbench: Option<EbRuntime>,
            /// VIGIL's prompt text for its protocol (made by the CLI; not serialised, its record is).
            #[serde(skip)]
            pub vigil: Option<crate::vigil_protocol::VigilRuntime>,
        }

        impl Default for ModelSettings {
            fn default() -> Self {
                Self {
                    prompt: PromptConfig { $($prompt)* max_steps_per_move: MAX_STEPS_PER_MOVE },
                    $($own)*
                    protocol: Protocol::Praxis,
                    embodiedbench: None,
                    vigil: None,
                }
            }
        }
    };
    (@munch [$($fields:tt)*] [$($own:tt)*] [$($prompt:tt)*]
        $(#[doc = $doc:literal])+ $key:ident : $ty:ty = $default:expr, own $(($skip:literal))?,
        $kind:ident $(($($karg:tt)*))?; $($rest:tt)*) => {
        declare_model_settings!(@munch
            [$($fields)* $(#[doc = $doc])+ $(#[serde(skip_serializing_if = $skip)])? pub $key: $ty,]
            [$($own)* $key: $default,]
            [$($prompt)*]
            $($rest)*);
    };
    (@munch [$($fields:tt)*] [$($own:tt)*] [$($prompt:tt)*]
        $(#[doc = $doc:literal])+ $key:ident : $ty:ty = $default:expr, prompt,
        $kind:ident $(($($karg:tt)*))?; $($rest:tt)*) => {
        declare_model_settings!(@munch [$($fields)*] [$($own)*] [$($prompt)* $key: $default,] $($rest)*);
    };
    ($($entries:tt)*) => {
        declare_model_settings!(@munch [] [] [] $($entries)*);
    };
}

crate::model_setting_entries!(declare_model_settings! {});

impl Default for PromptConfig {
    /// The model settings' prompt part, whose defaults are declared in the table above.
    fn default() -> Self {
        ModelSettings::default().prompt
    }
}

/// EmbodiedBench's planner as the settings carry it: shared, and equal only to itself.
#[derive(Debug, Clone)]
pub struct EbRuntime(pub Arc<EmbodiedBench>);

impl PartialEq for EbRuntime {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::client::Sampling;

    /// The defaults the table gives are the ones runs have always had (their manifests keep their bytes).
    #[test]
    fn the_table_gives_the_defaults_runs_have_had() {
        let s = ModelSettings::default();
        let p = &s.prompt;
        assert_eq!((p.observation, p.history_frames, p.feedback), (crate::prompt::ObservationMode::Image, 0, false));
        assert_eq!((p.image_format, p.max_steps_per_move), (crate::prompt::ImageFormat::Jpeg, 5));
        assert_eq!((s.tools, s.plan_mode, s.max_consecutive_invalid, s.strict_replies), (true, false, 10, false));
        assert_eq!(
            (s.response_schema, s.plan_schema, s.max_episode_tokens, s.record_tokens),
            (false, true, None, false)
        );
        assert_eq!(s.sampling, Sampling::default());
        let json = serde_json::to_string(&s).unwrap_or_default();
        assert!(json.starts_with(r#"{"prompt":{"observation":"image","history_frames":0,"feedback":false,"#), "{json}");
        assert!(json.ends_with(r#""response_schema":false,"plan_schema":true}"#), "{json}");
    }
}
