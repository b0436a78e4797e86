//! The prompt of the skill interface: one user message with the frame, the skill rules, the episode's numbered
//! skill list, worked examples written for the house world (kept with it, `praxis_house::skill_examples`), the task and the history of executed skills with their
//! feedback (EmbodiedBench's layout: no system message, no chat history). Its template is
//! `agent/prompts/skills.txt`, versioned apart from the function-call prompt, and [`skill_prompt_sha256`] covers
//! everything the builder adds. [`plan_schema`] is the reply's JSON schema for servers that take
//! `response_format`.

use praxis_envs::observation::hex;
use praxis_house::skill_examples::{SKILL_EXAMPLES, SkillExample};
use praxis_house::skills::{SkillSet, skill_names};
use serde_json::{Value, json};
use sha2::{Digest, Sha256};

use crate::client::{ChatMessage, Part};

/// The skill prompt's version: bump when the template changes meaning. (v2: the skill rules are the skill set's;
/// an EB-ALFRED-like episode's prompt is v1's, word for word.)
pub const SKILL_PROMPT_VERSION: &str = "skills-v3";
const TEMPLATE: &str = include_str!("../prompts/skills.txt");
/// How the skills of each set work, as the prompt tells it.
const RULES_ALFRED: &str = include_str!("../prompts/skill_rules_alfred.txt");
const RULES_REARRANGE: &str = include_str!("../prompts/skill_rules_rearrange.txt");
const HISTORY_HEADING: &str = "Skills run so far (with what happened):\n";
const NO_HISTORY: &str = "No skill has run yet.";

/// One skill already run, as the history shows it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SkillTurn {
    /// The skill's id in the list.
    pub action_id: usize,
    /// Its name.
    pub name: String,
    /// The feedback it returned.
    pub feedback: String,
}

/// SHA-256 over the template, the fragments and the examples (each followed by a zero byte).
pub fn skill_prompt_sha256() -> String {
    let mut h = Sha256::new();
    for part in [TEMPLATE, RULES_ALFRED, RULES_REARRANGE, HISTORY_HEADING, NO_HISTORY] {
        h.update(part.as_bytes());
        h.update([0u8]);
    }
    for SkillExample { task, visual, reasoning, skills: names } in SKILL_EXAMPLES {
        for part in [task, visual, reasoning] {
            h.update(part.as_bytes());
            h.update([0u8]);
        }
        for n in *names {
            h.update(n.as_bytes());
            h.update([0u8]);
        }
    }
    hex(&h.finalize())
}

/// The worked examples with their ids in `skills`, the episode's list. An example naming a skill the list does
/// not have (another harness's list, or the other skill set's) is left out, so that no example shows an id that
/// means something else; names match without regard to case (EB-ALFRED writes `find a Apple`), a receptacle
/// named "the counter in the kitchen" stands for the list's first numbered one ("the counter 2 in the kitchen")
/// when the house has several, and the list's own spelling is shown.
fn examples(skills: &[String]) -> String {
    let id_of = |n: &str| {
        skills.iter().position(|s| s.eq_ignore_ascii_case(n)).or_else(|| {
            let (head, room) = n.split_once(" in the ")?;
            skills.iter().position(|s| {
                s.strip_suffix(&format!(" in the {room}"))
                    .and_then(|rest| rest.strip_prefix(head)?.strip_prefix(' '))
                    .is_some_and(|k| k.parse::<u32>().is_ok())
            })
        })
    };
    let shown: Vec<String> = SKILL_EXAMPLES
        .iter()
        .filter_map(|SkillExample { task, visual, reasoning, skills: names }| {
            let ids: Vec<usize> = names.iter().map(|n| id_of(n)).collect::<Option<_>>()?;
            let plan: Vec<String> =
                ids.iter().map(|&id| json!({"action_id": id, "action_name": skills[id]}).to_string()).collect();
            let words: Vec<&str> = ids.iter().map(|&id| skills[id].as_str()).collect();
            // Written key by key: the order a reader expects (a JSON map would sort them).
            let reply = format!(
                "{{\"visual_state_description\": {}, \"reasoning_and_reflection\": {}, \"language_plan\": {}, \
                 \"executable_plan\": [{}]}}",
                Value::from(*visual),
                Value::from(*reasoning),
                Value::from(words.join(", then ")),
                plan.join(", ")
            );
            Some(format!("Task: {task}\nReply: {reply}"))
        })
        .collect();
    if shown.is_empty() {
        return "(none fits this episode's skill list)".to_string();
    }
    shown.join("\n\n")
}

