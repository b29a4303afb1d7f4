//! A global allocator wrapper that remembers the largest single request, so
//! that a decoder which trusts a length field ("allocate 4 GiB for a
//! sequence of 0xFFFFFFFF elements") is caught even where the machine's
//! overcommit would let the allocation succeed.
//!
//! Install it in the binary or test that runs the fuzzer:
//! `#[global_allocator] static A: multirotor_fuzz::alloc::Counting = multirotor_fuzz::alloc::Counting;`

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

static LARGEST: AtomicUsize = AtomicUsize::new(0);

/// The system allocator, recording the largest allocation since [`reset`].
pub struct Counting;

thread_local! {
    static IN_TRACE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// With `FUZZ_ALLOC_BACKTRACE` set, print where an allocation above the
/// fuzzer's limit comes from (once per thread at a time).
fn note(size: usize) {
    LARGEST.fetch_max(size, Ordering::Relaxed);
    if size > crate::ALLOCATION_LIMIT && !IN_TRACE.with(|t| t.replace(true)) {
        if std::env::var_os("FUZZ_ALLOC_BACKTRACE").is_some() {
            eprintln!(
                "fuzz: allocation of {size} bytes at\n{}",
                std::backtrace::Backtrace::force_capture()
            );
        }
        IN_TRACE.with(|t| t.set(false));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size());
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from the system allocator with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Forget the largest allocation seen so far.
pub fn reset() {
    LARGEST.store(0, Ordering::Relaxed);
}

/// The largest single allocation (bytes) since [`reset`].
pub fn largest() -> usize {
    LARGEST.load(Ordering::Relaxed)
}

/// Whether [`Counting`] is the global allocator of this process.
pub fn installed() -> bool {
    reset();
    let v: Vec<u8> = Vec::with_capacity(12_345);
    let seen = largest() >= 12_345;
    drop(std::hint::black_box(v));
    seen
}
