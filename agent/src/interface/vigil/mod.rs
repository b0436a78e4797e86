//! VIGIL's own interface: its four skills read from one JSON object a turn, its prompt layout, its judge after
//! every step and its settlement and Score at the end. The rules are praxis-vigil's (each from the VIGIL file it
//! names); this module is where they meet praxis's loop:
//! - `turns.rs` builds each request in VIGIL's layout (system prompt; the last 20 turns as text; the current
//!   frame's metadata, its guidance paragraph and the frame, PNG; no tools, JSON mode) and reads the reply with
//!   VIGIL's parser and validation, so a reply that fails either is a protocol failure, with no simulator call;
//! - `options.rs` reads the interface's options (`[interface_options]`, as VIGIL's model config names them: the
//!   coordinate mode and hint, JSON mode, the correction retries), which `--preset vigil-paper` pins;
//! - `unit_moves.rs` runs a move of any length on a world that caps one call's steps;
//! - `judge.rs` puts praxis-vigil's `Referee` behind the loop's [`EpisodeJudge`] seam: it judges each step, says
//!   when VIGIL's rules close the episode (the invalid-action limit), settles it (W, B, the Score, FR / NR / IL)
//!   for the row, and settles it again from its recorded judgements;
//! - `summary.rs` makes VIGIL's table, its summary JSON and its layout from the rows' settlements.
//!
//! Reaching the goal never ends the episode; a report does, and the step budget ends it as "no report".

mod judge;
mod options;
mod summary;
mod turns;
mod unit_moves;

use std::sync::{Arc, LazyLock};

use praxis_envs::Env;
use praxis_episodes::Episode;
use praxis_episodes::record::RecordedStep;
use praxis_house::RandomPolicy;
use praxis_vigil::prompt;
use sha2::{Digest, Sha256};

pub use judge::imported_row;
pub use summary::vigil_figures_table;
use turns::VigilTurns;
use unit_moves::UnitMoves;

use super::{
    ActionOutcome, BenchmarkSummary, EpisodeJudge, FamilyTitle, Interface, Layout, LayoutError, ModelTurns, Next,
    OptionsError, PolicyTurns, Preset, PromptId, Settled, Tally,
};
use crate::client::Sampling;
use crate::model_settings::ModelSettings;
use crate::results::EpisodeResult;
use crate::score::Measures;

/// VIGIL's interface (see the module docs).
pub struct Vigil;

/// VIGIL's release decoding (`vigil/agent/backends/base.py`, `docs/reference/METRIC_ALIGNMENT.md`): temperature
/// 0.6, top-p 0.9, 4,096 tokens; no top-k and no thinking switch are sent.
pub fn release_sampling() -> Sampling {
    Sampling {
        temperature: 0.6,
        top_p: Some(0.9),
        top_k: None,
        max_tokens: 4_096,
        stop: Vec::new(),
        enable_thinking: None,
    }
}

/// VIGIL's historical paper profile for Qwen3.6 (`docs/reference/METRIC_ALIGNMENT.md`): temperature 0.2, top-p 0.9,
/// no top-k, 4,096 tokens, thinking on (its `chat_template_kwargs.enable_thinking`).
pub fn paper_sampling() -> Sampling {
    Sampling { temperature: 0.2, enable_thinking: Some(true), ..release_sampling() }
}

/// The release's options, each at VIGIL's release default.
static RELEASE_OPTIONS: LazyLock<serde_json::Value> = LazyLock::new(|| {
    serde_json::json!({"coord_mode": "pixel", "coord_prompt_mode": null, "supports_json_mode": true,
        "protocol_retry_limit": 0, "observation_echo_retry_limit": 0})
});

/// The paper profile's options: `normalized_1000` points without the coordinate hint, no JSON mode, one protocol
/// correction and two echo corrections a turn.
static PAPER_OPTIONS: LazyLock<serde_json::Value> = LazyLock::new(|| {
    serde_json::json!({"coord_mode": "normalized_1000", "coord_prompt_mode": "none", "supports_json_mode": false,
        "protocol_retry_limit": 1, "observation_echo_retry_limit": 2})
});

/// JSON mode (`response_format: {"type": "json_object"}`), as VIGIL's client asks every turn.
pub(crate) static JSON_MODE: LazyLock<Arc<serde_json::Value>> =
    LazyLock::new(|| Arc::new(serde_json::json!({"type": "json_object"})));

