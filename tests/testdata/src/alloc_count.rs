//! A counting global allocator for the "no allocation per tick" tests: a test binary installs
//! [`CountingAllocator`] as its `#[global_allocator]` and measures a closure with
//! [`allocations_in`]. Only allocations on the measuring thread, while it measures, are counted.
// A global allocator is `unsafe impl GlobalAlloc`; this one only forwards to the system
// allocator and counts.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Forwards to the system allocator and counts allocations (not frees) while measuring.
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

// Both per thread: the test harness runs tests on parallel threads, and one test's deliberate
// allocation must not land in another's count (a shared counter did, now and then).
thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    if COUNTING.with(Cell::get) {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
    }
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded unchanged; the caller upholds GlobalAlloc's contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: as above; `ptr` came from this allocator, i.e. from System.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Heap allocations made by `f` on this thread (meaningful only in a test binary whose global
/// allocator is [`CountingAllocator`]).
pub fn allocations_in(f: impl FnOnce()) -> u64 {
    allocations_with(f).0
}

/// Like [`allocations_in`], also returning what `f` returned.
pub fn allocations_with<R>(f: impl FnOnce() -> R) -> (u64, R) {
    let before = ALLOCATIONS.with(Cell::get);
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (ALLOCATIONS.with(Cell::get) - before, r)
}