/// The turn's text: the template filled with the set's rules, the list, the examples, the task, the budget and the
/// history.
pub fn skill_turn_text(
    set: SkillSet,
    skills: &[String],
    instruction: &str,
    history: &[SkillTurn],
    max_steps: u32,
) -> String {
    let list: Vec<String> = skills.iter().enumerate().map(|(i, s)| format!("{i}: {s}")).collect();
    let history_text = if history.is_empty() {
        NO_HISTORY.to_string()
    } else {
        let lines: Vec<String> = history
            .iter()
            .enumerate()
            .map(|(i, t)| format!("{}. [{}] {} -> {}", i + 1, t.action_id, t.name, t.feedback))
            .collect();
        format!("{HISTORY_HEADING}{}", lines.join("\n"))
    };
    let steps_left = max_steps.saturating_sub(history.len() as u32);
    let rules = match set {
        SkillSet::Alfred => RULES_ALFRED,
        SkillSet::Rearrange => RULES_REARRANGE,
    };
    let vars = [
        ("skill_rules", rules.to_string()),
        ("skills", list.join("\n")),
        ("examples", examples(skills)),
        ("instruction", instruction.to_string()),
        ("history", history_text),
        ("max_steps", max_steps.to_string()),
        ("steps_left", steps_left.to_string()),
    ];
    let mut out = TEMPLATE.to_string();
    for (k, v) in vars {
        out = out.replace(&format!("{{{{{k}}}}}"), &v);
    }
    out
}

/// The one user message: the frames (oldest first, the current one last; none for text only), then the text.
pub fn skill_messages(images: Vec<std::sync::Arc<String>>, text: String) -> Vec<ChatMessage> {
    let mut parts: Vec<Part> = images.into_iter().map(Part::ImageUrl).collect();
    parts.push(Part::Text(text));
    vec![ChatMessage { role: "user", parts }]
}

/// The reply's JSON schema over a list of `skill_count` skills, for `response_format`: ids bounded by the list,
/// at most 20 steps, text fields bounded so that constrained decoding ends.
pub fn plan_schema(skill_count: usize) -> Value {
    let text = json!({"type": "string", "maxLength": 600});
    json!({
        "type": "object",
        "properties": {
            "visual_state_description": text,
            "reasoning_and_reflection": text,
            "language_plan": text,
            "executable_plan": {"type": "array", "maxItems": 20, "items": {
                "type": "object",
                "properties": {
                    "action_id": {"type": "integer", "minimum": 0, "maximum": skill_count.saturating_sub(1)},
                    "action_name": {"type": "string", "maxLength": 80}
                },
                "required": ["action_id", "action_name"],
                "additionalProperties": false
            }}
        },
        "required": ["visual_state_description", "reasoning_and_reflection", "language_plan", "executable_plan"],
        "additionalProperties": false
    })
}

/// [`plan_schema`] as the `response_format` a request sends (strict JSON schema), made once per list length.
pub fn plan_format(skill_count: usize) -> std::sync::Arc<Value> {
    std::sync::Arc::new(json!({
        "type": "json_schema",
        "json_schema": {"name": "praxis_plan", "strict": true, "schema": plan_schema(skill_count)}
    }))
}

