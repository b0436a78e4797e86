//! praxis-report: what a person sees of a run, kept out of the libraries that do the work. The runner publishes
//! progress events ([`praxis_agent::runner::RunWatcher`]) and scoring returns figures
//! ([`praxis_agent::score::Summary`], with what they measure, [`praxis_agent::score::Measures`]); this crate turns
//! them into the progress bar or log lines ([`progress`]), the summary chart ([`chart`]) and the summary files of
//! a run directory ([`summaries`]). The CLI is its only user.

pub mod chart;
pub mod progress;
pub mod summaries;

pub use chart::summary_svg;
pub use progress::TerminalProgress;
pub use summaries::{SummaryError, write_summaries};
