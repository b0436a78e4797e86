//! Resolving a run's settings: the defaults, then a `--config` TOML file, then the flags given, merged key by key
//! (unknown keys in the file refused with their line), with a named preset's pinned settings refused if changed;
//! and the values of settings that are praxis's own types (labels, presets, worker counts, protocols). Which
//! settings there are, with their defaults, docs and flags, is `settings.rs`'s table. The resolved value is what
//! the run manifest records.

use std::path::Path;

use anyhow::{Context, Result};
use praxis_agent::client::Sampling;
use praxis_agent::interface::Interface;
use praxis_agent::prompt::{HistoryLayout, ImageFormat};

pub use crate::setting_values::{EnvWorkers, Labels, ProtocolName};
pub use crate::settings::{MODEL_CONCURRENCY, RunConfig};

/// Every pinned setting `config` holds another value of, as its dotted key, its value and the preset's.
fn differences(
    pins: &serde_json::Value,
    config: &serde_json::Value,
) -> Vec<(String, serde_json::Value, serde_json::Value)> {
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
    walk(pins, config, "", &mut out);
    out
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

    /// In one pass: the defaults, with the pack's action interface's own over them
    /// ([`praxis_agent::interface::Interface::setting_defaults`]), then `file` (TOML) if given, then `flags` (a JSON
    /// object of the flags given, nested as the config is: `{"sampling": {"temperature": 0.2}}`), then a named
    /// preset's pins (the interface's, [`praxis_agent::interface::Interface::preset`]).
    pub fn resolve(file: Option<&Path>, flags: serde_json::Value, interface: &dyn Interface) -> Result<Self> {
        let mut base = serde_json::to_value(RunConfig::default()).context("the run config as JSON")?;
        merge_with_nulls(&mut base, interface.setting_defaults());
        let base: RunConfig = serde_json::from_value(base).context("the action interface's setting defaults")?;
        Self::resolve_over(base, file, flags, interface)
    }

    /// [`RunConfig::resolve`] over another base.
    pub fn resolve_over(
        base: RunConfig,
        file: Option<&Path>,
        flags: serde_json::Value,
        interface: &dyn Interface,
    ) -> Result<Self> {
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
        if let Some(name) = merged.get("preset").and_then(|p| p.as_str()).map(str::to_string) {
            let Some(preset) = interface.preset(&name) else {
                let known = interface.preset_names();
                anyhow::bail!(
                    "--preset {name} is not a protocol of this pack's episodes ({} interface)\nfix: {}",
                    interface.name(),
                    if known.is_empty() {
                        "drop --preset: these episodes' interface has no named protocol".to_string()
                    } else {
                        format!("use one of: {}", known.join(", "))
                    }
                );
            };
            // Its values go over the defaults; one the file or the flags set to something else is refused.
            let defaults = serde_json::to_value(&base).context("the run config as JSON")?;
            for (key, given, pin) in differences(&preset.pins, &merged) {
                let pointer = format!("/{}", key.replace('.', "/"));
                if defaults.pointer(&pointer) != merged.pointer(&pointer) {
                    anyhow::bail!(
                        "--preset {} fixes {key} at {pin}, and this run sets it to {given}\nfix: drop the {key} \
                         setting (flag or config key), or drop --preset to run a protocol of your own",
                        preset.label
                    );
                }
            }
            merge_with_nulls(&mut merged, preset.pins);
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
        interface.check_options(&config.interface_options)?;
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
    use praxis_agent::actor::PolicyKind;
    use praxis_agent::client::ServerProfile;
    use praxis_episodes::record::RecordMode;

    fn resolve(toml: &str, flags: serde_json::Value) -> Result<RunConfig> {
        resolve_in(toml, flags, &praxis_agent::interface::Calls)
    }

    /// The settings of a run of `interface`'s episodes, with `toml` as its config file.
    fn resolve_in(toml: &str, flags: serde_json::Value, interface: &dyn Interface) -> Result<RunConfig> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.toml");
        std::fs::write(&path, toml).unwrap();
        RunConfig::resolve(Some(&path), flags, interface)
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

    #[test]
    fn the_vigil_preset_pins_its_settings_and_refuses_a_change_naming_it() {
        let vigil = &praxis_agent::interface::Vigil;
        let c = resolve_in("", serde_json::json!({"preset": "vigil"}), vigil).unwrap();
        assert_eq!(c.preset.as_deref(), Some("vigil"));
        let s = &c.sampling;
        assert_eq!((s.temperature, s.top_p, s.top_k, s.max_tokens), (0.6, Some(0.9), None, 4_096));
        assert_eq!((s.enable_thinking, c.image_format, c.labels), (None, ImageFormat::Png, Labels::Off));
        let pins = vigil.preset("vigil").unwrap().pins;
        let defaults = resolve_in("", serde_json::Value::Null, vigil).unwrap();
        let off_default: Vec<String> =
            differences(&pins, &serde_json::to_value(defaults).unwrap()).into_iter().map(|(key, ..)| key).collect();
        assert_eq!(off_default, ["labels"], "a default run of VIGIL's episodes is its release protocol but for labels");
        let same = resolve_in("", serde_json::json!({"preset": "vigil", "sampling": {"temperature": 0.6}}), vigil);
        assert!(same.is_ok(), "the pinned value itself may be given");
        let changed = resolve_in("", serde_json::json!({"preset": "vigil", "sampling": {"temperature": 0.2}}), vigil);
        let e = format!("{:#}", changed.unwrap_err());
        assert!(e.contains("vigil 3 fixes sampling.temperature at 0.6") && e.contains("0.2"), "{e}");
        let e = format!(
            "{:#}",
            resolve_in("preset = \"vigil\"\nimage_format = \"jpeg\"\n", serde_json::Value::Null, vigil).unwrap_err()
        );
        assert!(e.contains("fixes image_format at \"png\"") && e.contains("drop --preset"), "{e}");
        let unpinned =
            resolve_in("", serde_json::json!({"preset": "vigil", "concurrency": 64, "record": "none"}), vigil);
        assert!(unpinned.is_ok(), "pacing and recording are not the protocol");
        let e = format!("{:#}", resolve("", serde_json::json!({"preset": "vigil"})).unwrap_err());
        assert!(
            e.contains("not a protocol of this pack's episodes (calls interface)") && e.contains("drop --preset"),
            "{e}"
        );
    }

    /// VIGIL's paper profile (`docs/reference/METRIC_ALIGNMENT.md`): temperature 0.2, thinking on, normalized_1000
    /// points without the hint, no JSON mode, one protocol and two echo correction retries; pinned like the release.
    #[test]
    fn the_vigil_paper_preset_pins_vigils_paper_profile_and_options_are_the_interfaces() {
        let vigil = &praxis_agent::interface::Vigil;
        let c = resolve_in("", serde_json::json!({"preset": "vigil-paper"}), vigil).unwrap();
        let s = &c.sampling;
        assert_eq!((s.temperature, s.top_p, s.top_k, s.max_tokens), (0.2, Some(0.9), None, 4_096));
        assert_eq!((s.enable_thinking, c.image_format, c.labels), (Some(true), ImageFormat::Png, Labels::Off));
        let o = &c.interface_options;
        assert_eq!(
            (o["coord_mode"].clone(), o["coord_prompt_mode"].clone()),
            ("normalized_1000".into(), "none".into())
        );
        assert_eq!(
            (o["protocol_retry_limit"].clone(), o["observation_echo_retry_limit"].clone()),
            (1.into(), 2.into())
        );
        assert_eq!(o["supports_json_mode"], false);
        let e = format!(
            "{:#}",
            resolve_in(
                "[interface_options]\nprotocol_retry_limit = 3\n",
                serde_json::json!({"preset": "vigil-paper"}),
                vigil
            )
            .unwrap_err()
        );
        assert!(e.contains("vigil-paper 1 fixes interface_options.protocol_retry_limit at 1"), "{e}");
        // Without a preset the options are the user's, checked by the interface.
        let own =
            resolve_in("[interface_options]\nprotocol_retry_limit = 2\n", serde_json::Value::Null, vigil).unwrap();
        assert_eq!(
            (own.interface_options["protocol_retry_limit"].clone(), own.interface_options["coord_mode"].clone()),
            (2.into(), "pixel".into())
        );
        let e = format!(
            "{:#}",
            resolve_in("[interface_options]\ncoord_mode = \"inches\"\n", serde_json::Value::Null, vigil).unwrap_err()
        );
        assert!(e.contains("the vigil interface has no coord_mode \"inches\""), "{e}");
        let e = format!(
            "{:#}",
            resolve("[interface_options]\ncoord_mode = \"pixel\"\n", serde_json::Value::Null).unwrap_err()
        );
        assert!(e.contains("the calls interface takes no option \"coord_mode\""), "{e}");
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
