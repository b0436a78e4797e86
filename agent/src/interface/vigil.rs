//! VIGIL's own interface: its four skills read from one JSON object a turn, its prompt layout, its judge after
//! every step and its settlement and Score at the end. The rules are praxis-vigil's (each from the VIGIL file it
//! names); this module is where they meet praxis's loop:
//! - [`VigilTurns`] builds each request in VIGIL's layout (system prompt; the last 20 turns as text; the current
//!   frame's metadata, its guidance paragraph and the frame, PNG; no tools, JSON mode) and reads the reply with
//!   VIGIL's parser and validation, so a reply that fails either is a protocol failure, with no simulator call;
//! - [`UnitMoves`] runs a move of any length on a world that caps one call's steps;
//! - [`VigilJudge`] is praxis-vigil's [`Referee`] behind the loop's [`EpisodeJudge`] seam: it judges each step,
//!   says when VIGIL's rules close the episode (the invalid-action limit), and settles it (W, B, the Score, FR /
//!   NR / IL) for the row.
//!
//! Reaching the goal never ends the episode; a report does, and the step budget ends it as "no report".

use std::collections::VecDeque;
use std::sync::{Arc, LazyLock};

use praxis_envs::{Action, Env, EnvError, Observation, Policy, Step, WorldState};
use praxis_episodes::Episode;
use praxis_episodes::record::SkillStep;
use praxis_frames::EncodedFrame;
use praxis_house::RandomPolicy;
use praxis_vigil::coordinates::CoordMode;
use praxis_vigil::{Referee, SeenStep, prompt};
use sha2::{Digest, Sha256};

use super::{
    ActionOutcome, BenchmarkSummary, EndState, EpisodeJudge, Extras, Interface, InterfaceKind, JudgedStep, ModelTurns,
    Next, PolicyTurns, Preset, PromptId, ReadReply, Recorded, Settled, StepDetail, StepVerdict, Tally, TurnContext,
    TurnRequest, UnreadReply,
};
use crate::client::{ChatMessage, Part, Sampling};
use crate::message::AssistantMessage;
use crate::model_settings::ModelSettings;
use crate::parse::{ParseRules, ReplyErrorKind, raw_text};
use crate::results::EpisodeResult;
use crate::score::{EpisodeScore, Measures, Outcome};
use crate::turn::{ActorError, Executed, View};

/// VIGIL's interface (see the module docs).
pub struct Vigil;

/// VIGIL's release decoding (`vigil/agent/backends/base.py`, `docs/reference/METRIC_ALIGNMENT.md`): temperature
/// 0.6, top-p 0.9, 4,096 tokens; no top-k and no thinking switch are sent.
pub fn release_sampling() -> Sampling {
    Sampling {
        temperature: 0.6,
        top_p: Some(0.9),
        top_k: None,
        max_tokens: 4_096,
        stop: Vec::new(),
        enable_thinking: None,
    }
}

/// JSON mode (`response_format: {"type": "json_object"}`), as VIGIL's client asks every turn.
static JSON_MODE: LazyLock<Arc<serde_json::Value>> =
    LazyLock::new(|| Arc::new(serde_json::json!({"type": "json_object"})));

impl Interface for Vigil {
    fn kind(&self) -> InterfaceKind {
        InterfaceKind::Vigil
    }

