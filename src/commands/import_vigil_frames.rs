//! An imported VIGIL run's episodes as praxis recordings (`RUN/episodes/<id>.mcap`), where VIGIL saved their frames
//! (`frames/<id>/step_NNN.png`): each step's action (the pixel VIGIL executed, for a click), its raw reply, its
//! judgement and the frame the next turn was asked on, so `praxis replay` shows them and draws the clicks, and
//! `praxis replay --rrd` makes a Rerun recording of them. The frames are VIGIL's PNG bytes; their hashes are of those
//! bytes (AI2-THOR's world is not praxis's to re-simulate).

use std::path::Path;

use anyhow::{Context, Result};
use praxis_agent::results::EpisodeResult;
use praxis_episodes::record::{EpisodeHeader, ModelExchange, RecordedStep, RecordingSummary};
use praxis_episodes::{Episode, McapRecorder, RecordingSink};
use praxis_vigil::coordinates::CoordMode;
use praxis_vigil::trace::{Trace, TraceStep};
use serde_json::Value;

/// Writes the recording of each of `traces` whose first frame VIGIL saved; returns how many were written.
pub fn write_recordings(dir: &Path, out: &Path, traces: &[(&Trace, EpisodeResult)], pack: &str) -> Result<usize> {
    let mut written = 0;
    for (trace, row) in traces {
        let frames = dir.join("frames").join(&trace.episode_id);
        let Ok(first) = std::fs::read(frames.join("step_000.png")) else { continue };
        let episodes = out.join("episodes");
        std::fs::create_dir_all(&episodes).with_context(|| format!("creating {}", episodes.display()))?;
        let path = praxis_episodes::file_in(&episodes, &trace.episode_id, "mcap")
            .map_err(|why| anyhow::anyhow!("episode id {:?} cannot name a file: {why}", trace.episode_id))?;
        let fail = |e: praxis_episodes::record::RecordError| anyhow::anyhow!("{}: {e}", path.display());
        let mut sink = McapRecorder::create(&path).map_err(fail)?;
        let size = png_size(&first);
        sink.header(&header(trace, row, pack, &first, size), &first, "png").map_err(fail)?;
        let mut frame = first;
        for (i, step) in trace.steps.iter().enumerate() {
            // The frame after step i is the one turn i + 1 was asked on; after the last step VIGIL saves none.
            if let Ok(next) = std::fs::read(frames.join(format!("step_{:03}.png", i + 1))) {
                frame = next;
            }
            sink.step(&recorded(i as u32 + 1, step, size, &frame), &frame, "png").map_err(fail)?;
        }
        let summary =
            RecordingSummary { w: row.w, b: row.b, outcome: row.outcome.as_str().into(), spl_b: 0.0, error: None };
        sink.finish(&summary).map_err(fail)?;
        written += 1;
    }
    Ok(written)
}

/// A PNG's width and height, from its header.
fn png_size(png: &[u8]) -> Option<[u32; 2]> {
    let word = |at: usize| png.get(at..at + 4).map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]));
    (png.get(12..16) == Some(b"IHDR")).then(|| Some([word(16)?, word(20)?])).flatten()
}

fn header(trace: &Trace, row: &EpisodeResult, pack: &str, first: &[u8], size: Option<[u32; 2]>) -> EpisodeHeader {
    let m = &trace.metadata;
    let text = |k: &str| m.get(k).and_then(Value::as_str).map(str::to_string);
    let facts = |k: &str| m.get(k).cloned().unwrap_or(Value::Null);
    let instruction = text("instruction")
        .or_else(|| text("task_instruction"))
        .unwrap_or_else(|| format!("{} ({}), as VIGIL ran it", facts("task_family"), facts("functional_template")));
    let episode = Episode {
        id: trace.episode_id.clone(),
        family: row.family.clone(),
        instruction,
        feasible: true,
        goal: None,
        expected_report: praxis_envs::ExpectedReport { status: praxis_envs::ReportStatus::Success, answer: None },
        interface: praxis_episodes::import_vigil::VIGIL,
        skill_set: Default::default(),
        max_steps: trace.max_steps,
        max_invalid: None,
        oracle_steps: 0,
        tags: Vec::new(),
        scene: praxis_house::Scene::empty(),
        external: None,
        benchmark: Some(serde_json::json!({
            "task_family": facts("task_family"),
            "functional_template": facts("functional_template"),
            "difficulty": facts("difficulty"),
            "primary_capabilities": facts("primary_capabilities"),
            "target_group": facts("target_group"),
        })),
    };
    EpisodeHeader {
        pack: pack.to_string(),
        pack_sha256: String::new(),
        env: "vigil".into(),
        env_made_with: m.get("scene_id").map(|scene| serde_json::json!({"scene_id": scene})),
        seed: 0,
        frame_blake3: blake3::hash(first).to_hex().to_string(),
        predicates: Vec::new(),
        goal: None,
        agent: None,
        frame_size: size,
        episode,
    }
}

/// Step `n` of the trace as a recorded step: the action as praxis writes it (a click at the pixel VIGIL executed),
/// the raw reply, VIGIL's judgement, and the hash of the frame after it.
fn recorded(n: u32, step: &TraceStep, size: Option<[u32; 2]>, frame: &[u8]) -> RecordedStep {
    let env = step.metadata.get("env_result");
    let action = step.action.as_ref().and_then(|(skill, requested)| {
        // A click's executed arguments are in pixels whatever the run's coordinate mode was.
        let mut args = requested.clone();
        if let Some(Value::Object(executed)) = env.and_then(|e| e.get("executed_arguments")) {
            for key in ["x", "y"] {
                if let Some(v) = executed.get(key) {
                    args.insert(key.into(), v.clone());
                }
            }
        }
        let [w, h] = size?;
        let vigil = praxis_vigil::validate(skill, &args).ok()?;
        praxis_vigil::on_praxis::to_praxis(&vigil, CoordMode::Pixel, w, h).ok()
    });
    let raw = step.metadata.get("raw_response").and_then(Value::as_str).map(str::to_string);
    let reasoning =
        step.metadata.get("agent_turn").and_then(|t| t.get("reasoning")).and_then(Value::as_str).map(str::to_string);
    RecordedStep {
        step: n,
        action,
        valid: step.action_valid,
        reason: step.error_type.clone(),
        predicates: Vec::new(),
        goal: Some(step.judge_success),
        agent: None,
        frame_blake3: blake3::hash(frame).to_hex().to_string(),
        model: Some(ModelExchange {
            request_text: String::new(),
            images: 1,
            raw_reply: raw,
            reasoning,
            finish_reason: None,
            reply_error: None,
            tokens: None,
        }),
        skill: None,
        judged: step.metadata.get("judge_result").cloned(),
    }
}
