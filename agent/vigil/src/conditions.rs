//! VIGIL's success conditions, as `vigil/data/conditions.py` evaluates them (`_evaluate_success_single`,
//! `evaluate_success`) over a world state in VIGIL's shape: `objects` (AI2-THOR's metadata: `objectId`,
//! `objectType`, `distance`, `visible`, `isOpen`, `isToggled`, `parentReceptacles`, ...), `inventory`
//! (`held_object_id`, `held_object_type`), `flags` (`grounding_hits`, `placed_objects`) and `agent` (`position`).
//! A backend that is not AI2-THOR (praxis's worlds) writes its state in that shape, so the one evaluation judges
//! both.
//!
//! Condition kinds: `all_of`, `any_of`, `flag_equals`, `report_status` (the expected label from the public evidence:
//! the target in view and its state, its complement in view but other, `fail` out of view), `agent_in_region`,
//! `agent_near_target` (1.5 m by default; progress 1 − d / max(3 · threshold, 1)), `target_grounded`,
//! `object_held`, `object_state`, `object_at_receptacle` (an allowed group, an id or a type, with the
//! placed-objects memory), `object_placed`; anything else is unresolved and false.

use serde_json::{Map, Value};

use crate::python;

/// One condition's evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The condition could be evaluated (its target found, its region given, ...).
    pub resolved: bool,
    /// It holds.
    pub success: bool,
    /// Progress, 0–1.
    pub progress: f64,
    /// For `report_status`: the label a report should give now.
    pub expected_report_status: Option<String>,
}

impl Evaluation {
    fn flag(resolved: bool, success: bool) -> Self {
        Self { resolved, success, progress: if success { 1.0 } else { 0.0 }, expected_report_status: None }
    }
}

/// `str(value or "").strip()` of a field of `map`.
fn text(map: &Value, key: &str) -> String {
    map.get(key).filter(|v| python::truthy(v)).map(python::to_str).unwrap_or_default().trim().to_string()
}

fn objects(world: &Value) -> Vec<&Value> {
    world.get("objects").and_then(Value::as_array).map(|a| a.iter().collect()).unwrap_or_default()
}

/// The objects a condition names: by `target_object_id` when given, else by `target_object_type`.
fn matched<'a>(world: &'a Value, spec: &Value) -> Vec<&'a Value> {
    let (id, kind) = (text(spec, "target_object_id"), text(spec, "target_object_type"));
    objects(world)
        .into_iter()
        .filter(|o| {
            if !id.is_empty() { text(o, "objectId") == id } else { !kind.is_empty() && text(o, "objectType") == kind }
        })
        .collect()
}

/// `_read_simulator_object_field`: the field by its name, or AI2-THOR's for `is_open` and `is_toggled`.
fn field<'a>(item: &'a Value, name: &str) -> Option<&'a Value> {
    item.get(name).or_else(|| match name {
        "is_open" => item.get("isOpen"),
        "is_toggled" => item.get("isToggled"),
        _ => None,
    })
}

/// `_normalize_receptacle_ids`.
fn ids(value: Option<&Value>) -> Vec<String> {
    let items: Vec<&Value> = match value {
        None | Some(Value::Null) => return Vec::new(),
        Some(Value::Array(a)) => a.iter().collect(),
        Some(v) => vec![v],
    };
    items
        .into_iter()
        .filter(|v| python::truthy(v))
        .map(python::to_str)
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

fn normal_label(value: Option<&Value>) -> Option<String> {
    let s = value.filter(|v| python::truthy(v)).map(python::to_str).unwrap_or_default();
    crate::actions::report_label(&s).map(str::to_string)
}

/// `_complement_report_status`.
pub fn complement(label: &str) -> &'static str {
    match label {
        "success" => "fail",
        "fail" => "success",
        "on" => "off",
        "off" => "on",
        "open" => "closed",
        "closed" => "open",
        _ => "fail",
    }
}

/// `_state_report_label_from_oracle`.
pub(crate) fn state_label(oracle: &Value) -> Option<&'static str> {
    let value = oracle.get("value").is_some_and(python::truthy);
    match text(oracle, "field").as_str() {
        "is_toggled" => Some(if value { "on" } else { "off" }),
        "is_open" => Some(if value { "open" } else { "closed" }),
        _ => None,
    }
}

/// `_agent_in_region`.
fn in_region(world: &Value, region: Option<&Value>) -> bool {
    let Some(region) = region.filter(|r| r.is_object()) else { return false };
    let position = world.get("agent").and_then(|a| a.get("position"));
    let coordinate = |v: Option<&Value>| v.filter(|v| !v.is_null()).and_then(python::float);
    let (Some(x), Some(z)) =
        (coordinate(position.and_then(|p| p.get("x"))), coordinate(position.and_then(|p| p.get("z"))))
    else {
        return false;
    };
    let bound = |k: &str| coordinate(region.get(k));
    match (bound("min_x"), bound("max_x"), bound("min_z"), bound("max_z")) {
        (Some(a), Some(b), Some(c), Some(d)) => a <= x && x <= b && c <= z && z <= d,
        _ => false,
    }
}

