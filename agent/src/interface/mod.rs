//! The action interface seam: how an agent acts in an episode. An [`Interface`] says what a turn asks the actor
//! (the model's prompt and request, [`ModelTurns`]; a built-in policy's choice, [`PolicyTurns`]), how a reply
//! becomes actions, what counts as a step, what ends the episode, how progress is counted and what its summary
//! measures. The episode loop ([`crate::episode_loop`]), rescoring and re-simulation ([`crate::replay`]) hold no
//! rule of their own about any interface: they ask the episode's.
//!
//! Three implementations: [`Calls`], praxis's own function calls (`navigate`, `interact_pixel`, `report`; B needs
//! a truthful terminal report; the interface praxis's VIGIL-style packs were written for), [`Skills`],
//! EmbodiedBench's numbered high-level skills answered as JSON plans (a plan stops at its first failed skill; the
//! goal after any skill is success), and [`Vigil`], VIGIL's own actions, replies, prompt layout, judge and score
//! (praxis-vigil holds its rules). An episode names its interface in the pack (`interface`), and [`of`] is the one
//! place that maps the name to the implementation ([`ALL`] lists them): another interface is another
//! implementation and another entry there, and no change to the loop. Each also names its suite's families and
//! their order ([`Interface::families`]); no other crate holds a list of families or of interfaces.
//!
//! A benchmark whose rules judge each step and settle the episode themselves (VIGIL's) says so through its
//! interface's [`EpisodeJudge`]; the loop tells it of every step and takes its settlement for the row.
//!
//! Threading: implementations are stateless values shared by every episode; the per-episode state lives in the
//! [`ModelTurns`] and [`PolicyTurns`] they make, used from their episode's task only.

mod calls;
pub mod eb_planner;
mod shortcut;
mod skills;
mod vigil;

use std::sync::Arc;

use praxis_envs::{Action, Env, WorldState};
use praxis_episodes::Episode;
use praxis_episodes::record::SkillStep;
use praxis_frames::EncodedFrame;

pub use calls::Calls;
pub use praxis_episodes::Interface as InterfaceName;
pub use shortcut::{CallShortcut, PlanShortcut, ShortcutError, StepShortcut};
pub use skills::{DEFAULT_MAX_INVALID_SKILLS, Skills, goal_progress, skill_feedback};
pub use vigil::{Vigil, imported_row, vigil_figures_table};

use crate::client::ChatMessage;
use crate::message::AssistantMessage;
use crate::model_settings::ModelSettings;
use crate::parse::{ParseRules, ReplyErrorKind};
use crate::results::EpisodeResult;
use crate::score::Measures;
use crate::turn::{ActorError, Executed, View};

/// An action interface (see the module docs).
pub trait Interface: Send + Sync {
    /// The name packs give it (`calls`).
    fn name(&self) -> &'static str;

    /// The families of its suites, in table order, each with its column title.
    fn families(&self) -> Vec<FamilyTitle>;

