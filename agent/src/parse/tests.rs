use praxis_envs::{Action, ActionLimits, Direction as D, ReportStatus as S, Verb as V};
use proptest::prelude::*;

use super::*;
use crate::message::{AssistantMessage, FunctionCall, ToolCall};

fn nav(d: D, steps: u32) -> Action {
    Action::Navigate { direction: d, steps }
}
fn px(v: V, x: f64, y: f64) -> Action {
    Action::InteractPixel { verb: v, x, y }
}
fn rep(s: S) -> Action {
    Action::Report { status: s, answer: None }
}
fn ans(s: S, a: &str) -> Action {
    Action::Report { status: s, answer: Some(a.into()) }
}

fn text(t: &str) -> Result<Vec<Action>, ReplyErrorKind> {
    parse_reply(&AssistantMessage::text(t), &ActionLimits::default()).map(|r| r.actions).map_err(|e| e.kind)
}

fn tools(calls: &[(&str, &str)]) -> AssistantMessage {
    AssistantMessage {
        content: None,
        tool_calls: calls
            .iter()
            .map(|(n, a)| ToolCall {
                id: None,
                function: FunctionCall { name: n.to_string(), arguments: serde_json::Value::String(a.to_string()) },
            })
            .collect(),
        reasoning: Some("I see the lamp".into()),
        reasoning_content: None,
        generated: None,
    }
}