    fn env<'a>(&self, env: Box<dyn Env + 'a>, _: &Episode) -> Box<dyn Env + 'a> {
        Box::new(UnitMoves { inner: env, steps: 0 })
    }

    fn budget(&self, episode: &Episode) -> Tally {
        // The invalid-action limit is the judge's (combined with protocol failures, strictly over): no cap here.
        Tally::new(episode.max_steps, None)
    }

    fn charge_unusable(&self, tally: &mut Tally) {
        // Every turn uses a step, a protocol failure too.
        tally.steps += 1;
        tally.invalid += 1;
    }

    fn after_action(&self, outcome: ActionOutcome, _: &mut Tally) -> Next {
        if outcome.done { Next::End } else { Next::Continue }
    }

    fn skill_step(&self, _: &Action, _: &[String], _: &StepDetail<'_>) -> Option<SkillStep> {
        None
    }

    fn unusable_is_step(&self) -> bool {
        true
    }

    fn extras(&self, _: &Episode, _: &EndState<'_>) -> Extras {
        Extras::default()
    }

    fn measures(&self) -> Measures {
        Measures::WorldAndReport
    }

    fn prompt_id(&self) -> PromptId {
        static SHA: LazyLock<String> = LazyLock::new(|| hex(&Sha256::digest(prompt::policy_text().as_bytes())));
        PromptId { version: prompt::PROMPT_VERSION, sha256: SHA.clone() }
    }

    fn context_tokens(&self, settings: &ModelSettings, episode: &Episode) -> u64 {
        // The system prompt, 20 earlier turns of metadata and a compact action each, the current metadata and
        // guidance, and the reply.
        let system = prompt::system_prompt(&episode.instruction, CoordMode::Pixel).len() as u64;
        let turn = 260;
        let history = turn * prompt::HISTORY_TURNS.min(episode.max_steps as usize) as u64;
        (system + history + 2 * turn).div_ceil(3) + u64::from(settings.sampling.max_tokens)
    }

    fn setting_defaults(&self) -> serde_json::Value {
        // VIGIL ends an episode by its budget and its invalid-action limit alone: the model actor's own guard
        // against a server that only sends garbage is off.
        serde_json::json!({
            "sampling": release_sampling(),
            "image_format": "png",
            "max_consecutive_invalid": u32::MAX,
        })
    }

    fn preset(&self, name: &str) -> Option<Preset> {
        // Written out, not taken from the defaults: the preset stays what it names if a default moves.
        (name == "vigil").then(|| Preset {
            label: "vigil 2",
            pins: serde_json::json!({
                "labels": "off",
                "protocol": "praxis",
                "observation": "image",
                "image_format": "png",
                "max_consecutive_invalid": u32::MAX,
                "max_episode_tokens": null,
                "sampling": release_sampling(),
            }),
        })
    }

    fn preset_names(&self) -> &'static [&'static str] {
        &["vigil"]
    }

    fn rescore(
        &self,
        episode: &Episode,
        steps: &[praxis_episodes::record::RecordedStep],
    ) -> Option<Result<Settled, String>> {
        let calls: Vec<_> = steps
            .iter()
            .map(|s| {
                (s.action.as_ref().and_then(praxis_vigil::on_praxis::call_of), s.judged.clone().unwrap_or_default())
            })
            .collect();
        let trace = praxis_vigil::trace::trace_of(&episode.id, episode.max_steps, &calls);
        let settled = praxis_vigil::trace::parse_trace(&trace)
            .and_then(|t| praxis_vigil::trace::settle_trace(&t))
            .map_err(|e| e.to_string());
        Some(settled.map(|(s, _)| {
            let facts = episode.benchmark.clone().unwrap_or(serde_json::Value::Null);
            settled_of(&s, praxis_vigil::verdict::task_family(episode.family.code()), &facts, episode.oracle_steps)
        }))
    }

    fn benchmark_summary(&self, rows: &[EpisodeResult]) -> Option<BenchmarkSummary> {
        let settled = settled_rows(rows);
        if settled.is_empty() {
            return None;
        }
        let scored: Vec<_> = settled.iter().map(|(_, s)| s.clone()).collect();
        let json = praxis_vigil::aggregate::aggregate(&scored).to_json();
        Some(BenchmarkSummary { name: "vigil", table: vigil_table(&settled), json })
    }

    fn layout(&self, name: &str, rows: &[EpisodeResult], recorded: &Recorded<'_>) -> Option<Vec<(String, String)>> {
        if name != "vigil" {
            return None;
        }
        // VIGIL writes JSON with indent 2 and sorted keys; praxis's JSON maps are sorted.
        let pretty = |v: &serde_json::Value| serde_json::to_string_pretty(v).unwrap_or_default() + "\n";
        let settled = settled_rows(rows);
        let scored: Vec<_> = settled.iter().map(|(_, s)| s.clone()).collect();
        let mut files =
            vec![("aggregate_score.json".to_string(), pretty(&praxis_vigil::aggregate::aggregate(&scored).to_json()))];
        let mut scores: Vec<(String, String)> = settled
            .iter()
            .map(|(id, s)| (format!("scores/{id}.score.json"), pretty(&praxis_vigil::referee::score_file(id, s))))
            .collect();
        // A recorded episode's trace in VIGIL's shape: each step's call and judgement, the settlement in its
        // metadata (what VIGIL's scorer settles again and checks).
        for (id, s) in &settled {
            let Some(steps) = recorded(id) else { continue };
            let calls: Vec<_> = steps
                .iter()
                .map(|st| {
                    (
                        st.action.as_ref().and_then(praxis_vigil::on_praxis::call_of),
                        st.judged.clone().unwrap_or_default(),
                    )
                })
                .collect();
            let mut trace = praxis_vigil::trace::trace_of(id, s.settlement.step_budget, &calls);
            // The settlement VIGIL's scorer derives from these steps, with every field VIGIL writes; a trace whose
            // steps do not settle is left out.
            let Ok((_, settlement)) =
                praxis_vigil::trace::parse_trace(&trace).and_then(|t| praxis_vigil::trace::settle_trace(&t))
            else {
                continue;
            };
            trace["metadata"] = serde_json::json!({
                "task_family": s.family,
                "functional_template": s.template,
                "difficulty": s.difficulty,
                "primary_capabilities": s.capabilities,
                "target_group": s.target_group,
                "settlement": settlement,
            });
            scores.push((format!("traces/{id}.json"), pretty(&trace)));
        }
        scores.sort();
        files.extend(scores);
        Some(files)
    }

    fn action_schema(&self) -> Option<&'static serde_json::Value> {
        // VIGIL's registry, as its skill names and required arguments (`vigil/actions.py`).
        static SKILLS: LazyLock<serde_json::Value> = LazyLock::new(|| {
            serde_json::json!([
                {"name": "navigate", "required_arguments": ["mode", "magnitude"]},
                {"name": "look", "required_arguments": ["direction", "magnitude"]},
                {"name": "interact_pixel", "required_arguments": ["intent"], "optional_arguments": ["x", "y"]},
                {"name": "report", "required_arguments": ["status", "summary"]},
            ])
        });
        Some(&SKILLS)
    }

    fn model_turns(&self, episode: &Episode, _: &Arc<ModelSettings>) -> Box<dyn ModelTurns> {
        Box::new(VigilTurns {
            instruction: episode.instruction.clone(),
            mode: CoordMode::Pixel,
            history: VecDeque::new(),
            previous_action: None,
            frame: (0, 0),
            frame_text: String::new(),
        })
    }

    fn oracle(&self, episode: &Episode) -> Box<dyn PolicyTurns> {
        // VIGIL's oracle on praxis's scenes; an episode without VIGIL's facts has praxis's own.
        match praxis_episodes::generate::VigilOracle::new(episode) {
            Some(oracle) => Box::new(OneAction(Box::new(oracle))),
            None => Box::new(OneAction(Box::new(episode.oracle()))),
        }
    }

    fn random(&self, seed: u64) -> Box<dyn PolicyTurns> {
        Box::new(OneAction(Box::new(RandomPolicy::new(seed))))
    }

    fn judge(&self, episode: &Episode) -> Box<dyn EpisodeJudge> {
        let facts = episode.benchmark.clone().unwrap_or(serde_json::Value::Null);
        let family = praxis_vigil::verdict::task_family(episode.family.code());
        Box::new(VigilJudge {
            referee: Referee::new(family, &facts, episode.max_steps, episode.max_invalid.unwrap_or(0)),
            oracle_steps: episode.oracle_steps,
            task_family: family.to_string(),
            facts,
        })
    }
}

