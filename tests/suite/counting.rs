//! A counting global allocator for the test binaries that bound memory: it records, per
//! thread, the live heap bytes and their peak since the last [`reset`], and refuses (returns
//! null, which aborts with "memory allocation of N bytes failed") any single request above
//! [`REFUSE_ABOVE`], so that a regression that asks for tens of gigabytes fails at once
//! instead of swapping the machine.
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Largest single allocation allowed in these test binaries (1 GiB).
pub const REFUSE_ABOVE: usize = 1 << 30;

/// The allocator: [`System`] with per-thread accounting.
pub struct Counting;

thread_local! {
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
    static BASE: Cell<isize> = const { Cell::new(0) };
}

fn record(delta: isize, size: usize) {
    // `try_with`: no accounting while a thread's locals are being torn down
    let _ = LIVE.try_with(|live| {
        let now = live.get() + delta;
        live.set(now);
        let _ = PEAK.try_with(|peak| peak.set(peak.get().max(now)));
    });
    if delta > 0 {
        let _ = LARGEST.try_with(|l| l.set(l.get().max(size)));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > REFUSE_ABOVE {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            record(layout.size() as isize, layout.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > REFUSE_ABOVE {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            record(layout.size() as isize, layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        record(-(layout.size() as isize), 0);
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > REFUSE_ABOVE {
            return std::ptr::null_mut();
        }
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            record(new_size as isize - layout.size() as isize, new_size);
        }
        p
    }
}

/// What this thread allocated since the last [`reset`].
#[derive(Clone, Copy, Debug)]
pub struct Usage {
    /// Largest live heap above the level at the reset, in bytes.
    pub peak: usize,
    /// Largest single request, in bytes.
    pub largest: usize,
}

/// Start measuring on this thread: the peak is counted from the live bytes now.
pub fn reset() {
    let now = LIVE.with(Cell::get);
    BASE.with(|b| b.set(now));
    PEAK.with(|p| p.set(now));
    LARGEST.with(|l| l.set(0));
}

/// This thread's usage since the last [`reset`].
pub fn usage() -> Usage {
    let base = BASE.with(Cell::get);
    Usage {
        peak: (PEAK.with(Cell::get) - base).max(0) as usize,
        largest: LARGEST.with(Cell::get),
    }
}
