//! `--protocol embodiedbench`: EmbodiedBench's planner, and `--protocol vigil`: VIGIL's prompt text, each read from
//! the user's install through the Python bridge and handed to the model actor's settings.

#[cfg(feature = "python")]
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use praxis_agent::actor::ModelSettings;
use praxis_agent::eb_protocol::{EbClient, EbOptions};
#[cfg(feature = "python")]
use praxis_agent::eb_protocol::{PlannerError, PlannerPrompts, PlannerTurn};
use praxis_agent::interface::Interface;
use praxis_episodes::Episode;

use crate::config::{ProtocolName, RunConfig};

/// Sets `settings` up for the run's protocol: nothing for praxis's own; for EmbodiedBench's, its planner, schemas
/// and templates read from the installed package, and their record.
pub fn apply(config: &RunConfig, model: &str, episodes: &[Episode], settings: &mut ModelSettings) -> Result<()> {
    if config.protocol == ProtocolName::Praxis {
        if config.protocol_args.is_some() {
            bail!("--protocol-args are an installed benchmark's options: add --protocol embodiedbench or vigil");
        }
        return Ok(());
    }
    if config.protocol == ProtocolName::Vigil {
        return vigil(config, episodes, settings);
    }
    if let Some(e) = episodes.iter().find(|e| e.interface != praxis_episodes::import_eb::SKILLS) {
        bail!(
            "--protocol embodiedbench asks in EmbodiedBench's skill protocol, and episode {} acts through function \
             calls: run a skill pack (pack import-eb, or the eb-alf-house / eb-hab-house packs)",
            e.id
        );
    }
    let mut options: EbOptions = match config.protocol_args.as_deref() {
        None => EbOptions::default(),
        Some(text) => serde_json::from_str(text).with_context(|| {
            "--protocol-args: not EmbodiedBench's planner options (a JSON object of n_shots, env_feedback, \
             language_only, client)"
        })?,
    };
    // Its evaluators' check_config_valid.
    if options.chat_history && options.multistep > 0 {
        bail!("--protocol-args: only one of multistep and chat_history can be on, as in EmbodiedBench");
    }
    if options.language_only && options.multistep > 0 {
        eprintln!("note: language_only sends no frames, so multistep is off (as EmbodiedBench sets it)");
        options.multistep = 0;
    }
    if config.image_format != praxis_agent::prompt::ImageFormat::Png && !options.language_only {
        bail!("EmbodiedBench's planner sends PNG frames: leave --image-format at png with --protocol embodiedbench");
    }
    let client = match options.client.or_else(|| EbClient::from_model_name(model)) {
        Some(c) => c,
        None => bail!(
            "EmbodiedBench picks its client by the model's name, and {model:?} is none it knows: pass \
             --protocol-args '{{\"client\": \"qwen2-vl-7b\"}}' with the client whose requests to send (one of {})",
            EbClient::NAMES
        ),
    };
    build(options, client, settings)
}

#[cfg(feature = "python")]
fn build(options: EbOptions, client: EbClient, settings: &mut ModelSettings) -> Result<()> {
    use praxis_agent::eb_protocol::{EbTexts, EmbodiedBench};
    use praxis_agent::model_settings::EbRuntime;

    let read = |function: &str| {
        praxis_python::call_json("praxis_sims.eb_protocol", function)
            .with_context(|| "reading EmbodiedBench's planner from its installed package")
    };
    let texts: EbTexts = serde_json::from_value(read("read")?).context("praxis_sims.eb_protocol.read()")?;
    let sha256 = read("fingerprint")?.as_str().unwrap_or_default().to_string();
    if client.appends_template() && texts.templates.is_none() {
        bail!(
            "EmbodiedBench's {} client appends its output template, which could not be read from \
             embodiedbench.planner.planner_utils: {}",
            client.as_str(),
            texts.templates_error.as_deref().unwrap_or("unknown error")
        );
    }
    let kwargs = serde_json::json!({
        "n_shots": options.n_shots,
        "chat_history": options.chat_history,
        "language_only": options.language_only,
        "env_feedback": options.env_feedback,
    });
    let planner = praxis_python::PyService::start("praxis_sims.eb_protocol", "Planner", &kwargs)
        .context("loading EmbodiedBench's planner")?;
    let protocol = EmbodiedBench { options, client, texts, sha256, prompts: Arc::new(PyPlanner(planner)) };
    settings.protocol = protocol.record();
    settings.embodiedbench = Some(EbRuntime(Arc::new(protocol)));
    Ok(())
}

/// VIGIL's options for its prompt text (`--protocol-args`): the agent profile and its prompt policy, as `vigil run`
/// names them.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct VigilArgs {
    #[serde(default)]
    profile: Option<String>,
    #[serde(default)]
    prompt_policy_name: Option<String>,
    #[serde(default)]
    prompt_policy_version: Option<String>,
}

