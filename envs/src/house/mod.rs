//! The built-in house world: 1 to 3 rooms joined by doorways, furniture and items from a catalogue of 25
//! categories, AI2-THOR-like rules (0.25 m moves, 30° turns, 1.5 m reach, one held object), an egocentric
//! renderer with an object-id buffer, a text description of the view, a scene generator, and two policies over
//! the [`crate::Env`] trait: the privileged oracle and a seeded random baseline.
//!
//! Everything is deterministic and pure Rust: no Python, GPU, X server or download.

pub mod catalogue;
pub mod describe;
pub mod generate;
pub mod geometry;
pub mod oracle;
pub mod physics;
pub mod pose;
pub mod random;
pub mod rearrange;
pub mod render;
pub mod scene;
pub mod skill_env;
pub mod skill_exec;
pub mod skill_oracle;
pub mod skills;
pub mod world;

pub use generate::generate_scene;
pub use oracle::OraclePolicy;
pub use pose::GridPose;
pub use random::{RandomPolicy, RandomSkills};
pub use render::RenderConfig;
pub use scene::{AgentStart, Facing, Room, Scene, SceneError, SceneObject, Support, Wall};
pub use skill_env::SkillEnv;
pub use world::{HouseConfig, HouseWorld};
