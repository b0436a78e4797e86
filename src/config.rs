//! The one run configuration: every setting of `praxis run` in one serde type ([`RunConfig`]), read from a
//! `--config` TOML file and overridden by the flags given on the command line.
//!
//! Each default is written once, in [`RunConfig::default`], which takes the model's from
//! [`ModelSettings::default`] and the client's from [`ClientConfig::new`]. Resolution is three layers merged key
//! by key: the defaults, the file (TOML, unknown keys refused with their line), the flags (only those given). The
//! resolved value is what the run manifest records.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use praxis_agent::actor::{ModelSettings, PolicyKind};
use praxis_agent::client::{ClientConfig, Sampling, ServerProfile};
use praxis_agent::prompt::{HistoryLayout, ImageFormat, ObservationMode, PromptConfig};
use praxis_agent::runner::STOP_AFTER_ERRORED;
use praxis_episodes::record::RecordMode;
use serde::{Deserialize, Serialize};

/// Episodes in flight for a model when `concurrency` is not set: enough to hide a server's latency.
pub const MODEL_CONCURRENCY: usize = 16;

/// Every setting of a run. In a `--config` file every field is optional; flags of the same name override it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// A built-in policy acts instead of a model.
    pub policy: Option<PolicyKind>,
    /// The model server's base URL, including /v1.
    pub model_url: Option<String>,
    /// The served model name.
    pub model: Option<String>,
    /// The server's dialect.
    pub profile: ServerProfile,
    /// The environment variable holding the API key (unset: PRAXIS_API_KEY, then OPENAI_API_KEY). The key itself
    /// is never written anywhere.
    pub api_key_env: Option<String>,
    /// The backend: house, mujoco, ai2thor or py:package.module:Class.
    pub env: String,
    /// Keyword arguments for a Python backend's constructor, a JSON object in a string.
    pub env_args: Option<String>,
    /// Category text on the frames (house, mujoco).
    pub labels: Labels,
    /// Only these families (comma-separated codes, or `all`).
    pub families: Option<String>,
    /// The run directory (unset: runs/PACK-ACTOR-UNIXTIME).
    pub out: Option<PathBuf>,
    /// Episodes in flight (unset: [`MODEL_CONCURRENCY`] for a model, the number of cores for a policy, which only
    /// computes).
    pub concurrency: Option<usize>,
    /// Threads that run the built-in world's calls (unset: the number of cores). Python backends run each env on
    /// a thread of its own and do not use them.
    pub env_threads: Option<usize>,
    /// The most envs alive at once (unset: one per episode in flight).
    pub env_pool: Option<usize>,
    /// Worker processes Python backends run in (`auto`: one per env in flight, up to the cores; 0: in praxis's own
    /// process). The manifest records the number resolved.
    pub env_workers: EnvWorkers,
    /// The Python whose environment (site-packages) a Python backend imports from, when not the project's venv.
    pub env_python: Option<PathBuf>,
    /// Each env worker's address-space limit, MiB (unset: none).
    pub env_worker_memory_mb: Option<u64>,
    /// The program env workers run as (unset: this praxis): a praxis built against another Python.
    pub env_worker_exe: Option<PathBuf>,
    /// What to record per episode.
    pub record: RecordMode,
    /// Recorded frames kept smaller than the model's: SCALE:QUALITY.
    pub log_frames: Option<String>,
    /// Stop after this many episodes in a row end errored (0: never).
    pub stop_after_errored: u32,
    /// Wait this long in all for a server that stopped answering, then go on.
    pub wait_for_server_secs: u64,
    /// Stop once the run's model calls have used this many tokens in all (unset: no cap).
    pub max_total_tokens: Option<u64>,
    /// End an episode once its model calls have used this many tokens (unset: no cap).
    pub max_episode_tokens: Option<u64>,
    /// Per-request timeout, seconds.
    pub timeout_secs: f64,
    /// Retries for transient server failures.
    pub max_retries: u32,
    /// The largest model reply read, bytes (a longer one ends its episode as errored).
    pub max_reply_bytes: u64,
    /// What the model sees.
    pub observation: ObservationMode,
    /// Tell the model whether each action worked.
    pub feedback: bool,
    /// Previous frames sent besides the current one.
    pub history_frames: usize,
    /// How a function-call prompt shows earlier turns.
    pub history: HistoryLayout,
    /// Record each model turn's token ids and logprobs.
    pub record_tokens: bool,
    /// Frame encoding for the model.
    pub image_format: ImageFormat,
    /// A named protocol whose settings are pinned (`vigil`): the file and the flags may not change them.
    pub preset: Option<Preset>,
    /// Whose prompt and reply reading a skill run uses.
    pub protocol: ProtocolName,
    /// EmbodiedBench's planner options (JSON), for `protocol = "embodiedbench"`.
    pub protocol_args: Option<String>,
    /// Offer the tool schema (off: calls are read from the reply text).
    pub tools: bool,
    /// Execute every call of a reply in order.
    pub plan_mode: bool,
    /// End an episode after this many unusable replies in a row.
    pub max_consecutive_invalid: u32,
    /// Read only the strict reply forms (no normalisations).
    pub strict_replies: bool,
    /// Constrain replies to one call with a JSON schema sent as `response_format` (needs `tools = false`).
    pub response_schema: bool,
    /// Skill interface: send the plan's JSON schema as `response_format`.
    pub plan_schema: bool,
    /// Decoding.
    pub sampling: Sampling,
}