    /// The env an episode runs on, made from the backend's: `env` itself, or `env` wrapped so that it takes this
    /// interface's actions.
    fn env<'a>(&self, env: Box<dyn Env + 'a>, episode: &Episode) -> Box<dyn Env + 'a>;

    /// The budget an episode starts with.
    fn budget(&self, episode: &Episode) -> Tally;

    /// Charges an unusable reply (no action could be read) to the budget.
    fn charge_unusable(&self, tally: &mut Tally);

    /// What follows an executed action (a report has already ended the episode): the next action of the plan, a
    /// new turn, or the end. Charges an invalid action to `tally`.
    fn after_action(&self, outcome: ActionOutcome, tally: &mut Tally) -> Next;

    /// What the trace and the recording keep of an executed skill (`None` for other actions, and in an interface
    /// without skills).
    fn skill_step(&self, action: &Action, skills: &[String], outcome: &StepDetail<'_>) -> Option<SkillStep> {
        let _ = (action, skills, outcome);
        None
    }

    /// Whether a turn whose reply was unusable counts as a step of the episode's score (a turn that ran an action
    /// always does; an empty plan's never does).
    fn unusable_is_step(&self) -> bool;

    /// Figures the results row carries besides the score, from the end of the episode (none by default).
    fn extras(&self, episode: &Episode, end: &EndState<'_>) -> Extras {
        let _ = (episode, end);
        Extras::default()
    }

    /// What an episode's score and its run's summary measure.
    fn measures(&self) -> Measures;

    /// The prompt a model is asked with: its version and the SHA-256 of everything the builder adds.
    fn prompt_id(&self) -> PromptId;

    /// An upper estimate of the context one request of `episode` can need, tokens (images not counted).
    fn context_tokens(&self, settings: &ModelSettings, episode: &Episode) -> u64;

    /// The settings this interface's runs default to, as the config's keys nested as it nests them (its decoding
    /// under `sampling`, with every field of [`Sampling`]; the frame format under `image_format`), applied over the
    /// defaults and under the file and the flags.
    fn setting_defaults(&self) -> serde_json::Value;

    /// The named protocol `name` of this interface's benchmark (`--preset`): the settings it pins and its label
    /// for the fingerprint; `None` when it has none of that name.
    fn preset(&self, name: &str) -> Option<Preset> {
        let _ = name;
        None
    }

    /// Checks the interface's own options (`interface_options`): an error names what is wrong and the fix. One
    /// without options refuses any.
    fn check_options(&self, options: &serde_json::Map<String, serde_json::Value>) -> Result<(), OptionsError> {
        match options.keys().next() {
            Some(key) => Err(OptionsError { interface: self.name(), reason: format!("takes no option {key:?}") }),
            None => Ok(()),
        }
    }

    /// The names [`Interface::preset`] knows, for the message that refuses another.
    fn preset_names(&self) -> &'static [&'static str] {
        &[]
    }

    /// The episode settled again from its recorded steps alone (each step's action, validity and judgement), where
    /// the benchmark settles episodes from its steps' evidence (VIGIL's `settle_trace`); `None` for praxis's own
    /// scoring, or when the steps do not settle (an `Err` names why).
    fn rescore(
        &self,
        episode: &Episode,
        steps: &[praxis_episodes::record::RecordedStep],
    ) -> Option<Result<Settled, Unsettled>> {
        let _ = (episode, steps);
        None
    }

    /// The benchmark's own figures of a run, from those of its rows it settled (`None`: none of them, or praxis's
    /// table says all): a Markdown table shown after praxis's, and JSON for summary.json.
    fn benchmark_summary(&self, rows: &[EpisodeResult]) -> Option<BenchmarkSummary> {
        let _ = rows;
        None
    }

    /// A run's files in the benchmark's own layout `name` (`praxis summary --format NAME`), from the run directory
    /// `dir` (its traces, recordings and usage) and its rows; `None` when the benchmark has no layout of that name.
    fn layout(&self, name: &str, dir: &std::path::Path, rows: &[EpisodeResult]) -> Option<Result<Layout, LayoutError>> {
        let _ = (name, dir, rows);
        None
    }

    /// The names [`Interface::layout`] knows.
    fn layout_names(&self) -> &'static [&'static str] {
        &[]
    }

    /// What a served client is shown of the actions it may send (`praxis serve`'s `available_actions`): a schema
    /// of the interface's own, or `None` for the episode's numbered skill list.
    fn action_schema(&self) -> Option<&'static serde_json::Value>;

    /// The form of its own a served client may send a step in besides a model's reply (`praxis serve`), where it
    /// has one.
    fn shortcut(&self) -> Option<&'static dyn StepShortcut> {
        None
    }

    /// A model's side of one episode.
    fn model_turns(&self, episode: &Episode, settings: &Arc<ModelSettings>) -> Box<dyn ModelTurns>;

    /// The privileged oracle's side of one episode.
    fn oracle(&self, episode: &Episode) -> Box<dyn PolicyTurns>;

    /// The seeded random baseline's side of one episode.
    fn random(&self, seed: u64) -> Box<dyn PolicyTurns>;

    /// The benchmark's judge of one episode: each step judged as its rules judge it, and the episode settled at
    /// the end. [`NoJudge`] where the interface's figures are praxis's own (the goal predicate and the report).
    fn judge(&self, episode: &Episode) -> Box<dyn EpisodeJudge>;
}

