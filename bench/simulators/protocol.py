"""trot's episode protocol for the benchmark, from the trot_evaluator package (worker/python),
whose PyBullet workers run the same loop: a robot bundle's manifest, seeded random gaits from
its bounds, and one timed evaluation.

The protocol (docs/physics.md, trot_evaluator.protocol): the robot spawned in the gait's t = 0
pose at the manifest's height and orientation, motors holding that pose for the settle (0.5 s),
then following theta_j(t) = c_j + a_j sin(omega t + b_j) for the window (10 s) at 240 Hz, one
thread. The gaits are drawn with numpy, not trot's ChaCha8 streams, so they are other gaits from
the same distribution: the times compare, the distances walked are of other gaits.
"""

import math
import os
import time

from trot_evaluator import Robot, Settings
from trot_evaluator.protocol import Diverged, run_episode, sample

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
PAPER_ROBOT = os.path.join(REPO, "robots", "urdf-assembly", "robot.toml")

__all__ = ["PAPER_ROBOT", "REPO", "Robot", "episode", "sample"]


def episode(sim, robot, gait, settle, duration, step_hz):
    """One evaluation on `sim`: (wall time s, forward displacement m, RMS tracking error
    degrees, whether it diverged, CPU time s)."""
    started, cpu_started = time.perf_counter(), time.process_time()
    settings = Settings(duration=duration, settle=settle, step_hz=step_hz)
    try:
        outcome = run_episode(sim, gait, settings, robot.spawn.forward)
        distance, tracking, diverged = outcome.fitness, outcome.tracking_rms_deg, False
    except Diverged:
        distance, tracking, diverged = math.nan, math.nan, True
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    return wall, distance, tracking, diverged, cpu
