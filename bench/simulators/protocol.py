"""trot's episode protocol for other simulators: a robot bundle's manifest, seeded random gaits
from its bounds, and one evaluation of a gait by `trot bench sim`'s rules.

The protocol (docs/physics.md): the robot spawned in the gait's t = 0 pose at the manifest's
height and orientation, motors holding that pose for the settle (0.5 s), then following
theta_j(t) = c_j + a_j sin(omega t + b_j) for the window (10 s) at 240 Hz, one thread. The
gaits are drawn with numpy, not trot's ChaCha8 streams, so they are other gaits from the same
distribution: the times compare, the distances walked are of other gaits.
"""

import math
import os
import time
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
PAPER_ROBOT = os.path.join(REPO, "robots", "urdf-assembly", "robot.toml")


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
    """Every driven joint's target angle and angular velocity at time t."""
    omega, a, b, c = gait
    return c + a * np.sin(omega * t + b), a * omega * np.cos(omega * t + b)


def episode(sim, robot, gait, settle, duration, step_hz):
    """One evaluation on `sim` (reset, drive, step, joint_angles, base, diverged): (wall time s,
    forward displacement m, RMS tracking error degrees, whether it diverged, CPU time s)."""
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