/// `_evaluate_success_single`.
pub fn evaluate(world: &Value, spec: &Value) -> Evaluation {
    let kind = text(spec, "type").to_lowercase();
    let children = || -> Vec<Evaluation> {
        spec.get("conditions")
            .and_then(Value::as_array)
            .map(|c| c.iter().map(|c| evaluate(world, c)).collect())
            .unwrap_or_default()
    };
    let flags = world.get("flags").cloned().unwrap_or(Value::Object(Map::new()));
    match kind.as_str() {
        "all_of" => {
            let c = children();
            let success = !c.is_empty() && c.iter().all(|e| e.success);
            let progress = c.iter().map(|e| e.progress).fold(None, |m: Option<f64>, p| Some(m.map_or(p, |m| m.min(p))));
            Evaluation {
                resolved: c.iter().all(|e| e.resolved),
                success,
                progress: progress.unwrap_or(0.0).clamp(0.0, 1.0),
                expected_report_status: None,
            }
        }
        "any_of" => {
            let c = children();
            let progress = c.iter().map(|e| e.progress).fold(0.0_f64, f64::max);
            Evaluation {
                resolved: c.iter().any(|e| e.resolved),
                success: c.iter().any(|e| e.success),
                progress: progress.clamp(0.0, 1.0),
                expected_report_status: None,
            }
        }
        "flag_equals" => {
            let key = spec.get("key").map(python::to_str).unwrap_or_default();
            let given = flags.get(&key).unwrap_or(&Value::Null);
            Evaluation::flag(true, python::eq(given, spec.get("value").unwrap_or(&Value::Null)))
        }
        "report_status" => report_status(world, spec),
        "agent_in_region" => {
            let region = spec.get("region").filter(|r| r.as_object().is_some_and(|m| !m.is_empty()));
            Evaluation::flag(region.is_some(), in_region(world, region))
        }
        "agent_near_target" => {
            let threshold = spec.get("distance_threshold").and_then(python::float).unwrap_or(1.5);
            let found = matched(world, spec);
            if found.is_empty() {
                return Evaluation::flag(false, false);
            }
            let best = found
                .iter()
                .map(|o| o.get("distance").and_then(python::float).unwrap_or(999.0))
                .fold(f64::INFINITY, f64::min);
            let success = best <= threshold;
            let progress = if success { 1.0 } else { (1.0 - best / f64::max(threshold * 3.0, 1.0)).clamp(0.0, 1.0) };
            Evaluation { resolved: true, success, progress, expected_report_status: None }
        }
        "target_grounded" => {
            let (id, kind) = (text(spec, "target_object_id"), text(spec, "target_object_type"));
            let hits = flags.get("grounding_hits").and_then(Value::as_array).cloned().unwrap_or_default();
            let success = hits.iter().any(|h| {
                (!id.is_empty() && text(h, "object_id") == id) || (!kind.is_empty() && text(h, "object_type") == kind)
            });
            Evaluation::flag(true, success)
        }
        "object_held" => {
            let inventory = world.get("inventory").cloned().unwrap_or(Value::Null);
            let held = |k: &str| inventory.get(k).filter(|v| !v.is_null()).cloned();
            let (id, kind) = (spec.get("target_object_id"), spec.get("target_object_type"));
            let success = (id.is_some_and(python::truthy) && held("held_object_id").as_ref() == id)
                || (kind.is_some_and(python::truthy) && held("held_object_type").as_ref() == kind);
            Evaluation::flag(true, success)
        }
        "object_state" => {
            let found = matched(world, spec);
            let unique_required = spec.get("_require_unique_match").is_some_and(python::truthy);
            if text(spec, "target_object_id").is_empty() && unique_required && found.len() != 1 {
                return Evaluation::flag(false, false);
            }
            let name = spec.get("field").map(python::to_str).unwrap_or_default();
            let expected = spec.get("value").unwrap_or(&Value::Null);
            let success = found.iter().any(|o| python::eq(field(o, &name).unwrap_or(&Value::Null), expected));
            Evaluation::flag(!found.is_empty(), success)
        }
        "object_at_receptacle" => {
            let found = matched(world, spec);
            let success = found.iter().any(|o| at_receptacle(o, spec, world, &flags));
            // VIGIL also needs a target label, which falls back to "required receptacle" and so is never empty.
            Evaluation::flag(!found.is_empty(), success)
        }
        "object_placed" => {
            let id = spec.get("target_object_id").filter(|v| python::truthy(v)).map(python::to_str);
            let placed = flags.get("placed_objects");
            let success = id.is_some_and(|id| {
                python::eq(
                    placed.and_then(|p| p.get(&id)).unwrap_or(&Value::Null),
                    spec.get("target_place_id").unwrap_or(&Value::Null),
                )
            });
            Evaluation::flag(true, success)
        }
        _ => Evaluation::flag(false, false),
    }
}

