//! MCAP recordings: every channel read back, exact frames, crash tolerance, rescore and re-simulation.

use praxis_agent::actor::ModelSettings;
use praxis_agent::episode_loop::LogFrames;
use praxis_agent::prompt::ImageFormat;
use praxis_agent::replay::resimulate;
use praxis_agent::runner::RunOptions;
use praxis_envs::{Action, Direction, Env};
use praxis_episodes::record::{RecordMode, RecordingSink};
use praxis_episodes::{McapRecorder, read_recording};
use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ReplyShape};

use crate::support::{calls_mini, house, house_envs, praxis, project_python, run_on_fake};

/// Records a few episodes (PNG frames, so they compare exactly) into `dir` and returns their ids.
fn record(dir: &std::path::Path) -> Vec<String> {
    record_with(dir, None)
}

fn record_with(dir: &std::path::Path, log_frames: Option<LogFrames>) -> Vec<String> {
    let episodes: Vec<_> = ["SM-000", "CR-002", "SV-001", "PG-003"]
        .iter()
        .map(|id| calls_mini().episodes.iter().find(|e| &e.id == id).unwrap().clone())
        .collect();
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let server = FakeModelServer::start(
            FakeMode::Oracle { episodes: episodes.clone(), shape: ReplyShape::QwenXml },
            Faults::default(),
            0,
            false,
        )
        .await
        .unwrap();
        let mut config = ModelSettings::default();
        config.prompt.image_format = ImageFormat::Png;
        let options =
            RunOptions { concurrency: 4, record: RecordMode::Mcap, log_frames, ..RunOptions::new(house_envs()) };
        run_on_fake(&server.base_url(), &episodes, &config, dir, &options).await;
    });
    episodes.iter().map(|e| e.id.clone()).collect()
}

#[test]
fn recordings_read_back_with_every_channel_and_exact_frames() {
    let dir = tempfile::tempdir().unwrap();
    let overlays = crate::support::artefacts("replay-overlay");
    for id in record(dir.path()) {
        let path = dir.path().join("episodes").join(format!("{id}.mcap"));
        let rec = read_recording(&path).unwrap();
        assert_eq!(rec.header.episode.id, id);
        assert_eq!(rec.header.pack_sha256, calls_mini().manifest.sha256);
        assert!(rec.summary.as_ref().is_some_and(|s| s.b), "{id}");
        assert_eq!(rec.frames.len(), rec.steps.len() + 1, "a frame after reset and after every step");
        // Replaying the actions in a fresh world gives exactly the recorded frames.
        let mut world = praxis_house::HouseWorld::new(Default::default());
        let obs = world.reset(&rec.header.episode.task(), rec.header.seed).unwrap();
        assert_eq!(decode_png(&rec.frames[0]), *obs.frame.rgb, "{id}: first frame");
        for (s, bytes) in rec.steps.iter().zip(&rec.frames[1..]) {
            let step = world.step(s.action.as_ref().unwrap()).unwrap();
            assert_eq!(decode_png(bytes), *step.observation.frame.rgb, "{id} step {}", s.step);
            let m = s.model.as_ref().expect("every step here had a model call");
            assert!(
                m.request_text.contains("Task:") && m.raw_reply.as_deref().is_some_and(|r| r.contains("<function="))
            );
            assert!(!s.predicates.is_empty());
        }
        // The channels are the documented ones.
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let mut topics: Vec<String> = summary.channels.values().map(|c| c.topic.clone()).collect();
        topics.sort();
        assert_eq!(
            topics,
            [
                "/agent/action",
                "/camera/image",
                "/episode/header",
                "/episode/summary",
                "/model/reply",
                "/model/request",
                "/world/predicates"
            ]
        );
        let image = summary.channels.values().find(|c| c.topic == "/camera/image").unwrap();
        assert_eq!(image.schema.as_ref().unwrap().name, "foxglove.CompressedImage");
        // Frames with the clicks drawn on them, for a person to look at.
        let out = overlays.join(&id);
        let written = praxis_agent::replay::write_overlay_pngs(&rec, &out, &mut house()).unwrap();
        assert_eq!(written, rec.steps.len() + 1);
        for step in 0..written {
            let png = std::fs::read(out.join(format!("{step:03}.png"))).unwrap();
            assert!(png.starts_with(b"\x89PNG"), "{id} step {step}");
        }
    }
}

fn decode_png(bytes: &[u8]) -> Vec<u8> {
    let mut reader = png::Decoder::new(std::io::Cursor::new(bytes.to_vec())).read_info().unwrap();
    let mut out = vec![0; reader.output_buffer_size()];
    reader.next_frame(&mut out).unwrap();
    out
}

/// Width and height from a JPEG's start-of-frame marker.
fn jpeg_size(bytes: &[u8]) -> (u16, u16) {
    let at = bytes.windows(2).position(|w| w == [0xFF, 0xC0]).expect("a baseline JPEG");
    let h = u16::from_be_bytes([bytes[at + 5], bytes[at + 6]]);
    let w = u16::from_be_bytes([bytes[at + 7], bytes[at + 8]]);
    (w, h)
}