/// A benchmark's judge of one episode (see [`Interface::judge`]): told of the world after reset and of every step
/// in order (an action the world ran, or a reply that gave none), it says what the step's judged record is and
/// whether its rules close the episode there; after the last step it settles the episode. Used from its episode's
/// task only.
pub trait EpisodeJudge: Send {
    /// Told of the world after reset.
    fn start(&mut self, world: &WorldState);

    /// Judges one step.
    fn step(&mut self, step: &JudgedStep<'_>) -> StepVerdict;

    /// The episode's score and the benchmark's own record of its settlement; `None`: praxis scores it.
    fn settle(&mut self) -> Option<Settled>;
}

/// One step, as a judge sees it.
#[derive(Debug, Clone, Copy)]
pub struct JudgedStep<'a> {
    /// The action the world ran (`None`: the reply gave none, and the world was not called).
    pub action: Option<&'a Action>,
    /// The world did it.
    pub valid: bool,
    /// The world's reason when it did not.
    pub reason: Option<&'a str>,
    /// The object an `interact_pixel` resolved to ([`praxis_envs::Step::target`]).
    pub target: Option<&'a str>,
    /// The world after the step.
    pub world: &'a WorldState,
}

/// A judge's word on one step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepVerdict {
    /// What the trace and the recording keep of the judgement (`None`: nothing).
    pub record: Option<serde_json::Value>,
    /// The benchmark's rules end the episode here.
    pub closes: bool,
}

/// An episode settled by its benchmark's rules.
#[derive(Debug, Clone, PartialEq)]
pub struct Settled {
    /// The row's score (W, B, the outcome class, ...), as the rules give it.
    pub score: crate::score::EpisodeScore,
    /// The benchmark's own settlement and figures, for the results row.
    pub record: serde_json::Value,
}

/// An interface's options that it cannot take.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("interface_options: the {interface} interface {reason}")]
pub struct OptionsError {
    /// The interface.
    pub interface: &'static str,
    /// What is wrong, and the fix.
    pub reason: String,
}

/// Recorded steps that the benchmark's rules cannot settle, and why.
#[derive(Debug, thiserror::Error)]
#[error("the recorded steps do not settle: {cause}")]
pub struct Unsettled {
    /// The benchmark's reason.
    #[source]
    pub cause: Box<dyn std::error::Error + Send + Sync>,
}

/// A named protocol: what it pins is fixed for every run that names it, so two users who run "VIGIL's protocol" ran
/// the same thing, and a run that would change any of it is refused naming the setting.
#[derive(Debug, Clone, PartialEq)]
pub struct Preset {
    /// Its name and version, for the fingerprint: a change to what it pins is a new version.
    pub label: &'static str,
    /// The settings it pins, as the config's keys nested as it nests them.
    pub pins: serde_json::Value,
}

/// The judge of an interface whose figures are praxis's own: it judges nothing and settles nothing.
pub struct NoJudge;

impl EpisodeJudge for NoJudge {
    fn start(&mut self, _: &WorldState) {}

    fn step(&mut self, _: &JudgedStep<'_>) -> StepVerdict {
        StepVerdict::default()
    }

    fn settle(&mut self) -> Option<Settled> {
        None
    }
}

/// A run in a benchmark's own layout (see [`Interface::layout`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Layout {
    /// Each file's path in the output directory and its bytes, in the order written.
    pub files: Vec<(String, Vec<u8>)>,
    /// What it holds, a line each, for the person who asked.
    pub lines: Vec<String>,
    /// What was left out, and why.
    pub warnings: Vec<String>,
}

