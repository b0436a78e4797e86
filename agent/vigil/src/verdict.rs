//! The world's verdict after a step, as `vigil/eval/judge.py`'s `judge_step` forms it before its closing rules: the
//! episode's success condition made effective (`_resolve_dual_success_contract_for_judging`: the semantic condition,
//! the strict one, an explicit dual contract's parts, SM's receptacle group, SV's expected label), an `object_state` target bound to the first object
//! of its type the agent acted on (`_resolve_bound_success_target_id`) or else required to be unique, the grounding
//! hits remembered, an interactive `object_state` task credited only after a successful interaction on its target
//! (`_requires_success_target_interaction`), and the condition evaluated over the world in VIGIL's shape
//! ([`crate::conditions::evaluate`]). What the judge then does with the verdict (latching `visible`, the report
//! rule, the limits) is [`crate::judge::Judge`]'s.
//!
//! Not done: synthetic bootstrap targets (`_requires_explicit_target_binding`), which no episode praxis writes has.

use serde_json::{Map, Value};

use crate::conditions::{Evaluation, evaluate};
use crate::judge::Verdict;
use crate::python;

/// VIGIL's eight families: praxis's code, VIGIL's `task_family`, and the release budgets (steps, invalid actions;
/// `docs/reference/PAPER_ALIGNMENT.md`). SM's budget is 30 for all but two of VIGIL's tasks (35 and 45).
pub const FAMILIES: [(&str, &str, u32, u32); 8] = [
    ("PG", "S1_pixel_grounding", 5, 3),
    ("DA", "S2_distance_approach", 12, 4),
    ("VS", "S3_view_search", 20, 6),
    ("SV", "S4_state_recognition", 5, 2),
    ("AI", "T1_grounded_interaction", 25, 8),
    ("SI", "T2_search_then_interact", 35, 10),
    ("SM", "T3_sequential_manipulation", 30, 10),
    ("CR", "T4_constraint_resolving", 40, 12),
];

/// VIGIL's `task_family` of a praxis family code (`PG` → `S1_pixel_grounding`); the code itself when it is none.
pub fn task_family(code: &str) -> &str {
    FAMILIES.iter().find(|f| f.0 == code).map_or(code, |f| f.1)
}

/// The praxis family code of VIGIL's `task_family` (its legacy alias, `S4_state_recognition`, too, and the code
/// itself), the inverse of [`task_family`]; `None` for a family VIGIL has not.
pub fn family_code(task_family: &str) -> Option<&'static str> {
    let key = crate::aggregate::family_key(task_family);
    FAMILIES
        .iter()
        .find(|f| crate::aggregate::family_key(f.1) == key || f.0.eq_ignore_ascii_case(task_family))
        .map(|f| f.0)
}

/// What the verdict reads of an episode (`EpisodeSpec`: `task_family`, `success_spec`,
/// `generation_hints.interactables`).
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRules {
    /// VIGIL's `task_family`.
    pub task_family: String,
    /// The success condition as the episode gives it.
    pub success: Value,
    /// The episode lists interactables: an `object_state` condition then needs an interaction on its target.
    pub has_interactables: bool,
}

impl EpisodeRules {
    /// The rules of an episode whose benchmark facts are `facts` (`success_condition`, `interactables`).
    pub fn new(task_family: &str, facts: &Value) -> Self {
        let success = facts.get("success_condition").cloned().unwrap_or(Value::Object(Map::new()));
        let has_interactables = facts.get("interactables").and_then(Value::as_array).is_some_and(|a| !a.is_empty());
        Self { task_family: task_family.to_string(), success, has_interactables }
    }

    fn kind(spec: &Value) -> String {
        text(spec, "type").to_lowercase()
    }

    /// `_normalize_effective_success_spec_for_judging`.
    fn effective(&self, spec: &Value) -> Value {
        let mut normal = spec.as_object().cloned().unwrap_or_default();
        let kind = Self::kind(spec);
        let place_type = [text(spec, "receptacle_type"), text(spec, "target_place_type")];
        if self.task_family == "T3_sequential_manipulation"
            && kind == "object_at_receptacle"
            && place_type.iter().any(|t| !t.is_empty())
        {
            normal.remove("receptacle_object_id");
            normal.remove("target_place_id");
        }
        if self.task_family == "S4_state_recognition"
            && kind == "report_status"
            && let Some(label) = spec.get("oracle_condition").and_then(crate::conditions::state_label)
        {
            normal.insert("expected".into(), Value::String(label.into()));
        }
        Value::Object(normal)
    }

