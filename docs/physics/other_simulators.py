"""Seconds per evaluation of the paper's robot in PyBullet and MuJoCo, by `trot bench sim`'s protocol.

docs/physics.md quotes this script's output beside `trot bench sim`. Same protocol: seeded
gaits drawn uniformly from the robot's bounds (robots/urdf-assembly/robot.toml), the robot spawned
in the gait's t = 0 pose at the manifest's height and orientation, motors holding that pose
for the settle (0.5 s), then following theta_j(t) = c_j + a_j sin(omega t + b_j) for the
window (10 s) at 240 Hz, one thread; the figures are the median wall time of an episode and,
for a machine busy with other work, the median CPU time of this process per episode. Each
simulator loads the robot once; an episode resets it and steps (as trot builds each episode
from a template made once per robot). Collisions are robot-ground only, as in trot and in
PyBullet's default for URDFs.

The gaits are drawn with numpy, not trot's ChaCha8 streams, so they are other gaits from the
same distribution: the times compare, the distances walked are of other gaits.

Usage (from the repository root):
    python3 -m venv /tmp/trot-sims && /tmp/trot-sims/bin/pip install -r docs/physics/requirements.txt
    /tmp/trot-sims/bin/python docs/physics/other_simulators.py [--evaluations 20] [--simulators pybullet,mujoco]
"""

import argparse
import math
import os
import statistics
import time
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER_ROBOT = os.path.join(HERE, "..", "..", "robots", "urdf-assembly", "robot.toml")


class Robot:
    """The manifest's URDF, driven joints in gait order, their bounds, spawn pose and motor."""

    def __init__(self, manifest_path):
        with open(manifest_path, "rb") as f:
            manifest = tomllib.load(f)
        folder = os.path.dirname(os.path.abspath(manifest_path))
        self.urdf = os.path.normpath(os.path.join(folder, manifest["urdf"]))
        self.omega = manifest.get("omega", [0.5, 10.0])
        self.joints = [j["name"] for j in manifest["joint"]]
        self.amplitude = [j["amplitude"] for j in manifest["joint"]]
        self.phase = [j.get("phase", [0.0, 2 * math.pi]) for j in manifest["joint"]]
        self.offset = [j["offset"] for j in manifest["joint"]]
        self.height = manifest["spawn"]["height"]
        self.rpy = manifest["spawn"].get("rpy", [0.0, 0.0, 0.0])
        self.forward = np.array(manifest["spawn"].get("forward", [1.0, 0.0, 0.0]))
        self.stiffness = manifest["motor"]["stiffness"]
        self.damping = manifest["motor"]["damping"]
        self.max_force = manifest["motor"]["max_force"]

    def sample(self, seed):
        """A gait drawn uniformly from the bounds: (omega, amplitudes, phases, offsets)."""
        rng = np.random.default_rng(seed)
        draw = lambda bounds: np.array([rng.uniform(lo, hi) for lo, hi in bounds])
        return (
            rng.uniform(*self.omega),
            draw(self.amplitude),
            draw(self.phase),
            draw(self.offset),
        )


def angles(gait, t):
    omega, a, b, c = gait
    return c + a * np.sin(omega * t + b), a * omega * np.cos(omega * t + b)


class PyBullet:
    """The paper's simulator: position motors capped at the manifest's force (the paper's 100)."""

    name = "pybullet"

    def __init__(self, robot, step_hz):
        import pybullet as p

        self.p = p
        self.client = p.connect(p.DIRECT)
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        p.setTimeStep(1.0 / step_hz, physicsClientId=self.client)
        import pybullet_data

        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        p.loadURDF("plane.urdf", physicsClientId=self.client)
        self.orientation = p.getQuaternionFromEuler(robot.rpy)
        self.body = p.loadURDF(
            robot.urdf,
            [0, 0, robot.height],
            self.orientation,
            physicsClientId=self.client,
        )
        names = {
            p.getJointInfo(self.body, i, physicsClientId=self.client)[1].decode(): i
            for i in range(p.getNumJoints(self.body, physicsClientId=self.client))
        }
        self.joints = [names[n] for n in robot.joints]
        self.forces = [robot.max_force] * len(self.joints)
        self.height = robot.height

    def reset(self, pose):
        p = self.p
        p.resetBasePositionAndOrientation(
            self.body, [0, 0, self.height], self.orientation, physicsClientId=self.client
        )
        p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        for joint, angle in zip(self.joints, pose):
            p.resetJointState(self.body, joint, angle, 0.0, physicsClientId=self.client)

    def drive(self, target, velocity):
        self.p.setJointMotorControlArray(
            self.body,
            self.joints,
            self.p.POSITION_CONTROL,
            targetPositions=list(target),
            targetVelocities=list(velocity),
            forces=self.forces,
            physicsClientId=self.client,
        )

    def step(self):
        self.p.stepSimulation(physicsClientId=self.client)

    def joint_angles(self):
        states = self.p.getJointStates(self.body, self.joints, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def base(self):
        return np.array(self.p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)[0])

    def diverged(self):
        return not np.all(np.isfinite(self.base()))