/// The table: raw reply text and the actions it must yield.
#[test]
fn table_of_valid_replies() {
    let cases: Vec<(&str, Vec<Action>)> = vec![
        // call text
        ("navigate(forward, 2)", vec![nav(D::Forward, 2)]),
        ("navigate(turn_left, 1)", vec![nav(D::TurnLeft, 1)]),
        ("navigate(\"look_down\", steps=1)", vec![nav(D::LookDown, 1)]),
        ("navigate(direction=\"right\", steps=3)", vec![nav(D::Right, 3)]),
        ("navigate(move_forward, 4)", vec![nav(D::Forward, 4)]),
        ("navigate(forward)", vec![nav(D::Forward, 1)]),
        ("Navigate(Forward, 2)", vec![nav(D::Forward, 2)]),
        ("interact_pixel(activate, 500, 440)", vec![px(V::Activate, 500.0, 440.0)]),
        ("interact_pixel activate(500,440)", vec![px(V::Activate, 500.0, 440.0)]),
        ("interact_pixel(\"activate\", x=500, y=440)", vec![px(V::Activate, 500.0, 440.0)]),
        ("interact_pixel(pickup, (120, 880))", vec![px(V::Pick, 120.0, 880.0)]),
        ("interact_pixel(verb='turn_off', x=10.5, y=999)", vec![px(V::Deactivate, 10.5, 999.0)]),
        ("report(success)", vec![rep(S::Success)]),
        ("report(failure)", vec![rep(S::Failure)]),
        ("report(success, \"yes\")", vec![ans(S::Success, "yes")]),
        ("report(status=\"success\", answer=\"no\")", vec![ans(S::Success, "no")]),
        // the Capek 0.5 report's rollout form
        ("navigate forward, 2", vec![nav(D::Forward, 2)]),
        ("report success", vec![rep(S::Success)]),
        ("Action: navigate turn_right, 3", vec![nav(D::TurnRight, 3)]),
        ("I will turn on the toaster now.\ninteract_pixel activate(512, 433)", vec![px(V::Activate, 512.0, 433.0)]),
        // several calls in order
        ("navigate(forward, 1)\nnavigate(turn_left, 1)", vec![nav(D::Forward, 1), nav(D::TurnLeft, 1)]),
        // thinking and answer wrappers
        ("<think>The lamp is on the left.</think>navigate(turn_left, 1)", vec![nav(D::TurnLeft, 1)]),
        ("the lamp is to the left, so turn</think>\n\nnavigate(turn_left, 1)", vec![nav(D::TurnLeft, 1)]),
        (
            "<think>maybe report(success)? no, not yet</think><answer>navigate(backward, 1)</answer>",
            vec![nav(D::Backward, 1)],
        ),
        ("<answer>interact_pixel open(300,600)</answer>", vec![px(V::Open, 300.0, 600.0)]),
        // Hermes text
        (
            "<tool_call>\n{\"name\": \"navigate\", \"arguments\": {\"direction\": \"forward\", \"steps\": 2}}\n</tool_call>",
            vec![nav(D::Forward, 2)],
        ),
        ("<tool_call>{\"name\": \"report\", \"arguments\": {\"status\": \"failure\"}}", vec![rep(S::Failure)]),
        (
            "<tool_call>{\"name\": \"interact_pixel\", \"arguments\": \"{\\\"verb\\\": \\\"open\\\", \\\"x\\\": 400, \\\"y\\\": 500}\"}</tool_call>",
            vec![px(V::Open, 400.0, 500.0)],
        ),
        (
            "<tool_call>{\"name\":\"navigate\",\"arguments\":{\"direction\":\"left\",\"steps\":1}}</tool_call>\n<tool_call>{\"name\":\"report\",\"arguments\":{\"status\":\"success\"}}</tool_call>",
            vec![nav(D::Left, 1), rep(S::Success)],
        ),
        (
            "</think><tool_call>{\"name\": \"navigate\", \"arguments\": {\"direction\": \"turn_right\", \"steps\": 2}}",
            vec![nav(D::TurnRight, 2)],
        ),
        // Qwen3.5 XML
        (
            "<tool_call>\n<function=navigate>\n<parameter=direction>\nforward\n</parameter>\n<parameter=steps>\n2\n</parameter>\n</function>\n</tool_call>",
            vec![nav(D::Forward, 2)],
        ),
        (
            "<tool_call><function=interact_pixel><parameter=verb>pick</parameter><parameter=x>250</parameter><parameter=y>700</parameter></function></tool_call>",
            vec![px(V::Pick, 250.0, 700.0)],
        ),
        (
            "<tool_call><function=report><parameter=status>success</parameter><parameter=answer>yes</parameter></function>",
            vec![ans(S::Success, "yes")],
        ),
        // JSON, bare and fenced
        (
            "{\"name\": \"navigate\", \"arguments\": {\"direction\": \"backward\", \"steps\": 1}}",
            vec![nav(D::Backward, 1)],
        ),
        ("```json\n{\"name\": \"report\", \"arguments\": {\"status\": \"success\"}}\n```", vec![rep(S::Success)]),
        (
            "Here is my action:\n```json\n{\"action\": \"interact_pixel\", \"verb\": \"close\", \"x\": 10, \"y\": 20}\n```",
            vec![px(V::Close, 10.0, 20.0)],
        ),
        (
            "[{\"name\": \"navigate\", \"arguments\": {\"direction\": \"forward\", \"steps\": 1}}, {\"name\": \"report\", \"arguments\": {\"status\": \"success\"}}]",
            vec![nav(D::Forward, 1), rep(S::Success)],
        ),
        (
            "{\"function\": {\"name\": \"navigate\", \"arguments\": \"{\\\"direction\\\": \\\"look_up\\\", \\\"steps\\\": 1}\"}}",
            vec![nav(D::LookUp, 1)],
        ),
        (
            "{\"name\": \"interact_pixel\", \"arguments\": {\"verb\": \"place\", \"point\": [640, 512]}}",
            vec![px(V::Place, 640.0, 512.0)],
        ),
        (
            "{\"visual_state_description\": \"a kitchen\", \"reasoning_and_reflection\": \"go\", \"language_plan\": \"walk\", \"executable_plan\": [{\"action_id\": 0, \"action_name\": \"navigate(forward, 3)\"}]}",
            vec![nav(D::Forward, 3)],
        ),
        ("```\nnavigate(turn_left, 2)\n```", vec![nav(D::TurnLeft, 2)]),
    ];
    assert!(cases.len() >= 40, "{} valid cases", cases.len());
    for (raw, expected) in cases {
        assert_eq!(text(raw), Ok(expected), "reply: {raw}");
    }
}