/// Why a run cannot be written in a benchmark's layout.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    /// An episode of the run is not one of the benchmark's.
    #[error("episode {episode} is of family {family}, which {layout}'s layout has no place for: it takes {takes}")]
    Foreign {
        /// The episode.
        episode: String,
        /// Its family.
        family: String,
        /// The layout.
        layout: &'static str,
        /// The runs it takes.
        takes: &'static str,
    },
    /// No episode of the run was settled by the benchmark's rules.
    #[error("no episode of this run was settled by {layout}'s rules: it takes {takes}")]
    NoneSettled {
        /// The layout.
        layout: &'static str,
        /// The runs it takes.
        takes: &'static str,
    },
    /// The run directory cannot be read.
    #[error("reading the run directory: {cause}")]
    Dir {
        /// Why.
        #[source]
        cause: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A file cannot be made.
    #[error("writing {file}: {reason}")]
    Unwritable {
        /// The file.
        file: String,
        /// Why.
        reason: String,
    },
}

/// An episode's recording, where the run directory `dir` holds one that reads.
pub fn recording_of(dir: &std::path::Path, id: &str) -> Option<praxis_episodes::Recording> {
    let path = praxis_episodes::file_in(&dir.join("episodes"), id, "mcap").ok()?;
    praxis_episodes::read_recording(&path).ok()
}

/// A benchmark's own summary of a run (see [`Interface::benchmark_summary`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BenchmarkSummary {
    /// Whose figures (`vigil`), the key they go under in summary.json.
    pub name: &'static str,
    /// The Markdown table.
    pub table: String,
    /// The figures as JSON.
    pub json: serde_json::Value,
}

/// Every interface, in the order their summaries are shown.
pub const ALL: [&'static dyn Interface; 3] = [&Calls, &Skills, &Vigil];

/// The benchmark summaries of a run's rows: each interface's of the rows it settled.
pub fn benchmark_summaries(rows: &[EpisodeResult]) -> Vec<BenchmarkSummary> {
    ALL.iter().filter_map(|i| i.benchmark_summary(rows)).collect()
}

/// One family of an interface's suite and the title tables give it (`COMMON`, "Common sense").
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FamilyTitle {
    /// The family.
    pub family: praxis_episodes::Family,
    /// Its column title (`None`: its code).
    pub title: Option<&'static str>,
}

/// A pack names an interface praxis has none of.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("interface {name:?} is none of praxis's ({known}): set the episode's \"interface\" to one of them")]
pub struct UnknownInterface {
    /// The name given.
    pub name: String,
    /// The names praxis has.
    pub known: String,
}

/// The interface named `name`.
pub fn of(name: &InterfaceName) -> Result<&'static dyn Interface, UnknownInterface> {
    ALL.iter().copied().find(|i| i.name() == name.as_str()).ok_or_else(|| UnknownInterface {
        name: name.as_str().to_string(),
        known: ALL.iter().map(|i| i.name()).collect::<Vec<_>>().join(", "),
    })
}

/// The interface a set of episodes is asked in (a run records one prompt): the first episode's (function calls
/// for none). A run refuses a pack whose episodes name more than one.
pub fn of_episodes<'a>(
    episodes: impl IntoIterator<Item = &'a Episode>,
) -> Result<&'static dyn Interface, UnknownInterface> {
    episodes.into_iter().next().map_or(Ok(&Calls as &'static dyn Interface), |e| of(&e.interface))
}

/// Every episode's interface is one praxis has: the first that is not, with its id.
pub fn check<'a>(episodes: impl IntoIterator<Item = &'a Episode>) -> Result<(), EpisodeInterfaceError> {
    for e in episodes {
        of(&e.interface).map_err(|error| EpisodeInterfaceError { episode: e.id.clone(), error })?;
    }
    Ok(())
}

