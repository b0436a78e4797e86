//! EmbodiedBench's skill interface: each turn the model is shown the episode's numbered skill list and answers
//! with a JSON plan of skill ids. A plan runs in order and stops at its first failed skill (the actor is asked
//! again with the new frame and every skill's feedback); the goal after any skill ends the episode as a success,
//! no report needed; an empty plan ends it; the budget counts skills, and an unusable reply costs no skill but is
//! an invalid action, `max_invalid` of which (10 unless the pack says) end the episode.

use std::sync::Arc;

use praxis_envs::{Action, ActionLimits, Env, Predicate, WorldState};
use praxis_episodes::Episode;
use praxis_episodes::record::SkillStep;
use praxis_frames::EncodedFrame;
use praxis_house::skill_oracle::SkillOracle;
use praxis_house::skills::{SkillSet, skill_id};
use praxis_house::{RandomSkills, SkillEnv};
use serde_json::Value;

use super::{
    ActionOutcome, EndState, Extras, FamilyTitle, Interface, LastTurn, Layout, LayoutError, ModelTurns, Next,
    PolicyTurns, PromptId, ReadReply, StepDetail, Tally, TurnContext, TurnRequest, UnreadReply,
};
use crate::client::Sampling;
use crate::message::AssistantMessage;
use crate::model_settings::ModelSettings;
use crate::parse::{ParseRules, ReplyErrorKind, parse_plan};
use crate::prompt::ObservationMode;
use crate::score::Measures;
use crate::skill_prompt::{SkillTurn, plan_format, skill_messages, skill_turn_text};
use crate::turn::{ActorError, Executed, View};

/// The most invalid actions a skill episode takes when its pack sets none (EmbodiedBench's cap).
pub const DEFAULT_MAX_INVALID_SKILLS: u32 = 10;

/// EmbodiedBench's decoding for its planner: greedy, 2,048 tokens.
const TEMPERATURE: f64 = 0.0;
const MAX_TOKENS: u32 = 2048;

/// The skill interface (see the module docs).
#[derive(Debug, Clone, Copy, Default)]
pub struct Skills;