fn place_id(spec: &Value) -> String {
    let id = text(spec, "receptacle_object_id");
    if id.is_empty() { text(spec, "target_place_id") } else { id }
}

fn place_type(spec: &Value) -> String {
    let kind = text(spec, "receptacle_type");
    if kind.is_empty() { text(spec, "target_place_type") } else { kind }
}

/// `_matches_receptacle_reference`: the object's parents (and where the placed-objects memory says it was put)
/// against an allowed group, else an id, else a type.
fn at_receptacle(item: &Value, spec: &Value, world: &Value, flags: &Value) -> bool {
    let allowed = ids(spec.get("allowed_receptacle_object_ids"));
    let (place, kind) = (place_id(spec), place_type(spec));
    let mut parents = ids(item.get("parentReceptacles"));
    let placed = flags.get("placed_objects").and_then(|p| p.get(text(item, "objectId")));
    if let Some(p) = placed.filter(|v| python::truthy(v)).map(|v| python::to_str(v).trim().to_string())
        && !p.is_empty()
    {
        parents.push(p);
    }
    if !allowed.is_empty() {
        return parents.iter().any(|p| allowed.contains(p));
    }
    if !place.is_empty() {
        return parents.contains(&place);
    }
    if kind.is_empty() {
        return false;
    }
    objects(world).iter().any(|o| parents.contains(&text(o, "objectId")) && text(o, "objectType") == kind)
}

/// `report_status`: the oracle condition judged on what is in view; the label a report should give follows it.
fn report_status(world: &Value, spec: &Value) -> Evaluation {
    let Some(oracle) = spec.get("oracle_condition").filter(|o| o.as_object().is_some_and(|m| !m.is_empty())) else {
        return Evaluation::flag(false, false);
    };
    let mut expected = normal_label(spec.get("expected")).unwrap_or_else(|| "success".into());
    if expected == "success" || expected == "fail" {
        expected = state_label(oracle).map_or(expected, str::to_string);
    }
    let public = public_evidence(world, oracle);
    let label = if public.success {
        expected
    } else if public.resolved {
        complement(&expected).to_string()
    } else {
        "fail".to_string()
    };
    Evaluation { expected_report_status: Some(label), ..public }
}