/// An upper estimate of one skill request's context, tokens: the last turn's text (every skill of the budget in the
/// history, each with the longest name and a long failure), 3 bytes a token as the function-call estimate counts,
/// plus the plan schema and `max_tokens`. Images are not counted.
pub fn skill_tokens_estimate(episode: &praxis_episodes::Episode, max_tokens: u32) -> u64 {
    // An external episode's list is its env's, unknown before the reset: EB-ALFRED's reach 298 skills.
    let names = if episode.external.is_some() {
        vec!["find a Something_10".to_string(); 300]
    } else {
        skill_names(&episode.scene, episode.skill_set)
    };
    let longest = names.iter().max_by_key(|n| n.len()).cloned().unwrap_or_default();
    let turn = SkillTurn {
        action_id: names.len(),
        name: longest,
        feedback: format!("The last skill failed: {}.", "x".repeat(100)),
    };
    let history = vec![turn; episode.max_steps as usize];
    let text = skill_turn_text(episode.skill_set, &names, &episode.instruction, &history, episode.max_steps);
    let schema = plan_schema(names.len()).to_string();
    (text.len() + schema.len()).div_ceil(3) as u64 + u64::from(max_tokens)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::message::AssistantMessage;
    use crate::parse::{ParseRules, parse_plan};
    use praxis_house::skills::{Skill, fixed_skills};

    fn skills() -> Vec<String> {
        fixed_skills().iter().map(Skill::to_string).collect()
    }

    #[test]
    fn the_turn_lists_every_skill_by_id_and_the_history_with_its_feedback() {
        let history =
            [SkillTurn { action_id: 3, name: "find a box".into(), feedback: "The last skill worked.".into() }];
        let text = skill_turn_text(SkillSet::Alfred, &skills(), "Open the fridge.", &history, 30);
        assert!(
            text.contains("0: find a apple\n")
                && text.contains(&format!("{}: {}", skills().len() - 1, skills().last().unwrap()))
        );
        assert!(
            text.contains("Task: Open the fridge.") && text.contains("1. [3] find a box -> The last skill worked.")
        );
        assert!(text.contains("You have 29 of 30 skill steps left.") && !text.contains("{{"), "{text}");
        assert!(text.contains("\"drop the object in hand\" lets go") && !text.contains("always fails"), "{text}");
    }

    #[test]
    fn every_worked_example_is_a_plan_the_parser_reads_with_the_ids_of_its_names() {
        let skills = skills();
        let examples = examples(&skills);
        let replies: Vec<&str> = examples.lines().filter_map(|l| l.strip_prefix("Reply: ")).collect();
        let alfred: Vec<_> =
            SKILL_EXAMPLES.iter().filter(|e| !e.skills.iter().any(|n| n.starts_with("place at"))).collect();
        assert_eq!(replies.len(), alfred.len(), "the rearrangement examples are not shown with this list");
        for (reply, SkillExample { skills: names, .. }) in replies.iter().zip(alfred) {
            let plan = parse_plan(&AssistantMessage::text(reply), &skills, ParseRules { strict: true }).unwrap();
            let got: Vec<&str> = plan.steps.iter().map(|s| skills[s.action_id].as_str()).collect();
            assert_eq!(got, *names, "every example names skills of the fixed list");
            assert!(plan.name_mismatches.is_empty());
        }
    }

    #[test]
    fn examples_keep_to_the_list_they_are_shown_with() {
        // Another harness's list, in its own spelling: only the example whose skills it has all of is shown,
        // with this list's ids and names.
        let list: Vec<String> = ["find a Fridge", "find a Television", "open the Fridge", "turn on the Television"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let shown = examples(&list);
        let has_all = |names: &[&str]| names.iter().all(|n| list.iter().any(|l| l.eq_ignore_ascii_case(n)));
        let expected = SKILL_EXAMPLES.iter().filter(|e| has_all(e.skills)).count();
        assert_eq!(expected, 1, "the television example fits, the apple one does not");
        assert_eq!(shown.lines().filter(|l| l.starts_with("Reply: ")).count(), expected, "{shown}");
        assert!(shown.contains(r#"{"action_id":3,"action_name":"turn on the Television"}"#), "{shown}");
        for reply in shown.lines().filter_map(|l| l.strip_prefix("Reply: ")) {
            let plan = parse_plan(&AssistantMessage::text(reply), &list, ParseRules { strict: true }).unwrap();
            assert!(plan.name_mismatches.is_empty(), "{reply}");
        }
        assert_eq!(examples(&[]), "(none fits this episode's skill list)");
        // A rearrangement list: a kitchen with two counters and one fridge.
        let list: Vec<String> = [
            "navigate to the counter 1 in the kitchen",
            "navigate to the counter 2 in the kitchen",
            "navigate to the fridge in the kitchen",
            "pick up the apple",
            "place at the fridge in the kitchen",
            "open the fridge in the kitchen",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let shown = examples(&list);
        assert_eq!(shown.lines().filter(|l| l.starts_with("Reply: ")).count(), 1, "{shown}");
        assert!(
            shown.contains(r#"{"action_id":0,"action_name":"navigate to the counter 1 in the kitchen"}"#),
            "{shown}"
        );
        assert!(!shown.contains("navigate to the counter in the kitchen"), "the list's own names: {shown}");
    }

    #[test]
    fn the_schema_bounds_ids_by_the_list() {
        let schema = plan_schema(59);
        assert_eq!(schema["properties"]["executable_plan"]["items"]["properties"]["action_id"]["maximum"], 58);
        assert_eq!(skill_prompt_sha256().len(), 64);
    }
}
