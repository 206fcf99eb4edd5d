"""trot, MuJoCo and PyBullet on one robot (the paper's by default), side by side in one run:
CPU seconds per evaluation of each and trot's time as a fraction of MuJoCo's, beside the
target of issue 13 (at most 0.8).

Every simulator runs the same protocol (protocol.py: 1/240 s steps, 120 settling and 2,400
measured steps, robot-ground contacts only, hulls of at most 48 vertices, one thread) on
`--evaluations` seeded random gaits, and the simulators take turns, `--rounds` times, so that
other work on a shared machine weighs on each alike; each figure is the median over rounds.

CPU time, not wall time, is the figure compared. trot's is its process's user + system time
(`trot bench sim` reports wall time only), without the loading: (CPU of `--evaluations N+1`
- CPU of `--evaluations 1`) / N. MuJoCo's and PyBullet's are this process's CPU time per
episode (PyBullet's includes the Python calls that drive its motors every step, as the
paper's code makes them).

Usage (from the repository root, in the venv of README.md, after `cargo build --release`):
    python bench/simulators/side_by_side.py [--evaluations 20] [--rounds 3] [--trot target/release/trot]
"""

import argparse
import json
import os
import resource
import statistics
import subprocess

from other_simulators import HEADER, add_protocol_arguments, measure, row, simulator
from protocol import REPO, Robot

# Issue 13: trot's CPU time per evaluation at most this fraction of MuJoCo's.
TARGET_RATIO = 0.8


def default_trot():
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(REPO, "target"))
    return os.path.join(target, "release", "trot")


def children_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def trot_bench(trot, args, evaluations):
    """`trot bench sim --json` on the robot: (its report, the CPU seconds it took)."""
    before = children_cpu()
    output = subprocess.run(
        [
            trot, "bench", "sim", "--json",
            "--robot", os.path.dirname(os.path.abspath(args.robot)),
            "--evaluations", str(evaluations),
            "--seed", str(args.seed),
            "--duration", str(args.duration),
            "--settle", str(args.settle),
            "--step-hz", str(args.step_hz),
        ],
        check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(output)[0], children_cpu() - before


def trot_cpu_per_evaluation(trot, args):
    """trot's CPU seconds per evaluation, loading excluded, and its report of the N gaits."""
    _, loading = trot_bench(trot, args, 1)
    report, total = trot_bench(trot, args, args.evaluations + 1)
    return (total - loading) / args.evaluations, report


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_protocol_arguments(parser)
    parser.add_argument("--rounds", type=int, default=3, help="turns each simulator takes")
    parser.add_argument("--simulators", default="mujoco,pybullet", help="besides trot")
    parser.add_argument("--trot", default=default_trot(), help="the trot binary")
    args = parser.parse_args()
    robot = Robot.load(args.robot)
    names = [n for n in args.simulators.split(",") if n]
    sims = {name: simulator(name, robot, args.step_hz, args.mujoco_stiffness) for name in names}
    cpu = {name: [] for name in ["trot", *names]}
    last = {}
    for turn in range(args.rounds):
        seconds, report = trot_cpu_per_evaluation(args.trot, args)
        cpu["trot"].append(seconds)
        last["trot"] = report
        for name, sim in sims.items():
            r = measure(sim, robot, args.evaluations, args.seed, args.settle, args.duration, args.step_hz)
            cpu[name].append(r["cpu_s"])
            last[name] = r
        print(f"round {turn + 1}: " + ", ".join(f"{n} {s[-1]:.4f} s" for n, s in cpu.items()), flush=True)

    print(
        f"\n{args.evaluations} seeded random gaits x {args.rounds} rounds, {args.duration} s window, "
        f"{args.settle} s settle, {args.step_hz} Hz, one thread; CPU s per evaluation, median of rounds"
    )
    t = last["trot"]
    print(f"{'simulator':<10} {'cpu s':>7}   tracking deg (median / worst)")
    print(
        f"{'trot':<10} {statistics.median(cpu['trot']):>7.4f}   "
        f"{t['tracking_rms_median_deg']:.2f} / {t['tracking_rms_max_deg']:.2f}"
    )
    for name in names:
        print(f"{name:<10} {statistics.median(cpu[name]):>7.4f}   {last[name]['tracking_deg']:.2f} (median)")
    if "mujoco" in cpu:
        ratio = statistics.median(cpu["trot"]) / statistics.median(cpu["mujoco"])
        verdict = "met" if ratio <= TARGET_RATIO else "missed"
        print(f"\ntrot / mujoco = {ratio:.2f} (target at most {TARGET_RATIO}: {verdict})")
    if names:
        print(f"\nlast round of the other simulators, as other_simulators.py prints it:\n{HEADER}")
        for name in names:
            print(row(name, last[name]))


if __name__ == "__main__":
    main()
