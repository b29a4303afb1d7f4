//! Which CPUs the benchmark's processes run on (`--cpu-placement`).
//!
//! One control step is a chain of thread wake-ups across three processes
//! (docs/transport.md, section 3): the plant's write wakes the stabilizer's
//! DDS event loop, which wakes its node task, whose command wakes the
//! plant's. When the kernel places the woken thread on the other CPU, the
//! waker sends an inter-processor interrupt, which on a virtual machine is an
//! exit to the hypervisor on both sides, and the woken CPU may have to come
//! out of its idle state first. The loop's two busy processes are therefore
//! kept on one CPU ([`PlacementChoice::Split`]): their hand-offs are same-CPU
//! wake-ups, and they never run at the same time anyway (the plant waits for
//! the command, the stabilizer for the state). Everything else — the
//! allocator (woken only by a new flight state, fault set or `/clock`), the
//! recorder and this benchmark's observer, which receive every message at
//! the same instant as the stabilizer — runs on the other CPUs, where it no
//! longer delays the loop's wake-ups. The ping-pong ceiling is placed like
//! the loop (both its processes on the loop's CPU), so that the ratio
//! compares like with like. [`PlacementChoice::Free`] leaves it all to the
//! scheduler, as a plain `ros2 launch` would.

use std::fmt;

use clap::ValueEnum;
use multirotor_ros::{sched::CpuSet, BoxError};

/// The user's choice (`--cpu-placement`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlacementChoice {
    /// The plant and the stabilizer on the first CPU this process may use;
    /// the allocator, the recorder and the observer on the others.
    Split,
    /// No affinity: wherever the scheduler puts them.
    Free,
}

/// Where each process of a run goes: split (see [`PlacementChoice::Split`])
/// or, without `split`, free.
#[derive(Debug, Clone, Copy)]
pub struct Placement {
    split: Option<Split>,
}

#[derive(Debug, Clone, Copy)]
struct Split {
    /// The plant and the stabilizer (and the ping-pong).
    loop_cpus: CpuSet,
    /// The allocator, the recorder, the observer.
    other_cpus: CpuSet,
}

/// The loop's busy nodes: the ones that wake each other every step.
const LOOP_NODES: [&str; 2] = ["plant_node", "stabilizer_node"];

/// Split `cpus` into the loop's CPU (the first) and the others; `None` with
/// fewer than two.
pub fn split(cpus: &[usize]) -> Option<(Vec<usize>, Vec<usize>)> {
    match cpus {
        [first, rest @ ..] if !rest.is_empty() => Some((vec![*first], rest.to_vec())),
        _ => None,
    }
}

impl Placement {
    /// No affinity set.
    pub const FREE: Placement = Placement { split: None };

    /// The placement for `choice` over the CPUs this thread may use: Split
    /// needs at least two of them (with one it is Free, said on stderr).
    pub fn choose(choice: PlacementChoice) -> Result<Placement, BoxError> {
        if choice == PlacementChoice::Free {
            return Ok(Placement::FREE);
        }
        let allowed = CpuSet::of_this_thread()
            .map_err(|e| format!("cannot read this process's CPU affinity: {e}"))?
            .cpus();
        match split(&allowed) {
            Some((loop_cpus, other_cpus)) => Ok(Placement {
                split: Some(Split {
                    loop_cpus: CpuSet::new(&loop_cpus)?,
                    other_cpus: CpuSet::new(&other_cpus)?,
                }),
            }),
            None => {
                eprintln!(
                    "loop_bench: one CPU allowed ({allowed:?}): --cpu-placement split needs two; \
                     running free"
                );
                Ok(Placement::FREE)
            }
        }
    }

    /// The CPUs for the process named `name` (a node binary, `bag`).
    pub fn for_process(&self, name: &str) -> Option<CpuSet> {
        if LOOP_NODES.contains(&name) {
            self.loop_cpus()
        } else {
            self.other_cpus()
        }
    }

    /// The CPUs of the loop (the one-process configuration, the ping-pong).
    pub fn loop_cpus(&self) -> Option<CpuSet> {
        self.split.map(|s| s.loop_cpus)
    }

    /// The CPUs of the instruments (this process: the observer).
    pub fn other_cpus(&self) -> Option<CpuSet> {
        self.split.map(|s| s.other_cpus)
    }

    /// For `--json`.
    pub fn to_json(self) -> serde_json::Value {
        match self.split {
            Some(s) => serde_json::json!({
                "kind": "split",
                "loop_cpus": s.loop_cpus.cpus(),
                "other_cpus": s.other_cpus.cpus(),
            }),
            None => serde_json::json!({ "kind": "free" }),
        }
    }
}

impl fmt::Display for Placement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.split {
            Some(s) => write!(
                f,
                "split: plant_node, stabilizer_node (one process: all three) and the ping-pong on CPU \
                 {}; allocator_node, bag record and the observer on CPU {}",
                s.loop_cpus, s.other_cpus
            ),
            None => f.write_str("free (no CPU affinity)"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loop_gets_the_first_cpu_the_rest_the_others() {
        assert_eq!(split(&[0, 1]), Some((vec![0], vec![1])));
        assert_eq!(split(&[2, 5, 7]), Some((vec![2], vec![5, 7])));
        assert_eq!(split(&[3]), None);
        assert_eq!(split(&[]), None);
        let p = Placement {
            split: Some(Split {
                loop_cpus: CpuSet::new(&[0]).unwrap(),
                other_cpus: CpuSet::new(&[1, 2]).unwrap(),
            }),
        };
        let cpus = |n| p.for_process(n).map(|s| s.cpus());
        assert_eq!(cpus("plant_node"), Some(vec![0]));
        assert_eq!(cpus("stabilizer_node"), Some(vec![0]));
        assert_eq!(cpus("allocator_node"), Some(vec![1, 2]));
        assert_eq!(cpus("bag"), Some(vec![1, 2]));
        assert!(Placement::FREE.for_process("plant_node").is_none());
    }
}
