//! What praxis and a worker say to each other over the worker's socket: requests one way, replies the other, each a
//! MessagePack value behind its length. MessagePack rather than JSON so floats cross bit for bit (NaN included)
//! and frames can travel as one binary string when shared memory is not available.

use std::io::{Read, Write};

use praxis_envs::{Action, EnvError, Observation, Step, Task, WorldState};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::frames::{FrameReader, Pixels};

/// The protocol's version: a worker says it first, and praxis refuses one that speaks another.
pub const PROTOCOL: u32 = 1;

/// The largest message either side reads; a longer length is a broken peer, not a frame.
pub const MAX_MESSAGE_BYTES: u32 = 256 << 20;

/// A message and the number that pairs a reply with its request.
#[derive(Debug, Serialize, Deserialize)]
pub struct Envelope<T> {
    /// The request's number; a reply carries its request's.
    pub seq: u64,
    /// The message.
    pub body: T,
}

/// What praxis asks a worker.
#[derive(Debug, Serialize, Deserialize)]
pub enum Request {
    /// Make a new env of the worker's backend.
    Open,
    /// The env's frames come inline: praxis could not open the worker's shared memory.
    FramesInline {
        /// Which env.
        env: u32,
    },
    /// `Env::reset`.
    Reset {
        /// Which env.
        env: u32,
        /// The task.
        task: Task,
        /// The seed.
        seed: u64,
    },
    /// `Env::step`.
    Step {
        /// Which env.
        env: u32,
        /// The action.
        action: Action,
    },
    /// `Env::world_state`.
    WorldState {
        /// Which env.
        env: u32,
    },
    /// Drop the env (its `close()` runs); no reply.
    Close {
        /// Which env.
        env: u32,
    },
    /// Close every env and exit 0; no reply.
    Shutdown,
}

/// What a worker answers.
#[derive(Debug, Serialize, Deserialize)]
pub enum Reply {
    /// Said once, unasked, when the worker starts.
    Hello {
        /// [`PROTOCOL`] of the worker's build.
        protocol: u32,
        /// Its praxis version.
        praxis_version: String,
    },
    /// A new env is ready.
    Opened {
        /// Its number in the worker.
        env: u32,
        /// Its backend name.
        name: String,
        /// `Env::runs_skills`.
        runs_skills: bool,
        /// The worker's descriptor of the env's shared frame memory, when it could make one.
        frames_fd: Option<i32>,
    },
    /// `reset`'s observation, and the skill list of an env that runs skills.
    Observation {
        /// The observation.
        observation: WireObservation,
        /// `Env::skill_names` after the reset.
        skill_names: Option<Vec<String>>,
    },
    /// `step`'s result.
    Step(WireStep),
    /// `world_state`'s answer.
    World(WorldState),
    /// The env's error.
    Error(WireError),
}

/// An observation as it crosses.
#[derive(Debug, Serialize, Deserialize)]
pub struct WireObservation {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The RGB8 bytes.
    pub pixels: Pixels,
    /// `Observation::text`.
    pub text: Option<String>,
    /// `Observation::step_index`.
    pub step_index: u32,
}

/// A step's result as it crosses.
#[derive(Debug, Serialize, Deserialize)]
pub struct WireStep {
    /// The observation after the action.
    pub observation: WireObservation,
    /// `Step::valid`.
    pub valid: bool,
    /// `Step::reason`.
    pub reason: Option<String>,
    /// `Step::done`.
    pub done: bool,
    /// `Step::moves`.
    pub moves: Vec<(Action, bool)>,
    /// `Step::feedback`.
    pub feedback: Option<String>,
    /// `Step::target`.
    #[serde(default)]
    pub target: Option<String>,
}

/// [`EnvError`] as it crosses.
#[derive(Debug, Serialize, Deserialize)]
pub enum WireError {
    /// [`EnvError::NotReset`].
    NotReset,
    /// [`EnvError::EpisodeOver`].
    EpisodeOver,
    /// [`EnvError::InvalidTask`].
    InvalidTask {
        /// The episode id.
        task_id: String,
        /// Why.
        reason: String,
    },
    /// [`EnvError::Backend`].
    Backend {
        /// Which backend.
        backend: String,
        /// What happened.
        message: String,
    },
}

