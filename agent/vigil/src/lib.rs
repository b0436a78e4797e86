//! praxis-vigil: VIGIL's rules, as VIGIL's own code states them (repository `xpeng-robotics/VIGIL`, commit
//! a68cc89), for the VIGIL benchmark's implementation of praxis's seams:
//! - its four skills with their arguments, enums, aliases and validation ([`actions`], `vigil/actions.py`);
//! - its reading of a model's reply ([`parser`], `vigil/agent/parser.py`);
//! - its pixel coordinates ([`coordinates`], `vigil/coordinates.py`);
//! - its success conditions over a world state in its shape ([`conditions`], `vigil/data/conditions.py`);
//! - each step's judgement and the episode's settlement ([`judge`], `vigil/eval/judge.py`);
//! - an episode's figures and primary Score from its settlement ([`score`], `vigil/eval/scoring.py`), and a
//!   run's aggregates by family, capability, template, target group and difficulty ([`aggregate`], the same file);
//! - a praxis world state in VIGIL's shape, with the episode's memory VIGIL keeps in its flags ([`world`]);
//! - the world's verdict after a step, from the episode's success condition made effective as VIGIL's judge makes
//!   it ([`verdict`]), and one episode judged step by step on a praxis world ([`referee`]);
//! - VIGIL's actions as praxis's actions and praxis's refusals in VIGIL's words ([`on_praxis`]);
//! - what the model is shown, in VIGIL's layout and praxis's words ([`prompt`]);
//! - VIGIL's trace files and the settlement its scorer derives from their steps ([`trace`], `vigil/eval/traces.py`,
//!   `vigil/eval/settlement.py`);
//! - the Python semantics those rules lean on ([`python`]: `float()`, `round()`, `==`, `str()`, truthiness).
//!
//! It holds no VIGIL text and no world of its own: inputs are JSON values, numbers and praxis's world state, outputs
//! are typed. Each rule names the
//! file it comes from; where praxis cannot do what VIGIL's Python does, the item says so.

pub mod actions;
pub mod aggregate;
pub mod conditions;
pub mod coordinates;
pub mod judge;
pub mod on_praxis;
pub mod parser;
pub mod prompt;
pub mod python;
pub mod referee;
pub mod score;
pub mod trace;
pub mod verdict;
pub mod world;

pub use actions::{Intent, LookDirection, NavigateMode, ProtocolFailure, ReportStatus, VigilAction, validate};
pub use judge::{EnvOutcome, Judge, StepJudgement, Verdict, report_outcome};
pub use parser::{
    ParseError, ParsedReply, canonical_payload_text, extract_payload, looks_like_observation_echo, parse_reply,
};
pub use referee::{Referee, SeenStep};
pub use score::{EpisodeFigures, Settlement, figures};