class MuJoCo:
    """MuJoCo's URDF import with a free base, a ground plane and a position actuator per driven
    joint (`stiffness`, the manifest's damping and force cap), implicit-in-velocity integration.

    MuJoCo's position actuator is explicit in position: at 240 Hz the manifest's 1000 N m/rad
    diverged on some gaits of the paper's light legs, so the stiffness is its own option."""

    name = "mujoco"

    def __init__(self, robot, step_hz, stiffness):
        import mujoco

        self.mj = mujoco
        with open(robot.urdf) as f:
            urdf = f.read()
        # MuJoCo reads its compiler options from a <mujoco> element inside the URDF.
        folder = os.path.dirname(robot.urdf)
        options = f'<mujoco><compiler meshdir="{folder}" strippath="false" discardvisual="true" fusestatic="false"/></mujoco>'
        head, rest = urdf.split("<robot", 1)
        tag_end = rest.index(">") + 1
        spec = mujoco.MjSpec.from_string(head + "<robot" + rest[:tag_end] + options + rest[tag_end:])
        spec.option.timestep = 1.0 / step_hz
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        base = spec.worldbody.first_body()
        base.add_freejoint()
        for geom in spec.geoms:
            geom.contype, geom.conaffinity = 1, 0  # robot-ground contacts only
        spec.worldbody.add_geom(
            type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], contype=0, conaffinity=1
        )
        for name in robot.joints:
            actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            actuator.set_to_position(kp=stiffness, kv=robot.damping)
            actuator.forcelimited = True
            actuator.forcerange = [-robot.max_force, robot.max_force]
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.qpos = [self.model.joint(n).qposadr[0] for n in robot.joints]
        roll, pitch, yaw = robot.rpy
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, [roll, pitch, yaw], "XYZ")
        self.spawn = np.concatenate([[0, 0, robot.height], quat])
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

    def diverged(self):
        # MuJoCo resets a diverged state and counts a warning rather than failing.
        return self.data.warning[self.mj.mjtWarning.mjWARN_BADQACC].number > 0

    def joint_angles(self):
        return self.data.qpos[self.qpos]

    def base(self):
        return self.data.xipos[self.base_id].copy()


def episode(sim, robot, gait, settle, duration, step_hz):
    """One evaluation: (wall time s, forward displacement m, RMS tracking error degrees,
    whether the simulation diverged, CPU time s)."""
    started, cpu_started = time.perf_counter(), time.process_time()
    dt = 1.0 / step_hz
    pose, _ = angles(gait, 0.0)
    sim.reset(pose)
    sim.drive(pose, np.zeros_like(pose))
    for _ in range(round(settle * step_hz)):
        sim.step()
    start = sim.base()
    squared, samples = 0.0, 0
    for step in range(round(duration * step_hz)):
        target, velocity = angles(gait, (step + 1) * dt)
        sim.drive(target, velocity)
        sim.step()
        error = (target - sim.joint_angles() + math.pi) % (2 * math.pi) - math.pi
        squared += float(error @ error)
        samples += len(error)
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    distance = float((sim.base() - start) @ robot.forward)
    return wall, distance, math.degrees(math.sqrt(squared / samples)), sim.diverged(), cpu


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default=PAPER_ROBOT, help="a robot.toml (default: the paper's robot)")
    parser.add_argument("--evaluations", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1, help="gait i is drawn with seed + i")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--settle", type=float, default=0.5)
    parser.add_argument("--step-hz", type=float, default=240.0)
    parser.add_argument("--simulators", default="pybullet,mujoco")
    parser.add_argument(
        "--mujoco-stiffness", type=float, default=300.0, help="MuJoCo's actuator gain (N m/rad)"
    )
    args = parser.parse_args()
    robot = Robot(args.robot)
    kinds = {
        "pybullet": lambda: PyBullet(robot, args.step_hz),
        "mujoco": lambda: MuJoCo(robot, args.step_hz, args.mujoco_stiffness),
    }
    print(
        f"{args.evaluations} seeded random gaits, {args.duration} s window, {args.settle} s settle, "
        f"{args.step_hz} Hz, one thread"
    )
    print(
        f"{'simulator':<10} {'median s':>9} {'min s':>7} {'max s':>7} {'cpu s':>7} "
        f"{'tracking deg':>13} {'median m':>9} {'diverged':>9}"
    )
    for name in args.simulators.split(","):
        sim = kinds[name]()
        runs = [
            episode(sim, robot, robot.sample(args.seed + i), args.settle, args.duration, args.step_hz)
            for i in range(args.evaluations)
        ]
        walls = [r[0] for r in runs]
        print(
            f"{name:<10} {statistics.median(walls):>9.3f} {min(walls):>7.3f} {max(walls):>7.3f} "
            f"{statistics.median(r[4] for r in runs):>7.3f} "
            f"{statistics.median(r[2] for r in runs):>13.2f} {statistics.median(r[1] for r in runs):>9.3f} "
            f"{sum(r[3] for r in runs):>9}"
        )


if __name__ == "__main__":
    main()