impl Default for RunConfig {
    fn default() -> Self {
        let model = ModelSettings::default();
        let client = ClientConfig::new("", "", ServerProfile::Vllm);
        Self {
            policy: None,
            model_url: None,
            model: None,
            profile: client.profile,
            api_key_env: None,
            env: "house".into(),
            env_args: None,
            labels: Labels::On,
            families: None,
            out: None,
            concurrency: None,
            env_threads: None,
            env_pool: None,
            env_workers: EnvWorkers::Auto,
            env_python: None,
            env_worker_memory_mb: None,
            env_worker_exe: None,
            record: RecordMode::default(),
            log_frames: None,
            stop_after_errored: STOP_AFTER_ERRORED,
            wait_for_server_secs: 0,
            max_total_tokens: None,
            max_episode_tokens: None,
            timeout_secs: client.timeout_secs,
            max_retries: client.max_retries,
            max_reply_bytes: client.max_reply_bytes,
            observation: model.prompt.observation,
            feedback: model.prompt.feedback,
            history_frames: model.prompt.history_frames,
            history: model.prompt.history,
            record_tokens: model.record_tokens,
            image_format: model.prompt.image_format,
            preset: None,
            protocol: ProtocolName::Praxis,
            protocol_args: None,
            tools: model.tools,
            plan_mode: model.plan_mode,
            max_consecutive_invalid: model.max_consecutive_invalid,
            strict_replies: model.strict_replies,
            response_schema: model.response_schema,
            plan_schema: model.plan_schema,
            sampling: model.sampling,
        }
    }
}

/// Whether frames carry category text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Labels {
    /// Each visible object's category above it, and the held object's name.
    #[default]
    On,
    /// No text: objects told apart by sight alone.
    Off,
}

/// A named protocol: what it pins is fixed for every run that names it, so two users who run "the VIGIL protocol"
/// ran the same thing, and a run that would change any of it is refused naming the setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// VIGIL's protocol as the Capek 0.5 report ran it: egocentric RGB only (JPEG, no labels: VIGIL's AI2-THOR
    /// frames carry no text), no action feedback, earlier
    /// turns as a log with no earlier frames, native tool calls one per turn, the report's decoding (temperature
    /// 0.7, top-p 0.95, top-k 20, 16,384 tokens, thinking on), every reply form read, and the pack's budgets.
    Vigil,
}

