//! A real inference server: llama.cpp's llama-server, built by scripts/llama/build-server.sh from its pinned
//! source package, serving a tiny Qwen2 network with random weights made here by scripts/llama/make-tiny-qwen2.py
//! (a real Qwen2 graph, byte-level BPE vocabulary, the real Qwen2.5 chat template). Its replies are noise, so what
//! these tests pin is what praxis does with a real server's behaviour: its grammar, its refusals, its seeds.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use praxis_envs::Env;

use crate::support::{praxis, project_python, root, small_pack, text};

/// The llama-server binary: `PRAXIS_LLAMA_SERVER` (scripts/test.sh sets it), else built now (cached).
fn server_binary() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        if let Some(path) = std::env::var_os("PRAXIS_LLAMA_SERVER") {
            return PathBuf::from(path);
        }
        let out = Command::new("bash").arg(root().join("scripts/llama/build-server.sh")).output().unwrap();
        assert!(out.status.success(), "building llama-server: {}", String::from_utf8_lossy(&out.stderr));
        PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
    })
}

/// The tiny model, made once per test run (the same bytes every time: the writer is seeded).
fn tiny_model() -> &'static Path {
    static MODEL: OnceLock<PathBuf> = OnceLock::new();
    MODEL.get_or_init(|| make_model("tiny-qwen2.gguf", &[]))
}

/// The tiny model with byte tokens only (`--merges 0`): every text has one tokenisation, so a reply's text
/// tokenised again is the ids it was sampled as, and what breaks a token prefix is the template alone.
fn byte_model() -> &'static Path {
    static MODEL: OnceLock<PathBuf> = OnceLock::new();
    MODEL.get_or_init(|| make_model("tiny-qwen2-bytes.gguf", &["--merges", "0"]))
}

/// The tiny model and its vision projector (`--mmproj`): llama-server then takes images, 16 tokens each.
fn vision_model() -> &'static (PathBuf, PathBuf) {
    static MODEL: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    MODEL.get_or_init(|| {
        let mmproj = root().join("target").join("llama-test").join("tiny-qwen2-mmproj.gguf");
        std::fs::create_dir_all(mmproj.parent().unwrap()).unwrap();
        let model = make_model("tiny-qwen2-vision.gguf", &["--mmproj", mmproj.to_str().unwrap()]);
        (model, mmproj)
    })
}

fn make_model(name: &str, args: &[&str]) -> PathBuf {
    let python = project_python().expect("the .venv from scripts/setup.sh (it has the gguf package)");
    let dir = root().join("target").join("llama-test");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    let out = Command::new(python)
        .arg(root().join("scripts/llama/make-tiny-qwen2.py"))
        .arg(&path)
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success(), "making the model: {}", String::from_utf8_lossy(&out.stderr));
    path
}

/// A llama-server child on 127.0.0.1, killed when dropped.
struct LlamaServer {
    child: Child,
    base_url: String,
    log: PathBuf,
}

impl LlamaServer {
    /// Starts a server of the tiny model with a context of `ctx` tokens over `slots` slots, and waits until it is
    /// ready.
    fn start(ctx: u32, slots: u32, log_name: &str) -> Self {
        Self::start_with(tiny_model(), ctx, slots, &[], log_name)
    }

