//! praxis-house, the built-in house world: 1 to 3 rooms joined by doorways, furniture and items from a catalogue of 25
//! categories, AI2-THOR-like rules (0.25 m moves, 30° turns, 1.5 m reach, one held object), an egocentric
//! renderer with an object-id buffer, a text description of the view, a scene generator, and two policies over
//! the [`praxis_envs::Env`] trait: the privileged oracle and a seeded random baseline.
//!
//! It also holds what every backend built from house scenes shares (MuJoCo's too): the scenes packs carry
//! ([`Scene`]), the skill interface's lists and their execution as low-level actions ([`SkillEnv`]), the oracles
//! that plan over a scene, and the worked examples of the skill prompt ([`skill_examples`]). It implements the
//! contract of praxis-envs and depends on nothing else of praxis.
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
pub mod skill;
pub mod skill_env;
pub mod skill_examples;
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

/// The built-in house world's env factory (backend name `house`).
pub fn env_factory(config: HouseConfig) -> praxis_envs::EnvFactory {
    praxis_envs::EnvFactory::new("house", move || Ok(Box::new(HouseWorld::new(config))))
}