impl Preset {
    /// Its name and version, for the manifest's fingerprint: a change to what it pins is a new version.
    pub fn label(self) -> &'static str {
        match self {
            Self::Vigil => "vigil 1",
        }
    }

    /// The settings it pins, as config keys (nested as the config is) and their values.
    fn pinned(self) -> serde_json::Value {
        match self {
            Self::Vigil => {
                // Written out, not taken from the defaults: the preset stays what it names if a default moves (a
                // test checks that today's defaults are the preset but for the labels).
                let sampling = Sampling {
                    temperature: 0.7,
                    top_p: Some(0.95),
                    top_k: Some(20),
                    max_tokens: 16_384,
                    stop: Vec::new(),
                    enable_thinking: Some(true),
                };
                serde_json::json!({
                    "labels": Labels::Off,
                    "protocol": ProtocolName::Praxis,
                    "observation": ObservationMode::Image,
                    "image_format": ImageFormat::Jpeg,
                    "feedback": false,
                    "history": HistoryLayout::Log,
                    "history_frames": 0,
                    "tools": true,
                    "plan_mode": false,
                    "strict_replies": false,
                    "response_schema": false,
                    "max_consecutive_invalid": 10,
                    "max_episode_tokens": null,
                    "sampling": sampling,
                })
            }
        }
    }

    /// Puts its settings into `config` (a config as JSON).
    fn apply(self, config: &mut serde_json::Value) {
        merge_with_nulls(config, self.pinned());
    }

    /// Every pinned setting `config` holds another value of, as its dotted key, its value and the preset's.
    fn differences(self, config: &serde_json::Value) -> Vec<(String, serde_json::Value, serde_json::Value)> {
        fn walk(
            pins: &serde_json::Value,
            given: &serde_json::Value,
            path: &str,
            out: &mut Vec<(String, serde_json::Value, serde_json::Value)>,
        ) {
            match pins {
                serde_json::Value::Object(m) => {
                    for (k, v) in m {
                        let sub = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                        walk(v, given.get(k).unwrap_or(&serde_json::Value::Null), &sub, out);
                    }
                }
                pin if pin != given => out.push((path.to_string(), given.clone(), pin.clone())),
                _ => {}
            }
        }
        let mut out = Vec::new();
        walk(&self.pinned(), config, "", &mut out);
        out
    }
}

/// How many worker processes Python backends run in: `auto`, or a number (0: in praxis's own process).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EnvWorkers {
    /// One per env in flight, up to the number of cores.
    #[default]
    Auto,
    /// This many (0: none, envs in process).
    Count(usize),
}

impl EnvWorkers {
    /// The number of workers for `envs_in_flight` envs on `cores` cores.
    pub fn resolve(self, envs_in_flight: usize, cores: usize) -> usize {
        match self {
            Self::Auto => envs_in_flight.clamp(1, cores.max(1)),
            Self::Count(n) => n,
        }
    }
}

impl std::str::FromStr for EnvWorkers {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(Self::Auto),
            _ => s.parse().map(Self::Count).map_err(|_| {
                anyhow::anyhow!(
                    "env workers {s:?}: give a number of worker processes (0 runs Python envs in praxis's own \
                     process) or auto"
                )
            }),
        }
    }
}

impl Serialize for EnvWorkers {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Self::Auto => s.serialize_str("auto"),
            Self::Count(n) => s.serialize_u64(*n as u64),
        }
    }
}

impl<'de> Deserialize<'de> for EnvWorkers {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Given {
            Count(usize),
            Word(String),
        }
        match Given::deserialize(d)? {
            Given::Count(n) => Ok(Self::Count(n)),
            Given::Word(w) => w.parse().map_err(serde::de::Error::custom),
        }
    }
}

/// Whose prompt and reply reading a skill run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ProtocolName {
    /// praxis's own.
    #[default]
    Praxis,
    /// The installed EmbodiedBench's planner.
    Embodiedbench,
}

impl RunConfig {
    /// The base EmbodiedBench's planner runs from: its decoding (temperature 0, 2,048 tokens, nothing else sent)
    /// and its PNG frames.
    pub fn embodiedbench_base() -> Self {
        let sampling = Sampling {
            temperature: 0.0,
            top_p: None,
            top_k: None,
            max_tokens: 2048,
            stop: Vec::new(),
            enable_thinking: None,
        };
        RunConfig { sampling, image_format: ImageFormat::Png, protocol: ProtocolName::Embodiedbench, ..Self::default() }
    }

    /// In one pass: the defaults, with `sampling` the decoding defaults of the pack's action interface
    /// ([`praxis_agent::interface::Interface::sampling_defaults`]), then `file` (TOML) if given, then `flags` (a
    /// JSON object of the flags given, nested as the config is: `{"sampling": {"temperature": 0.2}}`).
    pub fn resolve(file: Option<&Path>, flags: serde_json::Value, sampling: Sampling) -> Result<Self> {
        Self::resolve_over(RunConfig { sampling, ..RunConfig::default() }, file, flags)
    }

