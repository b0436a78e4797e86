//! Hostile replies: what a broken or malicious server might send, for the tests that show each one ends in a
//! typed error or an invalid step with memory bounded. Bodies are generated as they are sent, so the server
//! itself never holds a huge reply.

use std::time::Duration;

use axum::body::{Body, Bytes};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use futures_util::stream;
use serde::{Deserialize, Serialize};
use serde_json::json;

/// One kind of hostile reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Hostile {
    /// A well-formed completion whose content is `bytes` long, streamed with no declared length.
    Oversized {
        /// The body's size.
        bytes: u64,
    },
    /// A chunked body that never ends (64 KiB chunks, as fast as they are taken).
    Endless,
    /// One byte a second, forever.
    Drip,
    /// A body that is not UTF-8.
    InvalidUtf8,
    /// Status 200 with an HTML page.
    WrongContentType,
    /// JSON nested `depth` arrays deep in the content field's place.
    DeepNesting {
        /// Nesting depth.
        depth: usize,
    },
    /// A tool call whose arguments hold `NaN` (JSON has no such number).
    NanArguments,
    /// A tool call with coordinates of 1e308 and a step count of 1e30.
    HugeNumbers,
    /// `count` tool calls in one reply.
    ManyToolCalls {
        /// How many.
        count: usize,
    },
    /// llama-server's HTTP 500 for a reply it generated and could not parse (its grammar let through text its own
    /// chat parser refuses), the body byte for byte as llama.cpp 11434 sends it.
    UnparsedByServer,
}

impl Hostile {
    /// Every kind, with the sizes the tests use.
    pub const ALL: [Hostile; 10] = [
        Hostile::Oversized { bytes: 64 << 20 },
        Hostile::Endless,
        Hostile::Drip,
        Hostile::InvalidUtf8,
        Hostile::WrongContentType,
        Hostile::DeepNesting { depth: 100_000 },
        Hostile::NanArguments,
        Hostile::HugeNumbers,
        Hostile::ManyToolCalls { count: 5_000 },
        Hostile::UnparsedByServer,
    ];

    /// The kind's name, as `praxis serve-fake --hostile` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Hostile::Oversized { .. } => "oversized",
            Hostile::Endless => "endless",
            Hostile::Drip => "drip",
            Hostile::InvalidUtf8 => "invalid_utf8",
            Hostile::WrongContentType => "wrong_content_type",
            Hostile::DeepNesting { .. } => "deep_nesting",
            Hostile::NanArguments => "nan_arguments",
            Hostile::HugeNumbers => "huge_numbers",
            Hostile::ManyToolCalls { .. } => "many_tool_calls",
            Hostile::UnparsedByServer => "unparsed_by_server",
        }
    }

    /// The kind named `name` (see [`Hostile::name`]), with the sizes of [`Hostile::ALL`].
    pub fn parse(name: &str) -> Option<Hostile> {
        Self::ALL.into_iter().find(|h| h.name() == name)
    }

    /// The reply.
    pub fn respond(self) -> Response {
        match self {
            Hostile::Oversized { bytes } => {
                let head = Bytes::from_static(b"{\"choices\":[{\"index\":0,\"finish_reason\":\"stop\",\"message\":{\"role\":\"assistant\",\"content\":\"");
                let tail = Bytes::from_static(b"\"}}]}");
                let chunk = Bytes::from(vec![b'a'; 64 << 10]);
                let n = (bytes / (64 << 10)).max(1);
                let body = stream::iter(
                    std::iter::once(head)
                        .chain(std::iter::repeat_n(chunk, n as usize))
                        .chain(std::iter::once(tail))
                        .map(Ok::<_, std::io::Error>),
                );
                json_response(Body::from_stream(body))
            }
            Hostile::Endless => {
                let chunk = Bytes::from(vec![b' '; 64 << 10]);
                let body = stream::iter(std::iter::repeat(chunk).map(Ok::<_, std::io::Error>));
                json_response(Body::from_stream(body))
            }
            Hostile::Drip => {
                let body = stream::unfold((), |()| async {
                    tokio::time::sleep(Duration::from_secs(1)).await;
                    Some((Ok::<_, std::io::Error>(Bytes::from_static(b" ")), ()))
                });
                json_response(Body::from_stream(body))
            }
            Hostile::InvalidUtf8 => json_response(Body::from(vec![b'{', 0xff, 0xfe, b'"', 0xc3, b'}'])),
            Hostile::WrongContentType => {
                (StatusCode::OK, [(header::CONTENT_TYPE, "text/html")], "<html><body><h1>It works!</h1></body></html>")
                    .into_response()
            }
            Hostile::DeepNesting { depth } => {
                let mut text = String::with_capacity(depth * 2 + 64);
                text.push_str("{\"choices\":[{\"message\":{\"content\":");
                text.extend(std::iter::repeat_n('[', depth));
                text.extend(std::iter::repeat_n(']', depth));
                text.push_str("}}]}");
                json_response(Body::from(text))
            }
            Hostile::NanArguments => tool_calls(&["{\"verb\": \"pick\", \"x\": NaN, \"y\": NaN}".to_string()]),
            Hostile::HugeNumbers => tool_calls(&[
                json!({"verb": "pick", "x": 1e308, "y": -1e308}).to_string(),
                "{\"direction\": \"forward\", \"steps\": 1e30}".to_string(),
            ]),
            Hostile::ManyToolCalls { count } => {
                let one = json!({"direction": "turn_left", "steps": 1}).to_string();
                tool_calls(&vec![one; count])
            }
            Hostile::UnparsedByServer => (
                StatusCode::INTERNAL_SERVER_ERROR,
                [(header::CONTENT_TYPE, "application/json; charset=utf-8")],
                r#"{"error":{"code":500,"message":"The model produced output that does not match the expected peg-native format","type":"server_error"}}"#,
            )
                .into_response(),
        }
    }
}

fn json_response(body: Body) -> Response {
    (StatusCode::OK, [(header::CONTENT_TYPE, "application/json")], body).into_response()
}

/// A completion with one tool call per arguments string (navigate for step counts, interact_pixel otherwise).
fn tool_calls(arguments: &[String]) -> Response {
    let calls: Vec<serde_json::Value> = arguments
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let name = if a.contains("direction") { "navigate" } else { "interact_pixel" };
            json!({"id": format!("call_{i}"), "type": "function", "function": {"name": name, "arguments": a}})
        })
        .collect();
    let message = json!({"role": "assistant", "content": null, "tool_calls": calls});
    axum::Json(super::completion(message, "tool_calls")).into_response()
}