impl Interface for Skills {
    fn name(&self) -> &'static str {
        "skills"
    }

    fn shortcut(&self) -> Option<&'static dyn super::StepShortcut> {
        Some(&super::PlanShortcut)
    }

    fn layout(
        &self,
        name: &str,
        dir: &std::path::Path,
        rows: &[crate::results::EpisodeResult],
    ) -> Option<Result<Layout, LayoutError>> {
        (name == "embodiedbench").then(|| crate::score::embodiedbench::eb_layout(dir, rows))
    }

    fn layout_names(&self) -> &'static [&'static str] {
        &["embodiedbench"]
    }

    fn families(&self) -> Vec<FamilyTitle> {
        praxis_episodes::import_eb::EB_SUBSETS
            .iter()
            .map(|s| FamilyTitle { family: s.family.clone(), title: Some(s.title) })
            .collect()
    }

    fn env<'a>(&self, env: Box<dyn Env + 'a>, episode: &Episode) -> Box<dyn Env + 'a> {
        if env.runs_skills() {
            return env;
        }
        // A backend without skills of its own runs each skill as its low-level actions, planned over the scene.
        Box::new(SkillEnv::new(env, ActionLimits::default()).with_set(episode.skill_set))
    }

    fn budget(&self, episode: &Episode) -> Tally {
        Tally::new(episode.max_steps, Some(episode.max_invalid.unwrap_or(DEFAULT_MAX_INVALID_SKILLS)))
    }

    fn charge_unusable(&self, tally: &mut Tally) {
        // The budget is skills run; an unusable reply runs none.
        tally.invalid += 1;
    }

    fn after_action(&self, outcome: ActionOutcome, tally: &mut Tally) -> Next {
        if outcome.done || outcome.goal_met {
            return Next::End;
        }
        if !outcome.valid {
            tally.invalid += 1;
            return if tally.invalid_capped() { Next::End } else { Next::Replan };
        }
        Next::Continue
    }

    fn skill_step(&self, action: &Action, skills: &[String], outcome: &StepDetail<'_>) -> Option<SkillStep> {
        let Action::Skill { id } = action else { return None };
        let name = skills.get(*id as usize).cloned().unwrap_or_else(|| format!("(no skill {id})"));
        let moves = outcome.moves.iter().map(|(m, ok)| (m.to_string(), *ok)).collect();
        let feedback = skill_feedback(outcome.valid, outcome.reason, outcome.feedback);
        Some(SkillStep { name, feedback, moves })
    }

    fn unusable_is_step(&self) -> bool {
        // EmbodiedBench counts skills run: an unusable reply is an invalid action, not a step.
        false
    }

    fn extras(&self, episode: &Episode, end: &EndState<'_>) -> Extras {
        if episode.external.is_some() {
            // EmbodiedBench's own episode: its env's last reported progress (EB-Habitat's env latches it), and 0
            // when the last turn ran no skill (an empty plan, or an unusable reply at the cap), as its evaluator
            // records it.
            let progress = end.world.map(|world| match end.last_turn {
                LastTurn::EmptyPlan | LastTurn::Unusable => 0.0,
                LastTurn::None | LastTurn::Acted => goal_progress(episode.goal.as_ref(), world),
            });
            return Extras { progress, planner_calls: Some(end.planner_calls) };
        }
        // EB-Habitat counts the goal's parts ever reached (latched); EB-ALFRED those met at the end.
        let progress = end.world.map(|world| match episode.skill_set {
            SkillSet::Rearrange if !end.latched.is_empty() => {
                end.latched.iter().filter(|met| **met).count() as f64 / end.latched.len() as f64
            }
            _ => goal_progress(episode.goal.as_ref(), world),
        });
        Extras { progress, planner_calls: Some(end.planner_calls) }
    }

    fn measures(&self) -> Measures {
        Measures::SuccessAndProgress
    }

    fn prompt_id(&self) -> PromptId {
        PromptId {
            version: crate::skill_prompt::SKILL_PROMPT_VERSION,
            sha256: crate::skill_prompt::skill_prompt_sha256(),
        }
    }

    fn context_tokens(&self, settings: &ModelSettings, episode: &Episode) -> u64 {
        crate::skill_prompt::skill_tokens_estimate(episode, settings.sampling.max_tokens)
    }

    fn setting_defaults(&self) -> serde_json::Value {
        serde_json::json!({
            "sampling": Sampling { temperature: TEMPERATURE, max_tokens: MAX_TOKENS, ..Sampling::default() }
        })
    }

    fn action_schema(&self) -> Option<&'static serde_json::Value> {
        None
    }

    fn model_turns(&self, episode: &Episode, settings: &Arc<ModelSettings>) -> Box<dyn ModelTurns> {
        if let Some(planner) = &settings.embodiedbench {
            // EmbodiedBench's own planner asks and reads instead of praxis's skill prompt and parser.
            return Box::new(super::eb_planner::EbPlannerTurns::new(Arc::clone(&planner.0), episode));
        }
        // The list is the env's, known after its reset: the first turn fills it in.
        Box::new(SkillTurns {
            settings: Arc::clone(settings),
            names: Vec::new(),
            format: plan_format(0),
            history: Vec::new(),
        })
    }

    fn oracle(&self, episode: &Episode) -> Box<dyn PolicyTurns> {
        if episode.external.is_some() {
            // The skill oracle plans over a house scene: an external episode (EmbodiedBench's) has none.
            return Box::new(NoOracle);
        }
        let goal = episode.goal.clone().unwrap_or(Predicate::All(Vec::new()));
        Box::new(OraclePlans(SkillOracle::new(episode.scene.clone(), goal, episode.skill_set)))
    }

    fn random(&self, seed: u64) -> Box<dyn PolicyTurns> {
        Box::new(OneRandomSkill(RandomSkills::new(seed)))
    }

    fn judge(&self, _: &Episode) -> Box<dyn super::EpisodeJudge> {
        Box::new(super::NoJudge)
    }
}

/// The feedback a skill's agent is given: the backend's own words when it has them (EmbodiedBench's), else its
/// success or why it failed.
pub fn skill_feedback(valid: bool, reason: Option<&str>, own: Option<&str>) -> String {
    if let Some(own) = own {
        return own.to_string();
    }
    match (valid, reason) {
        (true, _) => "The last skill worked.".to_string(),
        (false, Some(r)) if r.starts_with("The last skill") => r.to_string(),
        (false, Some(r)) => format!("The last skill failed: {r}."),
        (false, None) => "The last skill failed.".to_string(),
    }
}

/// The fraction of `goal`'s conditions (the parts of a top-level `all`, else the goal itself) that hold in `world`;
/// a condition that cannot be evaluated counts as unmet.
pub fn goal_progress(goal: Option<&Predicate>, world: &WorldState) -> f64 {
    let Some(goal) = goal else { return 0.0 };
    if *goal == Predicate::TaskSuccess {
        // The backend judges its own task, and counts its own conditions.
        return world.task.map_or(0.0, |t| t.progress.clamp(0.0, 1.0));
    }
    let parts = goal.conjuncts();
    let met = parts.iter().filter(|p| p.eval(world).unwrap_or(false)).count();
    met as f64 / parts.len() as f64
}

