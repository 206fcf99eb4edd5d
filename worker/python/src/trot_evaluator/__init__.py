"""trot_evaluator: evaluate trot's candidate gaits in Python.

Write `evaluate(robot, gait, settings) -> Outcome` and serve it: the worker joins a trot
coordinator, fetches and caches each robot bundle, and returns your outcomes as results
(docs/evaluators.md).

    import trot_evaluator

    def evaluate(robot, gait, settings):
        return trot_evaluator.Outcome(fitness=...)

    trot_evaluator.serve(evaluate, "http://127.0.0.1:50051", slots=2)

or from the shell: `trot-evaluator --coordinator URL --slots 2 my_module:evaluate`.
`trot_evaluator.pybullet.evaluate` runs the paper's protocol in PyBullet. An evaluator driving a
real robot raises `InvalidTrial(reason)` for a trial that did not count, and may take a `task`
parameter (a TaskInfo: run, round, candidate) to tell the operator which trial it performs.
"""

from importlib.metadata import version

from .episode import Gait, InvalidTrial, Outcome, Settings, TaskInfo
from .fingerprint import fingerprint
from .robot import BundleError, Joint, Motor, Robot, Spawn
from .session import Refused
from .worker import serve

__version__ = version("trot-evaluator")

__all__ = [
    "BundleError",
    "Gait",
    "InvalidTrial",
    "Joint",
    "Motor",
    "Outcome",
    "Refused",
    "Robot",
    "Settings",
    "Spawn",
    "TaskInfo",
    "fingerprint",
    "serve",
]