impl From<EnvError> for WireError {
    fn from(e: EnvError) -> Self {
        match e {
            EnvError::NotReset => Self::NotReset,
            EnvError::EpisodeOver => Self::EpisodeOver,
            EnvError::InvalidTask { task_id, reason } => Self::InvalidTask { task_id, reason },
            EnvError::Backend { backend, message } => Self::Backend { backend, message },
        }
    }
}

impl From<WireError> for EnvError {
    fn from(e: WireError) -> Self {
        match e {
            WireError::NotReset => Self::NotReset,
            WireError::EpisodeOver => Self::EpisodeOver,
            WireError::InvalidTask { task_id, reason } => Self::InvalidTask { task_id, reason },
            WireError::Backend { backend, message } => Self::Backend { backend, message },
        }
    }
}

impl WireObservation {
    /// The observation back, its pixels read from `frames` when they are shared.
    pub fn into_observation(self, frames: Option<&FrameReader>) -> Result<Observation, BadFrame> {
        let (width, height) = (self.width, self.height);
        let expected = width as usize * height as usize * 3;
        let rgb = match self.pixels {
            Pixels::Inline(bytes) => bytes,
            Pixels::Shared { len } => {
                let reader = frames.ok_or(BadFrame::NotShared)?;
                let len = usize::try_from(len).map_err(|_| BadFrame::TooLong { len })?;
                if len != expected {
                    return Err(BadFrame::Length { width, height, len, expected });
                }
                reader.read(len).map_err(BadFrame::Read)?
            }
        };
        if rgb.len() != expected {
            return Err(BadFrame::Length { width, height, len: rgb.len(), expected });
        }
        Ok(Observation {
            frame: praxis_envs::Frame::new(self.width, self.height, rgb),
            text: self.text,
            step_index: self.step_index,
        })
    }
}

impl WireStep {
    /// The step back (see [`WireObservation::into_observation`]).
    pub fn into_step(self, frames: Option<&FrameReader>) -> Result<Step, BadFrame> {
        Ok(Step {
            observation: self.observation.into_observation(frames)?,
            valid: self.valid,
            reason: self.reason,
            done: self.done,
            moves: self.moves,
            feedback: self.feedback,
            target: self.target,
        })
    }
}

/// Why a frame that crossed cannot be read back.
#[derive(Debug, thiserror::Error)]
pub enum BadFrame {
    /// The worker shared a frame the env asked for inline.
    #[error("a shared frame, but the env's frames were asked inline")]
    NotShared,
    /// A shared frame longer than this machine addresses.
    #[error("a shared frame of {len} bytes")]
    TooLong {
        /// Its length, bytes.
        len: u64,
    },
    /// A frame whose bytes are not its size's.
    #[error("a {width}x{height} frame of {len} bytes (RGB8 is {expected})")]
    Length {
        /// Its width, pixels.
        width: u32,
        /// Its height, pixels.
        height: u32,
        /// The bytes it has.
        len: usize,
        /// The bytes its size needs.
        expected: usize,
    },
    /// The shared memory could not be read.
    #[error("reading the shared frame: {0}")]
    Read(std::io::Error),
}