/// An episode names an interface praxis has none of.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("episode {episode}: {error}")]
pub struct EpisodeInterfaceError {
    /// The episode's id.
    pub episode: String,
    /// What is wrong.
    pub error: UnknownInterface,
}

/// The interface named `name`, for code past a run's start, where the run ([`crate::runner::run_pack`], and the
/// CLI before `praxis serve`) checked every episode's with [`check`]: an unknown name cannot reach it there, and
/// would be function calls rather than a panic.
pub fn of_checked(name: &InterfaceName) -> &'static dyn Interface {
    of(name).unwrap_or(&Calls)
}

/// Where a family code sits in table order: the families of every interface in [`ALL`]'s order, each once.
pub fn family_rank(code: &str) -> Option<usize> {
    let mut seen: Vec<praxis_episodes::Family> = Vec::new();
    for f in ALL.iter().flat_map(|i| i.families()) {
        if !seen.contains(&f.family) {
            seen.push(f.family);
        }
    }
    seen.iter().position(|f| f.code() == code)
}

/// A family's column title (a skill subset's "Common sense"), or its code where its suite gives none.
pub fn family_title(code: &str) -> String {
    ALL.iter()
        .flat_map(|i| i.families())
        .find(|f| f.family.code() == code)
        .and_then(|f| f.title)
        .map_or_else(|| code.to_string(), str::to_string)
}

/// What a run of these families measures: the measures of the interface whose suite has the first (a family
/// belongs to one suite's scoring), when every family is that interface's; function calls' for none or a mix.
pub fn measures_of<'a>(families: impl IntoIterator<Item = &'a praxis_episodes::Family>) -> Measures {
    let owner = |f: &praxis_episodes::Family| ALL.iter().copied().find(|i| i.families().iter().any(|t| t.family == *f));
    let mut owners = families.into_iter().map(|f| owner(f).map(|i| i.name()));
    match owners.next() {
        Some(Some(first)) if owners.all(|o| o == Some(first)) => {
            ALL.iter().find(|i| i.name() == first).map_or(Calls.measures(), |i| i.measures())
        }
        _ => Calls.measures(),
    }
}

/// The budget of an episode and what it has used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tally {
    /// Steps taken (what the step budget counts).
    pub steps: u32,
    /// The step budget.
    pub max_steps: u32,
    /// Invalid actions so far (unusable replies and refused actions).
    pub invalid: u32,
    /// The invalid actions that end the episode (`None`: no cap).
    pub max_invalid: Option<u32>,
}

impl Tally {
    /// A fresh budget.
    pub fn new(max_steps: u32, max_invalid: Option<u32>) -> Self {
        Self { steps: 0, max_steps, invalid: 0, max_invalid }
    }

    /// Whether another turn may start.
    pub fn turn_left(&self) -> bool {
        self.steps < self.max_steps && !self.invalid_capped()
    }

    /// Whether another action may run.
    pub fn step_left(&self) -> bool {
        self.steps < self.max_steps
    }

    /// Whether the invalid actions have reached their cap.
    pub fn invalid_capped(&self) -> bool {
        self.max_invalid.is_some_and(|cap| self.invalid >= cap)
    }
}

/// How an executed action turned out, as the rules need it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ActionOutcome {
    /// The world accepted it.
    pub valid: bool,
    /// The world ended the episode.
    pub done: bool,
    /// The goal holds after it.
    pub goal_met: bool,
}

/// What comes after an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Next {
    /// The next action of the turn's plan.
    Continue,
    /// The rest of the plan is dropped: the actor is asked again.
    Replan,
    /// The episode ends.
    End,
}

/// What an executed step returned, for [`Interface::skill_step`].
#[derive(Debug, Clone, Copy)]
pub struct StepDetail<'a> {
    /// The world accepted it.
    pub valid: bool,
    /// The world's reason when it did not.
    pub reason: Option<&'a str>,
    /// The backend's own feedback.
    pub feedback: Option<&'a str>,
    /// A skill's low-level moves, each with whether the world accepted it.
    pub moves: &'a [(Action, bool)],
}