    /// The semantic condition, the strict one (`None`: there is none, as for SM with no receptacle group) and
    /// whether the strict one is the primary verdict (`_resolve_dual_success_contract_for_judging`).
    fn contract(&self) -> (Value, Option<Value>, bool) {
        if let Some(explicit) = self.explicit_contract() {
            return explicit;
        }
        let base = strip_dual(&self.success);
        let semantic = self.effective(&base);
        let strict = if self.task_family == "T3_sequential_manipulation" && Self::kind(&base) == "object_at_receptacle"
        {
            let group = base.get("allowed_receptacle_object_ids");
            let has_group = match group {
                Some(Value::Array(a)) => a.iter().any(python::truthy),
                Some(v) => python::truthy(v),
                None => false,
            };
            has_group.then(|| base.clone())
        } else {
            Some(semantic.clone())
        };
        (semantic, strict, false)
    }

    /// `_resolve_explicit_dual_success_contract`: a condition that carries its own `semantic_spec`, `strict_spec`
    /// or `evaluation` (VIGIL's CR episodes).
    fn explicit_contract(&self) -> Option<(Value, Option<Value>, bool)> {
        let part = |key: &str| self.success.get(key).filter(|v| python::truthy(v)).cloned();
        let (semantic, strict, evaluation) = (part("semantic_spec"), part("strict_spec"), part("evaluation"));
        if semantic.is_none() && strict.is_none() && evaluation.is_none() {
            return None;
        }
        let base = strip_dual(&self.success);
        let evaluation = evaluation.unwrap_or(Value::Null);
        let metric = |key: &str, default: &str, allowed: &[&str]| {
            let m = text(&evaluation, key).to_lowercase();
            if allowed.contains(&m.as_str()) { m } else { default.to_string() }
        };
        let primary = metric("primary", "semantic", &["semantic", "strict"]);
        let secondary = metric("secondary", "strict", &["semantic", "strict", "none"]);
        let semantic = self.effective(&semantic.unwrap_or_else(|| base.clone()));
        let strict = strict.or_else(|| (secondary == "strict").then_some(base)).filter(python::truthy);
        let strict = strict.map(|s| self.effective(&s));
        let strict_primary = primary == "strict" && strict.is_some();
        Some((semantic, strict, strict_primary))
    }
}

/// `_strip_dual_success_metadata`.
fn strip_dual(spec: &Value) -> Value {
    let mut cleaned = spec.as_object().cloned().unwrap_or_default();
    for key in ["evaluation", "semantic_spec", "strict_spec", "strict_unavailable_reason", "task_binding_mode"] {
        cleaned.remove(key);
    }
    Value::Object(cleaned)
}

/// `str(value or "").strip()`.
fn text(map: &Value, key: &str) -> String {
    map.get(key).filter(|v| python::truthy(v)).map(python::to_str).unwrap_or_default().trim().to_string()
}

/// The object an `interact_pixel` resolved to, with what came of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resolved<'a> {
    /// Its id.
    pub object_id: &'a str,
    /// Its type.
    pub object_type: &'a str,
    /// The step's intent.
    pub intent: &'a str,
    /// The simulator did it.
    pub simulator_success: bool,
    /// The env's error message (VIGIL's words).
    pub error_message: Option<&'a str>,
}

/// What the verdict remembers across steps (`JudgeState.bound_success_object_id`, `success_target_interacted`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VerdictMemory {
    bound_target: Option<String>,
    target_interacted: bool,
}

