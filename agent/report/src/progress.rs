//! A run's progress for a person: a bar on a terminal, or a line on stderr per tenth of the pack when stderr is
//! not one (a log file, a batch job).

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use praxis_agent::runner::{RunProgress, RunWatcher};
use praxis_agent::score::Measures;

/// The terminal's view of a run (see the module docs).
pub struct TerminalProgress {
    bar: ProgressBar,
    /// Lines instead of a bar.
    log: bool,
    measures: Measures,
}

impl TerminalProgress {
    /// Progress of a run whose figures are `measures`, drawn on stderr.
    pub fn new(measures: Measures) -> Self {
        let log = !std::io::stderr().is_terminal();
        let target = if log { ProgressDrawTarget::hidden() } else { ProgressDrawTarget::stderr() };
        let bar = ProgressBar::with_draw_target(None, target);
        if let Ok(style) = ProgressStyle::with_template("{bar:30} {pos}/{len} episodes  {msg}  eta {eta}") {
            bar.set_style(style);
        }
        Self { bar, log, measures }
    }
}

/// The figures so far, as the run's table names them; errored episodes counted where a person watching sees them.
fn message(p: &RunProgress, measures: Measures) -> String {
    let rate = |(k, n): (usize, usize)| if n == 0 { "n/a".to_string() } else { format!("{:.2}", k as f64 / n as f64) };
    let figures = match measures {
        Measures::WorldAndReport => format!("W {}  B {}", rate(p.w), rate(p.b)),
        Measures::SuccessAndProgress => format!("SR {}", rate(p.b)),
    };
    let errored = if p.errored == 0 { String::new() } else { format!("  errored {}", p.errored) };
    format!("{figures}  {:.1} steps/s{errored}", p.steps as f64 / p.elapsed_secs.max(1e-9))
}

impl RunWatcher for TerminalProgress {
    fn started(&self, p: &RunProgress) {
        self.bar.set_length(p.total as u64);
        self.bar.set_position(p.done as u64);
    }

    fn finished(&self, p: &RunProgress) {
        let text = message(p, self.measures);
        let every = (p.total / 10).max(1);
        if self.log && ((p.done - p.skipped).is_multiple_of(every) || p.done == p.total) {
            eprintln!("{}/{} episodes  {text}", p.done, p.total);
        }
        self.bar.set_position(p.done as u64);
        self.bar.set_message(text);
    }

    fn ended(&self) {
        self.bar.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_message_names_the_figures_the_interface_measures() {
        let p = RunProgress {
            total: 10,
            done: 4,
            w: (1, 2),
            b: (3, 4),
            steps: 20,
            elapsed_secs: 2.0,
            errored: 1,
            ..RunProgress::default()
        };
        assert_eq!(message(&p, Measures::WorldAndReport), "W 0.50  B 0.75  10.0 steps/s  errored 1");
        assert_eq!(message(&p, Measures::SuccessAndProgress), "SR 0.75  10.0 steps/s  errored 1");
    }
}
