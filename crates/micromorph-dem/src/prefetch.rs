//! A software prefetch: the one `unsafe` block of the engine.
//!
//! The pair loop reads each pair's partner grain (its shape, motion and load) at an index that
//! jumps around the grain arrays; at 10k grains and more those arrays outgrow L2, and the loop
//! waits for them, because each pair's work is too long for the processor to reach the next
//! pair's loads on its own. Asking for the partner of a pair a few places ahead hides that
//! wait: one thread is 9 % faster on settled 10k ellipsoids and 18 % (shape and motion) plus
//! 4 % (load) on the peer's 20k spheres (docs/performance.md, 2026-12-20). The wall pass does
//! the same for the scattered grains it lists near a wall (docs/performance.md, 2026-12-21).
//!
//! Stable Rust has no safe prefetch: `_mm_prefetch` is a `#[target_feature(enable = "sse")]`
//! function, so calling it needs `unsafe` even though SSE is part of every x86-64 target. It
//! is sound for any address: a prefetch is a hint that never faults and changes no value, and
//! the addresses here are formed with `wrapping_add` from a live reference. On other
//! architectures [`prefetch`] does nothing.

/// Asks the processor to bring every cache line of `*value` into L1 (a hint: no effect on any
/// value read or written).
#[inline(always)]
pub(crate) fn prefetch<T>(value: &T) {
    prefetch_start(value, size_of::<T>());
}

/// Asks for the cache lines of the first `bytes` bytes of `*value` only (at most its size):
/// what a loop reads of a larger value, e.g. a sphere's centre and radius, which
/// `Ellipsoid` keeps in its first line.
#[inline(always)]
pub(crate) fn prefetch_start<T>(value: &T, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        const LINE: usize = 64;
        let start = value as *const T as *const i8;
        let size = bytes.min(size_of::<T>()).max(1);
        // Points at most a line apart from the first byte to the last touch every line the
        // value spans; their number is a constant, so the loop unrolls (the last line may be
        // asked for twice, which costs one instruction). A value that starts a line (its
        // alignment is a whole line) or cannot straddle one (no larger than its alignment,
        // which divides the line: an f64) needs no hint at its last byte.
        let align = align_of::<T>();
        let exact = align.is_multiple_of(LINE) || (size <= align && LINE.is_multiple_of(align));
        let hint = |offset: usize| {
            // SAFETY: `_mm_prefetch` only needs SSE, which every x86-64 target has; a prefetch
            // never faults and writes nothing, whatever the address.
            #[allow(unsafe_code)]
            unsafe {
                _mm_prefetch::<_MM_HINT_T0>(start.wrapping_add(offset));
            }
        };
        for line in 0..size.div_ceil(LINE) {
            hint(line * LINE);
        }
        if !exact {
            hint(size - 1);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (value, bytes);
}

#[cfg(test)]
mod tests {
    use super::{prefetch, prefetch_start};

    /// A hint never reads: a zero-sized value (whose address is dangling), a value that
    /// straddles lines and one of many lines are all fine, and nothing they hold changes.
    #[test]
    fn a_prefetch_reads_nothing_and_changes_nothing() {
        prefetch(&());
        let bytes = [7u8; 200];
        prefetch(&bytes);
        prefetch(&bytes[63]);
        let big = Box::new([1.5f64; 10_000]);
        prefetch(&*big);
        prefetch_start(&*big, 100);
        prefetch_start(&bytes, 0);
        assert!(bytes.iter().all(|&b| b == 7));
        assert!(big.iter().all(|&x| x == 1.5));
    }
}
