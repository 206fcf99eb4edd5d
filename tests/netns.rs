//! Workers on other hosts, cut off by the network rather than killed. Each worker runs in a
//! Linux network namespace of its own, joined by a veth pair to a bridge on this host that holds
//! the coordinator's address, so everything it says crosses a real (virtual) link. Mid-run one
//! worker is partitioned silently (its bridge port stops forwarding: both links stay up and no
//! one gets an error or a reset, so the coordinator can only notice through the lease timeout)
//! and another loses its link (carrier down). The run must end exactly as an undisturbed one,
//! with every round and evaluation stored once; once the network is back, both workers must be
//! at work again by themselves. Needs root and `ip netns` (iproute2): without them it says so
//! and skips (under CI it fails).

use crate::support::{
    Cluster, PATIENCE, coordinator, counts_of, results_of, skip, temp_dir, undisturbed, worker_name,
};
use serde_json::Value;
use std::process::Command;
use std::time::{Duration, Instant};

const WORKERS: usize = 3;
/// 60 rounds of 6 candidates: the cuts happen in the first dozen.
const SPEC: &str = "--evaluations 360 --candidates 6 --seed 23 --duration 4";

/// Runs `ip` with `args`; `Err` has the command and what it said.
fn ip(args: &[&str]) -> Result<(), String> {
    let output = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if output.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&output.stderr).trim()
        ))
    }
}

/// A bridge on this host with the coordinator's address and, per worker, a namespace whose veth
/// pair is a port of the bridge. Names and the /24 come from the process id, so concurrent test
/// processes do not collide; all of it is removed on drop, also after a panic.
struct Network {
    bridge: String,
    /// The host side of each worker's veth pair.
    ports: Vec<String>,
    namespaces: Vec<String>,
    /// The first three bytes of the /24, as "10.a.b".
    prefix: String,
}

impl Network {
    /// The network, or `None` once the test skips, saying why this process may not make one
    /// (not root, no `ip`, a sandbox that forbids namespaces); under CI that fails the test.
    fn create(workers: usize) -> Option<Network> {
        Network::try_create(workers)
            .inspect_err(|why| skip(format_args!("network namespaces (root, iproute2): {why}")))
            .ok()
    }

    fn try_create(workers: usize) -> Result<Network, String> {
        let status = std::fs::read_to_string("/proc/self/status").map_err(|e| e.to_string())?;
        let uid = status
            .lines()
            .find_map(|l| l.strip_prefix("Uid:"))
            .and_then(|ids| ids.split_whitespace().nth(1))
            .unwrap_or("unknown");
        if uid != "0" {
            return Err(format!("not root (effective uid {uid})"));
        }
        let pid = std::process::id();
        let mut network = Network {
            bridge: format!("trot{pid}b"),
            ports: Vec::new(),
            namespaces: Vec::new(),
            prefix: format!("10.{}.{}", 128 + (pid >> 8) % 128, pid & 255),
        };
        for i in 0..workers {
            let namespace = format!("trot-{pid}-{i}");
            ip(&["netns", "add", &namespace])?;
            network.namespaces.push(namespace);
        }
        let address = format!("{}/24", network.coordinator_address());
        ip(&["link", "add", &network.bridge, "type", "bridge"])?;
        ip(&["addr", "add", &address, "dev", &network.bridge])?;
        ip(&["link", "set", &network.bridge, "up"])?;
        for (i, namespace) in network.namespaces.iter().enumerate() {
            let (port, peer) = (format!("trot{pid}h{i}"), format!("trot{pid}n{i}"));
            let peer_address = format!("{}.{}/24", network.prefix, i + 2);
            ip(&[
                "link", "add", &port, "type", "veth", "peer", "name", &peer, "netns", namespace,
            ])?;
            network.ports.push(port.clone());
            ip(&["link", "set", &port, "master", &network.bridge, "up"])?;
            ip(&["-n", namespace, "addr", "add", &peer_address, "dev", &peer])?;
            ip(&["-n", namespace, "link", "set", &peer, "up"])?;
            ip(&["-n", namespace, "link", "set", "lo", "up"])?;
        }
        Ok(network)
    }

    fn coordinator_address(&self) -> String {
        format!("{}.1", self.prefix)
    }

    /// Stops (or resumes) forwarding on worker `i`'s bridge port: a silent partition.
    fn partition(&self, i: usize, cut: bool) {
        let state = if cut { "0" } else { "3" }; // disabled, forwarding
        let status = Command::new("bridge")
            .args(["link", "set", "dev", &self.ports[i], "state", state])
            .status()
            .expect("running bridge");
        assert!(status.success(), "bridge link set {} failed", self.ports[i]);
    }

