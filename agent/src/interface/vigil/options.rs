//! The VIGIL interface's own options (`[interface_options]`), named and valued as VIGIL's model config names them
//! (`vigil/agent/backends/base.py`'s `ModelBackendConfig`), so a user's `vigil.json` settings carry over:
//! `coord_mode` (`pixel` or `normalized_1000`), `coord_prompt_mode` (`none` drops the coordinate hint),
//! `supports_json_mode` (JSON mode asked for), `protocol_retry_limit` and `observation_echo_retry_limit` (VIGIL's
//! correction retries, each asked within the turn). Absent options are VIGIL's release defaults.

use praxis_vigil::coordinates::CoordMode;
use serde::Deserialize;

use crate::interface::OptionsError;

/// The most correction retries of either kind praxis asks for in one turn (VIGIL sets no cap; its paper profile asks
/// for 1 and 2).
const MAX_RETRIES: u32 = 8;

/// The options as given.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct Given {
    #[serde(default)]
    coord_mode: Option<String>,
    #[serde(default)]
    coord_prompt_mode: Option<String>,
    #[serde(default = "yes")]
    supports_json_mode: bool,
    #[serde(default)]
    protocol_retry_limit: u32,
    #[serde(default)]
    observation_echo_retry_limit: u32,
}

fn yes() -> bool {
    true
}

/// The options a VIGIL episode's turns are asked with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct VigilOptions {
    /// How points are given.
    pub(super) mode: CoordMode,
    /// The system prompt states the `normalized_1000` coordinate rule.
    pub(super) coord_hint: bool,
    /// JSON mode is asked for.
    pub(super) json_mode: bool,
    /// Asks again, within the turn, when a reply holds no JSON object.
    pub(super) protocol_retries: u32,
    /// Asks again, within the turn, when a reply echoes the frame's metadata.
    pub(super) echo_retries: u32,
}

impl Default for VigilOptions {
    fn default() -> Self {
        Self { mode: CoordMode::Pixel, coord_hint: false, json_mode: true, protocol_retries: 0, echo_retries: 0 }
    }
}

impl VigilOptions {
    /// The options of `options`, or what is wrong with them.
    pub(super) fn of(options: &serde_json::Map<String, serde_json::Value>) -> Result<Self, OptionsError> {
        let bad = |reason: String| OptionsError { interface: "vigil", reason };
        let given: Given = serde_json::from_value(serde_json::Value::Object(options.clone())).map_err(|e| {
            bad(format!(
                "{e}: its options are coord_mode, coord_prompt_mode, supports_json_mode, protocol_retry_limit and \
                 observation_echo_retry_limit"
            ))
        })?;
        let mode = match given.coord_mode.as_deref().map(str::trim).map(str::to_lowercase).as_deref() {
            None | Some("" | "pixel" | "pixels") => CoordMode::Pixel,
            Some("normalized_1000") => CoordMode::Normalized1000,
            Some(other) => return Err(bad(format!("has no coord_mode {other:?}: use pixel or normalized_1000"))),
        };
        let hint = match given.coord_prompt_mode.as_deref().map(str::trim).map(str::to_lowercase).as_deref() {
            None | Some("") => mode == CoordMode::Normalized1000,
            Some("none" | "off" | "disabled") => false,
            Some(other) => return Err(bad(format!("has no coord_prompt_mode {other:?}: leave it out, or use none"))),
        };
        for (key, n) in [
            ("protocol_retry_limit", given.protocol_retry_limit),
            ("observation_echo_retry_limit", given.observation_echo_retry_limit),
        ] {
            if n > MAX_RETRIES {
                return Err(bad(format!("takes {key} up to {MAX_RETRIES}, not {n}")));
            }
        }
        Ok(Self {
            mode,
            coord_hint: hint,
            json_mode: given.supports_json_mode,
            protocol_retries: given.protocol_retry_limit,
            echo_retries: given.observation_echo_retry_limit,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn of(v: serde_json::Value) -> Result<VigilOptions, OptionsError> {
        VigilOptions::of(v.as_object().unwrap())
    }

    /// `vigil/agent/backends/base.py` (the config's defaults) and `vigil/agent/prompts.py`
    /// (`build_interact_pixel_system_hint`: the hint in normalized_1000 mode unless coord_prompt_mode is none).
    #[test]
    fn options_default_to_vigils_release_and_read_its_paper_profile() {
        assert_eq!(of(serde_json::json!({})).unwrap(), VigilOptions::default());
        let paper = of(serde_json::json!({"coord_mode": "normalized_1000", "coord_prompt_mode": "none",
            "supports_json_mode": false, "protocol_retry_limit": 1, "observation_echo_retry_limit": 2}))
        .unwrap();
        assert_eq!(
            paper,
            VigilOptions {
                mode: CoordMode::Normalized1000,
                coord_hint: false,
                json_mode: false,
                protocol_retries: 1,
                echo_retries: 2
            }
        );
        assert!(of(serde_json::json!({"coord_mode": "normalized_1000"})).unwrap().coord_hint);
        for bad in [
            serde_json::json!({"coord_mode": "inches"}),
            serde_json::json!({"temperature": 0.2}),
            serde_json::json!({"protocol_retry_limit": 99}),
            serde_json::json!({"protocol_retry_limit": -1}),
        ] {
            assert!(of(bad.clone()).is_err(), "{bad}");
        }
    }
}
