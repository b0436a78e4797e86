//! Goal predicates: a small JSON-serialisable language evaluated against a [`WorldState`].
//!
//! Packs, worlds, oracles and the scorer all speak it. Its JSON form is externally tagged:
//! `{"all": [{"is_on": "lamp_1"}, {"inside": {"object": "apple_1", "receptacle": "bowl_1"}}]}`.

use std::collections::BTreeSet;
use std::fmt;

use serde::{Deserialize, Serialize};

use crate::world_state::WorldState;

/// A condition on the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Predicate {
    /// Every part holds (true when empty).
    All(Vec<Predicate>),
    /// Some part holds (false when empty).
    Any(Vec<Predicate>),
    /// The part does not hold.
    Not(Box<Predicate>),
    /// The object is switched on.
    IsOn(String),
    /// The object is open.
    IsOpen(String),
    /// The agent holds the object.
    Holding(String),
    /// The object is inside the receptacle.
    Inside {
        /// The contained object.
        object: String,
        /// The container.
        receptacle: String,
    },
    /// The object rests on the surface.
    On {
        /// The supported object.
        object: String,
        /// The support.
        surface: String,
    },
    /// The agent is within `metres` (horizontal) of the object.
    Near {
        /// The object.
        object: String,
        /// Distance bound, metres.
        metres: f64,
    },
    /// The object is visible in the current frame.
    InView(String),
    /// The object was visible at some step so far.
    Seen(String),
    /// The object has been heated (see [`crate::ObjectState::heated`]).
    IsHeated(String),
    /// The object has been cooled (see [`crate::ObjectState::cooled`]).
    IsCooled(String),
    /// The object has been sliced (see [`crate::ObjectState::sliced`]).
    IsSliced(String),
    /// The object has been cleaned (see [`crate::ObjectState::cleaned`]).
    IsClean(String),
    /// The backend says its own task is done ([`crate::WorldState::task`]): the goal of an episode whose world
    /// judges itself, such as an EmbodiedBench episode. JSON: `"task_success"`.
    TaskSuccess,
}

/// Why a predicate cannot be evaluated.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PredicateError {
    /// The predicate names an object the world does not have.
    #[error("goal names unknown object {0:?}: the world has no object with that id")]
    UnknownObject(String),
    /// A `task_success` goal on a backend that reports no verdict of its own.
    #[error(
        "the goal is \"task_success\" but the backend reports no task status: such goals need a backend that judges \
         its own task (the env py:praxis_sims.embodiedbench:EBAlfred or :EBHabitat)"
    )]
    NoTaskStatus,
}

impl Predicate {
    /// Evaluates against a world state.
    pub fn eval(&self, world: &WorldState) -> Result<bool, PredicateError> {
        let object = |id: &str| world.objects.get(id).ok_or_else(|| PredicateError::UnknownObject(id.to_string()));
        Ok(match self {
            Predicate::All(parts) => {
                for p in parts {
                    if !p.eval(world)? {
                        return Ok(false);
                    }
                }
                true
            }
            Predicate::Any(parts) => {
                for p in parts {
                    if p.eval(world)? {
                        return Ok(true);
                    }
                }
                false
            }
            Predicate::Not(p) => !p.eval(world)?,
            Predicate::IsOn(id) => object(id)?.is_on == Some(true),
            Predicate::IsHeated(id) => object(id)?.heated,
            Predicate::IsCooled(id) => object(id)?.cooled,
            Predicate::IsSliced(id) => object(id)?.sliced,
            Predicate::IsClean(id) => object(id)?.cleaned,
            Predicate::IsOpen(id) => object(id)?.is_open == Some(true),
            Predicate::Holding(id) => {
                object(id)?;
                world.held.as_deref() == Some(id.as_str())
            }
            Predicate::Inside { object: o, receptacle } => {
                object(receptacle)?;
                object(o)?.inside.as_deref() == Some(receptacle.as_str())
            }
            Predicate::On { object: o, surface } => {
                object(surface)?;
                object(o)?.on.as_deref() == Some(surface.as_str())
            }
            Predicate::Near { object: o, metres } => object(o)?.distance_m <= *metres,
            Predicate::InView(id) => object(id)?.in_view,
            Predicate::Seen(id) => {
                let o = object(id)?;
                o.in_view || world.seen.contains(id)
            }
            Predicate::TaskSuccess => world.task.ok_or(PredicateError::NoTaskStatus)?.success,
        })
    }

