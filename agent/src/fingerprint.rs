//! A run's fingerprint: what decides whether two runs' numbers can be compared (the protocol, the prompt, what the
//! model sees and how it decodes, the server's dialect), derived from its manifest, so that `praxis compare` can
//! name every difference before its table and `praxis summary` can head its table with it.

use std::collections::BTreeMap;

use crate::actor::ActorManifest;
use crate::eb_protocol::Protocol;
use crate::prompt::ObservationMode;
use crate::run_dir::RunManifest;

/// The fingerprint, by key, sorted.
pub type Fingerprint = BTreeMap<&'static str, String>;

/// `manifest`'s fingerprint. Keys: `actor`, `env`, `resolution`, and for a model `protocol`, `prompt`, `image`,
/// `examples`, `history`, `guided_decoding`, `server_profile`, `temperature`, `max_tokens`, `top_p`, `top_k`,
/// `thinking`.
pub fn fingerprint(manifest: &RunManifest) -> Fingerprint {
    let mut out = Fingerprint::new();
    out.insert("env", manifest.env.clone());
    let resolution = manifest.config.pointer("/env_args").and_then(|a| a.as_str()).and_then(|text| {
        serde_json::from_str::<serde_json::Value>(text).ok()?.get("resolution").map(|r| r.to_string())
    });
    out.insert("resolution", resolution.unwrap_or_else(|| "the backend's own".into()));
    let ActorManifest::Model { model, profile, prompt_version, prompt_sha256, settings, .. } = &manifest.actor else {
        out.insert("actor", format!("policy {}", manifest.actor.name()));
        return out;
    };
    out.insert("actor", format!("model {model}"));
    out.insert("server_profile", profile.clone());
    out.insert("prompt", format!("{prompt_version} {}", prompt_sha256.get(..12).unwrap_or(prompt_sha256)));
    let s = &settings.sampling;
    out.insert("temperature", s.temperature.to_string());
    out.insert("max_tokens", s.max_tokens.to_string());
    out.insert("top_p", s.top_p.map_or("not sent".into(), |p| p.to_string()));
    out.insert("top_k", s.top_k.map_or("not sent".into(), |k| k.to_string()));
    out.insert("thinking", s.enable_thinking.map_or("not sent".into(), |t| t.to_string()));
    let image = match settings.prompt.observation {
        ObservationMode::Text => "none (text)".to_string(),
        _ => praxis_envs::variant_name::variant_name(&settings.prompt.image_format).to_string(),
    };
    match &settings.protocol {
        Protocol::Praxis => {
            out.insert("protocol", "praxis".into());
            out.insert("image", image);
            out.insert("examples", "praxis's".into());
            out.insert("history", format!("{} earlier frames", settings.prompt.history_frames));
            let guided = if settings.response_schema {
                "json_schema (one call)"
            } else if settings.plan_schema {
                "json_schema (a plan, for skill episodes)"
            } else if settings.tools {
                "tools"
            } else {
                "none"
            };
            out.insert("guided_decoding", guided.into());
        }
        Protocol::Embodiedbench(record) => {
            let o = &record.options;
            let client = o.client.map_or("?", |c| c.as_str());
            out.insert("protocol", format!("embodiedbench ({client} client)"));
            out.insert("image", if o.language_only { "none (language only)".into() } else { image });
            out.insert("examples", format!("{} shots", o.n_shots));
            out.insert("history", format!("chat_history {}, env_feedback {}", o.chat_history, o.env_feedback));
            let schema = o.client.is_some_and(|c| c.sends_schema());
            out.insert("guided_decoding", if schema { "json_schema embodied_planning" } else { "none" }.into());
        }
    }
    out
}

/// One line per key whose value differs between `a` and `b` (a key only one has included).
pub fn differences(a: &Fingerprint, b: &Fingerprint) -> Vec<String> {
    let keys: std::collections::BTreeSet<&&str> = a.keys().chain(b.keys()).collect();
    keys.into_iter()
        .filter(|k| a.get(**k) != b.get(**k))
        .map(|k| {
            let side = |f: &Fingerprint| f.get(*k).cloned().unwrap_or_else(|| "(none)".into());
            format!("{k}: {} (run 1) vs {} (run 2)", side(a), side(b))
        })
        .collect()
}

/// The fingerprint on one line, `key value` joined by ` · `.
pub fn one_line(f: &Fingerprint) -> String {
    f.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(" · ")
}