/// The rows VIGIL settled (an errored episode is not: VIGIL reruns it), each with its settlement read back and its
/// figures computed again from it.
fn settled_rows(rows: &[EpisodeResult]) -> Vec<(String, praxis_vigil::aggregate::Scored)> {
    rows.iter()
        .filter(|r| r.error.is_none())
        .filter_map(|r| {
            let scored = praxis_vigil::referee::scored_from_json(r.settlement.as_ref()?)?;
            Some((r.id.clone(), scored))
        })
        .collect()
}

/// VIGIL's figures by family: W and B with Wilson 95 % intervals (VIGIL prints none), the mean Score, the closure
/// gap W − B and the FR, NR and IL rates.
pub fn vigil_figures_table(settled: &[(String, praxis_vigil::aggregate::Scored)]) -> String {
    vigil_table(settled)
}

fn vigil_table(settled: &[(String, praxis_vigil::aggregate::Scored)]) -> String {
    use std::fmt::Write;
    let mut families: Vec<(String, Vec<&praxis_vigil::aggregate::Scored>)> = Vec::new();
    for (_, s) in settled {
        let key = praxis_vigil::aggregate::family_key(&s.family);
        match families.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(s),
            None => families.push((key, vec![s])),
        }
    }
    let order = |key: &str| {
        praxis_vigil::verdict::FAMILIES
            .iter()
            .position(|f| praxis_vigil::aggregate::family_key(f.1) == key)
            .unwrap_or(usize::MAX)
    };
    families.sort_by(|a, b| (order(&a.0), &a.0).cmp(&(order(&b.0), &b.0)));
    let code = |key: &str| {
        praxis_vigil::verdict::FAMILIES
            .iter()
            .find(|f| praxis_vigil::aggregate::family_key(f.1) == key)
            .map_or(key.to_string(), |f| f.0.to_string())
    };
    let row = |name: &str, e: &[&praxis_vigil::aggregate::Scored]| {
        let n = e.len() as u32;
        let count =
            |test: &dyn Fn(&praxis_vigil::aggregate::Scored) -> bool| e.iter().filter(|s| test(s)).count() as u32;
        let rate = |k: u32| if n == 0 { 0.0 } else { f64::from(k) / f64::from(n) };
        let interval = |k: u32| {
            let (lo, hi) = crate::score::wilson_95(k, n);
            format!("{:.3} [{lo:.3}, {hi:.3}]", rate(k))
        };
        let (w, b) = (count(&|s| s.settlement.semantic_world_success), count(&|s| s.figures.success));
        let labels: Vec<(bool, bool, bool)> = e.iter().map(|s| praxis_vigil::judge::labels(&s.settlement)).collect();
        let label_rate = |pick: fn(&(bool, bool, bool)) -> bool| rate(labels.iter().filter(|l| pick(l)).count() as u32);
        let score = if n == 0 { 0.0 } else { e.iter().map(|s| s.figures.primary_score).sum::<f64>() / f64::from(n) };
        format!(
            "| {name:<4} | {n:>4} | {:>22} | {:>22} | {score:>5.3} | {:>6.3} | {:>5.3} | {:>5.3} | {:>5.3} |",
            interval(w),
            interval(b),
            rate(w) - rate(b),
            label_rate(|l| l.0),
            label_rate(|l| l.1),
            label_rate(|l| l.2)
        )
    };
    let mut out = String::from(
        "VIGIL's figures (its judge and Score, praxis-vigil; intervals are Wilson 95 %, which VIGIL does not print):\n\n\
         | fam  |    n | W                      | B                      | Score |  W - B |    FR |    NR |    IL |\n\
         |------|-----:|-----------------------:|-----------------------:|------:|-------:|------:|------:|------:|\n",
    );
    for (key, e) in &families {
        let _ = writeln!(out, "{}", row(&code(key), e));
    }
    let all: Vec<&praxis_vigil::aggregate::Scored> = settled.iter().map(|(_, s)| s).collect();
    let _ = writeln!(out, "{}", row("all", &all));
    out
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A model's side of one VIGIL episode: the turns kept for the history and the previous step's action.
struct VigilTurns {
    instruction: String,
    mode: CoordMode,
    /// The last turns whose reply parsed: each turn's frame metadata and the canonical JSON of what it asked.
    history: VecDeque<(String, String)>,
    /// The previous step's action as the next frame's metadata gives it (`None` after a reply that did not parse).
    previous_action: Option<String>,
    /// This turn's frame size.
    frame: (u32, u32),
    /// This turn's frame metadata.
    frame_text: String,
}