    /// The goal's parts as progress counts them: the parts of a top-level non-empty `all`, else the goal itself.
    pub fn conjuncts(&self) -> Vec<&Predicate> {
        match self {
            Predicate::All(parts) if !parts.is_empty() => parts.iter().collect(),
            other => vec![other],
        }
    }

    /// The first part whose world `world` does not satisfy yet (a part that cannot be evaluated counts as met, so
    /// a planner skips it), if any.
    pub fn first_unmet(&self, world: &WorldState) -> Option<&Predicate> {
        self.conjuncts().into_iter().find(|p| !p.eval(world).unwrap_or(true))
    }

    /// Every object id the predicate names, sorted.
    pub fn objects(&self) -> BTreeSet<String> {
        let mut out = BTreeSet::new();
        self.collect_objects(&mut out);
        out
    }

    fn collect_objects(&self, out: &mut BTreeSet<String>) {
        match self {
            Predicate::All(parts) | Predicate::Any(parts) => parts.iter().for_each(|p| p.collect_objects(out)),
            Predicate::Not(p) => p.collect_objects(out),
            Predicate::IsOn(id)
            | Predicate::IsHeated(id)
            | Predicate::IsCooled(id)
            | Predicate::IsSliced(id)
            | Predicate::IsClean(id)
            | Predicate::IsOpen(id)
            | Predicate::Holding(id)
            | Predicate::InView(id)
            | Predicate::Seen(id) => {
                out.insert(id.clone());
            }
            Predicate::Inside { object, receptacle: other } | Predicate::On { object, surface: other } => {
                out.insert(object.clone());
                out.insert(other.clone());
            }
            Predicate::Near { object, .. } => {
                out.insert(object.clone());
            }
            Predicate::TaskSuccess => {}
        }
    }

    /// The atomic predicates (everything but all/any/not), in order of appearance: what a recording plots.
    pub fn atoms(&self) -> Vec<&Predicate> {
        let mut out = Vec::new();
        self.collect_atoms(&mut out);
        out
    }

    fn collect_atoms<'a>(&'a self, out: &mut Vec<&'a Predicate>) {
        match self {
            Predicate::All(parts) | Predicate::Any(parts) => parts.iter().for_each(|p| p.collect_atoms(out)),
            Predicate::Not(p) => p.collect_atoms(out),
            atom => out.push(atom),
        }
    }
}

