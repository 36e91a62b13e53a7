//! Where a learner's update spends its time: [`span`] times its body with the CPU's time-stamp
//! counter when the crate is built with the `profile` feature on x86_64 (`make profile`, which
//! runs `racer bench profile`), and is its body alone otherwise. The spans sit around the parts
//! of an update that do not nest in one another — the matrix products, transposes, activations
//! and their derivatives, bias sums, Adam, the target nets' soft updates and the finiteness
//! checks — and around each whole update, so what they leave out is the rest (sampling,
//! losses, copies, bookkeeping).

/// Whether spans are timed in this build.
pub const ENABLED: bool = cfg!(all(feature = "profile", target_arch = "x86_64"));

/// Runs `body`, adding its time-stamp-counter ticks and one call to span `name` when
/// [`ENABLED`].
#[inline(always)]
pub fn span<T>(name: &'static str, body: impl FnOnce() -> T) -> T {
    #[cfg(all(feature = "profile", target_arch = "x86_64"))]
    {
        let start = on::ticks();
        let out = body();
        on::add(name, on::ticks() - start);
        out
    }
    #[cfg(not(all(feature = "profile", target_arch = "x86_64")))]
    {
        let _ = name;
        body()
    }
}

/// One span's totals: its name, time-stamp-counter ticks and calls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SpanTotal {
    pub name: &'static str,
    pub ticks: u64,
    pub calls: u64,
}

/// This thread's span totals so far, in the order the spans first ran; empties them.
pub fn take() -> Vec<SpanTotal> {
    #[cfg(all(feature = "profile", target_arch = "x86_64"))]
    return on::TABLE.with(|t| std::mem::take(&mut *t.borrow_mut()));
    #[cfg(not(all(feature = "profile", target_arch = "x86_64")))]
    Vec::new()
}

/// The time-stamp counter's reading now (0 when spans are not timed): with a clock read at the
/// same moments, it converts ticks to seconds.
pub fn ticks_now() -> u64 {
    #[cfg(all(feature = "profile", target_arch = "x86_64"))]
    return on::ticks();
    #[cfg(not(all(feature = "profile", target_arch = "x86_64")))]
    0
}

#[cfg(all(feature = "profile", target_arch = "x86_64"))]
mod on {
    use super::SpanTotal;
    use std::cell::RefCell;

    thread_local! {
        pub static TABLE: RefCell<Vec<SpanTotal>> = const { RefCell::new(Vec::new()) };
    }

    #[inline(always)]
    pub fn ticks() -> u64 {
        // SAFETY: RDTSC exists on every x86_64 CPU.
        unsafe { core::arch::x86_64::_rdtsc() }
    }

    pub fn add(name: &'static str, ticks: u64) {
        TABLE.with(|t| {
            let mut t = t.borrow_mut();
            // A dozen names at most: a scan by address is the cheapest lookup.
            match t.iter_mut().find(|s| std::ptr::eq(s.name, name)) {
                Some(s) => {
                    s.ticks += ticks;
                    s.calls += 1;
                }
                None => t.push(SpanTotal {
                    name,
                    ticks,
                    calls: 1,
                }),
            }
        });
    }
}