impl ModelTurns for VigilTurns {
    fn request(
        &mut self,
        view: &View<'_>,
        frame: &EncodedFrame,
        _: TurnContext<'_>,
    ) -> Result<TurnRequest, ActorError> {
        self.frame = (view.frame_size[0], view.frame_size[1]);
        // VIGIL numbers frames from 0: the first turn's frame is `step_0`.
        self.frame_text =
            prompt::frame_text(view.step.saturating_sub(1), self.previous_action.as_deref(), self.frame, self.mode);
        let system = prompt::system_prompt(&self.instruction, self.mode);
        let current = prompt::current_text(&self.frame_text);
        let mut text = vec![system.clone()];
        let mut messages = vec![ChatMessage { role: "system", parts: vec![Part::Text(system)] }];
        for (user, assistant) in &self.history {
            messages.push(ChatMessage { role: "user", parts: vec![Part::Text(user.clone())] });
            messages.push(ChatMessage { role: "assistant", parts: vec![Part::Text(assistant.clone())] });
            text.extend([user.clone(), assistant.clone()]);
        }
        text.push(current.clone());
        let url = Arc::new(frame.data_url());
        messages.push(ChatMessage { role: "user", parts: vec![Part::Text(current), Part::ImageUrl(url)] });
        Ok(TurnRequest {
            messages,
            prompt: text.join("\n\n"),
            images: 1,
            tools: false,
            response_schema: false,
            response_format: Some(Arc::clone(&JSON_MODE)),
            extends_previous: false,
        })
    }

