//! The `praxis` command line: parse arguments, run the command, report an error once.

#[cfg(test)]
mod architecture_tests;
mod cli;
mod commands;
mod config;
mod setting_values;
mod settings;

use clap::Parser;

fn main() -> std::process::ExitCode {
    quiet_on_closed_stdout();
    log_to_stderr();
    let cli = cli::Cli::parse();
    match commands::dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            // Engines requeue on one status and give up on the other (see commands::EXIT_RETRY).
            let retry = e.downcast_ref::<commands::Retryable>().is_some();
            std::process::ExitCode::from(if retry { commands::EXIT_RETRY } else { 2 })
        }
    }
}

/// The libraries' warnings (a repaired results file, a recording that stopped) go to stderr; `PRAXIS_LOG` takes
/// tracing's filter syntax for more (`PRAXIS_LOG=praxis_agent=debug` shows each retry).
fn log_to_stderr() {
    use std::io::IsTerminal;
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_env("PRAXIS_LOG").unwrap_or_else(|_| EnvFilter::new("warn"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .without_time()
        .with_target(false)
        .init();
}

/// `praxis bench | head` closes stdout early: `println!` then panics with a broken pipe. Exit quietly instead,
/// as a command killed by SIGPIPE would (status 141); everything a run has finished is already on disk. Rust ignores
/// SIGPIPE so that sockets report EPIPE as errors, which the model client and Python backends rely on, so the
/// signal itself is left alone.
fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}