/// Malformed replies and the error each must give.
#[test]
fn table_of_malformed_replies() {
    let limits = ActionLimits::default();
    type Check = fn(&ReplyErrorKind) -> bool;
    let cases: Vec<(&str, Check)> = vec![
        ("", |k| *k == ReplyErrorKind::NoCall),
        ("I think I should look around first.", |k| *k == ReplyErrorKind::NoCall),
        ("<think>navigate(forward, 1)</think>", |k| *k == ReplyErrorKind::NoCall),
        ("<think>cut off while thinking about navigate(forward, 1)", |k| *k == ReplyErrorKind::NoCall),
        ("I will report back once I navigate to it.", |k| *k == ReplyErrorKind::NoCall),
        ("jump(3)", |k| *k == ReplyErrorKind::NoCall),
        (
            "{\"name\": \"fly\", \"arguments\": {\"height\": 3}}",
            |k| matches!(k, ReplyErrorKind::UnknownFunction { name } if name == "fly"),
        ),
        (
            "interact_pixel(smash, 500, 500)",
            |k| matches!(k, ReplyErrorKind::UnknownValue { what, .. } if what == "verb"),
        ),
        ("navigate(upward, 1)", |k| matches!(k, ReplyErrorKind::UnknownValue { what, .. } if what == "direction")),
        ("report(maybe)", |k| matches!(k, ReplyErrorKind::UnknownValue { what, .. } if what == "status")),
        (
            "interact_pixel(activate, 500)",
            |k| matches!(k, ReplyErrorKind::MissingArgument { argument, .. } if argument == "y"),
        ),
        ("navigate()", |k| matches!(k, ReplyErrorKind::MissingArgument { argument, .. } if argument == "direction")),
        ("report()", |k| matches!(k, ReplyErrorKind::MissingArgument { argument, .. } if argument == "status")),
        ("interact_pixel(activate, 1500, 440)", |k| matches!(k, ReplyErrorKind::CoordinateOutOfRange { .. })),
        ("interact_pixel(activate, -3, 440)", |k| matches!(k, ReplyErrorKind::CoordinateOutOfRange { .. })),
        ("interact_pixel(activate, NaN, 440)", |k| matches!(k, ReplyErrorKind::CoordinateOutOfRange { .. })),
        ("interact_pixel(activate, inf, 1)", |k| matches!(k, ReplyErrorKind::CoordinateOutOfRange { .. })),
        ("interact_pixel(open, left, top)", |k| matches!(k, ReplyErrorKind::BadArgument { .. })),
        ("navigate(forward, 9)", |k| matches!(k, ReplyErrorKind::StepsOutOfRange { .. })),
        ("navigate(forward, 0)", |k| matches!(k, ReplyErrorKind::StepsOutOfRange { .. })),
        ("navigate(forward, 1.5)", |k| matches!(k, ReplyErrorKind::StepsOutOfRange { .. })),
        ("navigate(forward, -2)", |k| matches!(k, ReplyErrorKind::StepsOutOfRange { .. })),
        ("<tool_call>{\"name\": \"navigate\", \"arguments\": {\"direction\": \"forward\", </tool_call>", |k| {
            matches!(k, ReplyErrorKind::BadArgument { .. })
        }),
        ("<tool_call>\n<parameter=steps>2</parameter></tool_call>", |k| {
            matches!(k, ReplyErrorKind::BadArgument { .. })
        }),
        ("navigate(forward, 1)\ninteract_pixel(activate, 2000, 0)", |k| {
            matches!(k, ReplyErrorKind::CoordinateOutOfRange { .. })
        }),
    ];
    assert!(cases.len() >= 10);
    for (raw, check) in cases {
        let err = parse_reply(&AssistantMessage::text(raw), &limits).expect_err(raw);
        assert!(check(&err.kind), "reply {raw:?} gave {:?}", err.kind);
        assert_eq!(err.raw, raw, "the raw text is kept");
    }
}

#[test]
fn native_tool_calls() {
    let limits = ActionLimits::default();
    let one = parse_reply(&tools(&[("navigate", "{\"direction\": \"forward\", \"steps\": 2}")]), &limits).unwrap();
    assert_eq!(one.actions, vec![nav(D::Forward, 2)]);
    assert_eq!(one.source, CallSource::ToolCalls);
    assert_eq!(one.reasoning.as_deref(), Some("I see the lamp"));

    let two = parse_reply(
        &tools(&[
            ("interact_pixel", "{\"verb\": \"activate\", \"x\": 500, \"y\": 440}"),
            ("report", "{\"status\": \"success\"}"),
        ]),
        &limits,
    )
    .unwrap();
    assert_eq!(two.actions, vec![px(V::Activate, 500.0, 440.0), rep(S::Success)]);

    // Ollama sends an object rather than a string.
    let mut obj = tools(&[]);
    obj.tool_calls.push(ToolCall {
        id: None,
        function: FunctionCall { name: "report".into(), arguments: serde_json::json!({"status": "failure"}) },
    });
    assert_eq!(parse_reply(&obj, &limits).unwrap().actions, vec![rep(S::Failure)]);

    let bad = parse_reply(&tools(&[("navigate", "{direction: forward")]), &limits).unwrap_err();
    assert!(matches!(bad.kind, ReplyErrorKind::BadArgument { .. }));
    assert!(bad.raw.contains("[tool_call] navigate({direction: forward)"));
    let unknown = parse_reply(&tools(&[("teleport", "{}")]), &limits).unwrap_err();
    assert!(matches!(unknown.kind, ReplyErrorKind::UnknownFunction { .. }));
}

