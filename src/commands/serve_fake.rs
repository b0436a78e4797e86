//! `praxis serve-fake`: the fake model server, until Ctrl-C.

use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use praxis_fake_server::{FakeMode, FakeModelServer, FakeTokens, Faults, Hostile, ReplyShape, ScriptedReply};

use crate::cli::ServeFakeArgs;

pub fn run(args: ServeFakeArgs) -> Result<ExitCode> {
    let mode = match (&args.pack, &args.script) {
        (None, None) if args.hostile.is_some() => {
            let name = args.hostile.as_deref().unwrap_or_default();
            let names: Vec<&str> = Hostile::ALL.iter().map(|h| h.name()).collect();
            let kind = Hostile::parse(name)
                .with_context(|| format!("unknown --hostile {name:?}: use one of {}", names.join(", ")))?;
            FakeMode::Hostile { kind, on_models: args.hostile_models }
        }
        (Some(pack), None) => {
            let loaded = praxis_episodes::read_pack(pack)?;
            let shape: ReplyShape = serde_json::from_value(serde_json::Value::String(args.shape.clone()))
                .with_context(|| format!("unknown --shape {:?}: use tool_calls, reasoning_content, hermes, qwen_xml, answer_text or fenced_json", args.shape))?;
            FakeMode::Oracle { episodes: loaded.episodes, shape }
        }
        (None, Some(script)) => {
            let text = std::fs::read_to_string(script).with_context(|| format!("reading {}", script.display()))?;
            let replies: Vec<ScriptedReply> = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a list of scripted replies", script.display()))?;
            FakeMode::Scripted { replies, cycle: true }
        }
        _ => bail!("give exactly one of --pack (oracle answers), --script (scripted replies) or --hostile KIND"),
    };
    let faults = Faults { rate: args.fault_rate, latency_ms: args.latency_ms, stall_ms: 2_000 };
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async {
        let tokens = FakeTokens { rewrite_history: args.rewrite_history, ..FakeTokens::default() };
        let server = FakeModelServer::start_with_tokens(mode, faults, args.port, false, tokens)
            .await
            .context("starting the fake server")?;
        eprintln!("FakeModelServer (no model) listening on {} ; stop with Ctrl-C", server.base_url());
        tokio::signal::ctrl_c().await.ok();
        Ok::<_, anyhow::Error>(())
    })?;
    Ok(ExitCode::SUCCESS)
}
