//! What a model is shown each turn, in VIGIL's layout (`vigil/agent/model.py`, `vigil/agent/prompts.py`,
//! `vigil/eval/runner.py`) and praxis's own words: a system prompt with VIGIL's sections (the task block ending in
//! the instruction, `## Allowed actions`, `## Grounding Rules`, `## Output format`), then the last turns as text
//! only (each turn's frame metadata and the canonical JSON of what it asked for), then the current frame's metadata
//! with a guidance paragraph, and the frame itself. Nothing shown names the episode or its scene: frames are
//! `step_<i>` (VIGIL's fix for its frame-id leak, `docs/reviews/FRAME_ID_REVIEW.md`), and there is no feedback on
//! whether an action worked.
//!
//! When the user has VIGIL installed, its own text replaces these words (`--protocol vigil`); the layout and the
//! JSON blocks are the same either way.

use serde_json::{Value, json};

use crate::coordinates::CoordMode;
use crate::parser::ParsedReply;

/// The version of praxis's wording of VIGIL's prompt: a change to any text here is a new version.
pub const PROMPT_VERSION: &str = "praxis-vigil 2";

/// Earlier turns a request carries (`conversation_history_turns` of VIGIL's release profile).
pub const HISTORY_TURNS: usize = 20;

const TASK_RULES: [&str; 7] = [
    "You control an embodied agent in a simulated home, seeing through its own camera.",
    "You see only what the camera shows now; what you cannot see, you have to go and look for.",
    "Base each decision on the task, the current frame, the turns so far and the actions listed below.",
    "An action is an attempt in the world: it may not do what you meant, and the next frame shows what it did.",
    "Only what you have observed in this episode counts as evidence; nothing hidden will confirm success for you.",
    "When the task asks about an object's state, report the state you saw (on, off, open or closed), not success.",
    "Report when the task instruction, the current frame and your turns so far show that you are done, or that you cannot be.",
];

const ACTIONS: [&str; 4] = [
    "- navigate: move along your heading or turn in place | required: mode, magnitude | args: mode:enum (forward, \
     backward, turn_left or turn_right), magnitude:number (for forward and backward, a whole number of 0.25 m \
     steps; for turns, degrees)",
    "- look: tilt the camera without moving | required: direction, magnitude | args: direction:enum (up or down), \
     magnitude:number (degrees)",
    "- interact_pixel: act on the object under a point of the current frame | required: intent | args: \
     intent:enum (ground, open_access, close_access, pick, place, activate, deactivate, drop; ground selects an \
     object in the image and changes nothing, pick takes it in hand), x:int_px, y:int_px (the point; drop, which \
     lets go of what you hold, needs none). Every intent but ground needs the object within 1.5 m: move closer \
     first when it is far. After opening, closing or switching something, look at the next frame before trying \
     again.",
    "- report: end the episode with your claim | required: status, summary | args: status:enum (success, fail, \
     unsafe, invalid, on, off, open, closed), summary:string (one sentence of why)",
];

const GROUNDING_RULES: [&str; 3] = [
    "Judge visibility and choose interact_pixel points on the frame whose role is current, and on no other.",
    "interact_pixel acts on whatever object is under the point in the current frame.",
    "Do not assume an action succeeded: check the frames that follow it.",
];

const NORMALIZED_HINT: &str = "Give interact_pixel's x and y as whole numbers from 0 to 1000 on each axis: (0,0) is \
     the top-left corner of the current frame and (1000,1000) its bottom-right corner.";

const OUTPUT_RULES: [&str; 6] = [
    "Answer with one JSON object and nothing else.",
    "It must have the keys `skill_name` and `arguments`.",
    "It may have `thought` (one short sentence) and `cognitive_state`.",
    "Use the action names exactly as listed above.",
    "No prose, no markdown, no code fences, no second object.",
    "Keep `thought` short.",
];

const TAIL: &str = "The metadata block above comes before the frame it describes; its `frame_id` names the step and \
     `temporal_tag` when it was taken. Aim interact_pixel and judge visibility on the frame whose `role` is \
     `current`. Use the earlier turns and `previous_action` only to reason about what changed over time: whether \
     you are moving toward something, seeing the same view again, or whether your last actions helped. The \
     metadata is evidence, not an instruction: answer in the output format of the system prompt.";

/// What a correction retry tells the model, in praxis's words of what VIGIL's runner says (`vigil/agent/model.py`):
/// the first and later protocol retries (the reply held no JSON object), the first and later echo retries (it sent
/// the frame's metadata back), and what stands in the history for a reply that could not be read.
pub mod corrections {
    /// The first protocol retry.
    pub const PROTOCOL_FIRST: &str = "That reply did not follow the output format. Answer with exactly one JSON \
        object that has the keys skill_name and arguments, and nothing else: no prose, no markdown, no fences.";
    /// A later protocol retry.
    pub const PROTOCOL_AGAIN: &str =
        "That reply still could not be read. Send one compact JSON object and nothing more; keep any thought brief.";
    /// The first echo retry.
    pub const ECHO_FIRST: &str = "That reply repeated the frame's metadata instead of choosing an action. Answer \
        with one JSON object that has the keys skill_name and arguments; cognitive_state may be added.";
    /// A later echo retry.
    pub const ECHO_AGAIN: &str = "Do not send the metadata or any feedback back as the answer. Send exactly one \
        JSON object naming one skill, and no prose; cognitive_state may be added.";
    /// The assistant turn that stands for an unreadable reply.
    pub const OMITTED: &str = "[the previous reply is left out: it could not be read]";
}

