"""The paper's evaluation protocol, for any simulator driven from Python: trot's episode rules
(worker/src/episode.rs, docs/physics.md) over a small simulator interface, so that PyBullet
here and the MuJoCo benchmark in bench/simulators run one loop, not copies of it.

An episode: the robot spawned in the gait's t = 0 pose, the motors holding that pose for the
settle, then the measured window, the motors commanded at every step the target angle (and
velocity) for the end of that step. The fitness is the base's displacement along the forward
axis over the window; the tracking error compares each target with the angle reached; the
robot fell if its torso's up axis tilted more than 60 degrees from where it started. A
simulator whose state stops being finite has diverged: an error, never a fitness.

A simulator here has reset(pose), drive(targets, velocities), step(), joint_angles(),
base() (the base's position) and base_orientation() (a quaternion x, y, z, w).
"""

import math

import numpy as np

from .episode import Gait, Outcome

# The torso counts as fallen once its up axis tilts more than 60 degrees (trot's FALLEN_UP_Z).
FALLEN_UP_Z = 0.5


class Diverged(Exception):
    """The simulation's state stopped being finite."""


def sample(robot, seed):
    """A gait drawn uniformly from the robot's bounds with numpy's generator `seed` (other
    draws than trot's ChaCha8 streams, from the same distribution)."""
    rng = np.random.default_rng(seed)
    draw = lambda bounds: tuple(rng.uniform(lo, hi) for lo, hi in bounds)  # noqa: E731
    joints = robot.joints
    return Gait(
        omega=rng.uniform(*robot.omega),
        amplitude=draw(j.amplitude for j in joints),
        phase=draw(j.phase for j in joints),
        offset=draw(j.offset for j in joints),
        joints=robot.joint_names,
    )


def up_z(orientation, start):
    """The world z of the torso's up axis, rotated by the base's turn since `start` (both
    quaternions x, y, z, w): 1 upright, 0 on its side."""
    x1, y1, z1, w1 = orientation
    x0, y0, z0, w0 = start
    # q = orientation * conjugate(start)
    x = w0 * x1 - x0 * w1 - y0 * z1 + z0 * y1
    y = w0 * y1 + x0 * z1 - y0 * w1 - z0 * x1
    return 1.0 - 2.0 * (x * x + y * y)


def _wrap(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


def run_episode(sim, gait, settings, forward):
    """One episode of `gait` on `sim` by `settings`, distance counted along the horizontal
    `forward` direction: an Outcome (its wall time left for the caller). Raises Diverged."""
    dt = 1.0 / settings.step_hz
    pose = gait.angles(0.0)
    sim.reset(pose)
    start_orientation = sim.base_orientation()
    sim.drive(pose, [0.0] * len(pose))
    for _ in range(settings.settle_steps):
        sim.step()
    start = np.array(sim.base())
    squared, largest, fell = 0.0, 0.0, False
    window = settings.window_steps
    for step in range(window):
        t = (step + 1) * dt
        targets = gait.angles(t)
        sim.drive(targets, gait.velocities(t))
        sim.step()
        for target, angle in zip(targets, sim.joint_angles()):
            error = abs(_wrap(target - angle))
            squared += error * error
            largest = max(largest, error)
        fell = fell or up_z(sim.base_orientation(), start_orientation) < FALLEN_UP_Z
    end = np.array(sim.base())
    if not (np.all(np.isfinite(end)) and math.isfinite(squared)):
        raise Diverged(f"the simulation diverged: base at {list(end)}")
    heading = np.array(forward, dtype=float)
    heading /= np.linalg.norm(heading)
    lateral = np.array([-heading[1], heading[0], 0.0])
    moved = end - start
    samples = max(window * len(gait.amplitude), 1)
    return Outcome(
        fitness=float(moved @ heading),
        lateral_drift=float(moved @ lateral),
        final_height=float(end[2]),
        fell=fell,
        tracking_rms_deg=math.degrees(math.sqrt(squared / samples)),
        tracking_max_deg=math.degrees(largest),
        steps=settings.total_steps,
    )
