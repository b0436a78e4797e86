//! The `praxis` binary as a user runs it.

use crate::support::{praxis, root};

#[test]
fn validate_and_show_the_committed_pack() {
    let pack = root().join("episodes/packs/calls-mini.jsonl");
    let out = praxis().args(["pack", "validate"]).arg(&pack).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("200 episodes, valid"));
    let out = praxis().args(["pack", "show"]).arg(&pack).args(["--episode", "SI-000"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("instruction:") && text.contains("goal:"), "{text}");
}

#[test]
fn run_writes_a_run_directory_and_a_table() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let out = praxis()
        .arg("run")
        .arg(root().join("episodes/packs/calls-mini.jsonl"))
        .args(["--policy", "oracle", "--families", "PG,SV", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("| PG ") && stdout.contains("| SV ") && stdout.contains("| all "), "{stdout}");
    let results = std::fs::read_to_string(out_dir.join("results.jsonl")).unwrap();
    assert_eq!(results.lines().count(), 50);
    let first: serde_json::Value = serde_json::from_str(results.lines().next().unwrap()).unwrap();
    for key in ["id", "family", "w", "b", "outcome", "steps"] {
        assert!(first.get(key).is_some(), "results rows carry {key}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["overall"]["b"]["value"], 1.0);
    // `praxis summary` prints the same table from results.jsonl alone (as for a run still going).
    let again = praxis().arg("summary").arg(&out_dir).output().unwrap();
    let text = String::from_utf8_lossy(&again.stdout);
    let md = std::fs::read_to_string(out_dir.join("summary.md")).unwrap();
    let table = md.split_once("\n\n").unwrap().1;
    assert!(again.status.success() && text.contains("50 episode(s) finished") && text.contains(table), "{text}");
}

#[test]
fn a_malformed_pack_runs_nothing_and_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let pack = dir.path().join("bad.jsonl");
    let good = std::fs::read_to_string(root().join("episodes/packs/calls-mini.jsonl")).unwrap();
    let first_two: Vec<&str> = good.lines().take(2).collect();
    std::fs::write(&pack, format!("{}\n{}\n{{not json\n", first_two[0], first_two[1])).unwrap();
    let out_dir = dir.path().join("run");
    let out = praxis().arg("run").arg(&pack).args(["--policy", "random", "--out"]).arg(&out_dir).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bad.jsonl:3:"), "{stderr}");
    assert!(!out_dir.exists(), "nothing ran");
    let out = praxis().args(["run"]).arg(root().join("episodes/packs/calls-mini.jsonl")).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("--policy"), "says what is missing");
}

#[test]
fn compare_pairs_two_runs_of_a_pack_and_refuses_two_packs() {
    let dir = tempfile::tempdir().unwrap();
    let run = |pack: &std::path::Path, policy: &str, out: &str| {
        let out_dir = dir.path().join(out);
        let done = praxis()
            .arg("run")
            .arg(pack)
            .args(["--policy", policy, "--families", "PG,SV", "--out"])
            .arg(&out_dir)
            .output()
            .unwrap();
        assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
        out_dir
    };
    let mini = root().join("episodes/packs/calls-mini.jsonl");
    let (oracle, random) = (run(&mini, "oracle", "oracle"), run(&mini, "random", "random"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(oracle.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["pack"]["name"], "calls-mini", "summary.json names its pack");

    let table = praxis().arg("compare").arg(&oracle).arg(&random).output().unwrap();
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(table.status.success(), "{}", String::from_utf8_lossy(&table.stderr));
    assert!(text.contains("- actor: policy oracle (run 1) vs policy random (run 2)"), "fingerprints first: {text}");
    assert!(
        text.contains("50 episodes paired, 0 errored in either run") && text.contains("| all  |    50 |"),
        "{text}"
    );
    let listed = praxis().arg("compare").arg(&oracle).arg(&random).arg("--episodes").output().unwrap();
    let text = String::from_utf8_lossy(&listed.stdout);
    assert!(text.contains("PG B run 1 only (") && text.contains(" PG-000"), "the episodes to replay: {text}");
    let json = praxis().arg("compare").arg(&oracle).arg(random.join("results.jsonl")).arg("--json").output().unwrap();
    let c: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let b = &c["overall"]["b"];
    assert_eq!((b["pairs"].as_u64(), b["run_1"].as_u64()), (Some(50), Some(50)), "{c}");
    assert!(b["run_2"].as_u64().unwrap() < 25 && b["p_value"].as_f64().unwrap() < 1e-6, "{c}");
    let same = praxis().arg("compare").arg(&oracle).arg(&oracle).arg("--json").output().unwrap();
    let c: serde_json::Value = serde_json::from_slice(&same.stdout).unwrap();
    assert_eq!(c["overall"]["b"]["p_value"], 1.0, "a run against itself: no discordant episode");

    // A run still going can end in a half-written row: it is left out, not an error.
    let text = std::fs::read_to_string(random.join("results.jsonl")).unwrap();
    std::fs::write(random.join("results.jsonl"), &text[..text.len() - 30]).unwrap();
    let torn = praxis().arg("compare").arg(&oracle).arg(&random).output().unwrap();
    let stdout = String::from_utf8_lossy(&torn.stdout);
    assert!(torn.status.success() && stdout.contains("49 episodes paired"), "{stdout}");
    assert!(String::from_utf8_lossy(&torn.stderr).contains("results.jsonl:50: a row still being written"));

    let other = dir.path().join("other.jsonl");
    let made = praxis()
        .args([
            "pack",
            "generate",
            "--suite",
            "calls",
            "--families",
            "PG,SV",
            "--per-family",
            "4",
            "--seed",
            "7",
            "--out",
        ])
        .arg(&other)
        .output()
        .unwrap();
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let elsewhere = run(&other, "oracle", "other");
    let refused = praxis().arg("compare").arg(&oracle).arg(&elsewhere).output().unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("different packs"), "{stderr}");
}
