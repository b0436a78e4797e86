//! The summary files of a finished run: `summary.json` (the figures, `pack`, and extra ones such as a model run's
//! usage; keys sorted), `summary.md` (a header and the table) and `summary.svg` (the chart).

use std::path::{Path, PathBuf};

use praxis_agent::results::{PackId, summary_json};
use praxis_agent::score::{Measures, Summary, summary_table};

/// Why a summary file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SummaryError {
    /// Writing the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
    /// The figures do not serialise (a non-finite number).
    #[error("{path}: the summary cannot be written as JSON: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What failed.
        source: serde_json::Error,
    },
}

/// Writes the summaries of a finished run into `dir`, its figures being what `measures` says; `appendix` (a
/// benchmark's own tables) follows praxis's table in summary.md.
pub fn write_summaries(
    dir: &Path,
    pack: &PackId,
    summary: &Summary,
    measures: Measures,
    header: &str,
    extra: &[(&str, serde_json::Value)],
    appendix: &str,
) -> Result<(), SummaryError> {
    let write = |name: &str, text: String| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| SummaryError::Io { path, source })
    };
    let json = summary_json(pack, summary, extra)
        .map_err(|source| SummaryError::Json { path: dir.join("summary.json"), source })?;
    write("summary.json", json)?;
    write("summary.md", format!("{header}\n\n{}{appendix}", summary_table(summary, measures)))?;
    let title = format!("{} ({} episodes)", pack.name, summary.overall.episodes);
    write("summary.svg", crate::chart::summary_svg(&title, &[("", summary)], measures))
}
