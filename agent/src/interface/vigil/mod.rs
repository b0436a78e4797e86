//! VIGIL's own interface: its four skills read from one JSON object a turn, its prompt layout, its judge after
//! every step and its settlement and Score at the end. The rules are praxis-vigil's (each from the VIGIL file it
//! names); this module is where they meet praxis's loop:
//! - `turns.rs` builds each request in VIGIL's layout (system prompt; the last 20 turns as text; the current
//!   frame's metadata, its guidance paragraph and the frame, PNG; no tools, JSON mode) and reads the reply with
//!   VIGIL's parser and validation, so a reply that fails either is a protocol failure, with no simulator call;
//! - `unit_moves.rs` runs a move of any length on a world that caps one call's steps;
//! - `judge.rs` puts praxis-vigil's `Referee` behind the loop's [`EpisodeJudge`] seam: it judges each step, says
//!   when VIGIL's rules close the episode (the invalid-action limit), settles it (W, B, the Score, FR / NR / IL)
//!   for the row, and settles it again from its recorded judgements;
//! - `summary.rs` makes VIGIL's table, its summary JSON and its layout from the rows' settlements.
//!
//! Reaching the goal never ends the episode; a report does, and the step budget ends it as "no report".

mod judge;
mod summary;
mod turns;
mod unit_moves;

use std::sync::{Arc, LazyLock};

use praxis_envs::Env;
use praxis_episodes::Episode;
use praxis_episodes::record::RecordedStep;
use praxis_house::RandomPolicy;
use praxis_vigil::coordinates::CoordMode;
use praxis_vigil::prompt;
use sha2::{Digest, Sha256};

pub use judge::imported_row;
pub use summary::vigil_figures_table;
use turns::VigilTurns;
use unit_moves::UnitMoves;

use super::{
    ActionOutcome, BenchmarkSummary, EpisodeJudge, Interface, InterfaceKind, ModelTurns, Next, PolicyTurns, Preset,
    PromptId, Recorded, Settled, Tally,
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

/// JSON mode (`response_format: {"type": "json_object"}`), as VIGIL's client asks every turn.
pub(crate) static JSON_MODE: LazyLock<Arc<serde_json::Value>> =
    LazyLock::new(|| Arc::new(serde_json::json!({"type": "json_object"})));

impl Interface for Vigil {
    fn kind(&self) -> InterfaceKind {
        InterfaceKind::Vigil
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
        static SHA: LazyLock<String> =
            LazyLock::new(|| praxis_envs::observation::hex(&Sha256::digest(prompt::policy_text().as_bytes())));
        PromptId { version: prompt::PROMPT_VERSION, sha256: SHA.clone() }
    }

    fn context_tokens(&self, settings: &ModelSettings, episode: &Episode) -> u64 {
        // The system prompt, 20 earlier turns of metadata and a compact action each, the current metadata and
        // guidance, and the reply.
        let system = prompt::system_prompt(&episode.instruction, CoordMode::Pixel).len() as u64;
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
        })
    }

    fn preset(&self, name: &str) -> Option<Preset> {
        // Written out, not taken from the defaults: the preset stays what it names if a default moves.
        (name == "vigil").then(|| Preset {
            label: "vigil 2",
            pins: serde_json::json!({
                "labels": "off",
                "protocol": "praxis",
                "observation": "image",
                "image_format": "png",
                "max_consecutive_invalid": u32::MAX,
                "max_episode_tokens": null,
                "sampling": release_sampling(),
            }),
        })
    }

    fn preset_names(&self) -> &'static [&'static str] {
        &["vigil"]
    }

    fn rescore(&self, episode: &Episode, steps: &[RecordedStep]) -> Option<Result<Settled, String>> {
        Some(judge::rescore(episode, steps))
    }

    fn benchmark_summary(&self, rows: &[EpisodeResult]) -> Option<BenchmarkSummary> {
        summary::benchmark_summary(rows)
    }

    fn layout(&self, name: &str, rows: &[EpisodeResult], recorded: &Recorded<'_>) -> Option<Vec<(String, String)>> {
        (name == "vigil").then(|| summary::layout(rows, recorded))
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

    fn model_turns(&self, episode: &Episode, _: &Arc<ModelSettings>) -> Box<dyn ModelTurns> {
        Box::new(VigilTurns::new(&episode.instruction))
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
