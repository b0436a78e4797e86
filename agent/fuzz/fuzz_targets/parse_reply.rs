//! Fuzzes the reply parser with arbitrary content and with arbitrary assistant-message JSON.
#![no_main]

use libfuzzer_sys::fuzz_target;
use praxis_agent::{AssistantMessage, parse_reply};
use praxis_envs::ActionLimits;

fuzz_target!(|data: &[u8]| {
    let limits = ActionLimits::default();
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = parse_reply(&AssistantMessage::text(text), &limits);
        if let Ok(message) = serde_json::from_str::<AssistantMessage>(text) {
            let _ = parse_reply(&message, &limits);
        }
    }
});