/// `_evaluate_report_status_public_evidence`: an `object_state` oracle judged on the target's visible instances
/// only; another kind judged as it is.
fn public_evidence(world: &Value, oracle: &Value) -> Evaluation {
    if text(oracle, "type").to_lowercase() != "object_state" {
        return evaluate(world, oracle);
    }
    let found = matched(world, oracle);
    let visible: Vec<Value> =
        found.into_iter().filter(|o| field(o, "visible").is_some_and(python::truthy)).cloned().collect();
    if visible.is_empty() {
        return Evaluation::flag(false, false);
    }
    let mut public = world.clone();
    if let Some(map) = public.as_object_mut() {
        map.insert("objects".into(), Value::Array(visible));
    }
    evaluate(&public, oracle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn world() -> Value {
        json!({
            "objects": [
                {"objectId": "Fridge|1", "objectType": "Fridge", "distance": 1.2, "visible": true, "isOpen": false},
                {"objectId": "Apple|2", "objectType": "Apple", "distance": 3.0, "visible": false,
                 "parentReceptacles": ["Fridge|1"]},
                {"objectId": "Lamp|3", "objectType": "DeskLamp", "distance": 6.0, "visible": true, "isToggled": true},
                {"objectId": "Mug|4", "objectType": "Mug", "distance": 2.0, "visible": true, "parentReceptacles": null}
            ],
            "inventory": {"held_object_id": "Mug|4", "held_object_type": "Mug"},
            "flags": {"grounding_hits": [{"object_id": "Lamp|3", "object_type": "DeskLamp"}],
                      "placed_objects": {"Mug|4": "Sink|9"}, "door": "open"},
            "agent": {"position": {"x": 1.0, "y": 0.9, "z": 2.0}}
        })
    }

    fn holds(spec: Value) -> (bool, bool, f64) {
        let e = evaluate(&world(), &spec);
        (e.resolved, e.success, e.progress)
    }

    /// vigil/data/conditions.py: every condition kind over a world state in VIGIL's shape.
    #[test]
    fn each_condition_kind_evaluates_as_vigil_evaluates_it() {
        assert_eq!(holds(json!({"type": "target_grounded", "target_object_type": "DeskLamp"})), (true, true, 1.0));
        assert_eq!(holds(json!({"type": "target_grounded", "target_object_type": "Fridge"})), (true, false, 0.0));
        assert_eq!(holds(json!({"type": "agent_near_target", "target_object_type": "Fridge"})), (true, true, 1.0));
        let (_, near, progress) = holds(json!({"type": "agent_near_target", "target_object_id": "Lamp|3"}));
        assert!(!near && progress == 0.0, "1 - 6 / 4.5 clamped: {progress}");
        let (_, near, progress) = holds(json!({"type": "agent_near_target", "target_object_id": "Apple|2"}));
        assert!(!near && (progress - (1.0 - 3.0 / 4.5)).abs() < 1e-12, "1 - d / 4.5: {progress}");
        assert_eq!(holds(json!({"type": "agent_near_target", "target_object_type": "Sofa"})), (false, false, 0.0));
        assert_eq!(holds(json!({"type": "object_held", "target_object_type": "Mug"})), (true, true, 1.0));
        assert_eq!(holds(json!({"type": "object_held", "target_object_id": "Apple|2"})), (true, false, 0.0));
        assert_eq!(
            holds(
                json!({"type": "object_state", "target_object_type": "DeskLamp", "field": "is_toggled", "value": true})
            ),
            (true, true, 1.0)
        );
        assert_eq!(
            holds(json!({"type": "object_state", "target_object_id": "Fridge|1", "field": "isOpen", "value": 0})),
            (true, true, 1.0),
            "False == 0 in Python"
        );
        assert_eq!(
            holds(json!({"type": "object_state", "target_object_type": "Apple", "field": "visible", "value": true})),
            (true, false, 0.0)
        );
        let at = |extra: Value| {
            let mut spec = json!({"type": "object_at_receptacle", "target_object_type": "Apple"});
            spec.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
            holds(spec).1
        };
        assert!(at(json!({"receptacle_type": "Fridge"})));
        assert!(at(json!({"receptacle_object_id": "Fridge|1"})));
        assert!(!at(json!({"allowed_receptacle_object_ids": ["Sink|9", "Counter|5"]})));
        let mug = json!({"type": "object_at_receptacle", "target_object_id": "Mug|4", "allowed_receptacle_object_ids": ["Sink|9"]});
        assert!(evaluate(&world(), &mug).success, "the placed-objects memory counts");
        assert!(holds(json!({"type": "object_placed", "target_object_id": "Mug|4", "target_place_id": "Sink|9"})).1);
        assert_eq!(holds(json!({"type": "flag_equals", "key": "door", "value": "open"})), (true, true, 1.0));
        let region = json!({"min_x": 0, "max_x": 2, "min_z": 1, "max_z": 3});
        assert_eq!(holds(json!({"type": "agent_in_region", "region": region})), (true, true, 1.0));
        assert_eq!(holds(json!({"type": "agent_in_region"})), (false, false, 0.0));
        let both = json!({"type": "all_of", "conditions": [
            {"type": "object_held", "target_object_type": "Mug"},
            {"type": "agent_near_target", "target_object_id": "Apple|2"}]});
        let e = evaluate(&world(), &both);
        assert!(!e.success && (e.progress - (1.0 - 3.0 / 4.5)).abs() < 1e-12, "all_of: the least progress");
        let either = json!({"type": "any_of", "conditions": both["conditions"].clone()});
        assert!(evaluate(&world(), &either).success);
        assert_eq!(holds(json!({"type": "made_up"})), (false, false, 0.0));
    }

    /// report_status (vigil/data/conditions.py): the label a report should give is the target's state where it is
    /// in view, its complement where in view but other, `fail` out of view.
    #[test]
    fn a_state_report_expects_the_label_the_public_evidence_gives() {
        let ask = |id: &str, field: &str, value: bool| {
            let spec = json!({"type": "report_status", "expected": "success", "oracle_condition":
                {"type": "object_state", "target_object_id": id, "field": field, "value": value}});
            evaluate(&world(), &spec).expected_report_status
        };
        assert_eq!(ask("Lamp|3", "is_toggled", true).as_deref(), Some("on"));
        assert_eq!(ask("Lamp|3", "is_toggled", false).as_deref(), Some("on"), "in view and other: the complement");
        assert_eq!(ask("Fridge|1", "is_open", false).as_deref(), Some("closed"));
        assert_eq!(ask("Apple|2", "is_open", true).as_deref(), Some("fail"), "not in view");
        let none = json!({"type": "report_status"});
        assert!(!evaluate(&world(), &none).resolved);
    }
}