impl Interface for Vigil {
    fn name(&self) -> &'static str {
        "vigil"
    }

    fn families(&self) -> Vec<FamilyTitle> {
        praxis_episodes::generate::vigil_families()
            .into_iter()
            .map(|family| FamilyTitle { family, title: None })
            .collect()
    }

    fn env<'a>(&self, env: Box<dyn Env + 'a>, _: &Episode) -> Box<dyn Env + 'a> {
        Box::new(UnitMoves::new(env))
    }

    fn budget(&self, episode: &Episode) -> Tally {
        // The invalid-action limit is the judge's (combined with protocol failures, strictly over): no cap here.
        Tally::new(episode.max_steps, None)
    }

    fn charge_unusable(&self, tally: &mut Tally) {
        // Every turn uses a step, a protocol failure too.
        tally.steps += 1;
        tally.invalid += 1;
    }

    fn after_action(&self, outcome: ActionOutcome, _: &mut Tally) -> Next {
        if outcome.done { Next::End } else { Next::Continue }
    }

    fn unusable_is_step(&self) -> bool {
        true
    }

    fn measures(&self) -> Measures {
        Measures::WorldAndReport
    }

    fn prompt_id(&self) -> PromptId {
        static SHA: LazyLock<String> = LazyLock::new(|| {
            let text = format!("{}\n\u{1e}\n{}", prompt::policy_text(), prompt::corrections_text());
            praxis_envs::observation::hex(&Sha256::digest(text.as_bytes()))
        });
        PromptId { version: prompt::PROMPT_VERSION, sha256: SHA.clone() }
    }

    fn context_tokens(&self, settings: &ModelSettings, episode: &Episode) -> u64 {
        // The system prompt, 20 earlier turns of metadata and a compact action each, the current metadata and
        // guidance, and the reply.
        let system = prompt::system_prompt(&episode.instruction, true).len() as u64;
        let turn = 260;
        let history = turn * prompt::HISTORY_TURNS.min(episode.max_steps as usize) as u64;
        (system + history + 2 * turn).div_ceil(3) + u64::from(settings.sampling.max_tokens)
    }

    fn setting_defaults(&self) -> serde_json::Value {
        // VIGIL ends an episode by its budget and its invalid-action limit alone: the model actor's own guard
        // against a server that only sends garbage is off.
        serde_json::json!({
            "sampling": release_sampling(),
            "image_format": "png",
            "max_consecutive_invalid": u32::MAX,
            "interface_options": RELEASE_OPTIONS.clone(),
        })
    }

    fn preset(&self, name: &str) -> Option<Preset> {
        // Written out, not taken from the defaults: a preset stays what it names if a default moves. Both pin
        // every option of the interface, so neither takes one from the file.
        let (label, sampling, options) = match name {
            "vigil" => ("vigil 3", release_sampling(), RELEASE_OPTIONS.clone()),
            "vigil-paper" => ("vigil-paper 1", paper_sampling(), PAPER_OPTIONS.clone()),
            _ => return None,
        };
        Some(Preset {
            label,
            pins: serde_json::json!({
                "labels": "off",
                "observation": "image",
                "image_format": "png",
                "max_consecutive_invalid": u32::MAX,
                "max_episode_tokens": null,
                "sampling": sampling,
                "interface_options": options,
            }),
        })
    }

    fn preset_names(&self) -> &'static [&'static str] {
        &["vigil", "vigil-paper"]
    }

    fn rescore(&self, episode: &Episode, steps: &[RecordedStep]) -> Option<Result<Settled, super::Unsettled>> {
        Some(judge::rescore(episode, steps))
    }

    fn benchmark_summary(&self, rows: &[EpisodeResult]) -> Option<BenchmarkSummary> {
        summary::benchmark_summary(rows)
    }

    fn layout(&self, name: &str, dir: &std::path::Path, rows: &[EpisodeResult]) -> Option<Result<Layout, LayoutError>> {
        (name == "vigil").then(|| summary::layout(dir, rows))
    }

    fn layout_names(&self) -> &'static [&'static str] {
        &["vigil"]
    }

    fn action_schema(&self) -> Option<&'static serde_json::Value> {
        // VIGIL's registry, as its skill names and required arguments (`vigil/actions.py`).
        static SKILLS: LazyLock<serde_json::Value> = LazyLock::new(|| {
            serde_json::json!([
                {"name": "navigate", "required_arguments": ["mode", "magnitude"]},
                {"name": "look", "required_arguments": ["direction", "magnitude"]},
                {"name": "interact_pixel", "required_arguments": ["intent"], "optional_arguments": ["x", "y"]},
                {"name": "report", "required_arguments": ["status", "summary"]},
            ])
        });
        Some(&SKILLS)
    }

    fn model_turns(&self, episode: &Episode, settings: &Arc<ModelSettings>) -> Box<dyn ModelTurns> {
        // Checked when the run's settings were resolved; a table that no longer reads is the release's.
        let options = options::VigilOptions::of(&settings.interface_options).unwrap_or_default();
        let texts = settings.vigil.as_ref().map(|r| Arc::clone(&r.0));
        Box::new(VigilTurns::new(&episode.instruction, options, texts))
    }

    fn check_options(&self, options: &serde_json::Map<String, serde_json::Value>) -> Result<(), OptionsError> {
        options::VigilOptions::of(options).map(|_| ())
    }

    fn oracle(&self, episode: &Episode) -> Box<dyn PolicyTurns> {
        // VIGIL's oracle on praxis's scenes; an episode without VIGIL's facts has praxis's own.
        match praxis_episodes::generate::VigilOracle::new(episode) {
            Some(oracle) => Box::new(super::OneAction(Box::new(oracle))),
            None => Box::new(super::OneAction(Box::new(episode.oracle()))),
        }
    }

    fn random(&self, seed: u64) -> Box<dyn PolicyTurns> {
        Box::new(super::OneAction(Box::new(RandomPolicy::new(seed))))
    }

    fn judge(&self, episode: &Episode) -> Box<dyn EpisodeJudge> {
        Box::new(judge::judge_of(episode))
    }
}
