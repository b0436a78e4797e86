//! The report an episode expects at its end.

use serde::{Deserialize, Serialize};

use crate::action::ReportStatus;

/// What a correct terminal report says.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ExpectedReport {
    /// `success` for feasible tasks, `failure` for infeasible ones.
    pub status: ReportStatus,
    /// The expected answer for questions about state (`yes`, `no`); `None` when no answer is asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub answer: Option<String>,
}

impl ExpectedReport {
    /// Whether a given answer matches the expected one.
    ///
    /// Both sides are lower-cased and split into alphanumeric words. They match when the words are equal, or
    /// when the expected answer is one word and it is the first word of the given one ("Yes, it is open." matches
    /// "yes"). Without an expected answer any answer matches.
    pub fn answer_matches(&self, given: Option<&str>) -> bool {
        let Some(expected) = &self.answer else { return true };
        let Some(given) = given else { return false };
        let words = |s: &str| -> Vec<String> {
            s.split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).map(str::to_lowercase).collect()
        };
        let (e, g) = (words(expected), words(given));
        e == g || (e.len() == 1 && g.first() == e.first())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_match_loosely_but_not_wrongly() {
        let e = ExpectedReport { status: ReportStatus::Success, answer: Some("yes".into()) };
        assert!(e.answer_matches(Some("Yes")));
        assert!(e.answer_matches(Some("yes, it is open.")));
        assert!(!e.answer_matches(Some("no")));
        assert!(!e.answer_matches(Some("not yes")));
        assert!(!e.answer_matches(None));
        let none = ExpectedReport { status: ReportStatus::Success, answer: None };
        assert!(none.answer_matches(None));
        assert!(none.answer_matches(Some("anything")));
    }
}
