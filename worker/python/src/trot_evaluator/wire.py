"""The wire protocol's messages, from the stubs generated at build time (setup.py), and the
conversions between them and the SDK's types: a Task's gait and settings in, an Outcome or an
error out as a TaskResult.
"""

import math

from ._stubs import trot_pb2 as pb
from ._stubs import trot_pb2_grpc as rpc
from .episode import Gait, Outcome, Settings

# The worker protocol's version (trot_proto::PROTOCOL_VERSION): the coordinator refuses a Hello
# of another. Version 3 has the batched Results message.
PROTOCOL_VERSION = 4

__all__ = ["PROTOCOL_VERSION", "pb", "rpc"]


def gait_of(task, joints):
    """The task's gait, its joints named from the robot's gait order."""
    g = task.gait
    return Gait(g.omega, tuple(g.amplitude), tuple(g.phase), tuple(g.offset), tuple(joints))


def settings_of(task):
    s = task.settings
    return Settings(duration=s.duration, settle=s.settle, step_hz=s.step_hz)


def message(**kind):
    """A WorkerMessage of one kind, e.g. message(heartbeat=pb.Heartbeat())."""
    return pb.WorkerMessage(**kind)


def failure(task_id, error, worker_fault):
    """A failed task: the candidate's fault, or with `worker_fault` this worker's."""
    return pb.TaskResult(task_id=task_id, error=error, worker_fault=worker_fault)


def invalid(task_id, reason, settings, wall_time_s):
    """The TaskResult of an invalid trial (evaluate raised InvalidTrial): an Outcome whose
    `invalid` says why, its fitness 0 and unused, its steps the episode's (the coordinator checks
    them as any outcome's)."""
    return pb.TaskResult(
        task_id=task_id,
        outcome=pb.Outcome(
            fitness=0.0, steps=settings.total_steps, wall_time_s=wall_time_s, invalid=reason
        ),
    )


def success(task_id, outcome, settings, wall_time_s):
    """The TaskResult of an Outcome (or of a bare number, taken as the fitness); the steps and
    wall time it leaves unset are filled in. A result that is no Outcome, or whose fitness is
    not a finite number, is the candidate's error, saying so."""
    if isinstance(outcome, (int, float)) and not isinstance(outcome, bool):
        outcome = Outcome(fitness=float(outcome))
    if not isinstance(outcome, Outcome):
        return failure(
            task_id,
            f"evaluate returned {type(outcome).__name__}, not a trot_evaluator.Outcome or a number",
            False,
        )
    if not math.isfinite(outcome.fitness):
        return failure(task_id, f"non-finite fitness {outcome.fitness}", False)
    return pb.TaskResult(
        task_id=task_id,
        outcome=pb.Outcome(
            fitness=outcome.fitness,
            lateral_drift=outcome.lateral_drift,
            final_height=outcome.final_height,
            fell=outcome.fell,
            tracking_rms_deg=outcome.tracking_rms_deg,
            tracking_max_deg=outcome.tracking_max_deg,
            steps=settings.total_steps if outcome.steps is None else outcome.steps,
            wall_time_s=wall_time_s if outcome.wall_time_s is None else outcome.wall_time_s,
        ),
    )