    /// [`RunConfig::resolve`] over another base.
    pub fn resolve_over(base: RunConfig, file: Option<&Path>, flags: serde_json::Value) -> Result<Self> {
        let mut merged = serde_json::to_value(&base).context("the run config as JSON")?;
        if let Some(path) = file {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
            let invalid =
                || format!("{}: not a valid run config (its keys are the long flags, with _ for -)", path.display());
            // Parsed whole first for its error message; then only the keys it sets go over the base.
            toml::from_str::<RunConfig>(&text).with_context(invalid)?;
            let set: toml::Value = toml::from_str(&text).with_context(invalid)?;
            merge(&mut merged, serde_json::to_value(set).with_context(invalid)?);
        }
        merge(&mut merged, flags);
        let preset = merged.get("preset").filter(|p| !p.is_null()).cloned();
        if let Some(preset) = preset {
            let preset: Preset = serde_json::from_value(preset).context("preset")?;
            // Its values go over the defaults; one the file or the flags set to something else is refused.
            let defaults = serde_json::to_value(&base).context("the run config as JSON")?;
            for (key, given, pin) in preset.differences(&merged) {
                let pointer = format!("/{}", key.replace('.', "/"));
                if defaults.pointer(&pointer) != merged.pointer(&pointer) {
                    anyhow::bail!(
                        "--preset {} fixes {key} at {pin}, and this run sets it to {given}\nfix: drop the {key} \
                         setting (flag or config key), or drop --preset to run a protocol of your own",
                        preset.label()
                    );
                }
            }
            preset.apply(&mut merged);
        }
        let config: RunConfig =
            serde_json::from_value(merged).context("the run config with the command line's flags")?;
        if config.response_schema && config.tools {
            // Servers refuse or ignore one of the two, each its own way: say so here, once, for all of them.
            anyhow::bail!(
                "response_schema constrains the reply text to one call, and tools ask for tool calls instead\n\
                 fix: add --no-tools (the prompt describes the calls; the schema holds the reply to one)"
            );
        }
        config.check_tokens_and_history()?;
        Ok(config)
    }

    /// Settings that cannot go together, refused with the fix.
    fn check_tokens_and_history(&self) -> Result<()> {
        if self.history == HistoryLayout::Chat && self.tools {
            anyhow::bail!(
                "history = chat keeps each reply as an assistant message, and a tool call there would need a tool \
                 result message praxis does not send\nfix: add --no-tools (calls are read from the reply text)"
            );
        }
        if self.history == HistoryLayout::Chat && self.history_frames > 0 {
            anyhow::bail!(
                "history = chat keeps every frame in its own message, so history_frames does not apply\nfix: drop \
                 --history-frames"
            );
        }
        if self.record_tokens {
            if self.policy.is_some() {
                anyhow::bail!(
                    "--record-tokens records model calls, and a policy makes none\nfix: drop --record-tokens"
                );
            }
            if let Err(why) = self.profile.token_capture() {
                anyhow::bail!("--record-tokens: {why}\nfix: {}", praxis_agent::client::TOKENS_FIX);
            }
        }
        Ok(())
    }

    /// The model actor's settings.
    pub fn model_settings(&self) -> ModelSettings {
        let prompt = PromptConfig {
            observation: self.observation,
            history_frames: self.history_frames,
            history: self.history,
            feedback: self.feedback,
            image_format: self.image_format,
            ..PromptConfig::default()
        };
        ModelSettings {
            prompt,
            sampling: self.sampling.clone(),
            tools: self.tools,
            plan_mode: self.plan_mode,
            max_consecutive_invalid: self.max_consecutive_invalid,
            strict_replies: self.strict_replies,
            response_schema: self.response_schema,
            plan_schema: self.plan_schema,
            max_episode_tokens: self.max_episode_tokens,
            record_tokens: self.record_tokens,
            // EmbodiedBench's planner is made by `praxis run`, which reads it from the user's install.
            ..ModelSettings::default()
        }
    }
}

/// Writes `over` onto `base`, object by object; `null`s in `over` (flags not given) change nothing.
fn merge(base: &mut serde_json::Value, over: serde_json::Value) {
    merge_into(base, over, false);
}

/// [`merge`], where a `null` in `over` is a value too (a preset pins "not sent").
fn merge_with_nulls(base: &mut serde_json::Value, over: serde_json::Value) {
    merge_into(base, over, true);
}

