//! ARCHITECTURE.md's "libraries name no flags", checked against the command line itself: no string literal in a
//! library crate's code (tests aside) names a long flag of praxis's. A library reports what went wrong with its
//! own words; the CLI, which knows which flag sets what, adds the flag that fixes it.

use std::path::{Path, PathBuf};

use clap::CommandFactory;

/// Every long flag of every subcommand.
fn praxis_flags() -> Vec<String> {
    fn walk(cmd: &clap::Command, out: &mut Vec<String>) {
        for arg in cmd.get_arguments() {
            out.extend(arg.get_long().map(|l| format!("--{l}")));
            out.extend(arg.get_all_aliases().into_iter().flatten().map(|a| format!("--{a}")));
        }
        for sub in cmd.get_subcommands() {
            walk(sub, out);
        }
    }
    let mut out = Vec::new();
    walk(&crate::cli::Cli::command(), &mut out);
    out.retain(|f| f != "--help" && f != "--version");
    out.sort();
    out.dedup();
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The string literals of `code` before its first `#[cfg(test)]`, with comments left out, and the line each
/// starts on.
fn literals(code: &str) -> Vec<(usize, String)> {
    let code = code.split("#[cfg(test)]").next().unwrap_or("");
    let mut out = Vec::new();
    let mut chars = code.char_indices().peekable();
    let line_of = |at: usize| code[..at].matches('\n').count() + 1;
    while let Some((at, c)) = chars.next() {
        match c {
            '/' if chars.peek().is_some_and(|(_, n)| *n == '/') => {
                for (_, n) in chars.by_ref() {
                    if n == '\n' {
                        break;
                    }
                }
            }
            '\'' => {
                // A char literal ('"' among them) or a lifetime: skip a quoted char.
                let rest = &code[at + 1..];
                let len = if rest.starts_with('\\') { rest.find('\'').map(|i| i + 1) } else { Some(2) };
                if rest.chars().nth(1) == Some('\'') || rest.starts_with('\\') {
                    for _ in 0..len.unwrap_or(0) {
                        chars.next();
                    }
                }
            }
            '"' => {
                let mut text = String::new();
                let mut escaped = false;
                for (_, n) in chars.by_ref() {
                    match (escaped, n) {
                        (false, '\\') => escaped = true,
                        (false, '"') => break,
                        _ => {
                            escaped = false;
                            text.push(n);
                        }
                    }
                }
                out.push((line_of(at), text));
            }
            _ => {}
        }
    }
    out
}

#[test]
fn no_library_names_a_flag_of_praxis() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let flags = praxis_flags();
    assert!(flags.len() > 50, "found only {flags:?}");
    let libraries = ["agent", "envs", "episodes", "python-bridge"];
    let mut files = Vec::new();
    for dir in libraries {
        rust_files(&root.join(dir), &mut files);
    }
    files.retain(|f| {
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let path = f.to_string_lossy();
        !(name == "tests.rs" || name.ends_with("_tests.rs") || path.contains("/tests/") || path.contains("/fuzz/"))
    });
    assert!(files.len() > 100, "found only {} library files", files.len());
    let mut named = Vec::new();
    for file in &files {
        let code = std::fs::read_to_string(file).unwrap_or_default();
        for (line, text) in literals(&code) {
            for flag in &flags {
                let hit = text.match_indices(flag.as_str()).any(|(i, _)| {
                    let after = text[i + flag.len()..].chars().next();
                    !after.is_some_and(|c| c.is_ascii_alphanumeric() || c == '-')
                });
                if hit {
                    named.push(format!("{}:{line}: {flag}", file.strip_prefix(root).unwrap_or(file).display()));
                }
            }
        }
    }
    assert!(named.is_empty(), "library code names praxis's flags (say it in words; the CLI adds the flag):\n{}", {
        named.join("\n")
    });
}

#[test]
fn the_literal_reader_finds_strings_and_skips_comments() {
    let code = "let a = \"one --x\"; // \"not --y\"\nlet c = '\"'; let b = \"two \\\" --z\";\n#[cfg(test)]\n\"t\"";
    let found = literals(code);
    assert_eq!(found, [(1, "one --x".to_string()), (2, "two \" --z".to_string())]);
}