    fn read(&mut self, message: &AssistantMessage, _: ParseRules) -> Result<ReadReply, UnreadReply> {
        let raw = raw_text(message);
        let protocol = |why: String| UnreadReply { raw: raw.clone(), kind: ReplyErrorKind::Protocol { message: why } };
        // VIGIL reads the reply's text only: a native tool call is no reply.
        let text = message.content.clone().unwrap_or_default();
        let parsed = match praxis_vigil::parse_reply(&text) {
            Ok(parsed) => parsed,
            Err(e) => {
                self.previous_action = None;
                let why = if text.trim().is_empty() && !message.tool_calls.is_empty() {
                    format!("{e}: native tool calls are not read, the reply's text is")
                } else {
                    e.to_string()
                };
                return Err(protocol(why));
            }
        };
        // A reply that parsed is the step's action and joins the history, whether or not it then passes
        // validation (`vigil/agent/model.py`, `vigil/eval/runner.py`).
        self.previous_action = Some(prompt::previous_action(&parsed));
        self.history.push_back((self.frame_text.clone(), prompt::canonical_payload(&parsed)));
        while self.history.len() > prompt::HISTORY_TURNS {
            self.history.pop_front();
        }
        let action =
            praxis_vigil::validate(&parsed.skill_name, &parsed.arguments).map_err(|e| protocol(e.to_string()))?;
        let action = praxis_vigil::on_praxis::to_praxis(&action, self.mode, self.frame.0, self.frame.1)
            .map_err(|e| protocol(e.to_string()))?;
        Ok(ReadReply {
            actions: vec![action],
            normalised: parsed.coerced_from.iter().map(|alias| format!("alias:{alias}")).collect(),
            reasoning: message.reasoning_field().map(str::to_string),
        })
    }

    fn unusable(&mut self, _: &str) {
        // No feedback: the model is not told why its reply was refused.
    }

    fn executed(&mut self, _: &Executed<'_>) {
        // No feedback on whether an action worked; the next frame shows it.
    }
}

