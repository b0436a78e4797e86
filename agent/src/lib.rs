//! praxis-agent: the agent side of praxis.
//!
//! It turns model replies into actions ([`parse`]), scores episodes and aggregates them ([`score`]), and (with the
//! model client, prompts, loop and runner) drives an [`praxis_envs::Env`] in closed loop. It is not a simulator
//! (praxis-envs) and does not own the pack or recording formats (praxis-episodes).

pub mod client;
pub mod compare;
pub mod episode_loop;
pub mod fake_server;
pub mod frame_encode;
pub mod message;
pub mod overlay;
pub mod parse;
pub mod policy_run;
pub mod prompt;
pub mod replay;
pub mod results;
pub mod run_dir;
pub mod runner;
pub mod score;

pub use message::AssistantMessage;
pub use parse::{CallSource, ParsedReply, ReplyError, ReplyErrorKind, parse_reply};
