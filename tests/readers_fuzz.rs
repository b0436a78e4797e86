//! Every reader of outside bytes, fuzzed on stable Rust with proptest: arbitrary bytes and structured mutations of
//! real files (truncated, bit-flipped, spliced, with bytes inserted). No panic, no hang, no unbounded allocation:
//! each input ends in a value or a typed error. (The reply parser has its own properties in praxis-agent; the
//! TOML run config in the CLI's unit tests.)
//!
//! CI runs proptest's default 256 cases per property; a long pass sets `PROPTEST_CASES` (see the README).

use std::path::Path;
use std::sync::OnceLock;

use praxis_agent::actor::PolicyKind;
use praxis_episodes::record::RecordMode;
use proptest::prelude::*;

use crate::support::{calls_mini, house_envs, root, run_policy};

/// A real file changed the ways files get damaged.
fn mutated(base: &'static [u8]) -> impl Strategy<Value = Vec<u8>> {
    let n = base.len().max(1);
    prop_oneof![
        (0..n).prop_map(move |cut| base[..cut].to_vec()),
        proptest::collection::vec((0..n, 0u8..8), 1..16).prop_map(move |flips| {
            let mut b = base.to_vec();
            for (at, bit) in flips {
                if let Some(x) = b.get_mut(at) {
                    *x ^= 1 << bit;
                }
            }
            b
        }),
        (0..n, 0..n, 0..n).prop_map(move |(a, b, at)| {
            let (lo, hi) = (a.min(b), a.max(b));
            let mut out = base[..at].to_vec();
            out.extend_from_slice(&base[lo..hi]);
            out.extend_from_slice(&base[at..]);
            out
        }),
        (0..n, proptest::collection::vec(any::<u8>(), 1..64)).prop_map(move |(at, junk)| {
            let mut out = base[..at].to_vec();
            out.extend_from_slice(&junk);
            out.extend_from_slice(&base[at..]);
            out
        }),
        proptest::collection::vec(any::<u8>(), 0..512),
    ]
}

/// The first 12 episodes of calls-mini, as the pack file holds them.
fn pack_bytes() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let text = std::fs::read_to_string(root().join("episodes/packs/calls-mini.jsonl")).unwrap();
        text.lines().step_by(17).take(12).flat_map(|l| format!("{l}\n").into_bytes()).collect()
    })
}

/// A real run's results.jsonl and one episode's MCAP recording (an oracle run of 6 episodes).
fn run_files() -> &'static (Vec<u8>, Vec<u8>) {
    static FILES: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    FILES.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let episodes: Vec<_> = calls_mini().episodes.iter().step_by(33).cloned().collect();
        run_policy(PolicyKind::Oracle, &episodes, 2, RecordMode::Mcap, house_envs(), dir.path());
        let results = std::fs::read(dir.path().join("results.jsonl")).unwrap();
        let mcap = std::fs::read(dir.path().join("episodes").join(format!("{}.mcap", episodes[1].id))).unwrap();
        (results, mcap)
    })
}

fn results_bytes() -> &'static [u8] {
    &run_files().0
}

fn mcap_bytes() -> &'static [u8] {
    &run_files().1
}

proptest! {
    #[test]
    fn the_pack_reader_and_validation_take_any_bytes(bytes in mutated(pack_bytes())) {
        let path = Path::new("fuzzed.jsonl");
        if let Ok((episodes, lines)) = praxis_episodes::pack::parse_episodes(path, &bytes) {
            let manifest = praxis_episodes::pack::manifest_for("fuzzed", &episodes, &bytes, None);
            let pack = praxis_episodes::Pack { path: path.into(), manifest, episodes, lines };
            let _ = praxis_episodes::validate(&pack);
            for e in &pack.episodes {
                prop_assert!(praxis_episodes::check_name(&e.id).is_ok(), "a read id is a safe name");
            }
        }
    }

    #[test]
    fn the_results_reader_resume_and_merge_trust_takes_any_bytes(bytes in mutated(results_bytes())) {
        let text = String::from_utf8_lossy(&bytes);
        let path = Path::new("results.jsonl");
        if let Ok((rows, _)) = praxis_agent::run_dir::parse_results(path, &text) {
            // What the commands do with rows must not panic either.
            let scored: Vec<_> = rows.iter().map(|r| r.scored()).collect();
            let _ = praxis_agent::score::summary_table(
                &praxis_agent::score::aggregate(&scored),
                praxis_agent::score::Measures::WorldAndReport,
            );
            let _ = praxis_agent::score::compare::compare(&rows, &rows);
        }
    }

    #[test]
    fn the_recording_reader_and_rescore_take_any_bytes(bytes in mutated(mcap_bytes())) {
        if let Ok(rec) = praxis_episodes::recording_from_bytes(Path::new("fuzzed.mcap"), &bytes) {
            let _ = praxis_agent::replay::rescore(&rec);
        }
    }
}

/// The case the long pass found: a record inside a chunk that claims more bytes than the chunk holds made the mcap
/// crate panic (a subtraction overflow in its linear reader). It is an error naming the chunk now.
#[test]
fn a_chunk_whose_record_runs_past_it_is_an_error_not_a_panic() {
    let mut bytes = mcap_bytes().to_vec();
    // Walk the top-level records (opcode, u64 length, body) to the first chunk (opcode 6).
    let mut pos = 8;
    while bytes[pos] != 0x06 {
        pos += 9 + u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
    }
    let body = pos + 9;
    let clen = u32::from_le_bytes(bytes[body + 28..body + 32].try_into().unwrap()) as usize;
    let records_len = u64::from_le_bytes(bytes[body + 32 + clen..body + 40 + clen].try_into().unwrap());
    let first_inner = body + 40 + clen;
    // Longer than the chunk by 9 bytes, but within the file: the crate reads it, then its count of the chunk's
    // remaining bytes goes below zero.
    bytes[first_inner + 1..first_inner + 9].copy_from_slice(&records_len.to_le_bytes());
    let err = praxis_episodes::recording_from_bytes(Path::new("bad.mcap"), &bytes).unwrap_err().to_string();
    assert!(err.contains("bad.mcap") && err.contains("runs past the chunk"), "{err}");
}
