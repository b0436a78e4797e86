//! praxis-episodes: what a run reads and writes.
//!
//! It owns the episode pack format (JSON Lines with a manifest carrying the file's SHA-256), pack generation on the
//! built-in house world for every suite (each suite names its own families: a pack's family and interface are
//! open names, which praxis-agent's interfaces give meaning to), pack validation, and per-episode seeds derived
//! from the pack and episode id only. It does not run episodes (praxis-agent does) and holds no simulator of its own
//! (it builds scenes with praxis-envs).

pub mod external;
pub mod generate;
pub mod import_eb;
pub mod import_vigil;
pub mod names;
pub mod pack;
pub mod record;
pub mod shard;
pub mod validate;

pub use external::{EbSuite, External, VigilEpisode};
pub use generate::{GenerateConfig, generate_pack};
pub use import_eb::import_eb;
pub use names::{NameError, check_name, file_in, to_name};
pub use pack::{
    BadFamilyCode, Episode, Family, Interface, Manifest, Pack, PackError, episode_seed, read_pack, write_pack,
};
pub use record::{McapRecorder, Recording, RecordingSink, read_recording, recording_from_bytes};
pub use validate::{Problem, validate};
