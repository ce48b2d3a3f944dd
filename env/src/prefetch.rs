//! A hint to the processor to bring a value's cache line in before it is read: no effect on any
//! value, only on when the read's memory latency is paid.
//!
//! A batch step touches every row's record and delay lines once per control step; with 1024 rows
//! their working set is larger than the L2 cache, so those lines are gone by the row's next turn,
//! and each row's first reads of them stalled on their own (perf, N = 1024, 2 ms: building the
//! lane groups, where those first reads are, was 18 % of the lock-step code's samples). Asking for
//! all of a lock-step chunk's lines up front lets the misses overlap.

/// Ask for the cache line holding `*x`.
#[inline(always)]
pub fn line<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: a prefetch never faults and reads nothing into the program's state; the
        // pointer comes from a reference, so it is valid anyway. SSE is part of x86-64.
        unsafe { std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>((x as *const T).cast::<i8>()) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// Ask for the cache lines of `xs` (every 64 bytes of it).
#[inline(always)]
pub fn lines(xs: &[f64]) {
    for x in xs.iter().step_by(8) {
        line(x);
    }
    if let Some(last) = xs.last() {
        line(last);
    }
}