impl VerdictMemory {
    /// The verdict after a step whose world is `post_state` (VIGIL's shape, flags included) and whose
    /// `interact_pixel`, if any, resolved as `resolved` (`None`: another skill, or nothing under the pixel).
    pub fn verdict(&mut self, rules: &EpisodeRules, post_state: &Value, resolved: Option<Resolved<'_>>) -> Verdict {
        let (semantic_spec, strict_spec, strict_primary) = rules.contract();
        let mut effective = semantic_spec.as_object().cloned().unwrap_or_default();
        let kind = EpisodeRules::kind(&semantic_spec);
        if kind == "object_state" && text(&semantic_spec, "target_object_id").is_empty() {
            let target_type = text(&semantic_spec, "target_object_type");
            if self.bound_target.is_none()
                && !target_type.is_empty()
                && let Some(r) = resolved.filter(|r| !r.object_id.is_empty() && r.object_type == target_type)
            {
                self.bound_target = Some(r.object_id.to_string());
            }
            if let Some(bound) = &self.bound_target {
                effective.insert("target_object_id".into(), Value::String(bound.clone()));
            } else {
                let objects = post_state.get("objects").and_then(Value::as_array);
                let count = objects.map_or(0, |o| o.iter().filter(|o| text(o, "objectType") == target_type).count());
                if !target_type.is_empty() && count > 1 {
                    effective.insert("_require_unique_match".into(), Value::Bool(true));
                }
            }
        }
        let effective = Value::Object(effective);
        let needs_interaction = kind == "object_state" && rules.has_interactables;
        if needs_interaction
            && let Some(r) = resolved
            && matches_target(r, &effective)
            && (r.simulator_success
                || r.error_message.map(|m| m.trim().to_lowercase()).as_deref() == Some("already_in_target_state"))
        {
            self.target_interacted = true;
        }
        let semantic = if needs_interaction && !self.target_interacted {
            Evaluation { resolved: false, success: false, progress: 0.0, expected_report_status: None }
        } else {
            evaluate(post_state, &effective)
        };
        let strict = strict_spec.map(|s| evaluate(post_state, &s));
        let visibility = kind == "object_state" && text(&effective, "field").to_lowercase() == "visible";
        // `_expected_report_status`, overridden by what the evaluation says the label is now.
        let expected_report = if kind == "report_status" {
            let when_true = effective
                .get("expected")
                .map(python::to_str)
                .and_then(|s| crate::actions::report_label(&s))
                .unwrap_or("success");
            let by_spec =
                if semantic.success { when_true.to_string() } else { crate::conditions::complement(when_true).into() };
            Some(semantic.expected_report_status.clone().unwrap_or(by_spec))
        } else {
            semantic.expected_report_status.clone()
        };
        // The primary verdict is the semantic one unless the episode makes the strict one primary.
        let primary = match (&strict, strict_primary) {
            (Some(strict), true) => strict.clone(),
            _ => semantic.clone(),
        };
        Verdict {
            success: primary.success,
            semantic_success: semantic.success,
            strict_success: strict.as_ref().map(|s| s.success),
            progress: primary.progress,
            semantic_progress: semantic.progress,
            strict_progress: strict.as_ref().map(|s| s.progress),
            visibility,
            expected_report,
        }
    }
}