#[test]
fn reasoning_comes_from_the_field_or_the_think_block() {
    let limits = ActionLimits::default();
    let r = parse_reply(&AssistantMessage::text("<think>left it is</think>navigate(turn_left, 1)"), &limits).unwrap();
    assert_eq!(r.reasoning.as_deref(), Some("left it is"));
    assert_eq!(r.source, CallSource::CallText);
    let mut m = AssistantMessage::text("navigate(turn_left, 1)");
    m.reasoning_content = Some("from the server".into());
    assert_eq!(parse_reply(&m, &limits).unwrap().reasoning.as_deref(), Some("from the server"));
    let xml = AssistantMessage::text(
        "<tool_call><function=report><parameter=status>success</parameter></function></tool_call>",
    );
    assert_eq!(parse_reply(&xml, &limits).unwrap().source, CallSource::QwenXml);
    let hermes = AssistantMessage::text(
        "<tool_call>{\"name\": \"report\", \"arguments\": {\"status\": \"success\"}}</tool_call>",
    );
    assert_eq!(parse_reply(&hermes, &limits).unwrap().source, CallSource::HermesText);
    let json = AssistantMessage::text("```json\n{\"name\": \"report\", \"arguments\": {\"status\": \"success\"}}\n```");
    assert_eq!(parse_reply(&json, &limits).unwrap().source, CallSource::Json);
}

#[test]
fn configurable_step_cap() {
    let limits = ActionLimits { max_navigate_steps: 10 };
    let r = parse_reply(&AssistantMessage::text("navigate(forward, 9)"), &limits).unwrap();
    assert_eq!(r.actions, vec![nav(D::Forward, 9)]);
}

/// Replies built from fragments of every form, shuffled: the parser must never panic.
fn fragment() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("<think>".to_string()),
        Just("</think>".to_string()),
        Just("<answer>".to_string()),
        Just("</answer>".to_string()),
        Just("<tool_call>".to_string()),
        Just("</tool_call>".to_string()),
        Just("<function=navigate>".to_string()),
        Just("<parameter=steps>".to_string()),
        Just("</parameter>".to_string()),
        Just("```json\n".to_string()),
        Just("navigate(".to_string()),
        Just("interact_pixel ".to_string()),
        Just("report".to_string()),
        Just("{\"name\": \"navigate\", \"arguments\": ".to_string()),
        Just("\"{\\\"x\\\": 1}\"".to_string()),
        Just("(500,440)".to_string()),
        Just(", x=".to_string()),
        Just("\n".to_string()),
        Just("é日本".to_string()),
        "[\\PC]{0,8}",
        any::<f64>().prop_map(|f| f.to_string()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, ..ProptestConfig::default() })]

    #[test]
    fn never_panics_on_arbitrary_text(raw in "\\PC{0,200}") {
        let _ = parse_reply(&AssistantMessage::text(&raw), &ActionLimits::default());
    }

    #[test]
    fn never_panics_on_shaped_fragments(parts in proptest::collection::vec(fragment(), 0..12)) {
        let raw = parts.concat();
        match parse_reply(&AssistantMessage::text(&raw), &ActionLimits::default()) {
            Ok(r) => {
                prop_assert!(!r.actions.is_empty());
                for a in &r.actions { prop_assert!(a.validate(&ActionLimits::default()).is_ok()); }
            }
            Err(e) => prop_assert_eq!(e.raw, raw),
        }
    }

    #[test]
    fn never_panics_on_arbitrary_tool_arguments(name in "[a-z_]{0,16}", args in "\\PC{0,120}") {
        let _ = parse_reply(&tools(&[(&name, &args)]), &ActionLimits::default());
    }

    #[test]
    fn canonical_text_round_trips(d in 0usize..8, steps in 1u32..=5, v in 0usize..6, x in 0u32..=1000, y in 0u32..=1000) {
        let limits = ActionLimits::default();
        let a = nav(praxis_envs::Direction::ALL[d], steps);
        prop_assert_eq!(parse_reply(&AssistantMessage::text(&a.to_string()), &limits).unwrap().actions, vec![a]);
        let b = px(praxis_envs::Verb::ALL[v], f64::from(x), f64::from(y));
        prop_assert_eq!(parse_reply(&AssistantMessage::text(&b.to_string()), &limits).unwrap().actions, vec![b]);
    }
}

