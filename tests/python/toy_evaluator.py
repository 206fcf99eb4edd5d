"""A pure-Python evaluator for tests/evaluators.rs: no simulator, a fitness any reader can
recompute from the gait, the sum of its amplitudes plus a hundredth of its omega, added in that
order (the test recomputes it in Rust, bit for bit).

TROT_TOY_SECONDS makes each evaluation take that long (a stand-in for a slow simulator, so
that a test can stop a worker with tasks in progress); TROT_TOY_FAIL_OMEGA_BELOW makes gaits
slower than that omega raise, as a candidate the simulator cannot evaluate would.
"""

import os
import time

from trot_evaluator import Outcome


def toy_fitness(gait):
    fitness = 0.0
    for amplitude in gait.amplitude:
        fitness += amplitude
    return fitness + gait.omega * 0.01


def evaluate(robot, gait, settings):
    seconds = float(os.environ.get("TROT_TOY_SECONDS", "0"))
    if seconds:
        time.sleep(seconds)
    fail_below = float(os.environ.get("TROT_TOY_FAIL_OMEGA_BELOW", "0"))
    if gait.omega < fail_below:
        raise ValueError(f"omega {gait.omega} is below {fail_below}")
    assert len(gait.amplitude) == len(robot.joints), "one amplitude per driven joint"
    return Outcome(fitness=toy_fitness(gait), final_height=0.2)


evaluate.capabilities = ["simulator=toy"]
evaluate.identity = "tests/python/toy_evaluator.py 1"
