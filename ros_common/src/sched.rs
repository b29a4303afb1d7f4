//! Where a program's threads stand in the CPU queue, and on which CPUs they
//! may run ([`CpuSet`]) (Linux, sched(7)).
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

/// A set of CPUs a thread may run on (sched_setaffinity(2)).
///
/// The loop benchmark places the loop's two busy nodes (plant, stabilizer)
/// on one CPU and the rest on the others (docs/transport.md, "CPU
/// placement"): a wake-up on the waker's own CPU costs no inter-processor
/// interrupt, which on a virtual machine is an exit to the hypervisor. Like
/// the priority, the affinity is set per thread and inherited by the threads
/// and processes it starts afterwards.
#[derive(Clone, Copy)]
pub struct CpuSet {
    set: libc::cpu_set_t,
}

impl CpuSet {
    /// The CPUs numbered in `cpus` (an error if empty or beyond the
    /// kernel's `CPU_SETSIZE`).
    pub fn new(cpus: &[usize]) -> io::Result<CpuSet> {
        if cpus.is_empty() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "an empty CPU set",
            ));
        }
        // SAFETY: cpu_set_t is a plain bit array; all-zero is the empty set.
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        for &c in cpus {
            if c >= libc::CPU_SETSIZE as usize {
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!("CPU {c} is beyond CPU_SETSIZE"),
                ));
            }
            // SAFETY: c < CPU_SETSIZE, the number of bits of `set`.
            unsafe { libc::CPU_SET(c, &mut set) };
        }
        Ok(CpuSet { set })
    }

    /// The CPUs the calling thread may run on now.
    pub fn of_this_thread() -> io::Result<CpuSet> {
        // SAFETY: as in `new`; the kernel fills `set` of the size given.
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        let r = unsafe { libc::sched_getaffinity(0, std::mem::size_of_val(&set), &mut set) };
        if r != 0 {
            return Err(io::Error::last_os_error());
        }
        let cpus: Vec<usize> = (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| is_set(&set, c))
            .collect();
        CpuSet::new(&cpus)
    }

    /// The CPU numbers, in increasing order.
    pub fn cpus(&self) -> Vec<usize> {
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| is_set(&self.set, c))
            .collect()
    }

    /// Restrict the calling thread to this set; the threads and processes
    /// it starts afterwards inherit it. A bare system call, so it may also
    /// run between `fork` and `exec` (`Command::pre_exec`).
    pub fn apply_to_this_thread(&self) -> io::Result<()> {
        // SAFETY: `self.set` is a valid cpu_set_t of the size given; pid 0
        // is the calling thread.
        let r = unsafe { libc::sched_setaffinity(0, std::mem::size_of_val(&self.set), &self.set) };
        if r == 0 {
            Ok(())
        } else {
            Err(io::Error::last_os_error())
        }
    }

    /// Make `command`'s child start on these CPUs (its threads inherit
    /// them): the affinity is set in the child between fork and exec.
    pub fn pin_child(self, command: &mut std::process::Command) {
        use std::os::unix::process::CommandExt;
        // SAFETY: the closure runs in the child between fork and exec; it
        // only makes the sched_setaffinity system call on a copied set
        // (async-signal-safe, no allocation, no lock).
        unsafe {
            command.pre_exec(move || self.apply_to_this_thread());
        }
    }
}

/// Whether CPU `c` (< `CPU_SETSIZE`) is in `set`.
fn is_set(set: &libc::cpu_set_t, c: usize) -> bool {
    // SAFETY: the callers pass c < CPU_SETSIZE, the number of bits of `set`.
    unsafe { libc::CPU_ISSET(c, set) }
}

impl std::fmt::Display for CpuSet {
    /// As taskset(1) lists it: `0`, `1,3`, `0-3` is written `0,1,2,3`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let list: Vec<String> = self.cpus().iter().map(|c| c.to_string()).collect();
        f.write_str(&list.join(","))
    }
}

impl std::fmt::Debug for CpuSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CpuSet({self})")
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

    /// A thread restricted to one of its CPUs reports that set, and a
    /// thread it starts inherits it; bad sets are errors.
    #[test]
    fn affinity_holds_and_is_inherited() {
        let all = CpuSet::of_this_thread().expect("sched_getaffinity");
        let last = *all.cpus().last().expect("at least one CPU");
        let (own, child) = std::thread::spawn(move || {
            CpuSet::new(&[last])
                .and_then(|s| s.apply_to_this_thread())
                .expect("one of our own CPUs");
            let child = std::thread::spawn(|| CpuSet::of_this_thread().map(|s| s.cpus()))
                .join()
                .expect("child thread");
            (CpuSet::of_this_thread().map(|s| s.cpus()), child)
        })
        .join()
        .expect("thread");
        assert_eq!(own.expect("own set"), vec![last]);
        assert_eq!(child.expect("child set"), vec![last]);
        assert_eq!(CpuSet::new(&[3, 1]).expect("set").to_string(), "1,3");
        assert!(CpuSet::new(&[]).is_err());
        assert!(CpuSet::new(&[libc::CPU_SETSIZE as usize]).is_err());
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
