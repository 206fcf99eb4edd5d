"""The worker's slots: one thread per slot, taking tasks from one queue, each calling the user's
evaluate function, in the thread itself or, with processes, in an evaluator process of the
slot's own (for evaluators that hold the GIL, as PyBullet does, so that slots run in parallel).

Every task gets exactly one result, sent to the session it came from: skipped as "cancelled"
if its run was cancelled before it started; the worker's fault if its robot could not be
fetched or loaded, or the evaluator process died; the candidate's error if evaluate raised or
returned no usable Outcome; an invalid trial's outcome if it raised InvalidTrial; otherwise its
outcome. An evaluate function that declares a `task` parameter is given the task's TaskInfo.
"""

import inspect
import logging
import multiprocessing
import queue
import signal
import threading
import time
import traceback

from . import wire
from .bundles import FetchError
from .episode import InvalidTrial, TaskInfo
from .robot import BundleError

log = logging.getLogger("trot_evaluator")


def wants_task(evaluate):
    """Whether evaluate declares a parameter named `task` (it is then given a TaskInfo)."""
    try:
        return "task" in inspect.signature(evaluate).parameters
    except (TypeError, ValueError):
        return False


def guarded(evaluate, robot, gait, settings, task):
    """Calls evaluate: ("ok", its result), ("invalid", why) if it raised InvalidTrial, or
    ("error", what else it raised)."""
    try:
        if wants_task(evaluate):
            return "ok", evaluate(robot, gait, settings, task=task)
        return "ok", evaluate(robot, gait, settings)
    except InvalidTrial as e:
        log.info("trial invalid: %s", e.reason)
        return "invalid", e.reason
    except Exception as e:  # noqa: BLE001 - any exception of user code is the candidate's error
        log.warning("evaluate raised:\n%s", traceback.format_exc().rstrip())
        return "error", f"evaluate raised {type(e).__name__}: {e}"


def _serve_evaluations(evaluate, connection):
    """An evaluator process's loop: (robot, gait, settings, task) in, guarded's answer out. Ctrl-C
    in a terminal reaches the whole process group: the worker, not this process, handles it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.basicConfig(level=logging.INFO, format="trot-evaluator: %(message)s")
    while True:
        try:
            robot, gait, settings, task = connection.recv()
        except EOFError:
            return
        connection.send(guarded(evaluate, robot, gait, settings, task))


class EvaluatorProcess:
    """A process of its own that evaluates one candidate at a time; started again if it dies."""

    def __init__(self, evaluate):
        self._evaluate = evaluate
        self._stopped = False
        self._start()

    def _start(self):
        context = multiprocessing.get_context("spawn")
        self._connection, child = context.Pipe()
        self._process = context.Process(
            target=_serve_evaluations, args=(self._evaluate, child), daemon=True
        )
        self._process.start()
        child.close()

    def __call__(self, robot, gait, settings, task):
        """guarded's answer, or ("crash", why) if the process died meanwhile."""
        try:
            self._connection.send((robot, gait, settings, task))
            return self._connection.recv()
        except (EOFError, OSError):
            self._process.join(1)
            code = self._process.exitcode
            if not self._stopped:
                self._start()
            return "crash", f"the evaluator process died (exit code {code})"

    def stop(self):
        self._stopped = True
        self._process.kill()
        self._process.join(1)


class SlotPool:
    """`slots` threads evaluating tasks with `evaluate`, robots from `bundles`."""

    def __init__(self, slots, evaluate, bundles, processes=False):
        self._jobs = queue.Queue()
        self._bundles = bundles
        self._processes = []
        for i in range(slots):
            if processes:
                call = EvaluatorProcess(evaluate)
                self._processes.append(call)
            else:

                def call(robot, gait, settings, task):
                    return guarded(evaluate, robot, gait, settings, task)

            threading.Thread(
                target=self._work, args=(call,), name=f"trot-slot-{i}", daemon=True
            ).start()

    def submit(self, task, session):
        """Queues `task`; its result goes to `session.finished`."""
        self._jobs.put((task, session))

    def stop(self):
        """Ends the evaluator processes (the slot threads end with the worker's process)."""
        for process in self._processes:
            process.stop()

    def _work(self, call):
        while True:
            task, session = self._jobs.get()
            if session.take_cancelled(task.task_id):
                result = wire.failure(task.task_id, "cancelled", False)
            else:
                result = self._evaluate(task, session, call)
            session.finished(result)

    def _evaluate(self, task, session, call):
        try:
            robot = self._bundles.robot(task.bundle_hash, session.fetch_bundle)
        except (BundleError, FetchError) as e:
            return wire.failure(task.task_id, str(e), True)
        settings = wire.settings_of(task)
        info = TaskInfo(task.run_id, task.round, task.candidate, task.task_id)
        started = time.perf_counter()
        verdict, answer = call(robot, wire.gait_of(task, robot.joint_names), settings, info)
        elapsed = time.perf_counter() - started
        if verdict == "ok":
            return wire.success(task.task_id, answer, settings, elapsed)
        if verdict == "invalid":
            return wire.invalid(task.task_id, answer, settings, elapsed)
        return wire.failure(task.task_id, answer, verdict == "crash")
