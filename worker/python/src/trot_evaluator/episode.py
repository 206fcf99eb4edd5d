"""What an evaluation is given and gives back: the gait (its parameter vector and what each
number means), the task's episode settings, which task it is (TaskInfo, for an evaluate function
that asks for it), and the Outcome an evaluate function returns, or InvalidTrial, which an
evaluator driving a real robot raises for a trial that did not count.

They mirror trot.proto's Gait, EpisodeSettings and Outcome, with the arithmetic an evaluator
needs: a joint's target angle at a time, and the step counts of an episode, rounded as the
Rust worker rounds them (half away from zero), because the coordinator refuses an outcome
whose `steps` is not the episode's.
"""

import math
from dataclasses import dataclass


def steps_in(seconds, step_hz):
    """Physics steps in `seconds` at `step_hz`: seconds * step_hz rounded half away from zero,
    as trot's worker counts them (Python's round() would round half to even)."""
    return math.floor(seconds * step_hz + 0.5)


@dataclass(frozen=True)
class Settings:
    """How the candidate is evaluated: settle (s) with the motors holding the gait's t = 0 pose,
    then the measured window of `duration` (s), at `step_hz` physics steps per second."""

    duration: float
    settle: float
    step_hz: float

    @property
    def settle_steps(self):
        return steps_in(self.settle, self.step_hz)

    @property
    def window_steps(self):
        """Physics steps in the measured window."""
        return steps_in(self.duration, self.step_hz)

    @property
    def total_steps(self):
        """Steps of the whole episode, settling included: the Outcome's `steps`."""
        return self.settle_steps + self.window_steps


@dataclass(frozen=True)
class Gait:
    """theta_j(t) = offset[j] + amplitude[j] * sin(omega * t + phase[j]) for each driven joint j,
    in the robot's gait order (`joints`: their URDF names). Angles in radians, omega in rad/s."""

    omega: float
    amplitude: tuple
    phase: tuple
    offset: tuple
    joints: tuple

    @property
    def parameters(self):
        """The parameter vector the hill-climber mutates: omega, then every amplitude, phase
        and offset."""
        return (self.omega, *self.amplitude, *self.phase, *self.offset)

    def angles(self, t):
        """Every driven joint's target angle (rad) at time t (s)."""
        return [
            c + a * math.sin(self.omega * t + b)
            for a, b, c in zip(self.amplitude, self.phase, self.offset)
        ]

    def velocities(self, t):
        """Every driven joint's target angular velocity (rad/s) at time t (s)."""
        return [
            a * self.omega * math.cos(self.omega * t + b)
            for a, b in zip(self.amplitude, self.phase)
        ]


@dataclass(frozen=True)
class TaskInfo:
    """Which task an evaluation is: given to an evaluate function that declares a parameter
    named `task` (evaluate(robot, gait, settings, task)), e.g. to tell the operator of a real
    robot which trial it performs. `task_id` is the coordinator's id of this dispatch (a
    re-issued candidate gets another); run_id, round and candidate name the candidate."""

    run_id: str
    round: int
    candidate: int
    task_id: int


class InvalidTrial(Exception):
    """Raise it from evaluate when a trial on a real robot did not count: the robot fell off the
    mat, the tracker lost it. The coordinator repeats the trial as a new attempt of the same
    candidate, not counted (docs/physical.md); `reason` is shown to the operator. Only a
    physical run (one that requires robot=physical:NAME) repeats trials: in any other run the
    candidate fails with the reason."""

    def __init__(self, reason):
        reason = str(reason).strip()
        if not reason:
            raise ValueError("InvalidTrial needs a reason (why the trial did not count)")
        super().__init__(reason)
        self.reason = reason


@dataclass
class Outcome:
    """What an evaluation found. `fitness` is what the hill-climber maximises: the distance (m)
    walked forward over the measured window. The rest describe the episode (trot.proto's
    Outcome); `steps` None is filled in with the episode's step count and `wall_time_s` None
    with the time the evaluate call took."""

    fitness: float
    lateral_drift: float = 0.0
    final_height: float = 0.0
    fell: bool = False
    tracking_rms_deg: float = 0.0
    tracking_max_deg: float = 0.0
    steps: int | None = None
    wall_time_s: float | None = None
