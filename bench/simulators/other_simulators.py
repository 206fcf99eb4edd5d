"""Seconds per evaluation of a robot (the paper's by default) in PyBullet and MuJoCo, by
`trot bench sim`'s protocol (protocol.py); bench/simulators/README.md says how to run it and
docs/physics.md quotes its figures.

Each simulator loads the robot once; an episode resets it and steps (as trot builds each
episode from a template made once per robot). Collisions are robot-ground only, as in trot and
in PyBullet's default for URDFs. The figures are the median wall time of an episode and, for a
machine busy with other work, the median CPU time of this process per episode.

Usage (from the repository root, in the venv of README.md):
    python bench/simulators/other_simulators.py [--evaluations 20] [--simulators pybullet,mujoco]
"""

import argparse
import statistics

import numpy as np

from trot_evaluator.pybullet import PyBullet

from protocol import PAPER_ROBOT, Robot, episode, sample


class MuJoCo:
    """MuJoCo's URDF import with a free base, a ground plane and a position actuator per driven
    joint (`stiffness`, the manifest's damping and force cap), implicit-in-velocity integration.

    MuJoCo's position actuator is explicit in position: at 240 Hz the manifest's 1000 N m/rad
    diverged on some gaits of the paper's light legs, so the stiffness is its own option."""

    name = "mujoco"

    def __init__(self, robot, step_hz, stiffness):
        import mujoco

        import mujoco_model

        self.mj = mujoco
        spec = mujoco_model.spec(robot, step_hz, stiffness)
        base = spec.worldbody.first_body()
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.qpos = [self.model.joint(n).qposadr[0] for n in robot.joint_names]
        roll, pitch, yaw = robot.spawn.rpy
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, [roll, pitch, yaw], "XYZ")
        self.spawn = np.concatenate([[0, 0, robot.spawn.height], quat])
        self.base_id = self.model.body(base.name).id

    def reset(self, pose):
        self.mj.mj_resetData(self.model, self.data)
        self.data.qpos[:7] = self.spawn
        self.data.qpos[self.qpos] = pose
        self.data.ctrl[:] = pose
        self.mj.mj_forward(self.model, self.data)

    def drive(self, target, velocity):
        self.data.ctrl[:] = target

    def step(self):
        self.mj.mj_step(self.model, self.data)

    def joint_angles(self):
        return self.data.qpos[self.qpos]

    def base(self):
        # MuJoCo resets a diverged state and counts a warning rather than failing: NaN then.
        if self.data.warning[self.mj.mjtWarning.mjWARN_BADQACC].number > 0:
            return np.full(3, np.nan)
        return self.data.xipos[self.base_id].copy()

    def base_orientation(self):
        w, x, y, z = self.data.xquat[self.base_id]
        return x, y, z, w


def simulator(name, robot, step_hz, mujoco_stiffness):
    """The simulator called `name` (pybullet or mujoco), with the robot loaded."""
    if name == "pybullet":
        return PyBullet(robot, step_hz)
    if name == "mujoco":
        return MuJoCo(robot, step_hz, mujoco_stiffness)
    raise SystemExit(f"unknown simulator {name!r}: pybullet or mujoco")


def measure(sim, robot, evaluations, seed, settle, duration, step_hz):
    """`evaluations` seeded gaits on `sim`: a row of medians (see HEADER)."""
    runs = [
        episode(sim, robot, sample(robot, seed + i), settle, duration, step_hz)
        for i in range(evaluations)
    ]
    walls = [r[0] for r in runs]
    return {
        "median_s": statistics.median(walls),
        "min_s": min(walls),
        "max_s": max(walls),
        "cpu_s": statistics.median(r[4] for r in runs),
        "tracking_deg": statistics.median(r[2] for r in runs),
        "median_m": statistics.median(r[1] for r in runs),
        "diverged": sum(r[3] for r in runs),
    }


HEADER = (
    f"{'simulator':<10} {'median s':>9} {'min s':>7} {'max s':>7} {'cpu s':>7} "
    f"{'tracking deg':>13} {'median m':>9} {'diverged':>9}"
)


def row(name, r):
    """One line of the table under HEADER."""
    return (
        f"{name:<10} {r['median_s']:>9.3f} {r['min_s']:>7.3f} {r['max_s']:>7.3f} {r['cpu_s']:>7.3f} "
        f"{r['tracking_deg']:>13.2f} {r['median_m']:>9.3f} {r['diverged']:>9}"
    )


def add_protocol_arguments(parser):
    """The options other_simulators.py and side_by_side.py share."""
    parser.add_argument("--robot", default=PAPER_ROBOT, help="a robot.toml (default: the paper's robot)")
    parser.add_argument("--evaluations", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1, help="gait i is drawn with seed + i")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--settle", type=float, default=0.5)
    parser.add_argument("--step-hz", type=float, default=240.0)
    parser.add_argument(
        "--mujoco-stiffness", type=float, default=300.0, help="MuJoCo's actuator gain (N m/rad)"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_protocol_arguments(parser)
    parser.add_argument("--simulators", default="pybullet,mujoco")
    args = parser.parse_args()
    robot = Robot.load(args.robot)
    print(
        f"{args.evaluations} seeded random gaits, {args.duration} s window, {args.settle} s settle, "
        f"{args.step_hz} Hz, one thread"
    )
    print(HEADER)
    for name in args.simulators.split(","):
        sim = simulator(name, robot, args.step_hz, args.mujoco_stiffness)
        r = measure(sim, robot, args.evaluations, args.seed, args.settle, args.duration, args.step_hz)
        print(row(name, r))


if __name__ == "__main__":
    main()
