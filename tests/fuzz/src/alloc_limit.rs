//! The fuzz runs' allocator: the system one, except that a single request above
//! [`LIMIT_BYTES`] is refused (the process aborts) after one line on stderr naming its size.
//!
//! Every fuzz input is at most a few hundred kilobytes, so a larger request can only come from a
//! size the input declared (a zip header, a PLY element count) and not checked against the bytes
//! that back it. Refusing it turns "unbounded memory" into a finding that names the culprit,
//! instead of a shared machine driven into swap.

use std::alloc::{GlobalAlloc, Layout, System};

/// The largest single allocation a fuzz case may make (bytes).
pub const LIMIT_BYTES: usize = 256 << 20;

/// The system allocator with a cap on one request.
pub struct LimitedAlloc;

fn refuse(size: usize) {
    // No allocation here: format the size into a stack buffer.
    let mut buf = [0u8; 96];
    let head = b"rpo-fuzz: refused an allocation of ";
    let mut n = head.len();
    buf[..n].copy_from_slice(head);
    let mut digits = [0u8; 20];
    let mut k = 0;
    let mut v = size;
    loop {
        digits[k] = b'0' + (v % 10) as u8;
        k += 1;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    for d in digits[..k].iter().rev() {
        buf[n] = *d;
        n += 1;
    }
    let tail = b" bytes (unbounded size from input)\n";
    buf[n..n + tail.len()].copy_from_slice(tail);
    n += tail.len();
    // SAFETY: writes `n` initialised bytes of `buf` to stderr.
    unsafe {
        libc::write(2, buf.as_ptr().cast(), n);
    }
}

// SAFETY: forwards to `System`, or returns null (a refused allocation), as `GlobalAlloc` allows.
unsafe impl GlobalAlloc for LimitedAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > LIMIT_BYTES {
            refuse(layout.size());
            return std::ptr::null_mut();
        }
        // SAFETY: the caller's layout is passed on unchanged.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > LIMIT_BYTES {
            refuse(layout.size());
            return std::ptr::null_mut();
        }
        // SAFETY: the caller's layout is passed on unchanged.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > LIMIT_BYTES {
            refuse(new_size);
            return std::ptr::null_mut();
        }
        // SAFETY: `ptr` came from `System` with `layout`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
