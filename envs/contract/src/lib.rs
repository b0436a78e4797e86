//! praxis-envs: the environment contract of praxis, apart from any world.
//!
//! This crate holds what a simulator must offer ([`Env`]), what an agent may do ([`Action`], the action language
//! with its canonical text form and synonym table), what it perceives ([`Observation`]), the hidden facts a world
//! reports ([`WorldState`]), the goal predicate language evaluated against them ([`Predicate`]), and
//! [`check_env`], the conformance suite every backend passes, and [`Policy`], the seam of model-free policies.
//!
//! It holds no world: the built-in house world is praxis-house, Python-backed worlds are praxis-python (the only
//! crate that links Python). It is not a model client, a loop or a scorer (those are praxis-agent), and it knows
//! nothing of packs or recordings (praxis-episodes).

pub mod action;
pub mod conformance;
pub mod env;
pub mod expected;
pub mod observation;
pub mod policy;
pub mod predicate;
pub mod rollout;
pub mod variant_name;
pub mod world_state;

pub use action::{Action, ActionError, ActionLimits, Direction, ReportStatus, Verb};
pub use conformance::{ConformanceError, ConformanceReport, check_env};
pub use env::{Env, EnvError, EnvFactory, Step, Task};
pub use expected::ExpectedReport;
pub use observation::{Frame, Observation};
pub use policy::Policy;
pub use predicate::{Predicate, PredicateError};
pub use rollout::{Rollout, RolloutStep, rollout};
pub use variant_name::{from_variant_name, variant_name};
pub use world_state::{AgentPose, ObjectState, TaskStatus, WorldState};
