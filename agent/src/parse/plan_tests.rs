//! Skill-plan replies: a table of valid and malformed replies, and properties over arbitrary text.

use proptest::prelude::*;

use super::{ParseRules, PlanErrorKind, PlanNormalisation as N, parse_plan};
use crate::message::{AssistantMessage, FunctionCall, ToolCall};

fn skills() -> Vec<String> {
    [
        "find a knife",
        "pick up the knife",
        "find a apple",
        "slice the apple",
        "put down the object in hand",
        "drop the object in hand",
        "open the microwave",
        "close the microwave",
        "turn on the microwave",
        "turn off the microwave",
        "find a cabinet",
        "find a cabinet_2",
    ]
    .map(String::from)
    .to_vec()
}

const PLAN: &str = r#"{"visual_state_description": "A counter with a knife.", "reasoning_and_reflection": "Get the knife first.", "language_plan": "Find the knife, pick it up.", "executable_plan": [{"action_id": 0, "action_name": "find a knife"}, {"action_id": 1, "action_name": "pick up the knife"}]}"#;

fn ids(reply: &str) -> Result<(Vec<usize>, Vec<N>), PlanErrorKind> {
    ids_of(&AssistantMessage::text(reply), false)
}

fn ids_of(message: &AssistantMessage, strict: bool) -> Result<(Vec<usize>, Vec<N>), PlanErrorKind> {
    parse_plan(message, &skills(), ParseRules { strict })
        .map(|p| (p.steps.iter().map(|s| s.action_id).collect(), p.normalised))
        .map_err(|e| e.kind)
}

fn tool(name: &str, arguments: serde_json::Value) -> AssistantMessage {
    AssistantMessage {
        tool_calls: vec![ToolCall { id: None, function: FunctionCall { name: name.into(), arguments } }],
        ..AssistantMessage::default()
    }
}

