//! Sharded runs as a cluster engine runs them: shard processes writing under one run directory, one killed and
//! started again, then `praxis merge`, which must give the bytes of a single-process run.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use praxis_episodes::shard::Shard;
use proptest::prelude::*;

use crate::support::{calls_mini, praxis, root};

fn pack() -> PathBuf {
    root().join("episodes/packs/calls-mini.jsonl")
}

/// `praxis run` of calls-mini's PG, SV and AI episodes (75) against the fake server at `url`, into `out`.
fn run_cmd(url: &str, out: &Path, extra: &[&str]) -> Command {
    let mut c = praxis();
    c.arg("run").arg(pack()).args([
        "--families",
        "PG,SV,AI",
        "--model-url",
        url,
        "--model",
        "fake",
        "--concurrency",
        "2",
    ]);
    c.args(["--record", "none", "--out"]).arg(out).args(extra);
    c
}

fn lines(path: &Path) -> usize {
    std::fs::read_to_string(path).map_or(0, |t| t.lines().count())
}

#[test]
fn four_shards_one_killed_and_restarted_merge_to_the_bytes_of_one_run() {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let episodes = calls_mini().episodes.clone();
    let server = runtime
        .block_on(praxis_fake_server::FakeModelServer::start(
            praxis_fake_server::FakeMode::Oracle { episodes, shape: praxis_fake_server::ReplyShape::ToolCalls },
            praxis_fake_server::Faults::default(),
            0,
            false,
        ))
        .unwrap();
    let url = server.base_url();
    let dir = tempfile::tempdir().unwrap();
    let (single, sharded) = (dir.path().join("single"), dir.path().join("sharded"));
    let out = run_cmd(&url, &single, &[]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let spawn = |i: u32, attempt: &str| -> Child {
        run_cmd(&url, &sharded, &["--shard", &format!("{i}/4")])
            .env("PRAXIS_ATTEMPT", attempt)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    let mut children: Vec<Child> = (0..4).map(|i| spawn(i, "first")).collect();
    // Shard 2 is killed once a few of its rows are written, then started again as a new attempt.
    let rows = sharded.join("shards/2-of-4/attempts/first/results.jsonl");
    let started = std::time::Instant::now();
    while lines(&rows) < 3 && started.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    children[2].kill().unwrap();
    children[2].wait().unwrap();
    let written_before_kill = lines(&rows);
    for (i, c) in children.iter_mut().enumerate() {
        if i != 2 {
            assert!(c.wait().unwrap().success(), "shard {i}");
        }
    }
    // Before shard 2 completes, merge refuses and names it.
    let early = praxis().arg("merge").arg(&sharded).output().unwrap();
    let stderr = String::from_utf8_lossy(&early.stderr);
    assert_eq!(early.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("2-of-4") && stderr.contains("sbatch --array=2 with PRAXIS_NUM_SHARDS=4"), "{stderr}");
    let again = run_cmd(&url, &sharded, &["--shard", "2/4"]).env("PRAXIS_ATTEMPT", "second").output().unwrap();
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{stderr}");
    assert!(stderr.contains(&format!("{written_before_kill} finished by earlier attempts")), "{stderr}");
    // A complete shard resubmitted costs nothing.
    let done = run_cmd(&url, &sharded, &["--shard", "2/4"]).env("PRAXIS_ATTEMPT", "third").output().unwrap();
    assert!(done.status.success() && String::from_utf8_lossy(&done.stdout).contains("is complete"));
    assert!(!sharded.join("shards/2-of-4/attempts/third").exists(), "and writes nothing");

    let merged = praxis().arg("merge").arg(&sharded).output().unwrap();
    assert!(merged.status.success(), "{}", String::from_utf8_lossy(&merged.stderr));
    let bytes = |d: &Path| std::fs::read(d.join("results.jsonl")).unwrap();
    assert_eq!(bytes(&sharded), bytes(&single), "the merged results are the single run's, byte for byte");
    let first = std::fs::read(sharded.join("summary.json")).unwrap();
    assert!(praxis().arg("merge").arg(&sharded).output().unwrap().status.success());
    assert_eq!(bytes(&sharded), bytes(&single));
    assert_eq!(std::fs::read(sharded.join("summary.json")).unwrap(), first, "merging again changes nothing");
    let summary = praxis().arg("summary").arg(&sharded).output().unwrap();
    assert!(String::from_utf8_lossy(&summary.stdout).contains("75 episode(s) finished of 75"));
    let compare = praxis().arg("compare").arg(&single).arg(&sharded).output().unwrap();
    assert!(compare.status.success() && String::from_utf8_lossy(&compare.stdout).contains("75 episodes paired"));

    // Refusals: a shard of another run (other families), and a shard count that overlaps.
    let other = dir.path().join("other");
    let out = praxis()
        .arg("run")
        .arg(pack())
        .args(["--families", "PG,SV", "--model-url", &url, "--model", "fake", "--record", "none", "--shard", "1/4"])
        .arg("--out")
        .arg(&other)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mixed = dir.path().join("mixed");
    copy_dir(&sharded.join("shards"), &mixed.join("shards"));
    std::fs::remove_dir_all(mixed.join("shards/1-of-4")).unwrap();
    copy_dir(&other.join("shards/1-of-4"), &mixed.join("shards/1-of-4"));
    let refused = praxis().arg("merge").arg(&mixed).output().unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        refused.status.code() == Some(2) && stderr.contains("another run") && stderr.contains("episodes"),
        "{stderr}"
    );
    let overlap = dir.path().join("overlap");
    copy_dir(&sharded.join("shards"), &overlap.join("shards"));
    copy_dir(&sharded.join("shards/0-of-4"), &overlap.join("shards/0-of-2"));
    let refused = praxis().arg("merge").arg(&overlap).output().unwrap();
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(refused.status.code() == Some(2) && stderr.contains("one shard count"), "{stderr}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dst = to.join(p.file_name().unwrap());
        if p.is_dir() { copy_dir(&p, &dst) } else { std::fs::copy(&p, &dst).map(|_| ()).unwrap() }
    }
}

/// Every episode in exactly one shard and sizes within one of each other, for N = 1 to 64.
#[test]
fn assignment_is_a_balanced_partition_for_every_count_up_to_64() {
    let episodes = &calls_mini().episodes;
    for count in 1..=64u32 {
        let shards = praxis_episodes::shard::partition(episodes, count);
        let mut seen = std::collections::BTreeSet::new();
        for (index, mine) in shards.iter().enumerate() {
            for e in mine {
                assert!(seen.insert(e.id.as_str()), "{} in two of {count} shards", e.id);
            }
            if [1, 4, 64].contains(&count) {
                let one: Vec<&str> =
                    Shard { index: index as u32, count }.select(episodes).iter().map(|e| e.id.as_str()).collect();
                assert_eq!(one, mine.iter().map(|e| e.id.as_str()).collect::<Vec<_>>());
            }
        }
        assert_eq!(seen.len(), episodes.len(), "N = {count}");
        let sizes: Vec<usize> = shards.iter().map(Vec::len).collect();
        assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1, "N = {count}: {sizes:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]
    /// The same shards whatever the order of the pack's lines.
    #[test]
    fn assignment_is_independent_of_line_order(count in 1u32..=64, seed in any::<u64>()) {
        let episodes = &calls_mini().episodes;
        let mut shuffled = episodes.clone();
        let mut state = seed | 1;
        for i in (1..shuffled.len()).rev() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            shuffled.swap(i, (state % (i as u64 + 1)) as usize);
        }
        let ids = |shards: Vec<Vec<&praxis_episodes::Episode>>| -> Vec<Vec<String>> {
            shards.into_iter().map(|s| { let mut v: Vec<String> = s.iter().map(|e| e.id.clone()).collect(); v.sort(); v }).collect()
        };
        let (a, b) = (praxis_episodes::shard::partition(episodes, count), praxis_episodes::shard::partition(&shuffled, count));
        prop_assert_eq!(ids(a), ids(b));
    }
}