    /// [`LlamaServer::start`] of `model`, with `extra` arguments.
    fn start_with(model: &Path, ctx: u32, slots: u32, extra: &[&str], log_name: &str) -> Self {
        let port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let log = root().join("target").join("llama-test").join(format!("{log_name}.log"));
        std::fs::create_dir_all(log.parent().unwrap()).unwrap();
        let child = Command::new(server_binary())
            .arg("-m")
            .arg(model)
            .args(extra)
            .args(["--alias", "tiny-qwen2", "--host", "127.0.0.1", "--port", &port.to_string()])
            .args(["-c", &ctx.to_string(), "-np", &slots.to_string(), "-t", "1", "--no-webui"])
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&log).unwrap())
            .stderr(Stdio::from(std::fs::File::options().append(true).open(&log).unwrap()))
            .spawn()
            .unwrap();
        let mut server = Self { child, base_url: format!("http://127.0.0.1:{port}/v1"), log };
        let started = Instant::now();
        while !health_ok(port) {
            if let Some(status) = server.child.try_wait().unwrap() {
                panic!("llama-server exited ({status}): {}", server.log_text());
            }
            assert!(started.elapsed() < Duration::from_secs(60), "llama-server not ready: {}", server.log_text());
            std::thread::sleep(Duration::from_millis(100));
        }
        server
    }

    fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// `praxis run PACK` against this server with `--out OUT`, the settings every test shares, and `extra`. A
    /// constrained call takes 35 to 70 of this vocabulary's tokens, whitespace included; 256 leaves room for the
    /// grammar's optional Markdown fence.
    fn run(&self, pack: &Path, out: &Path, extra: &[&str]) -> Output {
        praxis()
            .arg("run")
            .arg(pack)
            .args(["--model-url", &self.base_url, "--model", "tiny-qwen2", "--profile", "llamacpp"])
            .args(["--no-thinking", "--max-retries", "1", "--out"])
            .arg(out)
            .args(extra)
            .output()
            .unwrap()
    }
}

impl Drop for LlamaServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `GET /health` answers 200 (the model is loaded).
fn health_ok(port: u16) -> bool {
    let Ok(mut stream) = TcpStream::connect(("127.0.0.1", port)) else { return false };
    let _ = stream.set_read_timeout(Some(Duration::from_secs(2)));
    if stream.write_all(b"GET /health HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").is_err() {
        return false;
    }
    let mut reply = String::new();
    let _ = stream.read_to_string(&mut reply);
    reply.starts_with("HTTP/1.1 200") || reply.starts_with("HTTP/1.0 200")
}

/// Replies held to one call by its JSON schema, room for the call in max_tokens.
const SCHEMA: &[&str] = &["--no-tools", "--response-schema", "--max-tokens", "256"];
/// The world's text description instead of the frame (the tiny model without its projector has no vision).
const TEXT: &[&str] = &["--observation", "text"];

/// Every trace line of a run directory, per episode in file-name order.
fn traces(dir: &Path) -> Vec<(String, Vec<serde_json::Value>)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("traces")).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let lines = std::fs::read_to_string(&path).unwrap();
            let steps = lines.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
            (path.file_stem().unwrap().to_string_lossy().into_owned(), steps)
        })
        .collect()
}

fn results(dir: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("results.jsonl")).unwrap();
    text.lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn replies_held_to_the_call_schema_run_every_episode_to_its_end() {
    let server = LlamaServer::start(4096, 1, "schema");
    let dir = tempfile::tempdir().unwrap();
    let pack = small_pack(dir.path());
    let out = dir.path().join("schema");
    let done = server.run(&pack, &out, &[SCHEMA, TEXT].concat());
    assert!(done.status.success(), "{}", text(&done));
    let rows = results(&out);
    assert_eq!(rows.len(), 4);
    for (id, steps) in traces(&out) {
        let row = rows.iter().find(|r| r["id"] == id.as_str()).unwrap();
        assert_ne!(row["outcome"], "errored", "{id}: {row}");
        // Every reply is a call praxis reads as it is written: no unusable reply, no normalisation needed.
        for step in &steps {
            assert!(step["reply_error"].is_null() && step["action"].is_string(), "{id}: {step}");
            assert!(step.get("normalised").is_none_or(|n| n.as_array().is_some_and(Vec::is_empty)), "{step}");
            assert_eq!(step["finish_reason"], "stop", "{id}: the grammar ended the reply, not max_tokens");
            assert!(step["speeds"]["completion_tokens_per_s"].as_f64().is_some_and(|v| v > 0.0), "{step}");
        }
        // It ended by its own report or at its budget.
        let last = steps.last().unwrap();
        let reported = last["action"].as_str().unwrap().starts_with("report(");
        assert!(reported || row["steps"] == steps.len(), "{id}: {last}");
    }
    let usage = std::fs::read_to_string(out.join("usage.jsonl")).unwrap();
    assert!(usage.contains("\"completion_tokens_per_s\":"), "llama-server's timings reach usage.jsonl: {usage}");

    // The same model offered the tools instead (tool_choice "auto", the llamacpp profile's): nothing holds its
    // replies, they run to max_tokens as free text, and praxis records each as unusable; it never guesses one.
    let free = dir.path().join("tools");
    let done = server.run(&pack, &free, &[TEXT, &["--families", "PG", "--max-tokens", "96"]].concat());
    assert!(done.status.success(), "{}", text(&done));
    let steps: Vec<serde_json::Value> = traces(&free).into_iter().flat_map(|(_, s)| s).collect();
    let unusable = steps.iter().filter(|s| !s["reply_error"].is_null()).count();
    assert!(unusable * 2 > steps.len(), "{unusable} of {} replies unusable", steps.len());
    assert!(steps.iter().filter(|s| !s["reply_error"].is_null()).all(|s| s["action"].is_null()));
}