#[test]
fn too_many_calls_in_one_reply_are_refused_before_any_is_built() {
    let many: Vec<(&str, &str)> =
        vec![("navigate", r#"{"direction": "forward", "steps": 1}"#); MAX_CALLS_PER_REPLY + 1];
    let err = parse_reply(&tools(&many), &ActionLimits::default()).unwrap_err();
    assert_eq!(err.kind, ReplyErrorKind::TooManyCalls { count: MAX_CALLS_PER_REPLY + 1 });
    let most = &many[..MAX_CALLS_PER_REPLY];
    assert_eq!(parse_reply(&tools(most), &ActionLimits::default()).unwrap().actions.len(), MAX_CALLS_PER_REPLY);
    let as_text = "navigate(forward, 1) ".repeat(MAX_CALLS_PER_REPLY + 1);
    assert_eq!(text(&as_text), Err(ReplyErrorKind::TooManyCalls { count: MAX_CALLS_PER_REPLY + 1 }));
}

/// Each normalisation: one reply real models write, what it reads as, and the record it leaves; `--strict-replies`
/// refuses every one.
#[test]
fn table_of_normalisations() {
    let limits = ActionLimits::default();
    let cases: Vec<(AssistantMessage, Action, Vec<Normalisation>)> = vec![
        (
            tools(&[("interact_pixel(pick, 974, 953)", r#"{"verb": "pick", "x": 974, "y": 953}"#)]),
            px(V::Pick, 974.0, 953.0),
            vec![Normalisation::CallTextAsName],
        ),
        (tools(&[("navigate(forward, 2)", "{}")]), nav(D::Forward, 2), vec![Normalisation::CallTextAsName]),
        (tools(&[("pick", r#"{"x": 500, "y": 440}"#)]), px(V::Pick, 500.0, 440.0), vec![Normalisation::VerbAsName]),
        (tools(&[("turn_left", r#"{"steps": 2}"#)]), nav(D::TurnLeft, 2), vec![Normalisation::DirectionAsName]),
        // The arguments repeating the name's verb or direction (a 0.5B model wrote the first twice in 136 steps).
        (
            tools(&[("pick", r#"{"verb": "pick", "x": 176, "y": 532}"#)]),
            px(V::Pick, 176.0, 532.0),
            vec![Normalisation::VerbAsName],
        ),
        (
            tools(&[("turn_left", r#"{"direction": "turn_left", "steps": 2}"#)]),
            nav(D::TurnLeft, 2),
            vec![Normalisation::DirectionAsName],
        ),
        (
            AssistantMessage::text(r#"{"name": "navigate", "arguments": {"direction": "forward", "steps": 2}"#),
            nav(D::Forward, 2),
            vec![Normalisation::ClosedBrackets],
        ),
        (
            tools(&[("navigate", r#"{"direction": "backward", "steps": 3"#)]),
            nav(D::Backward, 3),
            vec![Normalisation::ClosedBrackets],
        ),
        (
            AssistantMessage::text(r#"<think>go</think>{"name": "activate", "arguments": {"x": 10, "y": 20"#),
            px(V::Activate, 10.0, 20.0),
            vec![Normalisation::ClosedBrackets, Normalisation::VerbAsName],
        ),
    ];
    for (message, want, applied) in cases {
        let parsed = parse_reply(&message, &limits).unwrap_or_else(|e| panic!("{message:?}: {e}"));
        assert_eq!((parsed.actions, parsed.normalised), (vec![want], applied), "{message:?}");
        let strict = parse_reply_with(&message, &limits, ParseRules { strict: true });
        assert!(strict.is_err(), "--strict-replies refuses {message:?}");
    }
    // Not certain, so not normalised: call text that disagrees with its arguments, a verb without its pixel, a
    // direction beside another direction, a cut inside a string, a strictly valid reply (nothing recorded).
    for refused in [
        tools(&[("interact_pixel(pick, 974, 953)", r#"{"verb": "place", "x": 974, "y": 953}"#)]),
        tools(&[("pick", r#"{"x": 500}"#)]),
        tools(&[("forward", r#"{"direction": "left", "steps": 1}"#)]),
        tools(&[("pick", r#"{"verb": "place", "x": 176, "y": 532}"#)]),
        tools(&[("pick", r#"{"verb": 3, "x": 176, "y": 532}"#)]),
        AssistantMessage::text(r#"{"name": "navigate", "arguments": {"direction": "forw"#),
    ] {
        assert!(parse_reply(&refused, &limits).is_err(), "{refused:?}");
    }
    let strict_ok = parse_reply(&tools(&[("navigate", r#"{"direction": "left", "steps": 1}"#)]), &limits).unwrap();
    assert!(strict_ok.normalised.is_empty());
}
