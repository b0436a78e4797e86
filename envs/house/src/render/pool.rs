//! Pixel and id buffers shared by every view in the process, handed out most recently used first.
//!
//! With hundreds of episodes in flight, a buffer per env means each render writes 0.9 MB of pixels that have
//! left the cache since that env's last step (`render_cost`: 64 views rendered in turn cost ~24 % more per frame
//! than one view rendered again), and a 256-episode run holds 256 of them. A frame that was just encoded and
//! dropped is still in cache, so views take their buffers from here instead of keeping their own: at
//! `bench --model-concurrency 256` the peak RSS falls from ~565 MB to ~420 MB and page faults by ~20 %.
//!
//! A buffer is free when the pool holds its only strong reference: observers hold `Arc` clones, and once the
//! last one is dropped (the runtime drops a frame as soon as it is encoded and hashed) the buffer can be
//! rendered into again. Taking it out is `Arc::try_unwrap`, atomic against a world upgrading its weak copy at the
//! same moment (the world then keeps that buffer and the taker uses its own). Thread-safe; the lock is held only
//! to pick or return a buffer, never while rendering.

use std::sync::{Arc, Mutex};

/// Buffers a pool keeps at most (64 640x480 frames are 59 MB). Every frame in flight is held, and at 256
/// episodes on 2 cores dozens of blocking threads are mid-step at once: with 8 kept, buffers were evicted while
/// held and made anew so often that page faults tripled. Beyond this, extra buffers are made and freed.
const MAX_KEPT: usize = 64;

/// The pool every house view takes its RGB buffer from.
pub static FRAMES: BufferPool<u8> = BufferPool::new();
/// The pool of dense id buffers frames are rendered with; a view keeps only its runs (`IdRuns`), so these are
/// free again as soon as the frame is done.
pub static IDS: BufferPool<u16> = BufferPool::new();

/// Buffers, each either free (held by the pool alone) or held by observers too; most recently given last.
pub struct BufferPool<T> {
    kept: Mutex<Vec<Arc<Vec<T>>>>,
}

impl<T> BufferPool<T> {
    /// An empty pool.
    pub const fn new() -> Self {
        Self { kept: Mutex::new(Vec::new()) }
    }

    /// A buffer no one else holds, the most recently given first, as its contents (the caller resizes and
    /// writes it, then hands it back with [`BufferPool::give`]); `own`, the caller's previous buffer, when none
    /// is free (callers that keep their frames, such as tests holding many views).
    pub fn take(&self, own: Vec<T>) -> Vec<T> {
        let Ok(mut kept) = self.kept.lock() else { return own };
        // Weak references do not hold a buffer: their holder (a world keeping its last frame in case the next
        // step changes nothing) finds it gone and renders again.
        let free = kept.iter().rposition(|b| Arc::strong_count(b) == 1);
        free.map(|i| kept.remove(i)).and_then(|b| Arc::try_unwrap(b).ok()).unwrap_or(own)
    }

    /// Returns a buffer no one needs any more, free for the next [`BufferPool::take`].
    pub fn put(&self, buffer: Vec<T>) {
        drop(self.give(buffer));
    }

    /// Wraps a written buffer for observers and keeps a reference, so it returns to [`BufferPool::take`] once
    /// they drop it.
    pub fn give(&self, buffer: Vec<T>) -> Arc<Vec<T>> {
        let shared = Arc::new(buffer);
        if let Ok(mut kept) = self.kept.lock() {
            if kept.len() >= MAX_KEPT {
                // Forget the least recently given; if it is still held, it is freed when its holder drops it.
                kept.remove(0);
            }
            kept.push(Arc::clone(&shared));
        }
        shared
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dropped_buffer_is_handed_out_again_and_a_held_one_is_not() {
        let pool = BufferPool::<u8>::new();
        let held = pool.give(vec![1; 4096]);
        let dropped = pool.give(vec![2; 4096]);
        let dropped_at = dropped.as_ptr();
        drop(dropped);
        let again = pool.take(Vec::new());
        assert_eq!(again.as_ptr(), dropped_at, "the dropped buffer comes back");
        assert_eq!(pool.take(vec![7]), vec![7], "the held buffer is not handed out: the caller's own comes back");
        assert_eq!(*held, vec![1; 4096], "the held buffer is untouched");
        // Given back, the buffer is free again once its observer drops it; the most recent comes first.
        let first = pool.give(again);
        let second = pool.give(vec![3; 16]);
        let second_at = second.as_ptr();
        drop((first, second));
        let (a, b) = (pool.take(Vec::new()), pool.take(Vec::new()));
        assert_eq!((a.as_ptr(), b.as_ptr()), (second_at, dropped_at));
    }
}