#[test]
fn a_constrained_reply_cut_off_at_max_tokens_is_an_unusable_reply_the_model_is_told_of() {
    // Cut off inside its grammar, a reply comes back as the partial text with finish_reason "length": praxis
    // records it as unusable (never an action guessed from half a call), tells the model why on its next turn, and
    // the episode goes on and is scored.
    let server = LlamaServer::start(4096, 1, "cut-off");
    let dir = tempfile::tempdir().unwrap();
    let pack = small_pack(dir.path());
    let out = dir.path().join("run");
    let done = server.run(&pack, &out, &[TEXT, &["--no-tools", "--response-schema", "--max-tokens", "8"]].concat());
    assert!(done.status.success(), "{}", text(&done));
    for row in results(&out) {
        assert_ne!(row["outcome"], "errored", "{row}");
    }
    for (id, steps) in traces(&out) {
        for (i, step) in steps.iter().enumerate() {
            assert!(!step["reply_error"].is_null() && step["action"].is_null(), "{id}: {step}");
            assert_eq!((&step["finish_reason"], &step["attempts"]), (&"length".into(), &1.into()), "{id}: {step}");
            if i > 0 {
                let prompt = step["prompt"].as_str().unwrap();
                assert!(prompt.contains("(the reply was cut off at max_tokens)"), "{id}: told why: {prompt}");
            }
        }
    }
}

#[test]
fn images_are_refused_before_any_episode_with_the_fix() {
    let server = LlamaServer::start(4096, 1, "images");
    let dir = tempfile::tempdir().unwrap();
    let pack = small_pack(dir.path());
    let out = dir.path().join("run");
    let refused = server.run(&pack, &out, &[SCHEMA, &["--observation", "image"]].concat());
    let said = text(&refused);
    assert_eq!(refused.status.code(), Some(2), "not retryable: {said}");
    assert!(said.contains("modalities.vision is false") && said.contains("--mmproj"), "{said}");
    assert!(said.contains("observation = text"), "{said}");
    assert!(!out.exists(), "nothing was started, so nothing is on disk");
}