/// The end of an episode, for [`Interface::extras`].
#[derive(Debug, Clone, Copy)]
pub struct EndState<'a> {
    /// The world at the end (`None`: the episode ended before its first observation was read).
    pub world: Option<&'a WorldState>,
    /// Each part of the goal's top-level `all`: whether it held after some step.
    pub latched: &'a [bool],
    /// Turns the actor was asked.
    pub planner_calls: u32,
    /// What the episode's last turn was.
    pub last_turn: LastTurn,
}

/// What an episode's last turn was: EmbodiedBench's evaluator scores progress 0 when it was no skill.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LastTurn {
    /// The episode had no turn.
    None,
    /// It ran an action.
    Acted,
    /// An empty plan: the model ended the episode.
    EmptyPlan,
    /// A reply that could not be used.
    Unusable,
}

/// Figures of the results row besides the score.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Extras {
    /// The fraction of the goal's conditions met.
    pub progress: Option<f64>,
    /// Turns the actor was asked.
    pub planner_calls: Option<u32>,
}

/// A prompt's identity for the run manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PromptId {
    /// The template version.
    pub version: &'static str,
    /// SHA-256 over everything the builder adds.
    pub sha256: String,
}

/// A model's side of one episode in an interface: the request of each turn, the reading of its reply, and the
/// history of what ran.
pub trait ModelTurns: Send {
    /// This turn's request; `frame` is the turn's frame, `images` the frames kept from earlier turns. An error
    /// ends the episode (errored).
    fn request(
        &mut self,
        view: &View<'_>,
        frame: &EncodedFrame,
        ctx: TurnContext<'_>,
    ) -> Result<TurnRequest, ActorError>;

    /// The reply's actions, or why none could be read.
    fn read(&mut self, message: &AssistantMessage, rules: ParseRules) -> Result<ReadReply, UnreadReply>;

    /// Told of an unusable reply (`why` is what the model will be told).
    fn unusable(&mut self, why: &str);

    /// Where the interface's protocol asks again within the turn (VIGIL's correction retries): told of each reply
    /// of the turn in order, the messages to send after the turn's own request for another try, or `None` to read
    /// this reply. A try costs no step; the trace counts it.
    fn correction(&mut self, reply: &AssistantMessage) -> Option<Vec<ChatMessage>> {
        let _ = reply;
        None
    }

    /// Told of each executed action, in order.
    fn executed(&mut self, done: &Executed<'_>);
}

/// What a turn's request is built with besides the view.
pub struct TurnContext<'a> {
    /// Frames the last `history_frames` actions were taken on (data URLs, oldest first).
    pub images: &'a mut ImageHistory,
    /// Why the previous reply could not be used.
    pub reply_error: Option<&'a str>,
}

/// The frames a model is shown again.
#[derive(Debug, Default)]
pub struct ImageHistory {
    /// Data URLs of the frames the last `history_frames` actions were taken on, oldest first (each encoded once).
    pub past: Vec<Arc<String>>,
    /// This turn's frame URL until its first action is executed (then it joins `past`).
    pub turn: Option<Arc<String>>,
}

/// One turn's request, before decoding settings and ids are added.
pub struct TurnRequest {
    /// The messages.
    pub messages: Vec<ChatMessage>,
    /// The prompt's text for the trace (images left out).
    pub prompt: String,
    /// Images the messages carry.
    pub images: u32,
    /// Offer the tool schema.
    pub tools: bool,
    /// Constrain the reply to one call's JSON schema.
    pub response_schema: bool,
    /// A JSON-schema `response_format` of the interface's own (a plan).
    pub response_format: Option<Arc<serde_json::Value>>,
    /// The messages are the previous turn's, its reply, then new ones (a conversation that grows): the prompt's
    /// tokens should extend the previous turn's prompt and completion (checked with `--record-tokens`).
    pub extends_previous: bool,
}