impl fmt::Display for Predicate {
    /// A compact text form: `all(is_on(lamp_1), near(mug_1, 1))`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list = |f: &mut fmt::Formatter<'_>, name: &str, parts: &[Predicate]| {
            write!(f, "{name}(")?;
            for (i, p) in parts.iter().enumerate() {
                if i > 0 {
                    write!(f, ", ")?;
                }
                write!(f, "{p}")?;
            }
            write!(f, ")")
        };
        match self {
            Predicate::All(parts) => list(f, "all", parts),
            Predicate::Any(parts) => list(f, "any", parts),
            Predicate::Not(p) => write!(f, "not({p})"),
            Predicate::IsOn(id) => write!(f, "is_on({id})"),
            Predicate::IsHeated(id) => write!(f, "is_heated({id})"),
            Predicate::IsCooled(id) => write!(f, "is_cooled({id})"),
            Predicate::IsSliced(id) => write!(f, "is_sliced({id})"),
            Predicate::IsClean(id) => write!(f, "is_clean({id})"),
            Predicate::IsOpen(id) => write!(f, "is_open({id})"),
            Predicate::Holding(id) => write!(f, "holding({id})"),
            Predicate::Inside { object, receptacle } => write!(f, "inside({object}, {receptacle})"),
            Predicate::On { object, surface } => write!(f, "on({object}, {surface})"),
            Predicate::Near { object, metres } => write!(f, "near({object}, {metres})"),
            Predicate::InView(id) => write!(f, "in_view({id})"),
            Predicate::Seen(id) => write!(f, "seen({id})"),
            Predicate::TaskSuccess => write!(f, "task_success"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world_state::ObjectState;

    fn obj(category: &str) -> ObjectState {
        ObjectState { distance_m: 3.0, ..ObjectState::new(category) }
    }

    fn world() -> WorldState {
        let mut w = WorldState::default();
        let mut lamp = obj("lamp");
        lamp.is_on = Some(true);
        lamp.in_view = true;
        w.objects.insert("lamp_1".into(), lamp);
        let mut apple = obj("apple");
        apple.inside = Some("bowl_1".into());
        apple.heated = true;
        apple.distance_m = 0.8;
        w.objects.insert("apple_1".into(), apple);
        w.objects.insert("bowl_1".into(), obj("bowl"));
        let mut fridge = obj("fridge");
        fridge.is_open = Some(false);
        w.objects.insert("fridge_1".into(), fridge);
        w.seen.insert("fridge_1".into());
        w.held = Some("mug_1".into());
        w.objects.insert("mug_1".into(), obj("mug"));
        w
    }

    #[test]
    fn atoms_evaluate() {
        let w = world();
        let t = |json: &str| serde_json::from_str::<Predicate>(json).unwrap().eval(&w).unwrap();
        assert!(t(r#"{"is_on": "lamp_1"}"#));
        assert!(t(r#"{"is_heated": "apple_1"}"#) && !t(r#"{"is_cooled": "apple_1"}"#));
        assert!(!t(r#"{"is_open": "fridge_1"}"#));
        assert!(t(r#"{"not": {"is_open": "fridge_1"}}"#));
        assert!(t(r#"{"holding": "mug_1"}"#));
        assert!(t(r#"{"inside": {"object": "apple_1", "receptacle": "bowl_1"}}"#));
        assert!(!t(r#"{"on": {"object": "apple_1", "surface": "bowl_1"}}"#));
        assert!(t(r#"{"near": {"object": "apple_1", "metres": 1.0}}"#));
        assert!(!t(r#"{"near": {"object": "lamp_1", "metres": 1.0}}"#));
        assert!(t(r#"{"in_view": "lamp_1"}"#));
        assert!(t(r#"{"seen": "fridge_1"}"#));
        assert!(t(r#"{"seen": "lamp_1"}"#), "in view now counts as seen");
        assert!(!t(r#"{"seen": "apple_1"}"#));
        assert!(t(r#"{"all": [{"is_on": "lamp_1"}, {"holding": "mug_1"}]}"#));
        assert!(!t(r#"{"all": [{"is_on": "lamp_1"}, {"is_open": "fridge_1"}]}"#));
        assert!(t(r#"{"any": [{"is_open": "fridge_1"}, {"holding": "mug_1"}]}"#));
        assert!(t(r#"{"all": []}"#));
        assert!(!t(r#"{"any": []}"#));
    }

    #[test]
    fn unknown_object_is_an_error() {
        let p: Predicate = serde_json::from_str(r#"{"all": [{"is_on": "lamp_1"}, {"is_on": "tv_9"}]}"#).unwrap();
        assert_eq!(p.eval(&world()), Err(PredicateError::UnknownObject("tv_9".into())));
    }

    #[test]
    fn objects_atoms_and_text() {
        let p: Predicate = serde_json::from_str(
            r#"{"all": [{"inside": {"object": "apple_1", "receptacle": "bowl_1"}}, {"not": {"is_on": "lamp_1"}}]}"#,
        )
        .unwrap();
        assert_eq!(p.objects().into_iter().collect::<Vec<_>>(), vec!["apple_1", "bowl_1", "lamp_1"]);
        assert_eq!(p.atoms().len(), 2);
        assert_eq!(p.to_string(), "all(inside(apple_1, bowl_1), not(is_on(lamp_1)))");
        let back: Predicate = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn unknown_fields_are_rejected() {
        assert!(serde_json::from_str::<Predicate>(r#"{"is_lit": "lamp_1"}"#).is_err());
    }
}
