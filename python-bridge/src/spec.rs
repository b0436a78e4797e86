//! Which Python env to start, by backend name: `py:package.module:Class`, `mujoco`, `ai2thor`.

use serde_json::{Value, json};

/// A Python env class and the keyword arguments it is constructed with.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSpec {
    /// The backend's name in results and errors (`mujoco`, `ai2thor`, or the class path).
    pub name: String,
    /// The module to import.
    pub module: String,
    /// The class in it.
    pub class: String,
    /// Keyword arguments for the constructor (a JSON object).
    pub kwargs: Value,
    /// Environment variables set before the module is imported (MuJoCo reads `MUJOCO_GL` at import).
    pub env_vars: Vec<(String, String)>,
}

/// Why a backend name cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SpecError {
    /// Not one of the known forms.
    #[error("unknown backend {0:?}: use house, mujoco, or py:package.module:Class")]
    Unknown(String),
    /// The AI2-THOR adapter praxis once had, retired.
    #[error(
        "the backend ai2thor is retired: its adapter mapped praxis's actions onto AI2-THOR in ways that changed \
         scores (grid snapping with 30-degree turns, in-view read as visible, no step timeout)\nfix: run AI2-THOR \
         through EmbodiedBench's EB-ALFRED (the backend py:praxis_sims.embodiedbench:EBAlfred), or a class of your \
         own that drives your AI2-THOR install (py:your.module:Class; python-bridge/README.md has the contract)"
    )]
    Ai2ThorRetired,
}

impl EnvSpec {
    /// Parses a backend name other than `house` (the built-in world needs no Python).
    pub fn parse(text: &str) -> Result<Self, SpecError> {
        if let Some(path) = text.strip_prefix("py:") {
            let (module, class) = path.rsplit_once(':').ok_or_else(|| SpecError::Unknown(text.to_string()))?;
            if module.is_empty() || class.is_empty() {
                return Err(SpecError::Unknown(text.to_string()));
            }
            return Ok(Self::new(path, module, class));
        }
        match text {
            "mujoco" => Ok(Self::mujoco()),
            "ai2thor" => Err(SpecError::Ai2ThorRetired),
            _ => Err(SpecError::Unknown(text.to_string())),
        }
    }

    /// A class with no arguments.
    pub fn new(name: &str, module: &str, class: &str) -> Self {
        Self {
            name: name.to_string(),
            module: module.to_string(),
            class: class.to_string(),
            kwargs: json!({}),
            env_vars: Vec::new(),
        }
    }

    /// The MuJoCo house backend, rendering headless through EGL unless `MUJOCO_GL` says otherwise. It is given
    /// the built-in world's catalogue and palette so both backends build the same objects in the same colours from
    /// the same scene data (without the palette every object rendered grey, and "the yellow mug" could not be told
    /// from "the blue mug" on MuJoCo).
    pub fn mujoco() -> Self {
        let gl = std::env::var("MUJOCO_GL").unwrap_or_else(|_| "egl".into());
        let catalogue = serde_json::to_value(praxis_house::catalogue::CATALOGUE).unwrap_or(Value::Null);
        let colours: serde_json::Map<String, Value> =
            praxis_house::catalogue::COLOURS.iter().map(|(name, rgb)| ((*name).to_string(), json!(rgb))).collect();
        Self {
            name: "mujoco".into(),
            module: "praxis_sims.mujoco_house".into(),
            class: "MujocoHouseEnv".into(),
            kwargs: json!({ "catalogue": catalogue, "colours": colours }),
            env_vars: vec![("MUJOCO_GL".into(), gl.clone()), ("PYOPENGL_PLATFORM".into(), gl)],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_paths_and_named_backends_parse() {
        let s = EnvSpec::parse("py:my_sim.envs:HouseEnv").unwrap();
        assert_eq!(
            (s.module.as_str(), s.class.as_str(), s.name.as_str()),
            ("my_sim.envs", "HouseEnv", "my_sim.envs:HouseEnv")
        );
        let m = EnvSpec::parse("mujoco").unwrap();
        assert_eq!((m.module.as_str(), m.class.as_str()), ("praxis_sims.mujoco_house", "MujocoHouseEnv"));
        assert!(m.env_vars.iter().any(|(k, _)| k == "MUJOCO_GL"), "MUJOCO_GL is set before import");
        assert_eq!(m.kwargs["catalogue"].as_array().map(Vec::len), Some(praxis_house::catalogue::CATALOGUE.len()));
        assert_eq!(m.kwargs["colours"]["yellow"], json!([225, 200, 40]), "the palette goes with the catalogue");
        assert_eq!(EnvSpec::parse("ai2thor").unwrap_err(), SpecError::Ai2ThorRetired);
    }

    #[test]
    fn malformed_specs_name_the_accepted_forms() {
        for bad in ["py:", "py:module", "py::Class", "py:module:", "thor", ""] {
            let e = EnvSpec::parse(bad).unwrap_err();
            assert!(e.to_string().contains("py:package.module:Class"), "{bad}: {e}");
        }
    }
}