#[test]
fn images_reach_a_real_server_with_a_projector_as_jpeg_and_png_with_earlier_frames_and_replay() {
    let (model, mmproj) = vision_model();
    let server = LlamaServer::start_with(model, 8192, 1, &["--mmproj", mmproj.to_str().unwrap()], "vision");
    // The server's own count: one frame in a request adds its image tokens to the prompt.
    let frame = crate::support::house().reset(&crate::support::calls_mini().episodes[0].task(), 1).unwrap().frame;
    let url = format!(
        "data:image/png;base64,{}",
        base64::Engine::encode(&base64::engine::general_purpose::STANDARD, frame.to_png().unwrap())
    );
    let ask = |content: serde_json::Value| {
        let body = serde_json::json!({"model": "tiny-qwen2", "max_tokens": 1, "messages": [{"role": "user", "content": content}]});
        post(&server, "/v1/chat/completions", &body)["usage"]["prompt_tokens"].as_u64().unwrap()
    };
    let with_image =
        ask(serde_json::json!([{"type": "image_url", "image_url": {"url": url}}, {"type": "text", "text": "hi"}]));
    let without = ask(serde_json::json!([{"type": "text", "text": "hi"}]));
    assert_eq!(with_image - without, 16, "a 56x56 projector in 14-pixel patches: 16 image tokens a frame");
    drop(server);

    // The context check counts them as the server does: a slot too small is warned of with the images' share.
    let small = LlamaServer::start_with(model, 512, 1, &["--mmproj", mmproj.to_str().unwrap()], "vision-small");
    let dir = tempfile::tempdir().unwrap();
    let pack = small_pack(dir.path());
    let args = [SCHEMA, &["--observation", "image", "--history-frames", "2"]].concat();
    let said = text(&small.run(&pack, &dir.path().join("small"), &args));
    assert!(said.contains("48 of them for 3 frames of 16 image tokens by the server's count"), "{said}");
    drop(small);
    let server = LlamaServer::start_with(model, 8192, 1, &["--mmproj", mmproj.to_str().unwrap()], "vision");

    let dir = tempfile::tempdir().unwrap();
    let pack = small_pack(dir.path());
    for format in ["jpeg", "png"] {
        let out = dir.path().join(format);
        let args = [SCHEMA, &["--observation", "image", "--image-format", format, "--history-frames", "2"]].concat();
        let done = server.run(&pack, &out, &args);
        assert!(done.status.success(), "{format}: the vision check passes and every episode runs: {}", text(&done));
        let rows = results(&out);
        assert_eq!(rows.len(), 4, "{format}");
        assert!(rows.iter().all(|r| r["outcome"] != "errored"), "{format}: {rows:?}");
        let mut images = Vec::new();
        for (id, _) in traces(&out) {
            let rec = praxis_episodes::read_recording(&out.join("episodes").join(format!("{id}.mcap"))).unwrap();
            images.extend(rec.steps.iter().filter_map(|s| s.model.as_ref()).map(|m| m.images));
        }
        assert_eq!(images.first(), Some(&1), "{format}: the first turn sends its frame");
        assert!(images.contains(&3), "{format}: later turns send two earlier frames too: {images:?}");
        assert!(images.iter().all(|&n| (1..=3).contains(&n)), "{format}: {images:?}");
        let rescored = praxis().arg("rescore").arg(&out).output().unwrap();
        assert!(text(&rescored).contains("4 agree, 0 disagree"), "{format}: {}", text(&rescored));
        for (id, _) in traces(&out) {
            let mcap = out.join("episodes").join(format!("{id}.mcap"));
            let resim = praxis().arg("replay").arg(&mcap).arg("--resim").output().unwrap();
            assert!(resim.status.success(), "{format} {id}: {}", text(&resim));
        }
    }
}

#[test]
fn a_prompt_longer_than_a_slot_is_warned_of_then_fatal_naming_c_and_np() {
    // 512 tokens over 2 slots: 256 per request, and the first prompt alone is about 900.
    let server = LlamaServer::start(512, 2, "context");
    let dir = tempfile::tempdir().unwrap();
    let pack = small_pack(dir.path());
    let out = dir.path().join("run");
    let stopped = server.run(&pack, &out, &[SCHEMA, TEXT].concat());
    let said = text(&stopped);
    assert!(said.contains("per-slot context is 256 tokens (-c 512 over -np 2)"), "the warning first: {said}");
    assert!(said.contains("exceed_context_size_error"), "the server's refusal is quoted: {said}");
    assert!(said.contains("-c divided by -np") && said.contains("larger -c"), "the fix names -c and -np: {said}");
    assert_eq!(stopped.status.code(), Some(2), "not retryable: {said}");
    assert!(std::fs::read_to_string(out.join("results.jsonl")).unwrap().is_empty(), "no episode is scored");
}