    /// Takes worker `i`'s link down (its side loses carrier) or up again.
    fn set_link(&self, i: usize, up: bool) {
        ip(&[
            "link",
            "set",
            &self.ports[i],
            if up { "up" } else { "down" },
        ])
        .unwrap();
    }
}

impl Drop for Network {
    fn drop(&mut self) {
        // Deleting one side of a veth pair deletes both, at once (a namespace goes lazily).
        for link in self.ports.iter().chain([&self.bridge]) {
            ip(&["link", "del", link]).ok();
        }
        for namespace in &self.namespaces {
            ip(&["netns", "del", namespace]).ok();
        }
    }
}

/// Whether worker `name` has evaluated something since the listing `before`: one of its sessions
/// (the same stream or a new one) has evaluations it did not have then.
fn back_at_work(now: &[Value], before: &[Value], name: &str) -> bool {
    let sessions = |list: &[Value]| -> Vec<(Value, u64)> {
        list.iter()
            .filter(|w| w["name"] == name)
            .map(|w| (w["id"].clone(), w["evaluations"].as_u64().unwrap_or(0)))
            .collect()
    };
    let earlier = sessions(before);
    sessions(now)
        .into_iter()
        .any(|session| session.1 > 0 && !earlier.contains(&session))
}

#[test]
fn workers_cut_off_by_the_network_change_nothing_and_come_back() {
    let Some(network) = Network::create(WORKERS) else {
        return;
    };
    let expected = undisturbed(&[SPEC]).remove(0);
    let total = expected["total_rounds"].as_u64().unwrap();

    let listen = format!("{}:0", network.coordinator_address());
    let config = coordinator()
        .listen(listen)
        .args(["--insecure", "--lease-timeout", "1"]);
    let mut cluster = Cluster::start_from(config, 0);
    // Each host has its own cache, so each fetches the robot over its own link.
    let caches: Vec<_> = (0..WORKERS).map(|_| temp_dir()).collect();
    for (namespace, cache) in network.namespaces.iter().zip(&caches) {
        let cache = cache.path().to_str().unwrap();
        cluster.add_worker_via(&["ip", "netns", "exec", namespace], &["--cache", cache]);
    }
    let id = cluster.create_run(SPEC);
    cluster.wait_for_round(&id, 3);

    // Worker 0 goes silent: a task it holds comes back only when its lease expires.
    let cut_at = cluster.run_status(&id)["round"].as_u64().unwrap();
    assert!(cut_at + 6 < total, "cut at round {cut_at} of {total}");
    network.partition(0, true);
    cluster.wait_for_round(&id, cut_at + 3);

    // Worker 1's link goes down as well: the run goes on with worker 2 alone.
    let down_at = cluster.run_status(&id)["round"].as_u64().unwrap();
    network.set_link(1, false);
    cluster.wait_for_round(&id, down_at + 3);

    // Both come back by themselves; a second, long run makes sure there is work for them.
    let before = cluster.workers();
    network.partition(0, false);
    network.set_link(1, true);
    let restored = Instant::now();
    let more = cluster.create_run("--evaluations 60000 --candidates 6");
    let mut pending = vec![worker_name(0), worker_name(1)];
    while !pending.is_empty() {
        assert!(
            restored.elapsed() < Duration::from_secs(60),
            "{pending:?} not back at work 60 s after the network came back"
        );
        std::thread::sleep(Duration::from_millis(50));
        let now = cluster.workers();
        pending.retain(|name| {
            let back = back_at_work(&now, &before, name);
            if back {
                let after = restored.elapsed().as_secs_f64();
                println!("{name} back at work {after:.2} s after the network came back");
            }
            !back
        });
    }
    assert!(cluster.client(&["run", "cancel", &more]).status.success());

    let run = cluster.wait_for_end(&id, PATIENCE);
    assert_eq!(run["state"], "succeeded", "{run}");
    assert_eq!(results_of(&run), results_of(&expected));
    assert_eq!(cluster.stored(&id), counts_of(&expected), "the store");
    // Figures, not checks: the cuts show as rounds that waited for a lease to expire.
    let rounds = run["rounds"].as_array().unwrap();
    let wall = |r: &Value| r["times"]["wall"].as_f64().unwrap();
    let slowest = |from: u64| {
        rounds
            .iter()
            .filter(|r| (from + 1..=from + 3).contains(&r["round"].as_u64().unwrap()))
            .map(wall)
            .fold(0.0, f64::max)
    };
    let mut sorted: Vec<f64> = rounds.iter().map(wall).collect();
    sorted.sort_by(f64::total_cmp);
    println!(
        "slowest round after the silent partition {:.2} s, after the link went down {:.2} s \
         (lease timeout 1 s; median round {:.3} s)",
        slowest(cut_at),
        slowest(down_at),
        sorted[sorted.len() / 2]
    );
}