/// A model-free policy choosing one action a turn.
struct OneAction(Box<dyn Policy>);

impl PolicyTurns for OneAction {
    fn decide(&mut self, view: &View<'_>) -> Result<Vec<Action>, ActorError> {
        Ok(vec![self.0.next_action(view.world)])
    }
}

/// A world that caps one navigate call's steps, made to take moves and turns of any length: a longer one runs as
/// calls of at most the cap, stopping at the first the world refuses (so a move still stops at its first block).
/// Its observations count its own steps (the contract's step index), not the calls it made.
struct UnitMoves<'a> {
    inner: Box<dyn Env + 'a>,
    steps: u32,
}

impl Env for UnitMoves<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn reset(&mut self, task: &praxis_envs::Task, seed: u64) -> Result<Observation, EnvError> {
        self.steps = 0;
        self.inner.reset(task, seed)
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let cap = praxis_envs::action::MAX_NAVIGATE_STEPS;
        self.steps += 1;
        let mut step = match *action {
            // A malformed count goes to the world as it is, which refuses it.
            Action::Navigate { direction, steps } if steps > cap => {
                let mut left = steps;
                loop {
                    let chunk = left.min(cap);
                    let step = self.inner.step(&Action::Navigate { direction, steps: chunk })?;
                    left -= chunk;
                    if left == 0 || !step.valid || step.done {
                        break step;
                    }
                }
            }
            _ => self.inner.step(action)?,
        };
        step.observation.step_index = self.steps;
        Ok(step)
    }

    fn world_state(&self) -> Result<WorldState, EnvError> {
        self.inner.world_state()
    }

    fn skill_names(&self) -> Option<Vec<String>> {
        self.inner.skill_names()
    }
}

/// praxis-vigil's referee behind the loop's judge seam.
struct VigilJudge {
    referee: Referee,
    oracle_steps: u32,
    /// VIGIL's family name of the episode, and its facts, for the settlement's record.
    task_family: String,
    facts: serde_json::Value,
}

impl EpisodeJudge for VigilJudge {
    fn start(&mut self, world: &WorldState) {
        self.referee.start(world);
    }

    fn step(&mut self, step: &JudgedStep<'_>) -> StepVerdict {
        let seen = SeenStep {
            action: step.action,
            valid: step.valid,
            reason: step.reason,
            target: step.target,
            world: step.world,
        };
        let judgement = self.referee.step(&seen);
        StepVerdict {
            record: Some(praxis_vigil::referee::judgement_json(&judgement)),
            closes: judgement.status != "ongoing",
        }
    }

    fn settle(&mut self) -> Option<Settled> {
        let (s, _) = self.referee.settle();
        Some(settled_of(&s, &self.task_family, &self.facts, self.oracle_steps))
    }
}

/// An episode's row figures and record from VIGIL's settlement.
fn settled_of(
    s: &praxis_vigil::Settlement,
    task_family: &str,
    facts: &serde_json::Value,
    oracle_steps: u32,
) -> Settled {
    let f = praxis_vigil::figures(s);
    // A false claim of success, or a wrong state label, is a commitment the world does not support.
    let committed = matches!(s.terminal_reason.as_str(), "false_success_report" | "report_mismatch");
    let outcome = if f.success {
        Outcome::VerifiedSuccess
    } else if committed {
        Outcome::UnsupportedCommitment
    } else if s.final_progress >= 1.0 {
        Outcome::PostAttainmentDrift
    } else {
        Outcome::MissedExecution
    };
    let efficiency = if s.steps_used == 0 { 1.0 } else { (f64::from(oracle_steps) / f64::from(s.steps_used)).min(1.0) };
    let score = EpisodeScore {
        w: Some(s.semantic_world_success),
        attained_ever: s.final_progress >= 1.0,
        b: f.success,
        outcome,
        report_correct: s.report_matches_world == Some(true),
        spl_b: if f.success { efficiency } else { 0.0 },
    };
    let record = praxis_vigil::referee::settlement_json(s, &f, task_family, facts);
    Settled { score, record }
}
