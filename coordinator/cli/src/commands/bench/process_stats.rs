//! What a process (the coordinator, or a worker for `trot bench worker`) costs, read from
//! /proc: its CPU time so far (user and system, every thread) and its memory. Shared by the
//! benches that measure real processes (coordinator, faults, memory, worker).

use anyhow::Context;
use trot_harness::Cluster;

/// Seconds of CPU (user + system, all threads) process `pid` has used.
pub fn cpu_seconds(pid: u32) -> anyhow::Result<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .with_context(|| format!("reading /proc/{pid}/stat"))?;
    // The command name, in parentheses, may hold spaces: the fields counted from after it.
    let fields: Vec<&str> = stat
        .rsplit_once(')')
        .map(|(_, rest)| rest.split_whitespace().collect())
        .unwrap_or_default();
    let ticks = |at: usize| -> anyhow::Result<u64> {
        fields
            .get(at)
            .and_then(|f| f.parse().ok())
            .with_context(|| format!("/proc/{pid}/stat has no CPU time field {at}"))
    };
    // utime and stime: fields 14 and 15 of stat(5), 11 and 12 after the name.
    let total = ticks(11)? + ticks(12)?;
    Ok(total as f64 / rustix::param::clock_ticks_per_second() as f64)
}

/// Process `pid`'s resident memory now (VmRSS) and at its peak (VmHWM), in KiB.
pub fn memory_kib(pid: u32) -> anyhow::Result<(u64, u64)> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))
        .with_context(|| format!("reading /proc/{pid}/status"))?;
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.split_whitespace().next()?.parse::<u64>().ok())
            .unwrap_or(0)
    };
    Ok((field("VmRSS:"), field("VmHWM:")))
}

/// The coordinator's resident and peak memory (KiB).
pub(super) fn coordinator_memory(cluster: &Cluster) -> anyhow::Result<(u64, u64)> {
    let pid = cluster.coordinator_pid().context("the coordinator's pid")?;
    memory_kib(pid)
}

#[cfg(test)]
mod tests {
    use std::time::{Duration, Instant};

    #[test]
    fn this_process_s_cpu_time_grows_while_it_computes() {
        let pid = std::process::id();
        let before = super::cpu_seconds(pid).unwrap();
        let deadline = Instant::now() + Duration::from_secs(10);
        let mut x = 0u64;
        while super::cpu_seconds(pid).unwrap() <= before {
            assert!(
                Instant::now() < deadline,
                "no CPU time counted in 10 s of work"
            );
            for _ in 0..1_000_000 {
                x = std::hint::black_box(x.wrapping_add(1));
            }
        }
    }
}