fn merge_into(base: &mut serde_json::Value, over: serde_json::Value, nulls: bool) {
    use serde_json::Value;
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => merge_into(slot, v, nulls),
                    None if nulls || !v.is_null() => {
                        b.insert(k, v);
                    }
                    None => {}
                }
            }
        }
        (_, Value::Null) if !nulls => {}
        (slot, v) => *slot = v,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn resolve(toml: &str, flags: serde_json::Value) -> Result<RunConfig> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.toml");
        std::fs::write(&path, toml).unwrap();
        RunConfig::resolve(Some(&path), flags, Sampling::default())
    }

    #[test]
    fn flags_override_the_file_and_the_file_overrides_the_defaults() {
        let c = resolve(
            "feedback = true\nconcurrency = 8\n[sampling]\ntemperature = 0.1\n",
            serde_json::json!({"feedback": false, "concurrency": null, "sampling": {"top_p": 0.5, "top_k": null}}),
        )
        .unwrap();
        assert!(!c.feedback, "--no-feedback turns off a true in the file");
        assert_eq!(c.concurrency, Some(8), "a flag not given leaves the file's value");
        assert_eq!((c.sampling.temperature, c.sampling.top_p), (0.1, Some(0.5)));
        assert_eq!(c.sampling.top_k, Sampling::default().top_k, "defaults fill what neither sets");
        assert_eq!(c.max_retries, RunConfig::default().max_retries);
    }

    /// Every `(default X)` a `praxis run` flag's help states is the default the config resolves to: each default
    /// is written once, and the help cannot drift from it.
    #[test]
    fn the_help_states_the_configs_defaults() {
        use clap::CommandFactory;
        let cli = crate::cli::Cli::command();
        let run = cli.find_subcommand("run").unwrap();
        let defaults = serde_json::to_value(RunConfig::default()).unwrap();
        let mut checked = Vec::new();
        for arg in run.get_arguments() {
            let (Some(long), Some(help)) = (arg.get_long(), arg.get_help()) else { continue };
            let help = help.to_string();
            let Some(at) = help.find("(default ") else { continue };
            let said: String = help[at + "(default ".len()..]
                .chars()
                .take_while(|c| !matches!(c, ' ' | ')' | ';' | ',' | ':'))
                .collect();
            let key = long.replace('-', "_");
            let value = defaults.get(&key).or_else(|| defaults["sampling"].get(&key));
            let same = match (key.as_str(), value) {
                ("concurrency", _) => said == MODEL_CONCURRENCY.to_string(),
                // Said in MiB.
                ("max_reply_bytes", Some(v)) => said.parse::<u64>().ok().map(|m| m << 20) == v.as_u64(),
                (_, Some(serde_json::Value::String(v))) => said == *v,
                (_, Some(v)) if v.is_number() => said.parse::<f64>().ok() == v.as_f64(),
                (_, v) => panic!("--{long} says (default {said}) and the config's {key} is {v:?}"),
            };
            assert!(same, "--{long} says (default {said}) but the config's {key} is {value:?}");
            checked.push(long.to_string());
        }
        assert!(checked.len() >= 10, "checked only {checked:?}");
    }

    #[test]
    fn the_vigil_preset_pins_its_settings_and_refuses_a_change_naming_it() {
        let c = resolve("", serde_json::json!({"preset": "vigil"})).unwrap();
        assert_eq!(c.preset, Some(Preset::Vigil));
        let s = &c.sampling;
        assert_eq!((s.temperature, s.top_p, s.top_k, s.max_tokens), (0.7, Some(0.95), Some(20), 16_384));
        assert_eq!((s.enable_thinking, c.feedback, c.history_frames, c.tools), (Some(true), false, 0, true));
        let off_default: Vec<String> = Preset::Vigil
            .differences(&serde_json::to_value(RunConfig::default()).unwrap())
            .into_iter()
            .map(|(key, ..)| key)
            .collect();
        assert_eq!(off_default, ["labels"], "a default function-call run is VIGIL's protocol but for the labels");
        assert_eq!(c.labels, Labels::Off);
        let same = resolve("", serde_json::json!({"preset": "vigil", "sampling": {"temperature": 0.7}}));
        assert!(same.is_ok(), "the pinned value itself may be given");
        let e = format!(
            "{:#}",
            resolve("", serde_json::json!({"preset": "vigil", "sampling": {"temperature": 0.2}})).unwrap_err()
        );
        assert!(e.contains("vigil 1 fixes sampling.temperature at 0.7") && e.contains("0.2"), "{e}");
        let e = format!("{:#}", resolve("preset = \"vigil\"\nfeedback = true\n", serde_json::Value::Null).unwrap_err());
        assert!(e.contains("fixes feedback at false") && e.contains("drop --preset"), "{e}");
        let e = format!("{:#}", resolve("", serde_json::json!({"preset": "vigil", "history_frames": 2})).unwrap_err());
        assert!(e.contains("history_frames"), "{e}");
        let unpinned = resolve("", serde_json::json!({"preset": "vigil", "concurrency": 64, "record": "none"}));
        assert!(unpinned.is_ok(), "pacing and recording are not the protocol");
    }

    #[test]
    fn env_workers_are_a_number_or_auto_in_the_file_and_on_the_command_line() {
        assert_eq!(resolve("env_workers = 3\n", serde_json::Value::Null).unwrap().env_workers, EnvWorkers::Count(3));
        let c = resolve("env_workers = 3\n", serde_json::json!({"env_workers": "auto"})).unwrap();
        assert_eq!(c.env_workers, EnvWorkers::Auto, "a flag goes over the file");
        assert_eq!(RunConfig::default().env_workers, EnvWorkers::Auto);
        let e = format!("{:#}", resolve("env_workers = \"many\"\n", serde_json::Value::Null).unwrap_err());
        assert!(e.contains("run.toml") && e.contains("0 runs Python envs in praxis's own"), "{e}");
        assert_eq!(EnvWorkers::Auto.resolve(16, 2), 2, "auto: up to the cores");
        assert_eq!(EnvWorkers::Auto.resolve(1, 64), 1, "auto: one per env in flight");
        assert_eq!(EnvWorkers::Count(0).resolve(16, 2), 0);
        assert_eq!(serde_json::to_value(EnvWorkers::Count(2)).unwrap(), serde_json::json!(2));
    }

    #[test]
    fn a_response_schema_with_tools_is_refused_with_the_fix() {
        let e = format!("{:#}", resolve("response_schema = true\n", serde_json::Value::Null).unwrap_err());
        assert!(e.contains("--no-tools"), "{e}");
        let c = resolve("response_schema = true\n", serde_json::json!({"tools": false})).unwrap();
        assert!(c.model_settings().response_schema && !c.model_settings().tools);
    }

    #[test]
    fn unknown_keys_and_bad_values_name_the_file() {
        let e = format!("{:#}", resolve("temprature = 0.1\n", serde_json::Value::Null).unwrap_err());
        assert!(e.contains("run.toml") && e.contains("temprature"), "{e}");
        let e = format!("{:#}", resolve("profile = \"vllmm\"\n", serde_json::Value::Null).unwrap_err());
        assert!(e.contains("run.toml") && e.contains("vllmm"), "{e}");
    }

    #[test]
    fn enums_read_as_their_command_line_names() {
        let c =
            resolve("record = \"mcap+rerun\"\nprofile = \"llama.cpp\"\npolicy = \"oracle\"\n", serde_json::Value::Null)
                .unwrap();
        assert_eq!(
            (c.record, c.profile, c.policy),
            (RecordMode::McapRerun, ServerProfile::Llamacpp, Some(PolicyKind::Oracle))
        );
    }

    /// A real config file, damaged the ways files get damaged: the reader ends in a config or an error naming the
    /// file, never a panic (`PROPTEST_CASES` for a long pass).
    const REAL: &str = "model_url = \"http://localhost:8000/v1\"\nmodel = \"capek-0.5\"\nprofile = \"vllm\"\n\
        concurrency = 64\nfeedback = true\nrecord = \"mcap\"\nlog_frames = \"2:70\"\n[sampling]\ntemperature = 0.6\n\
        top_k = 20\nstop = [\"</s>\"]\n";

    proptest::proptest! {
        #[test]
        fn the_toml_reader_takes_any_text(
            cut in 0..REAL.len(),
            flips in proptest::collection::vec((0..REAL.len(), 0u8..7), 0..8),
            junk in "\\PC{0,40}",
        ) {
            let mut bytes = REAL.as_bytes()[..cut].to_vec();
            bytes.extend_from_slice(junk.as_bytes());
            bytes.extend_from_slice(&REAL.as_bytes()[cut..]);
            for (at, bit) in flips {
                if let Some(b) = bytes.get_mut(at) {
                    *b ^= 1 << bit;
                }
            }
            let text = String::from_utf8_lossy(&bytes);
            if let Ok(config) = toml::from_str::<RunConfig>(&text) {
                // A config that reads also resolves with flags over it.
                let _ = serde_json::to_value(&config).map(serde_json::from_value::<RunConfig>);
            }
        }
    }
}
