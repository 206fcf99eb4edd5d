"""A STAND-IN FOR HARDWARE, for tests/physical.rs: an evaluator that pretends to drive a real
robot (it offers robot=physical:standin) without any robot or simulator. Nothing here is
physics: it exists to exercise trot's trial flow (approval, operator fitness, invalid trials,
restarts) with a real `trot-evaluator` process.

- Its fitness is noisy, as a real robot's is: a simple deterministic function of the gait (the
  sum of its amplitudes plus a hundredth of its omega) plus Gaussian noise (sd 0.01 m) drawn
  from a generator seeded with TROT_STANDIN_SEED (default 1) and the number of the trial.
- It appends one line per trial it performs to the file TROT_STANDIN_LOG (if set): the run, the
  round, the candidate, the coordinator's task id, "valid" or "invalid", and the fitness, space
  separated, so that a test can tell which trials the "robot" performed, and how often.
- Every TROT_STANDIN_INVALID_EVERY-th trial it performs (default 4; 0: none) it reports invalid
  ("the stand-in fell off the mat"), as an evaluator whose robot fell or whose tracker lost it
  would.
"""

import os
import random
import threading

from trot_evaluator import InvalidTrial, Outcome

_lock = threading.Lock()
_performed = 0


def gait_fitness(gait):
    """The noiseless fitness of a gait."""
    fitness = 0.0
    for amplitude in gait.amplitude:
        fitness += amplitude
    return fitness + gait.omega * 0.01


def evaluate(robot, gait, settings, task):
    global _performed
    with _lock:
        _performed += 1
        number = _performed
    seed = int(os.environ.get("TROT_STANDIN_SEED", "1"))
    noise = random.Random(seed * 1_000_003 + number).gauss(0.0, 0.01)
    fitness = gait_fitness(gait) + noise
    every = int(os.environ.get("TROT_STANDIN_INVALID_EVERY", "4"))
    invalid = every > 0 and number % every == 0
    log = os.environ.get("TROT_STANDIN_LOG")
    if log:
        verdict = "invalid" if invalid else "valid"
        with _lock, open(log, "a") as f:
            f.write(f"{task.run_id} {task.round} {task.candidate} {task.task_id} {verdict} {fitness!r}\n")
    if invalid:
        raise InvalidTrial("the stand-in fell off the mat")
    return Outcome(fitness=fitness, final_height=0.2)


evaluate.capabilities = ["robot=physical:standin"]
evaluate.identity = "tests/python/hardware_standin.py 1"