#[test]
fn seeded_replies_repeat_and_a_text_run_is_recorded_rescored_and_resimulated() {
    let server = LlamaServer::start(4096, 1, "seeded");
    let dir = tempfile::tempdir().unwrap();
    let pack = small_pack(dir.path());
    let (one, two) = (dir.path().join("one"), dir.path().join("two"));
    for out in [&one, &two] {
        // Temperature 0.7 (the default): the replies repeat because the request seed does, not by greedy decoding.
        let done = server.run(&pack, out, &[SCHEMA, TEXT].concat());
        assert!(done.status.success(), "{}", text(&done));
    }
    let replies = |dir: &Path| -> Vec<(String, Vec<serde_json::Value>)> {
        traces(dir)
            .into_iter()
            .map(|(id, steps)| (id, steps.iter().map(|s| s["raw_reply"].clone()).collect()))
            .collect()
    };
    assert_eq!(replies(&one), replies(&two), "one request in flight and the same seeds: the same replies");
    assert_eq!(std::fs::read(one.join("results.jsonl")).unwrap(), std::fs::read(two.join("results.jsonl")).unwrap());
    // The fingerprint holds what the server says of its build.
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("manifest.json")).unwrap()).unwrap();
    let version = manifest["fingerprint"]["server_version"].as_str().unwrap_or_default().to_string();
    assert!(version.starts_with("llamacpp b"), "{manifest}");

    let rescored = praxis().arg("rescore").arg(&one).output().unwrap();
    assert!(text(&rescored).contains("4 agree, 0 disagree"), "{}", text(&rescored));
    for (id, _) in traces(&one) {
        let mcap = one.join("episodes").join(format!("{id}.mcap"));
        let resim = praxis().arg("replay").arg(&mcap).arg("--resim").output().unwrap();
        assert!(resim.status.success() && text(&resim).contains("re-simulation matches"), "{id}: {}", text(&resim));
    }
}