/// `_resolved_target_matches_success_spec`.
fn matches_target(r: Resolved<'_>, spec: &Value) -> bool {
    let (id, kind) = (text(spec, "target_object_id"), text(spec, "target_object_type"));
    if !id.is_empty() {
        !r.object_id.is_empty() && r.object_id == id
    } else if !kind.is_empty() {
        !r.object_type.is_empty() && r.object_type == kind
    } else {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn world(objects: Value) -> Value {
        json!({"objects": objects, "inventory": {}, "flags": {"grounding_hits": [], "placed_objects": {}}, "agent": {}})
    }

    /// `vigil/eval/judge.py`: an interactive `object_state` task is not credited on the world alone; the first
    /// interaction on an object of the target type binds the target, and only then does its state count.
    #[test]
    fn an_interactive_state_task_needs_an_interaction_on_its_bound_target() {
        let rules = EpisodeRules::new(
            "T1_grounded_interaction",
            &json!({"success_condition": {"type": "object_state", "target_object_type": "lamp", "field": "isToggled",
                    "value": true}, "interactables": ["lamp"]}),
        );
        let lit = world(json!([
            {"objectId": "lamp_1", "objectType": "lamp", "isToggled": true},
            {"objectId": "lamp_2", "objectType": "lamp", "isToggled": false},
        ]));
        let mut memory = VerdictMemory::default();
        assert!(!memory.verdict(&rules, &lit, None).success, "no interaction yet");
        let on_2 = Resolved {
            object_id: "lamp_2",
            object_type: "lamp",
            intent: "activate",
            simulator_success: false,
            error_message: Some("too_far"),
        };
        assert!(!memory.verdict(&rules, &lit, Some(on_2)).success, "lamp_2 is bound, and it is off");
        let lit_2 = world(json!([{"objectId": "lamp_2", "objectType": "lamp", "isToggled": true}]));
        let done = Resolved { simulator_success: true, error_message: None, ..on_2 };
        assert!(memory.verdict(&rules, &lit_2, Some(done)).success);
    }

    /// `_normalize_s4_state_report_spec`: SV's expected label comes from its oracle condition, and out of view the
    /// evaluation's own label (`fail`) wins.
    #[test]
    fn a_state_report_expects_the_oracle_conditions_label() {
        let rules = EpisodeRules::new(
            "S4_state_recognition",
            &json!({"success_condition": {"type": "report_status", "target_object_type": "fridge",
                    "oracle_condition": {"type": "object_state", "target_object_type": "fridge",
                    "field": "is_open", "value": false}}}),
        );
        let shut = world(json!([{"objectId": "f", "objectType": "fridge", "visible": true, "isOpen": false}]));
        let v = VerdictMemory::default().verdict(&rules, &shut, None);
        assert_eq!(v.expected_report.as_deref(), Some("closed"));
        let hidden = world(json!([{"objectId": "f", "objectType": "fridge", "visible": false, "isOpen": false}]));
        let v = VerdictMemory::default().verdict(&rules, &hidden, None);
        assert_eq!(v.expected_report.as_deref(), Some("fail"));
    }

    /// `_resolve_dual_success_contract_for_judging`: SM's strict verdict needs its receptacle group; without one
    /// there is none.
    #[test]
    fn sequential_manipulation_is_strict_only_with_a_receptacle_group() {
        let spec = json!({"type": "object_at_receptacle", "target_object_type": "apple", "receptacle_type": "bowl"});
        let rules = EpisodeRules::new("T3_sequential_manipulation", &json!({"success_condition": spec}));
        let w = world(json!([{"objectId": "a", "objectType": "apple", "parentReceptacles": ["bowl_1"]},
                              {"objectId": "bowl_1", "objectType": "bowl"}]));
        let v = VerdictMemory::default().verdict(&rules, &w, None);
        assert!(v.success && v.strict_success.is_none());
        let grouped = json!({"success_condition": {"type": "object_at_receptacle", "target_object_type": "apple",
                             "receptacle_type": "bowl", "allowed_receptacle_object_ids": ["bowl_2"]}});
        let v = VerdictMemory::default().verdict(&EpisodeRules::new("T3_sequential_manipulation", &grouped), &w, None);
        assert_eq!(v.strict_success, Some(false), "bowl_1 is not in the group");
    }

    /// `_resolve_explicit_dual_success_contract`: a CR condition with its own semantic and strict parts judges
    /// each by its part; the semantic one is primary unless `evaluation.primary` says strict.
    #[test]
    fn an_explicit_dual_contract_judges_each_part() {
        let held = json!({"type": "object_held", "target_object_id": "lettuce_1"});
        let facts = json!({"success_condition": {"type": "object_held", "target_object_type": "lettuce",
            "evaluation": {"primary": "semantic", "secondary": "strict"},
            "semantic_spec": {"type": "object_held", "target_object_type": "lettuce"}, "strict_spec": held}});
        let rules = EpisodeRules::new("T4_constraint_resolving", &facts);
        let w = json!({"objects": [], "inventory": {"held_object_id": "lettuce_2", "held_object_type": "lettuce"},
                       "flags": {}, "agent": {}});
        let v = VerdictMemory::default().verdict(&rules, &w, None);
        assert_eq!((v.success, v.strict_success), (true, Some(false)), "another lettuce: semantic yes, strict no");
        let mut strict_first = facts.clone();
        strict_first["success_condition"]["evaluation"]["primary"] = json!("strict");
        let v =
            VerdictMemory::default().verdict(&EpisodeRules::new("T4_constraint_resolving", &strict_first), &w, None);
        assert!(!v.success && v.semantic_success, "strict primary");
    }
}