fn vigil(config: &RunConfig, episodes: &[Episode], settings: &mut ModelSettings) -> Result<()> {
    if let Some(e) = episodes.iter().find(|e| e.interface.as_str() != praxis_agent::interface::Vigil.name()) {
        bail!(
            "--protocol vigil asks with VIGIL's own prompt text, and episode {} is in the {} interface: run a pack              in VIGIL's interface (episodes/packs/vigil-house.jsonl, house-mini.jsonl)",
            e.id,
            e.interface.as_str()
        );
    }
    let args: VigilArgs = match config.protocol_args.as_deref() {
        None => VigilArgs::default(),
        Some(text) => serde_json::from_str(text).with_context(|| {
            "--protocol-args: not VIGIL's prompt options (a JSON object of profile, prompt_policy_name, \
             prompt_policy_version)"
        })?,
    };
    let option = |key: &str| config.interface_options.get(key).cloned().unwrap_or(serde_json::Value::Null);
    let kwargs = serde_json::json!({
        "profile": args.profile,
        "prompt_policy_name": args.prompt_policy_name,
        "prompt_policy_version": args.prompt_policy_version,
        "coord_mode": option("coord_mode"),
        "coord_prompt_mode": option("coord_prompt_mode"),
    });
    build_vigil(&kwargs, settings)
}

#[cfg(feature = "python")]
fn build_vigil(kwargs: &serde_json::Value, settings: &mut ModelSettings) -> Result<()> {
    use praxis_agent::vigil_protocol::{VigilRecord, VigilRuntime};

    let texts = praxis_python::PyService::start("praxis_sims.vigil_protocol", "Texts", kwargs)
        .context("loading VIGIL's prompt text from its installed package (pip install -e . in VIGIL's checkout)")?;
    let record = texts.call("record", &serde_json::json!([])).context("reading VIGIL's prompt policy")?;
    let record: VigilRecord = serde_json::from_value(record).context("praxis_sims.vigil_protocol's record()")?;
    settings.protocol = praxis_agent::eb_protocol::Protocol::Vigil(Box::new(record));
    settings.vigil = Some(VigilRuntime(Arc::new(PyVigilTexts(texts))));
    Ok(())
}

#[cfg(not(feature = "python"))]
fn build_vigil(_: &serde_json::Value, _: &mut ModelSettings) -> Result<()> {
    bail!("--protocol vigil reads VIGIL's prompt text through Python: build praxis with --features python")
}

/// The installed VIGIL's `vigil.agent.prompts`, called through the bridge.
#[cfg(feature = "python")]
struct PyVigilTexts(praxis_python::PyService);

#[cfg(feature = "python")]
impl PyVigilTexts {
    fn text(&self, method: &str, args: &serde_json::Value) -> Result<String, praxis_agent::vigil_protocol::TextsError> {
        let fail = |message: String| praxis_agent::vigil_protocol::TextsError { message };
        let value = self.0.call(method, args).map_err(|e| fail(e.to_string()))?;
        value.as_str().map(str::to_string).ok_or_else(|| fail(format!("{method} returned {value}, no text")))
    }
}

#[cfg(feature = "python")]
impl praxis_agent::vigil_protocol::VigilTexts for PyVigilTexts {
    fn system_prompt(&self, instruction: &str) -> Result<String, praxis_agent::vigil_protocol::TextsError> {
        self.text("system_prompt", &serde_json::json!([instruction]))
    }

    fn observation_text(
        &self,
        step_index: u32,
        previous_action: Option<&str>,
        frame: (u32, u32),
        tail: bool,
    ) -> Result<String, praxis_agent::vigil_protocol::TextsError> {
        self.text("observation_text", &serde_json::json!([step_index, previous_action, frame.0, frame.1, tail]))
    }
}

#[cfg(not(feature = "python"))]
fn build(_: EbOptions, _: EbClient, _: &mut ModelSettings) -> Result<()> {
    bail!("--protocol embodiedbench reads EmbodiedBench's planner through Python: build praxis with --features python")
}

/// The installed planner's `process_prompt`, called through the bridge.
#[cfg(feature = "python")]
struct PyPlanner(praxis_python::PyService);

#[cfg(feature = "python")]
impl PlannerPrompts for PyPlanner {
    fn prompt(&self, turn: &PlannerTurn<'_>) -> Result<String, PlannerError> {
        let args = serde_json::json!([turn.suite, turn.subset, turn.actions, turn.instruction, turn.history]);
        let text = self.0.call("prompt", &args).map_err(|e| PlannerError(e.to_string()))?;
        text.as_str()
            .map(str::to_string)
            .ok_or_else(|| PlannerError(format!("process_prompt returned {text}, no text")))
    }
}