#[test]
fn table_of_valid_plan_replies() {
    let fenced = format!("Here is my plan.\n```json\n{PLAN}\n```\nDone.");
    let thought = format!("<think>The knife is on the counter; find it first.</think>\n{PLAN}");
    let half_thought = format!("I should look for the knife.</think>{PLAN}");
    let answer = format!("<answer>{PLAN}</answer>");
    let after_text = format!("My reply: {PLAN} That is all.");
    let two = format!("{{\"note\": 1}} then {PLAN}");
    let cases: Vec<(&str, String, Vec<usize>, Vec<N>)> = vec![
        ("bare", PLAN.into(), vec![0, 1], vec![]),
        ("fenced with text around", fenced, vec![0, 1], vec![]),
        ("after thinking", thought, vec![0, 1], vec![]),
        ("after a closing think tag only", half_thought, vec![0, 1], vec![]),
        ("inside answer", answer, vec![0, 1], vec![]),
        ("text before and after", after_text, vec![0, 1], vec![]),
        ("an unrelated object first", two, vec![0, 1], vec![]),
        ("empty plan ends the episode", r#"{"executable_plan": []}"#.into(), vec![], vec![]),
        ("ids only", r#"{"executable_plan": [{"action_id": 11}, {"action_id": 3}]}"#.into(), vec![11, 3], vec![]),
        (
            "last id",
            r#"{"executable_plan": [{"action_id": 11, "action_name": "find a cabinet_2"}]}"#.into(),
            vec![11],
            vec![],
        ),
        (
            "repeated skills",
            r#"{"executable_plan": [{"action_id": 2}, {"action_id": 2}, {"action_id": 2}]}"#.into(),
            vec![2, 2, 2],
            vec![],
        ),
        (
            "ids as strings",
            r#"{"executable_plan": [{"action_id": "6"}, {"action_id": " 8 "}]}"#.into(),
            vec![6, 8],
            vec![N::IdAsString],
        ),
        ("plan as a string", r#"{"executable_plan": "[{\"action_id\": 4}]"}"#.into(), vec![4], vec![N::PlanAsString]),
        (
            "a bare list",
            r#"[{"action_id": 0, "action_name": "find a knife"}, {"action_id": 1}]"#.into(),
            vec![0, 1],
            vec![N::BarePlanList],
        ),
        (
            "cut off at its end",
            r#"{"language_plan": "x", "executable_plan": [{"action_id": 5}, {"action_id": 4}"#.into(),
            vec![5, 4],
            vec![N::ClosedBrackets],
        ),
        (
            "extra keys kept out",
            r#"{"executable_plan": [{"action_id": 7, "reason": "close it", "confidence": 0.9}], "extra": true}"#.into(),
            vec![7],
            vec![],
        ),
        (
            "pretty-printed",
            "{\n  \"executable_plan\": [\n    {\n      \"action_id\": 9\n    }\n  ]\n}".into(),
            vec![9],
            vec![],
        ),
        ("unicode around", format!("Plan ✓ — {PLAN} ✓"), vec![0, 1], vec![]),
    ];
    let n = cases.len();
    for (what, reply, want, normalised) in cases {
        assert_eq!(ids(&reply), Ok((want, normalised)), "{what}: {reply}");
    }
    // As native tool calls: arguments as a JSON string or an object, any function name.
    let args: serde_json::Value = serde_json::from_str(PLAN).unwrap();
    assert_eq!(ids_of(&tool("execute_plan", args.clone()), false), Ok((vec![0, 1], vec![])));
    assert_eq!(ids_of(&tool("plan", args.to_string().into()), false), Ok((vec![0, 1], vec![])));
    let cut = args.to_string();
    assert_eq!(ids_of(&tool("plan", cut[..cut.len() - 1].into()), false), Ok((vec![0, 1], vec![N::ClosedBrackets])));
    assert!(n + 3 >= 21);
}

#[test]
fn the_descriptions_and_name_mismatches_are_kept() {
    let reply = r#"{"visual_state_description": "a knife", "reasoning_and_reflection": "r", "language_plan": "lp",
        "executable_plan": [{"action_id": 0, "action_name": "Find a Knife."}, {"action_id": 3, "action_name": "pick up the knife"}]}"#;
    let message = AssistantMessage { reasoning: Some("thought".into()), ..AssistantMessage::text(reply) };
    let plan = parse_plan(&message, &skills(), ParseRules::default()).unwrap();
    assert_eq!(plan.visual_state.as_deref(), Some("a knife"));
    assert_eq!((plan.reflection.as_deref(), plan.language_plan.as_deref()), (Some("r"), Some("lp")));
    assert_eq!(plan.thinking.as_deref(), Some("thought"));
    assert_eq!(plan.name_mismatches, vec![1], "case and a full stop aside, step 2's name is not skill 3's");
    assert_eq!(plan.steps[1].action_name.as_deref(), Some("pick up the knife"));
}

#[test]
fn table_of_malformed_plan_replies() {
    let bad_step = |index: usize, why: &str| PlanErrorKind::BadStep { index, why: why.into() };
    let many = format!("{{\"executable_plan\": [{}]}}", vec![r#"{"action_id": 0}"#; 65].join(","));
    let in_thinking = format!("<think>{PLAN}</think>I am done thinking.");
    let cases: Vec<(&str, &str, PlanErrorKind)> = vec![
        ("empty reply", "", PlanErrorKind::NoPlan),
        ("prose only", "I will find the knife and pick it up.", PlanErrorKind::NoPlan),
        ("a function call, not a plan", "navigate(forward, 2)", PlanErrorKind::NoPlan),
        ("JSON without a plan", r#"{"language_plan": "find the knife"}"#, PlanErrorKind::NoPlan),
        ("plan is an object", r#"{"executable_plan": {"action_id": 1}}"#, PlanErrorKind::NotAList),
        ("plan is a number", r#"{"executable_plan": 3}"#, PlanErrorKind::NotAList),
        ("plan is null", r#"{"executable_plan": null}"#, PlanErrorKind::NotAList),
        ("a step is a number", r#"{"executable_plan": [0, 1]}"#, bad_step(1, "the step is not an object")),
        (
            "a step without an id",
            r#"{"executable_plan": [{"action_id": 0}, {"action_name": "pick up the knife"}]}"#,
            bad_step(2, "it is missing"),
        ),
        ("a fractional id", r#"{"executable_plan": [{"action_id": 1.5}]}"#, bad_step(1, "1.5 is not an integer")),
        ("a word id", r#"{"executable_plan": [{"action_id": "one"}]}"#, bad_step(1, "\"one\" is not an integer")),
        (
            "a negative id",
            r#"{"executable_plan": [{"action_id": -1}]}"#,
            PlanErrorKind::UnknownActionId { index: 1, id: -1, last: 11 },
        ),
        (
            "an id past the list",
            r#"{"executable_plan": [{"action_id": 2}, {"action_id": 12}]}"#,
            PlanErrorKind::UnknownActionId { index: 2, id: 12, last: 11 },
        ),
        (
            "a huge id",
            r#"{"executable_plan": [{"action_id": 99999999999}]}"#,
            PlanErrorKind::UnknownActionId { index: 1, id: 99_999_999_999, last: 11 },
        ),
        ("too many steps", &many, PlanErrorKind::TooManySteps { count: 65 }),
        ("the plan only in thinking", &in_thinking, PlanErrorKind::NoPlan),
        (
            "cut off inside a string",
            r#"{"executable_plan": [{"action_id": 0, "action_name": "find a kn"#,
            PlanErrorKind::NoPlan,
        ),
    ];
    for (what, reply, want) in &cases {
        assert_eq!(ids(reply), Err(want.clone()), "{what}: {reply}");
    }
    assert!(cases.len() >= 17);
    let refused = parse_plan(&AssistantMessage::text("no plan"), &skills(), ParseRules::default()).unwrap_err();
    assert_eq!(refused.raw, "no plan", "the raw text goes to the trace");
}

#[test]
fn strict_rules_read_no_variant() {
    for reply in [
        r#"{"executable_plan": [{"action_id": "6"}]}"#,
        r#"{"executable_plan": "[{\"action_id\": 4}]"}"#,
        r#"[{"action_id": 0}]"#,
        r#"{"executable_plan": [{"action_id": 5}"#,
    ] {
        let strict = ids_of(&AssistantMessage::text(reply), true);
        assert!(strict.is_err(), "{reply}: {strict:?}");
        assert!(ids(reply).is_ok(), "{reply} is read without strict rules");
    }
}

proptest! {
    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        let _ = parse_plan(&AssistantMessage::text(&text), &skills(), ParseRules::default());
        let _ = parse_plan(&tool("plan", text.clone().into()), &skills(), ParseRules { strict: true });
    }

    #[test]
    fn json_shaped_text_never_panics(text in r#"[\[\]{}":,0-9a-z_ \\-]{0,300}"#) {
        let wrapped = format!("{{\"executable_plan\": {text}");
        let _ = parse_plan(&AssistantMessage::text(&wrapped), &skills(), ParseRules::default());
        let _ = parse_plan(&AssistantMessage::text(&text), &skills(), ParseRules::default());
    }

    #[test]
    fn every_valid_plan_is_read_back_in_every_shape(steps in proptest::collection::vec(0usize..12, 0..20), shape in 0usize..5) {
        let list: Vec<serde_json::Value> =
            steps.iter().map(|&i| serde_json::json!({"action_id": i, "action_name": skills()[i]})).collect();
        let object = serde_json::json!({"visual_state_description": "v", "reasoning_and_reflection": "r",
            "language_plan": "l", "executable_plan": list});
        let message = match shape {
            0 => AssistantMessage::text(&object.to_string()),
            1 => AssistantMessage::text(&format!("```json\n{object:#}\n```")),
            2 => AssistantMessage::text(&format!("<think>plan {{ it }}</think>\n{object}")),
            3 => tool("plan", object.to_string().into()),
            _ => tool("plan", object.clone()),
        };
        let plan = parse_plan(&message, &skills(), ParseRules { strict: true }).unwrap();
        prop_assert_eq!(plan.steps.iter().map(|s| s.action_id).collect::<Vec<_>>(), steps);
        prop_assert!(plan.name_mismatches.is_empty() && plan.normalised.is_empty());
    }
}