/// `POST path` of a JSON body to the server (its own endpoints, beside `/v1`), read as JSON.
fn post(server: &LlamaServer, path: &str, body: &serde_json::Value) -> serde_json::Value {
    let port = server.base_url.trim_end_matches("/v1").rsplit(':').next().unwrap().parse::<u16>().unwrap();
    let mut stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let body = body.to_string();
    let head = format!(
        "POST {path} HTTP/1.0\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).unwrap();
    stream.write_all(body.as_bytes()).unwrap();
    let mut reply = String::new();
    stream.read_to_string(&mut reply).unwrap();
    let (status, json) = reply.split_once("\r\n\r\n").unwrap();
    assert!(status.contains(" 200 "), "{path}: {reply}");
    serde_json::from_str(json).unwrap()
}

/// Recorded messages in the form the server takes (text only: these runs are text).
fn wire_messages(recorded: &[serde_json::Value]) -> serde_json::Value {
    let messages: Vec<serde_json::Value> = recorded
        .iter()
        .map(|m| {
            let text: Vec<&str> =
                m["content"].as_array().unwrap().iter().map(|p| p["text"].as_str().unwrap()).collect();
            serde_json::json!({"role": m["role"], "content": text.join("\n")})
        })
        .collect();
    serde_json::Value::Array(messages)
}

/// A template written for this test: ChatML, as Qwen2.5's, but every earlier reply is shown as a note instead of
/// its text (templates that drop earlier reasoning, as Qwen3's does, rewrite history the same way).
const REWRITING_TEMPLATE: &str = "{%- for message in messages %}<|im_start|>{{ message.role }}\n\
{%- if message.role == 'assistant' %}\n(an earlier reply){%- else %}\n{{ message.content }}{%- endif %}<|im_end|>\n\
{% endfor %}{%- if add_generation_prompt %}<|im_start|>assistant\n{% endif %}";

#[test]
fn recorded_tokens_are_the_servers_and_the_append_only_check_tells_a_kept_history_from_a_rewritten_one() {
    // Byte tokens: a reply's text tokenises back to its ids, so a broken prefix can only be the template's.
    let server = LlamaServer::start_with(byte_model(), 32768, 1, &[], "tokens-kept");
    let dir = tempfile::tempdir().unwrap();
    let pack = small_pack(dir.path());
    let out = dir.path().join("kept");
    let chat = ["--record-tokens", "--history", "chat"];
    let done = server.run(&pack, &out, &[SCHEMA, TEXT, &chat].concat());
    assert!(done.status.success(), "{}", text(&done));
    assert!(!text(&done).contains("do not begin with"), "Qwen2.5's template keeps the history: {}", text(&done));
    let mut turns = 0;
    for (id, steps) in traces(&out) {
        // The previous turn's prompt then completion: a prompt that extends it keeps only what follows.
        // (messages likewise: a turn that extends the previous one keeps only the messages it adds).
        let (mut before, mut said): (Vec<serde_json::Value>, Vec<serde_json::Value>) = (Vec::new(), Vec::new());
        for (i, step) in steps.iter().filter(|s| s["tokens"].is_object()).enumerate() {
            let t = &step["tokens"];
            let shared = t["prompt_shared"].as_u64().unwrap_or(0) as usize;
            let mut prompt = before[..shared].to_vec();
            prompt.extend(t["prompt_ids"].as_array().unwrap().iter().cloned());
            before = prompt.clone();
            before.extend(t["completion_ids"].as_array().unwrap().iter().cloned());
            said.truncate(t["messages_shared"].as_u64().unwrap_or(0) as usize);
            said.extend(t["messages"].as_array().unwrap().iter().cloned());
            let ids: Vec<u64> = t["completion_ids"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
            let lps = t["completion_logprobs"].as_array().unwrap();
            assert_eq!(lps.len(), ids.len(), "{id}: one logprob per sampled token");
            assert!(lps.iter().all(|l| l.as_f64().unwrap() <= 0.0), "{id}: {lps:?}");
            assert_eq!(ids.len() as u64, step["completion_tokens"].as_u64().unwrap(), "{id}: the server's count");
            // The ids spell the text the model generated; the server's reply is that text with its whitespace and any
            // Markdown fence taken off.
            let spelled = post(&server, "/detokenize", &serde_json::json!({"tokens": ids}));
            let generated = t["completion_text"].as_str().unwrap();
            assert_eq!(spelled["content"].as_str().unwrap(), format!("{generated}<|im_end|>"), "{id} step {i}");
            let reply = step["raw_reply"].as_str().unwrap().trim();
            assert!(!reply.is_empty() && generated.contains(reply), "{id} step {i}: {generated:?} vs {reply:?}");
            // The prompt ids are the server's own tokenisation of its own template of the messages sent, and as many
            // as it counted.
            let templated = post(
                &server,
                "/apply-template",
                &serde_json::json!({"messages": wire_messages(&said), "chat_template_kwargs": {"enable_thinking": false}}),
            );
            let tokenized = post(
                &server,
                "/tokenize",
                &serde_json::json!({"content": templated["prompt"], "add_special": true, "parse_special": true}),
            );
            assert_eq!(tokenized["tokens"], serde_json::Value::Array(prompt.clone()), "{id} step {i}");
            assert_eq!(prompt.len() as u64, step["prompt_tokens"].as_u64().unwrap(), "{id}: the server's count");
            if i > 0 {
                assert_eq!(t["prefix"]["holds"], serde_json::Value::Bool(true), "{id} step {i}: {}", t["prefix"]);
            }
            turns += 1;
        }
    }
    assert!(turns > traces(&out).len(), "conversations of several turns: {turns}");
    let file = dir.path().join("rollouts.jsonl");
    let exported = praxis().args(["export", "rollouts"]).arg(&out).arg("--out").arg(&file).output().unwrap();
    assert!(exported.status.success() && text(&exported).contains("4 as one sequence"), "{}", text(&exported));

    // The same run under a template that rewrites earlier replies: said once, recorded at the turn it broke.
    let template = dir.path().join("rewriting.jinja");
    std::fs::write(&template, REWRITING_TEMPLATE).unwrap();
    let rewriting = LlamaServer::start_with(
        byte_model(),
        32768,
        1,
        &["--chat-template-file", template.to_str().unwrap()],
        "tokens-rewritten",
    );
    let out = dir.path().join("rewritten");
    let done = rewriting.run(&pack, &out, &[SCHEMA, TEXT, &chat].concat());
    let said = text(&done);
    assert!(done.status.success(), "{said}");
    assert_eq!(said.matches("do not begin with the previous turn's prompt").count(), 1, "once a run: {said}");
    let broken: Vec<(String, u64)> = traces(&out)
        .into_iter()
        .flat_map(|(id, steps)| {
            steps
                .into_iter()
                .filter(|s| s["tokens"]["prefix"]["holds"] == false)
                .map(move |s| (id.clone(), s["step"].as_u64().unwrap()))
        })
        .collect();
    let multi_turn =
        traces(&out).iter().filter(|(_, s)| s.iter().filter(|t| t["tokens"].is_object()).count() > 1).count();
    assert!(!broken.is_empty() && broken.len() >= multi_turn, "every later turn of a conversation: {broken:?}");
    // The first episode to finish with a break is named, with its turn.
    assert!(broken.iter().any(|(id, step)| said.contains(&format!("episode {id} step {step}:"))), "{said}");
}
