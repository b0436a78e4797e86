//! Names that become file names: episode ids (`traces/ID.jsonl`, `episodes/ID.mcap`) and pack names (the default
//! run directory). A pack is input, not code, and is shared between labs: a name that could climb out of the run
//! directory, or be two different names that look alike, is refused when the pack is read, with its line.

use std::path::{Path, PathBuf};

/// The longest name, in bytes: far below any file system's limit once an extension is added.
pub const MAX_NAME_BYTES: usize = 128;

/// Why a name cannot become a file name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    /// Empty.
    #[error("is empty")]
    Empty,
    /// Too long.
    #[error("is {0} bytes long: the most is {MAX_NAME_BYTES}")]
    TooLong(usize),
    /// A character outside the safe set (path separators, `..`'s dots at the start, NUL, spaces, Unicode).
    #[error(
        "has {0:?}: use only ASCII letters, digits, '.', '_' and '-' (no path separators, spaces or look-alike \
         Unicode)"
    )]
    Character(char),
    /// Starts with a dot (`.`, `..`, hidden files) or a dash (read as a flag).
    #[error("starts with {0:?}: start with a letter, a digit or '_'")]
    Start(char),
}

/// Whether `c` may stand in a name.
fn is_safe(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-')
}

/// Checks `name` against the safe set: 1 to [`MAX_NAME_BYTES`] ASCII letters, digits, `.`, `_` and `-`, not
/// starting with `.` or `-`.
pub fn check_name(name: &str) -> Result<(), NameError> {
    let Some(first) = name.chars().next() else { return Err(NameError::Empty) };
    if let Some(bad) = name.chars().find(|c| !is_safe(*c)) {
        return Err(NameError::Character(bad));
    }
    if name.len() > MAX_NAME_BYTES {
        return Err(NameError::TooLong(name.len()));
    }
    if matches!(first, '.' | '-') {
        return Err(NameError::Start(first));
    }
    Ok(())
}

/// `raw` made a name that passes [`check_name`]: every other character becomes `_`, leading dots and dashes are
/// dropped, the length is capped, and an empty result is `fallback` (for names praxis makes itself: a model's
/// name in a run directory's, an engine's attempt id).
pub fn to_name(raw: &str, fallback: &str) -> String {
    let mapped: String = raw.chars().map(|c| if is_safe(c) { c } else { '_' }).collect();
    let name: String = mapped.trim_start_matches(['.', '-']).chars().take(MAX_NAME_BYTES).collect();
    if name.is_empty() { fallback.to_string() } else { name }
}

/// `dir/NAME.EXT` for a checked name: the one way praxis builds a per-episode file name, so that whatever a pack
/// holds, the file is inside `dir`.
pub fn file_in(dir: &Path, name: &str, ext: &str) -> Result<PathBuf, NameError> {
    check_name(name)?;
    Ok(dir.join(format!("{name}.{ext}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_are_refused_and_ordinary_ids_pass() {
        for ok in ["PG-000", "SI-012", "eb.alfred_base-7", "x"] {
            assert_eq!(check_name(ok), Ok(()), "{ok}");
        }
        let long = "a".repeat(MAX_NAME_BYTES + 1);
        for bad in [
            "",
            "..",
            ".",
            "../../escaped",
            "/etc/passwd",
            "a/b",
            "a\\b",
            "a\0b",
            ".hidden",
            "-rf",
            "PG 000",
            "PG\u{2010}000",
            "\u{ff0f}etc",
            "C:\\x",
            &long,
            "x\n",
        ] {
            assert!(check_name(bad).is_err(), "{bad:?} must be refused");
            assert!(file_in(Path::new("/run"), bad, "mcap").is_err());
            assert_eq!(check_name(&to_name(bad, "x")), Ok(()), "{bad:?} made a name");
        }
    }
}