/// Why a message could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum WireFault {
    /// The channel failed or closed mid-message.
    #[error("the worker channel: {0}")]
    Io(#[from] std::io::Error),
    /// A length beyond [`MAX_MESSAGE_BYTES`].
    #[error("a message of {0} bytes, over the {MAX_MESSAGE_BYTES}-byte limit (a peer that is not a praxis worker?)")]
    TooLong(u32),
    /// Not a message of this protocol.
    #[error("a message that is not praxis's worker protocol: {0}")]
    Decode(#[from] rmp_serde::decode::Error),
    /// A value that cannot be written.
    #[error("a message that cannot be written: {0}")]
    Encode(#[from] rmp_serde::encode::Error),
}

/// Writes one message in one `write_all`, so messages from several threads under one lock never interleave.
pub fn write_message<T: Serialize>(out: &mut impl Write, message: &Envelope<T>) -> Result<(), WireFault> {
    let mut buf = vec![0u8; 4];
    rmp_serde::encode::write_named(&mut buf, message)?;
    let len = u32::try_from(buf.len() - 4).map_err(|_| WireFault::TooLong(u32::MAX))?;
    if len > MAX_MESSAGE_BYTES {
        return Err(WireFault::TooLong(len));
    }
    buf[..4].copy_from_slice(&len.to_le_bytes());
    out.write_all(&buf)?;
    Ok(())
}

/// Reads one message; `None` at a clean end of the channel (between messages).
pub fn read_message<T: DeserializeOwned>(input: &mut impl Read) -> Result<Option<Envelope<T>>, WireFault> {
    let mut len = [0u8; 4];
    match input.read_exact(&mut len) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(e.into()),
    }
    let len = u32::from_le_bytes(len);
    if len > MAX_MESSAGE_BYTES {
        return Err(WireFault::TooLong(len));
    }
    let mut body = vec![0u8; len as usize];
    input.read_exact(&mut body)?;
    Ok(Some(rmp_serde::from_slice(&body)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use praxis_envs::{Direction, ReportStatus};

    fn round_trip<T: Serialize + DeserializeOwned>(body: T) -> T {
        let mut buf = Vec::new();
        write_message(&mut buf, &Envelope { seq: 7, body }).unwrap();
        let back: Envelope<T> = read_message(&mut buf.as_slice()).unwrap().unwrap();
        assert_eq!(back.seq, 7);
        back.body
    }

    #[test]
    fn tasks_and_actions_cross_bit_for_bit() {
        let scene = serde_json::json!({"x": 0.1 + 0.2, "tiny": 5e-324, "big": u64::MAX, "neg": -3, "s": "é"});
        let task = Task { id: "PG-001".into(), instruction: "find the mug".into(), scene };
        let Request::Reset { task: back, seed, .. } =
            round_trip(Request::Reset { env: 1, task: task.clone(), seed: 9 })
        else {
            panic!("not a reset")
        };
        assert_eq!((back, seed), (task, 9));
        for action in [
            Action::InteractPixel { verb: praxis_envs::Verb::Pick, x: 1.0 / 3.0, y: f64::NAN },
            Action::Navigate { direction: Direction::TurnLeft, steps: 2 },
            Action::Report { status: ReportStatus::Success, answer: None },
            Action::Skill { id: 4 },
        ] {
            let Request::Step { action: back, .. } = round_trip(Request::Step { env: 0, action: action.clone() })
            else {
                panic!("not a step")
            };
            assert_eq!(format!("{back:?}"), format!("{action:?}"), "NaN compares by its text");
        }
    }

    #[test]
    fn inline_frames_and_errors_cross() {
        let obs = WireObservation {
            width: 2,
            height: 1,
            pixels: Pixels::Inline(vec![1, 2, 3, 4, 5, 6]),
            text: Some("a".into()),
            step_index: 3,
        };
        let Reply::Observation { observation, .. } =
            round_trip(Reply::Observation { observation: obs, skill_names: None })
        else {
            panic!("not an observation")
        };
        let o = observation.into_observation(None).unwrap();
        assert_eq!((o.frame.width, o.frame.rgb.as_slice(), o.step_index), (2, &[1u8, 2, 3, 4, 5, 6][..], 3));
        let e = EnvError::InvalidTask { task_id: "t".into(), reason: "r".into() };
        let Reply::Error(w) = round_trip(Reply::Error(e.clone().into())) else { panic!("not an error") };
        assert_eq!(EnvError::from(w), e);
    }

    #[test]
    fn short_frames_and_long_lengths_are_refused() {
        let obs =
            WireObservation { width: 2, height: 2, pixels: Pixels::Inline(vec![0; 5]), text: None, step_index: 0 };
        assert!(obs.into_observation(None).unwrap_err().to_string().contains("2x2 frame of 5 bytes"));
        let mut bad = (MAX_MESSAGE_BYTES + 1).to_le_bytes().to_vec();
        bad.extend([0; 8]);
        assert!(matches!(read_message::<Request>(&mut bad.as_slice()), Err(WireFault::TooLong(_))));
        let garbage = [3u8, 0, 0, 0, 0xc1, 0xc1, 0xc1];
        assert!(matches!(read_message::<Request>(&mut garbage.as_slice()), Err(WireFault::Decode(_))));
        assert!(read_message::<Request>(&mut [].as_slice()).unwrap().is_none(), "a clean end is no message");
    }
}
