//! Every run setting, declared once: one entry of the table below gives a setting its config key, its type, its
//! default, its doc line (the field's doc and the flag's help), its home (a run setting, or its field in
//! [`ModelSettings`]) and its flag (and `--no-` flag). The model settings' entries are praxis-agent's
//! ([`praxis_agent::model_setting_entries`], which also makes `ModelSettings` and its defaults from them, so a
//! library user who builds a model actor without the CLI gets the defaults a run does); the run settings' are here.
//! From the one table come [`RunConfig`] (the resolved settings, the `--config` file's keys), its `Default`,
//! [`RunFlags`] (the flags of `praxis run` and `praxis serve`, as the JSON object of those given), the help text's
//! defaults (read from `RunConfig::default()`, so they cannot drift) and [`RunConfig::model_settings`]. Resolution
//! (file over defaults, flags over the file, presets) is `config.rs`'s.

use std::path::PathBuf;

use clap::builder::ValueParser;
use clap::{Arg, ArgAction, ArgMatches, Command};
use praxis_agent::actor::{ModelSettings, PolicyKind};
use praxis_agent::client::{ClientConfig, ServerProfile};
use praxis_agent::runner::STOP_AFTER_ERRORED;
use praxis_episodes::record::RecordMode;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::setting_values::{EnvWorkers, Labels, ProtocolName};

/// One flag of the table, made into clap arguments at run time (the help's default read from the defaults).
pub struct Flag {
    /// The clap id and the long name with `_` for `-`.
    id: &'static str,
    /// Where its value goes in the config, as a JSON pointer.
    pointer: &'static str,
    /// The doc line.
    help: String,
    kind: FlagKind,
}