/// A model's side of a skill episode: the env's list, the plan schema over it, and the skills run so far.
struct SkillTurns {
    settings: Arc<ModelSettings>,
    /// The numbered list the model is shown.
    names: Vec<String>,
    /// The plan schema as `response_format`.
    format: Arc<Value>,
    /// Skills run so far with their feedback.
    history: Vec<SkillTurn>,
}

impl ModelTurns for SkillTurns {
    fn request(
        &mut self,
        view: &View<'_>,
        frame: &EncodedFrame,
        ctx: TurnContext<'_>,
    ) -> Result<TurnRequest, ActorError> {
        // The env's list, fixed from its reset for the whole episode: taken on the first turn.
        if self.names.is_empty() && !view.skills.is_empty() {
            self.names = view.skills.to_vec();
            self.format = plan_format(self.names.len());
        }
        let settings = &self.settings;
        let episode = view.episode;
        let mut text =
            skill_turn_text(episode.skill_set, &self.names, &episode.instruction, &self.history, episode.max_steps);
        let observation = settings.prompt.observation;
        if observation == ObservationMode::Text {
            text = text.replacen("(the image above)", "(described in words below)", 1);
        }
        if observation != ObservationMode::Image
            && let Some(seen) = view.text
        {
            text.push_str(&format!("\n\nWhat the robot sees, in words: {seen}"));
        }
        if let Some(why) = ctx.reply_error {
            text.push_str(&format!("\n\nYour last reply could not be used: {why}. Reply with the JSON object only."));
        }
        // The current frame, after the frames the last `history_frames` skills were run on (none by default, as
        // EmbodiedBench shows one frame).
        let mut frames = Vec::new();
        if observation != ObservationMode::Text {
            let url = Arc::new(frame.data_url());
            frames.extend(ctx.images.past.iter().cloned());
            frames.push(Arc::clone(&url));
            ctx.images.turn = Some(url);
        }
        Ok(TurnRequest {
            extends_previous: false,
            images: frames.len() as u32,
            messages: skill_messages(frames, text.clone()),
            prompt: text,
            tools: false,
            response_schema: false,
            response_format: settings.plan_schema.then(|| Arc::clone(&self.format)),
        })
    }

    fn read(&mut self, message: &AssistantMessage, rules: ParseRules) -> Result<ReadReply, UnreadReply> {
        match parse_plan(message, &self.names, rules) {
            Ok(plan) => Ok(ReadReply {
                actions: plan.steps.iter().map(|s| Action::Skill { id: s.action_id as u32 }).collect(),
                normalised: plan.normalised.iter().map(|n| n.as_str().to_string()).collect(),
                reasoning: plan.thinking.or(plan.reflection),
            }),
            Err(e) => Err(UnreadReply { raw: e.raw, kind: ReplyErrorKind::BadPlan { plan: e.kind } }),
        }
    }

    fn unusable(&mut self, _why: &str) {
        // The skill prompt says why once, on the next turn; its history lists skills run only.
    }

    fn executed(&mut self, done: &Executed<'_>) {
        let Action::Skill { id } = done.action else { return };
        let name = self.names.get(*id as usize).cloned().unwrap_or_default();
        // The loop words every skill's feedback once (the backend's own, or praxis's).
        let feedback = done.feedback.unwrap_or_default().to_string();
        self.history.push(SkillTurn { action_id: *id as usize, name, feedback });
    }
}

/// The skill oracle, its skills turned into ids by name in the episode's list.
struct OraclePlans(SkillOracle);

impl PolicyTurns for OraclePlans {
    fn decide(&mut self, view: &View<'_>) -> Result<Vec<Action>, ActorError> {
        let plan = self.0.next_plan(view.world);
        let ids: Option<Vec<Action>> =
            plan.iter().map(|s| skill_id(view.skills, s).map(|id| Action::Skill { id })).collect();
        // A skill not in the list would be the oracle's bug: the plan is then empty and the episode ends.
        Ok(ids.unwrap_or_default())
    }
}

/// The oracle asked of an episode it cannot plan (no house scene).
struct NoOracle;

impl PolicyTurns for NoOracle {
    fn decide(&mut self, _: &View<'_>) -> Result<Vec<Action>, ActorError> {
        Err(ActorError::Episode(crate::turn::EpisodeFault::NoScene))
    }
}

/// One random skill a turn.
struct OneRandomSkill(RandomSkills);

impl PolicyTurns for OneRandomSkill {
    fn decide(&mut self, view: &View<'_>) -> Result<Vec<Action>, ActorError> {
        Ok(vec![Action::Skill { id: self.0.next_skill(view.skills.len() as u32) }])
    }
}