#[test]
fn log_frames_can_be_smaller_but_the_hash_is_of_what_the_model_saw() {
    let dir = tempfile::tempdir().unwrap();
    for id in record_with(dir.path(), Some(LogFrames { scale: 2, jpeg_quality: 60 })) {
        let rec = read_recording(&dir.path().join("episodes").join(format!("{id}.mcap"))).unwrap();
        assert_eq!(rec.header.frame_size, Some([640, 480]), "the model's frame size");
        for frame in &rec.frames {
            assert_eq!(jpeg_size(frame), (320, 240), "{id}: logged at half size");
        }
        // Hashes are of the model's frames: re-simulation still matches every step.
        assert_eq!(resimulate(&rec, &mut house()), Ok(rec.steps.len() as u32), "{id}");
    }
}

#[test]
fn a_file_cut_short_reads_up_to_its_last_full_step() {
    let dir = tempfile::tempdir().unwrap();
    let id = &record(dir.path())[0];
    let path = dir.path().join("episodes").join(format!("{id}.mcap"));
    let full = read_recording(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let partial = read_recording(&cut).unwrap();
    assert!(partial.summary.is_none());
    assert!(
        !partial.steps.is_empty() && partial.steps.len() < full.steps.len(),
        "{} of {}",
        partial.steps.len(),
        full.steps.len()
    );
    assert_eq!(partial.steps[..], full.steps[..partial.steps.len()]);
    assert_eq!(praxis_agent::replay::rescore(&partial), None, "an interrupted episode is not scored");
}

#[test]
fn resim_names_the_first_step_that_differs() {
    let dir = tempfile::tempdir().unwrap();
    let id = &record(dir.path())[0];
    let path = dir.path().join("episodes").join(format!("{id}.mcap"));
    let rec = read_recording(&path).unwrap();
    assert_eq!(resimulate(&rec, &mut house()), Ok(rec.steps.len() as u32));
    // Corrupt the third recorded action and write the recording out again.
    let mut bad = rec.clone();
    bad.steps[2].action = Some(Action::Navigate { direction: Direction::Backward, steps: 1 });
    let bad_path = dir.path().join("corrupt.mcap");
    let mut sink = McapRecorder::create(&bad_path).unwrap();
    sink.header(&bad.header, &bad.frames[0], "png").unwrap();
    for (s, f) in bad.steps.iter().zip(&bad.frames[1..]) {
        sink.step(s, f, "png").unwrap();
    }
    sink.finish(bad.summary.as_ref().unwrap()).unwrap();
    let out = praxis().args(["replay", "--resim"]).arg(&bad_path).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("step 3:"), "{text}");
    let ok = praxis().args(["replay", "--resim"]).arg(&path).output().unwrap();
    assert!(ok.status.success() && String::from_utf8_lossy(&ok.stdout).contains("matches the recording"));
    // Rescoring the run directory agrees with results.jsonl.
    let rescored = praxis().arg("rescore").arg(dir.path()).output().unwrap();
    assert!(rescored.status.success(), "{}", String::from_utf8_lossy(&rescored.stdout));
    assert!(String::from_utf8_lossy(&rescored.stdout).contains("4 agree, 0 disagree"));
}

#[test]
fn the_python_mcap_package_reads_every_channel() {
    let Some(python) = project_python() else {
        assert!(std::env::var_os("CI").is_none(), "CI must have the .venv from scripts/setup.sh");
        eprintln!("skipped: no .venv (run scripts/setup.sh)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for id in record(dir.path()) {
        let path = dir.path().join("episodes").join(format!("{id}.mcap"));
        let rec = read_recording(&path).unwrap();
        let out = std::process::Command::new(&python)
            .arg(crate::support::root().join("scripts/read_mcap.py"))
            .arg(&path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let n = rec.steps.len() as u64;
        let counts = &v["counts"];
        assert_eq!(counts["/episode/header"], 1);
        assert_eq!(counts["/episode/summary"], 1);
        assert_eq!(counts["/camera/image"], n + 1, "{id}");
        assert_eq!(counts["/world/predicates"], n + 1, "{id}");
        assert_eq!(counts["/agent/action"], n, "{id}");
        assert_eq!(counts["/model/request"], n, "{id}");
        assert_eq!(counts["/model/reply"], n, "{id}");
        assert_eq!(v["schemas"]["/camera/image"], "foxglove.CompressedImage");
    }
}

#[test]
fn a_run_with_labels_off_records_it_and_resimulates_without_them() {
    let dir = tempfile::tempdir().unwrap();
    let pack = crate::support::small_pack(dir.path());
    let run = dir.path().join("run");
    let out = praxis()
        .arg("run")
        .arg(&pack)
        .args(["--policy", "oracle", "--labels", "off", "--out"])
        .arg(&run)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", crate::support::text(&out));
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["config"]["labels"], "off");
    assert!(manifest["fingerprint"]["labels"].as_str().is_some_and(|l| l.starts_with("off")), "{manifest}");
    let mcap = run.join("episodes/PG-000.mcap");
    let rec = praxis_episodes::record::read_recording(&mcap).unwrap();
    assert_eq!(rec.header.env_made_with, Some(serde_json::json!({"labels": "off"})));
    let resim = praxis().args(["replay", "--resim"]).arg(&mcap).output().unwrap();
    assert!(resim.status.success(), "the same frames without labels: {}", crate::support::text(&resim));
}
