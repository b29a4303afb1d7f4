//! Where a program's threads stand in the CPU queue (Linux, sched(7)).
//!
//! A control step of the lockstep loop is three thread wake-ups per hop (the
//! writer's DDS event loop, the reader's, the node's task), docs/transport.md.
//! On a two-core machine the thread that delays a wake-up is most often the
//! recorder's (`bag record`), woken by the same message at the same instant:
//! without the recorder the loop's state→command p99 is ≈ 160 µs, with it at
//! normal priority ≈ 290–460 µs. The recorder therefore runs at
//! [`CpuPriority::Background`] by default: its threads take the CPU only when
//! no node thread wants it, and it records in the time the loop leaves idle.
//! The loop benchmark's observer can be lowered the same way
//! (`--observer-priority`).
//!
//! What each level is:
//! - [`CpuPriority::Normal`]: as started (`SCHED_OTHER`, the caller's nice);
//! - [`CpuPriority::Low`]: `SCHED_OTHER` at nice 19 — its weight is 15
//!   against a normal thread's 1024 (the kernel's `sched_prio_to_weight`),
//!   but EEVDF may still let it finish its slice before a woken thread runs;
//! - [`CpuPriority::Background`]: `SCHED_IDLE` — any waking normal thread
//!   preempts it at once (`check_preempt_wakeup_fair` in kernel/sched/fair.c).
//!
//! Lowering one's own priority needs no privilege. The policy is set on the
//! calling thread and inherited by the threads it creates afterwards, so a
//! program sets it first thing, before its runtime and DDS participant start
//! their threads (a lowered thread cannot raise itself again without
//! privilege, so what it starts later is never above it). On a machine kept
//! busy by other work a background recorder falls behind and, far enough
//! behind, holds the nodes' reliable writers; `bag record --cpu-priority
//! normal` then keeps the recording complete at the loop's expense.

use std::io;

/// A thread's CPU priority (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CpuPriority {
    /// As started.
    Normal,
    /// Nice 19.
    Low,
    /// `SCHED_IDLE`: only when nothing else wants the CPU.
    #[default]
    Background,
}

impl CpuPriority {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CpuPriority::Normal => "normal",
            CpuPriority::Low => "low",
            CpuPriority::Background => "background",
        }
    }
}

impl std::str::FromStr for CpuPriority {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "normal" => Ok(CpuPriority::Normal),
            "low" => Ok(CpuPriority::Low),
            "background" => Ok(CpuPriority::Background),
            other => Err(format!(
                "unknown CPU priority {other:?}: normal, low or background"
            )),
        }
    }
}

impl std::fmt::Display for CpuPriority {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Set the calling thread to `priority`; the threads it starts afterwards
/// inherit it. `Normal` changes nothing.
pub fn set_this_thread(priority: CpuPriority) -> io::Result<()> {
    match priority {
        CpuPriority::Normal => Ok(()),
        CpuPriority::Low => {
            // PRIO_PROCESS with who = 0 is the calling thread on Linux
            // (setpriority(2), "BUGS": nice is per thread)
            // SAFETY: plain syscall wrapper with scalar arguments.
            let r = unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, 19) };
            if r == 0 {
                Ok(())
            } else {
                Err(io::Error::last_os_error())
            }
        }
        CpuPriority::Background => {
            let param = libc::sched_param { sched_priority: 0 };
            // SAFETY: `param` is a valid sched_param for the duration of the call;
            // pid 0 is the calling thread.
            let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) };
            if r == 0 {
                Ok(())
            } else {
                Err(io::Error::last_os_error())
            }
        }
    }
}

/// The calling thread's priority as [`set_this_thread`] sets it (Normal
/// when neither of the lowered ones).
pub fn this_thread() -> CpuPriority {
    // SAFETY: no arguments; returns the policy or -1.
    let policy = unsafe { libc::sched_getscheduler(0) };
    if policy == libc::SCHED_IDLE {
        return CpuPriority::Background;
    }
    // SAFETY: scalar arguments; errno is reset first because −1 is a valid nice.
    let nice = unsafe {
        *libc::__errno_location() = 0;
        libc::getpriority(libc::PRIO_PROCESS, 0)
    };
    if nice >= 19 {
        CpuPriority::Low
    } else {
        CpuPriority::Normal
    }
}

/// The 1-minute load average (/proc/loadavg, Linux), if readable: what the
/// benchmarks report beside their figures.
pub fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each level is what the kernel reports afterwards, and a thread started
    /// after it inherits it (checked on fresh threads: a lowered thread cannot
    /// raise itself again without privilege).
    #[test]
    fn lowered_priorities_hold_and_are_inherited() {
        for p in [CpuPriority::Low, CpuPriority::Background] {
            let (own, child) = std::thread::spawn(move || {
                set_this_thread(p).expect("lowering needs no privilege");
                let child = std::thread::spawn(this_thread)
                    .join()
                    .expect("child thread");
                (this_thread(), child)
            })
            .join()
            .expect("thread");
            assert_eq!(own, p);
            assert_eq!(child, p);
        }
        let normal = std::thread::spawn(|| {
            set_this_thread(CpuPriority::Normal).expect("no-op");
            this_thread()
        })
        .join()
        .expect("thread");
        assert_eq!(normal, CpuPriority::Normal);
    }

    #[test]
    fn names_round_trip() {
        for p in [
            CpuPriority::Normal,
            CpuPriority::Low,
            CpuPriority::Background,
        ] {
            assert_eq!(p.name().parse::<CpuPriority>(), Ok(p));
        }
        assert!("fast".parse::<CpuPriority>().is_err());
    }
}
