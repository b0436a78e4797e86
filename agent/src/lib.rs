//! praxis-agent: who acts in an episode, the loop that runs it, the runner and run directory around it, and the
//! scoring of what happened.
//!
//! - [`actor`]: the seam for "who chooses the next action": a model ([`actor::ModelActor`]: [`prompt`],
//!   [`client`], [`parse`]) or a model-free policy ([`actor::PolicyActor`]: oracle, random).
//! - [`episode_loop`]: one episode, observe → decide → act, the same for both kinds of actor and every action
//!   interface; [`interface`] is the seam that says how an agent acts (function calls, numbered skills): what a
//!   turn asks, how a reply becomes actions, what counts as a step and what ends the episode; [`turn`] holds what
//!   one turn passes between the loop and an actor.
//! - [`runner`] and [`run_dir`]: many episodes in flight, each finished one written at once (manifest, results,
//!   traces, usage), resume and retry; [`results`] is the row of `results.jsonl` and its one reader.
//! - [`score`]: W, B, report accuracy and SPL-B per episode, aggregation with Wilson intervals, the tables, and
//!   the paired comparison of two runs ([`score::compare`]); the summary files and chart are praxis-report's.
//! - [`eb_protocol`]: EmbodiedBench's own planner protocol (its prompt, message layout, decoding and reading), an
//!   alternative to praxis's own for the skill interface.
//! - [`fingerprint`]: what decides whether two runs compare, from their manifests.
//! - [`replay`]: rescoring and re-simulation from recordings alone.
//!
//! It is not a simulator (praxis-envs), does not own the pack or recording formats (praxis-episodes), encodes no
//! images (praxis-frames) and serves no HTTP (praxis-fake-server).

pub mod actor;
pub mod client;
pub mod eb_protocol;
pub mod env_pool;
pub mod env_threads;
pub mod episode_loop;
pub mod fingerprint;
pub mod interface;
pub mod message;
pub mod model_settings;
pub mod parse;
pub mod prompt;
pub mod replay;
pub mod results;
pub mod run_dir;
pub mod runner;
pub mod score;
pub mod shards;
pub mod skill_prompt;
pub mod turn;
pub mod vigil_protocol;

pub use message::AssistantMessage;
pub use parse::{CallSource, ParsedReply, ReplyError, ReplyErrorKind, parse_reply};

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod test_fakes;
