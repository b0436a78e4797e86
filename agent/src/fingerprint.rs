//! A run's fingerprint: what decides whether two runs' numbers can be compared (the protocol, the prompt, what the
//! model sees and how it decodes, the server's dialect), derived from its manifest, so that `praxis compare` can
//! name every difference before its table and `praxis summary` can head its table with it. The CLI adds
//! `server_version`, what the server says of itself, which no manifest field holds.

use std::collections::BTreeMap;

use crate::actor::ActorManifest;
use crate::eb_protocol::Protocol;
use crate::prompt::ObservationMode;
use crate::run_dir::RunManifest;

/// The fingerprint, by key, sorted.
pub type Fingerprint = BTreeMap<String, String>;

/// `manifest`'s fingerprint. Keys: `actor`, `env`, `resolution`, `labels` when off, and for a model `protocol`, `prompt`, `image`,
/// `examples`, `history`, `guided_decoding`, `server_profile`, `temperature`, `max_tokens`, `top_p`, `top_k`,
/// `thinking`.
pub fn fingerprint(manifest: &RunManifest) -> Fingerprint {
    let prompt_text = |version: &str, sha256: &str| format!("{version} {}", sha256.get(..12).unwrap_or(sha256));
    let mut out = Fingerprint::new();
    put(&mut out, "env", manifest.env.clone());
    let resolution = manifest.config.pointer("/env_args").and_then(|a| a.as_str()).and_then(|text| {
        serde_json::from_str::<serde_json::Value>(text).ok()?.get("resolution").map(|r| r.to_string())
    });
    put(&mut out, "resolution", resolution.unwrap_or_else(|| "the backend's own".into()));
    if manifest.config.pointer("/labels").and_then(|l| l.as_str()) == Some("off") {
        // Only when off, so runs from before the setting (all with labels) keep their fingerprints.
        put(&mut out, "labels", "off (objects told apart by sight alone)".into());
    }
    let (model, profile, prompt_version, prompt_sha256, settings) = match &manifest.actor {
        ActorManifest::Model { model, profile, prompt_version, prompt_sha256, settings, .. } => {
            (model, profile, prompt_version, prompt_sha256, settings)
        }
        ActorManifest::Served { protocol, prompt_version, prompt_sha256, .. } => {
            // The client's model and decoding are its own: praxis knows only what it showed it.
            put(&mut out, "actor", format!("served over {protocol}"));
            put(&mut out, "prompt", prompt_text(prompt_version, prompt_sha256));
            return out;
        }
        ActorManifest::Policy { .. } => {
            put(&mut out, "actor", format!("policy {}", manifest.actor.name()));
            return out;
        }
    };
    put(&mut out, "actor", format!("model {model}"));
    put(&mut out, "server_profile", profile.clone());
    put(&mut out, "prompt", prompt_text(prompt_version, prompt_sha256));
    let s = &settings.sampling;
    put(&mut out, "temperature", s.temperature.to_string());
    put(&mut out, "max_tokens", s.max_tokens.to_string());
    put(&mut out, "top_p", s.top_p.map_or("not sent".into(), |p| p.to_string()));
    put(&mut out, "top_k", s.top_k.map_or("not sent".into(), |k| k.to_string()));
    put(&mut out, "thinking", s.enable_thinking.map_or("not sent".into(), |t| t.to_string()));
    let image = match settings.prompt.observation {
        ObservationMode::Text => "none (text)".to_string(),
        _ => praxis_envs::variant_name::variant_name(&settings.prompt.image_format).to_string(),
    };
    match &settings.protocol {
        Protocol::Praxis => {
            put(&mut out, "protocol", "praxis".into());
            put(&mut out, "image", image);
            put(&mut out, "examples", "praxis's".into());
            let history = match settings.prompt.history {
                crate::prompt::HistoryLayout::Log => format!("{} earlier frames", settings.prompt.history_frames),
                crate::prompt::HistoryLayout::Chat => "one growing conversation (chat)".to_string(),
            };
            put(&mut out, "history", history);
            let guided = if settings.response_schema {
                "json_schema (one call)"
            } else if settings.plan_schema {
                "json_schema (a plan, for skill episodes)"
            } else if settings.tools {
                "tools"
            } else {
                "none"
            };
            put(&mut out, "guided_decoding", guided.into());
        }
        Protocol::Embodiedbench(record) => {
            let o = &record.options;
            let client = o.client.map_or("?", |c| c.as_str());
            put(&mut out, "protocol", format!("embodiedbench ({client} client)"));
            put(&mut out, "image", if o.language_only { "none (language only)".into() } else { image });
            put(&mut out, "examples", format!("{} shots", o.n_shots));
            put(&mut out, "history", format!("chat_history {}, env_feedback {}", o.chat_history, o.env_feedback));
            let schema = o.client.is_some_and(|c| c.sends_schema());
            put(&mut out, "guided_decoding", if schema { "json_schema embodied_planning" } else { "none" }.into());
        }
        Protocol::Vigil(record) => {
            put(&mut out, "protocol", format!("vigil ({} {})", record.policy_name, record.policy_version));
            put(&mut out, "prompt_policy_sha256", record.policy_sha256.clone());
            put(&mut out, "image", image);
        }
    }
    if !settings.interface_options.is_empty() {
        // The interface's own options change the experiment (VIGIL's coordinates and correction retries).
        let options = serde_json::Value::Object(settings.interface_options.clone());
        put(&mut out, "interface_options", options.to_string());
    }
    if settings.record_tokens {
        // The request asks for more (its token fields), so two runs that differ in it are told apart.
        put(&mut out, "token_capture", "token ids and logprobs asked for".into());
    }
    out
}

fn put(out: &mut Fingerprint, key: &str, value: String) {
    out.insert(key.to_string(), value);
}

/// One line per key whose value differs between `a` and `b` (a key only one has included).
pub fn differences(a: &Fingerprint, b: &Fingerprint) -> Vec<String> {
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    keys.into_iter()
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| {
            let side = |f: &Fingerprint| f.get(k).cloned().unwrap_or_else(|| "(none)".into());
            format!("{k}: {} (run 1) vs {} (run 2)", side(a), side(b))
        })
        .collect()
}

/// The fingerprint on one line, `key value` joined by ` · `.
pub fn one_line(f: &Fingerprint) -> String {
    f.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(" · ")
}
