//! The oracle mode for episodes of the skill interface: the skill oracle's plans, written as JSON plan replies.
//!
//! The fake keeps its own copy of each episode's world (the built-in house world under [`SkillEnv`]) and runs each
//! plan there as it answers it, so the plan it gives at step `s` is the one for the world the client's run has
//! reached after `s - 1` skills (the oracle's skills do not fail in the house world, so both stay in step).

use std::collections::BTreeMap;

use praxis_envs::{Action, ActionLimits, Env};
use praxis_episodes::Episode;
use praxis_house::skill_oracle::SkillOracle;
use praxis_house::skills::{skill_id, skill_names};
use praxis_house::{HouseConfig, HouseWorld, SkillEnv};
use serde_json::{Value, json};

use crate::{OracleFault, ReplyShape};

/// One planned skill: its id and name.
pub type PlannedSkill = (u32, String);

/// One skill episode as the fake plays it.
pub struct PlanEpisode {
    env: SkillEnv<HouseWorld>,
    oracle: SkillOracle,
    /// The episode's list, by id.
    names: Vec<String>,
    answers: BTreeMap<u32, Vec<PlannedSkill>>,
    next_step: u32,
}

impl PlanEpisode {
    /// Starts `episode` in the fake's own world.
    pub fn start(episode: &Episode) -> Result<Self, OracleFault> {
        let set = episode.skill_set;
        let mut env = SkillEnv::new(HouseWorld::new(HouseConfig::default()), ActionLimits::default()).with_set(set);
        env.reset(&episode.task(), 0)?;
        let goal = episode.goal.clone().ok_or_else(|| OracleFault::NoGoal { id: episode.id.clone() })?;
        let oracle = SkillOracle::new(episode.scene.clone(), goal, set);
        Ok(Self { env, oracle, names: skill_names(&episode.scene, set), answers: BTreeMap::new(), next_step: 1 })
    }

    /// The plan answered at skill step `step` (1-based), computed once and kept.
    pub fn plan_at(&mut self, step: u32) -> Result<Vec<PlannedSkill>, OracleFault> {
        while self.next_step <= step {
            let world = self.env.world_state()?;
            let plan = self.oracle.next_plan(&world);
            let mut planned = Vec::new();
            for skill in &plan {
                let id =
                    skill_id(&self.names, skill).ok_or_else(|| OracleFault::NoSkill { skill: skill.to_string() })?;
                planned.push((id, skill.to_string()));
            }
            for (id, _) in &planned {
                self.env.step(&Action::Skill { id: *id })?;
            }
            let len = planned.len().max(1) as u32;
            self.answers.insert(self.next_step, planned);
            self.next_step += len;
            if plan.is_empty() {
                break;
            }
        }
        self.answers.get(&step).cloned().ok_or(OracleFault::NoPlan { step })
    }
}

/// The plan object a model is asked for.
pub fn plan_object(plan: &[PlannedSkill]) -> Value {
    let steps: Vec<Value> = plan.iter().map(|(id, name)| json!({"action_id": id, "action_name": name})).collect();
    let names: Vec<&str> = plan.iter().map(|(_, n)| n.as_str()).collect();
    json!({
        "visual_state_description": "The view as the oracle knows it.",
        "reasoning_and_reflection": "The oracle plans the skills for the first unmet part of the goal.",
        "language_plan": names.join(", then "),
        "executable_plan": steps,
    })
}

/// Writes a plan as an assistant message in `shape`: a native tool call (`tool_calls`, `reasoning_content`),
/// fenced JSON after thinking (`fenced_json`, `hermes`), bare JSON (`qwen_xml`), or JSON inside `<answer>`.
pub fn render_plan(plan: &[PlannedSkill], shape: ReplyShape) -> (Value, &'static str) {
    let object = plan_object(plan);
    let thought = format!("{} skills to run next.", plan.len());
    match shape {
        ReplyShape::ToolCalls | ReplyShape::ReasoningContent => {
            crate::tool_call_message("plan", &object, &thought, shape)
        }
        ReplyShape::FencedJson | ReplyShape::Hermes => {
            let text = format!("<think>{thought}</think>\nMy plan:\n```json\n{object:#}\n```");
            (json!({"role": "assistant", "content": text}), "stop")
        }
        ReplyShape::QwenXml => (json!({"role": "assistant", "content": object.to_string()}), "stop"),
        ReplyShape::AnswerText => {
            (json!({"role": "assistant", "content": format!("<answer>{object}</answer>")}), "stop")
        }
    }
}