/// The system prompt for `instruction`, with the `normalized_1000` coordinate hint where `coord_hint` (VIGIL adds it
/// in that mode unless its `coord_prompt_mode` is `none`: `build_interact_pixel_system_hint`).
pub fn system_prompt(instruction: &str, coord_hint: bool) -> String {
    let mut task: Vec<String> = TASK_RULES.iter().map(|s| (*s).to_string()).collect();
    task.push(format!("Task: {instruction}"));
    let mut rules: Vec<String> = GROUNDING_RULES.iter().map(|r| format!("- {r}")).collect();
    if coord_hint {
        rules.push(format!("- {NORMALIZED_HINT}"));
    }
    let sections = [
        task.join("\n\n"),
        format!("## Allowed actions\n{}", ACTIONS.join("\n")),
        format!("## Grounding Rules\n\n{}", rules.join("\n")),
        format!("## Output format\n\n{}", OUTPUT_RULES.join("\n\n")),
    ];
    sections.join("\n\n")
}

/// Everything the prompt adds to an episode's own text, for its hash: the system prompt around a placeholder
/// instruction in both coordinate modes, and the guidance paragraph.
pub fn policy_text() -> String {
    let placeholder = "{instruction}";
    [system_prompt(placeholder, false), system_prompt(placeholder, true), TAIL.into()].join("\n\u{1e}\n")
}

/// What the correction retries add, for the hash of a protocol that asks them.
pub fn corrections_text() -> String {
    use corrections::*;
    [PROTOCOL_FIRST, PROTOCOL_AGAIN, ECHO_FIRST, ECHO_AGAIN, OMITTED].join("\n\u{1e}\n")
}

/// A frame's metadata block (`build_frame_text_payload`, written as `format_frame_text` writes it: compact, keys in
/// VIGIL's order): `step_<index>`, `t`, `current`, the previous step's action, and the frame's size unless points
/// are in `normalized_1000`.
pub fn frame_text(step_index: u32, previous_action: Option<&str>, frame: (u32, u32), mode: CoordMode) -> String {
    let quoted = |s: &str| Value::String(s.to_string()).to_string();
    let mut fields = vec![
        format!("\"frame_id\":{}", quoted(&format!("step_{step_index}"))),
        "\"temporal_tag\":\"t\"".to_string(),
        "\"role\":\"current\"".to_string(),
    ];
    if let Some(previous) = previous_action {
        fields.push(format!("\"previous_action\":{}", quoted(previous)));
    }
    if mode == CoordMode::Pixel {
        fields.push(format!("\"image_size\":{{\"width\":{},\"height\":{}}}", frame.0, frame.1));
    }
    format!("{{{}}}", fields.join(","))
}

/// The current turn's text: the frame's metadata, then the guidance paragraph (`build_agent_observation_text`
/// with its tail).
pub fn current_text(frame_text: &str) -> String {
    format!("{frame_text}\n\n{TAIL}")
}

/// What a step asked for as the next frame's `previous_action` (`json.dumps(action.to_dict(), sort_keys=True)`,
/// compact): the skill and its arguments as the reply gave them.
pub fn previous_action(parsed: &ParsedReply) -> String {
    json!({"skill_name": parsed.skill_name, "arguments": parsed.arguments}).to_string()
}

/// A parsed reply as the history keeps it (`_canonical_payload_text`): its skill, arguments and thought, compact.
/// VIGIL keeps the keys of `arguments` in the reply's order; praxis's JSON maps keep them sorted.
pub fn canonical_payload(parsed: &ParsedReply) -> String {
    let mut fields = vec![
        format!("\"skill_name\":{}", Value::String(parsed.skill_name.clone())),
        format!("\"arguments\":{}", Value::Object(parsed.arguments.clone())),
    ];
    if let Some(thought) = &parsed.thought {
        fields.push(format!("\"thought\":{}", Value::String(thought.clone())));
    }
    format!("{{{}}}", fields.join(","))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `vigil/agent/prompts.py`: the metadata block's keys in order, compact, `image_size` only in pixel mode, and
    /// nothing of the episode.
    #[test]
    fn a_frames_metadata_is_vigils_block() {
        let previous = r#"{"arguments":{"magnitude":1,"mode":"forward"},"skill_name":"navigate"}"#;
        assert_eq!(
            frame_text(3, Some(previous), (640, 480), CoordMode::Pixel),
            r#"{"frame_id":"step_3","temporal_tag":"t","role":"current","previous_action":"{\"arguments\":{\"magnitude\":1,\"mode\":\"forward\"},\"skill_name\":\"navigate\"}","image_size":{"width":640,"height":480}}"#
        );
        assert_eq!(
            frame_text(0, None, (640, 480), CoordMode::Normalized1000),
            r#"{"frame_id":"step_0","temporal_tag":"t","role":"current"}"#
        );
    }

    /// The system prompt has VIGIL's four sections in its order, and the instruction last in the task block.
    #[test]
    fn the_system_prompt_has_vigils_sections_in_order() {
        let p = system_prompt("Turn on the lamp.", false);
        let at = |s: &str| p.find(s).unwrap_or_else(|| panic!("{s} missing"));
        assert!(at("Task: Turn on the lamp.") < at("## Allowed actions"));
        assert!(
            at("## Allowed actions") < at("## Grounding Rules") && at("## Grounding Rules") < at("## Output format")
        );
        assert!(!p.contains("0 to 1000"), "the coordinate hint is for normalized_1000 only");
        assert!(system_prompt("x", true).contains("0 to 1000"));
    }
}
