//! Frames through shared memory: each env in a worker has a memfd the worker writes its frame into and praxis
//! reads it from, so the socket carries only the frame's length. Both sides copy once (the worker in, praxis out
//! into the observation's own buffer), with positioned reads and writes rather than mappings, so neither side
//! holds memory the other may change under it. Where memfd or `/proc/PID/fd` is not available (another OS, a
//! sandbox), frames travel inline in the reply.

use std::fs::File;
use std::os::fd::AsRawFd;
use std::os::unix::fs::FileExt;

use serde::{Deserialize, Serialize};

/// The worker's side: one env's frame memory.
pub struct FrameWriter {
    memory: File,
    /// Bytes the memory holds (it grows to the largest frame and stays).
    capacity: u64,
    /// praxis could not open the memory: frames go inline.
    inline: bool,
}

impl FrameWriter {
    /// A new memory, or `None` where the OS offers none (frames then go inline).
    pub fn new() -> Option<Self> {
        let fd = rustix::fs::memfd_create("praxis-frames", rustix::fs::MemfdFlags::CLOEXEC).ok()?;
        Some(Self { memory: File::from(fd), capacity: 0, inline: false })
    }

    /// The descriptor praxis opens through `/proc/PID/fd`.
    pub fn fd(&self) -> i32 {
        self.memory.as_raw_fd()
    }

    /// From now on, frames go inline.
    pub fn set_inline(&mut self) {
        self.inline = true;
    }

    /// Puts `rgb` where praxis will read it: into the memory, or inline if that fails.
    pub fn put(&mut self, rgb: Vec<u8>) -> Pixels {
        if self.inline {
            return Pixels::Inline(rgb);
        }
        let len = rgb.len() as u64;
        if len > self.capacity {
            if self.memory.set_len(len).is_err() {
                return Pixels::Inline(rgb);
            }
            self.capacity = len;
        }
        match self.memory.write_all_at(&rgb, 0) {
            Ok(()) => Pixels::Shared { len },
            Err(_) => Pixels::Inline(rgb),
        }
    }
}

/// praxis's side: the same memory, opened through the worker's descriptor.
#[derive(Debug)]
pub struct FrameReader {
    memory: File,
}

impl FrameReader {
    /// Opens the worker `pid`'s descriptor `fd` (Linux's `/proc`); `None` where that is not allowed.
    pub fn open(pid: u32, fd: i32) -> Option<Self> {
        File::open(format!("/proc/{pid}/fd/{fd}")).ok().map(|memory| Self { memory })
    }

    /// The first `len` bytes. The worker wrote them before it replied and writes again only when asked for the
    /// env's next frame, which is not asked before this read returns.
    pub fn read(&self, len: usize) -> std::io::Result<Vec<u8>> {
        let mut out = vec![0u8; len];
        self.memory.read_exact_at(&mut out, 0)?;
        Ok(out)
    }
}

/// Where a frame's pixels are.
#[derive(Debug, Serialize, Deserialize)]
pub enum Pixels {
    /// In the env's shared memory, from its start.
    Shared {
        /// Bytes.
        len: u64,
    },
    /// In the message.
    Inline(#[serde(with = "serde_bytes")] Vec<u8>),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_written_is_read_through_proc_and_the_memory_grows() {
        let Some(mut writer) = FrameWriter::new() else { return }; // no memfd here: frames go inline
        let reader = FrameReader::open(std::process::id(), writer.fd()).expect("this process's own /proc");
        assert!(matches!(writer.put(vec![7; 12]), Pixels::Shared { len: 12 }));
        assert_eq!(reader.read(12).unwrap(), vec![7; 12]);
        assert!(matches!(writer.put((0..=255).collect()), Pixels::Shared { len: 256 }));
        assert_eq!(reader.read(256).unwrap()[255], 255);
        writer.set_inline();
        assert!(matches!(writer.put(vec![1]), Pixels::Inline(v) if v == [1]));
    }
}