/// A reply's actions.
pub struct ReadReply {
    /// The actions, in order.
    pub actions: Vec<Action>,
    /// The normalisations that made it readable, by name.
    pub normalised: Vec<String>,
    /// The model's reasoning.
    pub reasoning: Option<String>,
}

/// A reply no action could be read from.
pub struct UnreadReply {
    /// The reply's text as received.
    pub raw: String,
    /// Why.
    pub kind: ReplyErrorKind,
}

/// A built-in policy's side of one episode.
pub trait PolicyTurns: Send {
    /// This turn's actions.
    fn decide(&mut self, view: &View<'_>) -> Result<Vec<Action>, ActorError>;
}

/// A model-free policy choosing one action a turn (the function-call and VIGIL interfaces' policies).
pub(crate) struct OneAction(pub(crate) Box<dyn praxis_envs::Policy>);

impl PolicyTurns for OneAction {
    fn decide(&mut self, view: &View<'_>) -> Result<Vec<Action>, ActorError> {
        Ok(vec![self.0.next_action(view.world)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: ActionOutcome = ActionOutcome { valid: true, done: false, goal_met: false };
    const REFUSED: ActionOutcome = ActionOutcome { valid: false, done: false, goal_met: false };

    #[test]
    fn calls_go_on_after_a_refused_action_and_charge_every_turn_to_the_budget() {
        let mut t = Tally::new(3, None);
        assert_eq!(Calls.after_action(REFUSED, &mut t), Next::Continue);
        assert_eq!(Calls.after_action(ActionOutcome { goal_met: true, ..OK }, &mut t), Next::Continue);
        assert_eq!(Calls.after_action(ActionOutcome { done: true, ..OK }, &mut t), Next::End);
        Calls.charge_unusable(&mut t);
        assert_eq!((t.steps, t.invalid), (1, 2), "an unusable reply is a step and an invalid action");
        assert!(Calls.unusable_is_step() && Calls.measures() == Measures::WorldAndReport);
    }

    #[test]
    fn skills_replan_after_a_refused_skill_end_on_the_goal_and_cap_invalid_actions() {
        let mut t = Skills.budget(&crate::test_fakes::episode("PG-000"));
        assert_eq!(t.max_invalid, Some(DEFAULT_MAX_INVALID_SKILLS));
        assert_eq!(Skills.after_action(OK, &mut t), Next::Continue);
        assert_eq!(Skills.after_action(REFUSED, &mut t), Next::Replan, "a plan stops at its first refused skill");
        assert_eq!(Skills.after_action(ActionOutcome { goal_met: true, ..OK }, &mut t), Next::End);
        Skills.charge_unusable(&mut t);
        assert_eq!((t.steps, t.invalid), (0, 2), "an unusable reply costs no skill");
        t.invalid = DEFAULT_MAX_INVALID_SKILLS - 1;
        assert_eq!(Skills.after_action(REFUSED, &mut t), Next::End, "the tenth invalid action ends the episode");
        assert!(!t.turn_left() && !Skills.unusable_is_step() && Skills.measures() == Measures::SuccessAndProgress);
    }

    #[test]
    fn a_runs_families_say_what_it_measures() {
        use praxis_episodes::Family;
        let [base, long, pg, sv] = ["BASE", "LONG", "PG", "SV"].map(Family::known);
        assert_eq!(measures_of([&base, &long]), Measures::SuccessAndProgress);
        assert_eq!(measures_of([&pg, &sv]), Measures::WorldAndReport);
        assert_eq!(measures_of([&pg, &base]), Measures::WorldAndReport, "a mix: the calls' figures");
        assert_eq!(measures_of([]), Measures::WorldAndReport);
        assert_eq!(family_title("COMMON"), "Common sense");
        assert_eq!((family_rank("PG"), family_rank("BASE"), family_rank("XX")), (Some(0), Some(8), None));
    }
}