/// A flag's form.
enum FlagKind {
    /// `--name VALUE`.
    Value { parser: ValueParser, value_name: Option<&'static str>, alias: Option<&'static str>, read: Reader },
    /// `--name` sets true, `--no-name` false (the last given wins).
    Switch { no_help: &'static str },
    /// `--name` sets true; not given leaves the file's value.
    Set,
    /// `--name` puts this value at the pointer (a shorthand), and may not go with `conflicts`.
    Shorthand { value: fn() -> Value, conflicts: &'static str },
}

/// Reads a value flag's parsed value as JSON.
type Reader = fn(&ArgMatches, &str) -> serde_json::Result<Option<Value>>;

fn read<T: Serialize + Clone + Send + Sync + 'static>(m: &ArgMatches, id: &str) -> serde_json::Result<Option<Value>> {
    m.get_one::<T>(id).map(serde_json::to_value).transpose()
}

/// A doc comment's lines as one help line, without its final full stop (as clap's derive shows a doc comment).
fn doc(lines: &[&str]) -> String {
    let text = lines.iter().map(|l| l.trim()).collect::<Vec<_>>().join(" ");
    text.strip_suffix('.').map(str::to_string).unwrap_or(text)
}

/// The clap arguments of one table entry's flag, if it has one (`$kind` as the table writes it).
macro_rules! flag_of {
    (file, $($rest:tt)*) => { None };
    (value, $id:expr, $ptr:expr, $help:expr, $ty:ty) => { flag_of!(@value $id, $ptr, $help, $ty, None, None) };
    (value($name:literal), $id:expr, $ptr:expr, $help:expr, $ty:ty) => {
        flag_of!(@value $id, $ptr, $help, $ty, Some($name), None)
    };
    (optional($inner:ty), $id:expr, $ptr:expr, $help:expr, $ty:ty) => {
        flag_of!(@value $id, $ptr, $help, $inner, None, None)
    };
    (optional($inner:ty, $name:literal), $id:expr, $ptr:expr, $help:expr, $ty:ty) => {
        flag_of!(@value $id, $ptr, $help, $inner, Some($name), None)
    };
    (optional($inner:ty, alias $alias:literal), $id:expr, $ptr:expr, $help:expr, $ty:ty) => {
        flag_of!(@value $id, $ptr, $help, $inner, None, Some($alias))
    };
    (switch($no:literal), $id:expr, $ptr:expr, $help:expr, $ty:ty) => {
        Some(Flag { id: $id, pointer: $ptr, help: $help, kind: FlagKind::Switch { no_help: $no } })
    };
    (set, $id:expr, $ptr:expr, $help:expr, $ty:ty) => {
        Some(Flag { id: $id, pointer: $ptr, help: $help, kind: FlagKind::Set })
    };
    (shorthand($value:expr, conflicts $with:literal), $id:expr, $ptr:expr, $help:expr, $ty:ty) => {
        Some(Flag {
            id: $id,
            pointer: $ptr,
            help: $help,
            kind: FlagKind::Shorthand { value: || serde_json::json!($value), conflicts: $with },
        })
    };
    (@value $id:expr, $ptr:expr, $help:expr, $ty:ty, $name:expr, $alias:expr) => {
        Some(Flag {
            id: $id,
            pointer: $ptr,
            help: $help,
            kind: FlagKind::Value {
                parser: clap::value_parser!($ty).into(),
                value_name: $name,
                alias: $alias,
                read: read::<$ty>,
            },
        })
    };
}

/// Puts an entry's value in its home in the model settings (`own`, `prompt`), or nowhere (`run`).
macro_rules! to_model {
    (run, $m:ident, $key:ident, $value:expr) => {};
    (own, $m:ident, $key:ident, $value:expr) => {
        $m.$key = $value.clone()
    };
    (prompt, $m:ident, $key:ident, $value:expr) => {
        $m.prompt.$key = $value.clone()
    };
}

/// The table's grammar: first the flags that are not keys of their own (the decoding table's, shorthands), each
/// with the JSON pointer it writes; then the entries, each its doc lines, `KEY: TYPE = DEFAULT`, its home (`run`: a
/// run setting; `own` and `prompt`: a model setting, from praxis-agent's [`praxis_agent::model_setting_entries`],
/// which adds its entries after the CLI's) and its flag's form: `value`, `value("NAME")`, `optional(INNER)` (an
/// `Option` given as its inner type), `switch("help of --no-KEY")`, `set` (`--KEY` only) or `file` (a config key
/// without a flag).
macro_rules! run_settings {
    (
        defaults { $(let $bind:ident = $init:expr;)* }
        flags {
            $(
                $(#[doc = $fdoc:literal])+
                $fid:ident at $fptr:literal, $fkind:ident $(($($fkarg:tt)*))? : $fty:ty;
            )*
        }
        $(
            $(#[doc = $doc:literal])+
            $key:ident : $ty:ty = $default:expr, $home:ident $(($($harg:tt)*))?, $kind:ident $(($($karg:tt)*))?;
        )*
    ) => {
        /// Every setting of a run. In a `--config` file every field is optional; flags of the same name override it.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct RunConfig {
            $( $(#[doc = $doc])+ pub $key: $ty, )*
        }

        impl Default for RunConfig {
            fn default() -> Self {
                $(let $bind = $init;)*
                Self { $( $key: $default, )* }
            }
        }

        impl RunConfig {
            /// The model actor's settings: each model entry's value in its home (EmbodiedBench's planner is made
            /// by `praxis run`, which reads it from the user's install).
            pub fn model_settings(&self) -> ModelSettings {
                let mut model = ModelSettings::default();
                $( to_model!($home, model, $key, self.$key); )*
                model
            }
        }

        /// Every flag of the table: the entries' in their order, then the flag-only ones.
        fn flags() -> Vec<Flag> {
            let mut out = Vec::new();
            $(
                let flag: Option<Flag> = flag_of!(
                    $kind $(($($karg)*))?,
                    stringify!($key),
                    concat!("/", stringify!($key)),
                    doc(&[$($doc),+]),
                    $ty
                );
                out.extend(flag);
            )*
            $(
                let flag: Option<Flag> = flag_of!(
                    $fkind $(($($fkarg)*))?,
                    stringify!($fid),
                    $fptr,
                    doc(&[$($fdoc),+]),
                    $fty
                );
                out.extend(flag);
            )*
            out
        }
    };
}

/// Episodes in flight for a model when `concurrency` is not set: enough to hide a server's latency.
pub const MODEL_CONCURRENCY: usize = 16;

praxis_agent::model_setting_entries!(run_settings! {
    defaults {
        let client = ClientConfig::new("", "", ServerProfile::Vllm);
    }
    flags {
        /// Execute every call of a reply in order (multi-action plans).
        plan at "/plan_mode", switch("Execute only the first call of a reply."): bool;
        /// Shorthand for --record mcap+rerun: a Rerun .rrd beside each MCAP, written while running.
        rerun at "/record", shorthand(RecordMode::McapRerun, conflicts "record"): bool;
        /// Sampling temperature.
        temperature at "/sampling/temperature", value: f64;
        /// Nucleus sampling.
        top_p at "/sampling/top_p", value: f64;
        /// Top-k.
        top_k at "/sampling/top_k", value: u32;
        /// Completion token cap.
        max_tokens at "/sampling/max_tokens", value: u32;
        /// Thinking on: chat_template_kwargs.enable_thinking = true.
        thinking at "/sampling/enable_thinking", switch("Thinking off: chat_template_kwargs.enable_thinking = false."): bool;
    }

    /// A built-in policy acts instead of a model.
    policy: Option<PolicyKind> = None, run, optional(PolicyKind);
    /// The model server's base URL, including /v1 (as OpenAI clients take it).
    model_url: Option<String> = None, run, optional(String);
    /// The served model name.
    model: Option<String> = None, run, optional(String);
    /// The server's dialect.
    profile: ServerProfile = client.profile, run, value;
    /// The environment variable holding the API key (unset: PRAXIS_API_KEY, then OPENAI_API_KEY). The key itself
    /// is never written anywhere.
    api_key_env: Option<String> = None, run, file;
    /// The backend: house (built in), mujoco, or py:package.module:Class (the last two need the
    /// `python` feature).
    env: String = "house".into(), run, value;
    /// Keyword arguments for a Python backend's constructor, a JSON object (`'{"resolution": 500}'`); they go
    /// over the ones praxis gives it.
    env_args: Option<String> = None, run, optional(String, "JSON");
    /// Category text on the frames, on the backends that draw it (house, mujoco): off, objects are told apart by
    /// sight alone, as in AI2-THOR's frames; the world and its text description are the same.
    labels: Labels = Labels::On, run, value;
    /// Only these families (comma-separated codes, of any suite: PG, ..., CR, BASE, ..., LONG), or all.
    families: Option<String> = None, run, optional(String);
    /// The run directory (default: runs/PACK-ACTOR-UNIXTIME).
    out: Option<PathBuf> = None, run, optional(PathBuf);
    /// Episodes in flight at once (default 16 with a model, the number of cores with a policy, which only
    /// computes).
    concurrency: Option<usize> = None, run, optional(usize, alias "workers");
    /// Threads that run the built-in world's steps, first come first served (default: the number of cores).
    /// Python backends (mujoco, py:) run each env on a thread of its own instead.
    env_threads: Option<usize> = None, run, optional(usize);
    /// The most simulator envs alive at once (default: one per episode in flight). With a slow or GPU-bound
    /// Python backend, episodes beyond it wait for a free env instead of starting more simulator processes.
    env_pool: Option<usize> = None, run, optional(usize);
    /// Worker processes Python backends run in, each a `praxis env-worker` with its envs: a native crash costs
    /// the episodes in that worker, not the run, and each worker has its own interpreter (auto: one per env in
    /// flight, up to the cores; 0: in praxis's own process). The manifest records the number resolved.
    env_workers: EnvWorkers = EnvWorkers::Auto, run, value("N|auto");
    /// The Python whose packages a Python backend imports (a conda env's or venv's bin/python, of the Python
    /// version this praxis embeds); default the project's .venv.
    env_python: Option<PathBuf> = None, run, optional(PathBuf, "PATH");
    /// Each env worker's memory limit, MiB (its address space): a backend that allocates past it fails its
    /// episode with MemoryError instead of waking the system's OOM killer.
    env_worker_memory_mb: Option<u64> = None, run, optional(u64, "MIB");
    /// How long one step of an env in a worker may take, seconds: past it praxis kills that worker's process
    /// group (the simulator's too), the episode ends errored naming the timeout (rerun with --retry-errored), and
    /// the run goes on. Needs env workers.
    env_step_timeout_secs: Option<f64> = None, run, optional(f64, "SECS");
    /// The program env workers run as (default: this praxis), e.g. a praxis built against another Python for a
    /// backend that needs it (PYO3_PYTHON=/path/to/python cargo build --features python).
    env_worker_exe: Option<PathBuf> = None, run, optional(PathBuf, "PATH");
    /// What to record per episode (files in OUT/episodes/).
    record: RecordMode = RecordMode::default(), run, value;
    /// Keep recorded frames smaller than the model's: SCALE:QUALITY, e.g. 2:70 (half size, JPEG 70). The hash
    /// recorded is still of the frame the model saw.
    log_frames: Option<String> = None, run, optional(String);
    /// Stop the run after this many episodes in a row end errored, as when the server goes down (0: never). What
    /// finished is kept; --retry-errored continues.
    stop_after_errored: u32 = STOP_AFTER_ERRORED, run, value;
    /// When such a stop comes with a server that does not answer, wait for it (up to this many seconds in all),
    /// then re-run the errored episodes and go on (0: stop at once). For unattended runs whose server restarts.
    wait_for_server_secs: u64 = 0, run, value("SECS");
    /// Stop the run once its model calls have used this many tokens in all (prompt and completion, as the server
    /// counts them, across resumes), as an outage stops it: what finished is kept, and --resume with a higher cap
    /// continues. A spend guard for paid APIs and runaway replies.
    max_total_tokens: Option<u64> = None, run, optional(u64, "TOKENS");
    /// Per-request timeout, seconds.
    timeout_secs: f64 = client.timeout_secs, run, value;
    /// Retries for transient server failures.
    max_retries: u32 = client.max_retries, run, value;
    /// The largest model reply read, bytes; a longer reply is abandoned as it arrives and its episode ends
    /// errored.
    max_reply_bytes: u64 = client.max_reply_bytes, run, value;
    /// A named protocol of the pack's interface with its settings pinned, recorded in the fingerprint (VIGIL's
    /// interface has `vigil`, its release profile, and `vigil-paper`, its paper profile). A flag or config key that
    /// would change a pinned setting is refused.
    preset: Option<String> = None, run, optional(String, "NAME");
    /// Whose prompt and reply reading a skill run uses: praxis's own, or `embodiedbench`: the installed
    /// EmbodiedBench's planner (its prompt, examples, message layout, JSON schema, temperature 0 and 2,048 tokens,
    /// its strict reading), read from its package at run time.
    protocol: ProtocolName = ProtocolName::Praxis, run, value;
    /// EmbodiedBench's planner options as JSON: n_shots (10), env_feedback (true), language_only (false),
    /// chat_history (false), multistep (0), client (gpt, qwen2-vl-7b, qwen2-vl-72b, llama-3.2-90b, internvl,
    /// local; by default picked from --model as EmbodiedBench picks it).
    protocol_args: Option<String> = None, run, optional(String, "JSON");
});
/// The flags of `praxis run` (and `praxis serve`) that are run settings, as the JSON object of those given,
/// shaped like the run config (`{"sampling": {"temperature": 0.2}}`); a flag not given is not in it.
#[derive(Debug, Clone, Default)]
pub struct RunFlags(pub Value);

impl RunFlags {
    /// The flags given, as a JSON object shaped like the run config.
    pub fn overrides(&self) -> Value {
        self.0.clone()
    }
}

/// The default at `pointer` as the help says it, if there is one to say.
fn default_text(defaults: &Value, pointer: &str) -> Option<String> {
    match defaults.pointer(pointer)? {
        Value::Null => None,
        Value::String(s) => Some(s.clone()),
        Value::Number(n) if n.as_f64().is_some_and(|f| f.fract() == 0.0 && !n.is_i64() && !n.is_u64()) => {
            n.to_string().strip_suffix(".0").map(str::to_string)
        }
        v => Some(v.to_string()),
    }
}

fn no_id(id: &str) -> String {
    format!("no_{id}")
}

fn long(id: &str) -> String {
    id.replace('_', "-")
}

impl clap::Args for RunFlags {
    fn augment_args(mut cmd: Command) -> Command {
        let defaults = serde_json::to_value(RunConfig::default()).unwrap_or(Value::Null);
        for flag in flags() {
            let given = default_text(&defaults, flag.pointer);
            let arg = Arg::new(flag.id).long(long(flag.id));
            cmd = match flag.kind {
                FlagKind::Value { parser, value_name, alias, .. } => {
                    let help = match given {
                        Some(d) => format!("{} (default {d})", flag.help),
                        None => flag.help,
                    };
                    let mut arg = arg.help(help).value_parser(parser).action(ArgAction::Set);
                    arg = arg.value_name(value_name.map_or_else(|| flag.id.to_uppercase(), str::to_string));
                    if let Some(alias) = alias {
                        arg = arg.visible_alias(alias);
                    }
                    cmd.arg(arg)
                }
                FlagKind::Switch { no_help } => {
                    let on = given.as_deref() == Some("true");
                    let mark = |text: String, is_default: bool| {
                        if is_default { format!("{text} (the default)") } else { text }
                    };
                    let no = no_id(flag.id);
                    cmd.arg(arg.help(mark(flag.help, on)).action(ArgAction::SetTrue).overrides_with(no.clone())).arg(
                        Arg::new(no.clone())
                            .long(long(&no))
                            .help(mark(doc(&[no_help]), !on))
                            .action(ArgAction::SetTrue)
                            .overrides_with(flag.id),
                    )
                }
                FlagKind::Set => cmd.arg(arg.help(flag.help).action(ArgAction::SetTrue)),
                FlagKind::Shorthand { conflicts, .. } => {
                    cmd.arg(arg.help(flag.help).action(ArgAction::SetTrue).conflicts_with(conflicts))
                }
            };
        }
        cmd
    }

    fn augment_args_for_update(cmd: Command) -> Command {
        Self::augment_args(cmd)
    }
}

impl clap::FromArgMatches for RunFlags {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        let mut out = Value::Object(Default::default());
        for flag in flags() {
            let value = match &flag.kind {
                FlagKind::Value { read, .. } => read(m, flag.id).map_err(|e| {
                    clap::Error::raw(clap::error::ErrorKind::ValueValidation, format!("--{}: {e}", long(flag.id)))
                })?,
                FlagKind::Switch { .. } if m.get_flag(flag.id) => Some(Value::Bool(true)),
                FlagKind::Switch { .. } if m.get_flag(&no_id(flag.id)) => Some(Value::Bool(false)),
                FlagKind::Switch { .. } => None,
                FlagKind::Set => m.get_flag(flag.id).then_some(Value::Bool(true)),
                FlagKind::Shorthand { value, .. } => m.get_flag(flag.id).then(value),
            };
            if let Some(value) = value {
                put(&mut out, flag.pointer, value);
            }
        }
        Ok(Self(out))
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(m)?;
        Ok(())
    }
}

/// Writes `value` at `pointer` in `root`, making the objects on the way.
fn put(root: &mut Value, pointer: &str, value: Value) {
    let mut at = root;
    let mut keys = pointer.trim_start_matches('/').split('/').peekable();
    while let Some(key) = keys.next() {
        if !at.is_object() {
            *at = Value::Object(Default::default());
        }
        let Value::Object(map) = at else { return };
        if keys.peek().is_none() {
            map.insert(key.to_string(), value);
            return;
        }
        at = map.entry(key.to_string()).or_insert_with(|| Value::Object(Default::default()));
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// A doc line states no default of its own where the help adds the default it reads from `RunConfig`: a
    /// default is said in one place only.
    #[test]
    fn no_doc_line_states_a_default_the_help_adds() {
        let defaults = serde_json::to_value(RunConfig::default()).unwrap();
        for flag in flags() {
            let generated = default_text(&defaults, flag.pointer).is_some();
            let states = flag.help.contains("(default") || flag.help.contains("the default");
            assert!(!(generated && states), "--{}: its doc states a default: {}", long(flag.id), flag.help);
        }
    }

    #[test]
    fn every_flag_writes_a_key_of_the_config() {
        let defaults = serde_json::to_value(RunConfig::default()).unwrap();
        for flag in flags() {
            assert!(defaults.pointer(flag.pointer).is_some(), "--{} writes {}", long(flag.id), flag.pointer);
        }
    }

    /// The flags given, and only those, as the config's keys: values typed by clap, pairs as true or false (the
    /// last given wins), the decoding flags in `[sampling]`, a shorthand as its value.
    #[test]
    fn flags_become_the_json_of_the_keys_they_set() {
        use clap::Parser;
        let parse = |args: &[&str]| {
            let cli = crate::cli::Cli::try_parse_from([&["praxis", "run", "p.jsonl"], args].concat()).unwrap();
            let crate::cli::Command::Run(run) = cli.command else { panic!("not run") };
            run.settings.overrides()
        };
        assert_eq!(parse(&[]), serde_json::json!({}));
        let given = parse(&[
            "--no-tools",
            "--feedback",
            "--no-feedback",
            "--plan",
            "--temperature",
            "0.2",
            "--no-thinking",
            "--rerun",
            "--env-workers",
            "3",
            "--workers",
            "4",
            "--labels",
            "off",
            "--record-tokens",
        ]);
        let want = serde_json::json!({
            "tools": false, "feedback": false, "plan_mode": true, "record": "mcap+rerun", "env_workers": 3,
            "concurrency": 4, "labels": "off", "record_tokens": true,
            "sampling": {"temperature": 0.2, "enable_thinking": false},
        });
        assert_eq!(given, want);
        let bad = crate::cli::Cli::try_parse_from(["praxis", "run", "p", "--labels", "dim"]).unwrap_err().to_string();
        assert!(bad.contains("--labels") && bad.contains("dim") && bad.contains("off"), "{bad}");
        let both = crate::cli::Cli::try_parse_from(["praxis", "run", "p", "--rerun", "--record", "none"]);
        assert!(both.is_err(), "--rerun is --record's shorthand");
    }

    #[test]
    fn the_run_defaults_are_the_model_settings_defaults() {
        assert_eq!(RunConfig::default().model_settings(), ModelSettings::default());
    }
}
