"""A robot as an evaluator sees it: an unpacked bundle folder, its parsed robot.toml and the
path of its URDF, with the manifest's defaults filled in as trot's Rust worker fills them
(worker/src/manifest.rs; docs/robots.md describes every field).

A bundle the coordinator sends names its URDF inside the bundle; a local robot.toml given to
`Robot.load` may name one elsewhere (robots/urdf-assembly reads the paper's URDF in place).

A robot whose robot.toml has a `[safety]` section has `Robot.safety` (a `Safety`), for an
evaluator that drives hardware: the coordinator has already clamped every gait it sends into
that envelope (worker/src/envelope.rs); `Safety.ramped` plays the ramp-in and ramp-out as
trot's own episode does.
"""

import math
import os
import tomllib
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass

MANIFEST_FILE = "robot.toml"
DEFAULT_OMEGA = (0.5, 10.0)
DEFAULT_PHASE = (0.0, 2 * math.pi)
DEFAULT_FORWARD = (1.0, 0.0, 0.0)
DEFAULT_FRICTION = 0.8


class BundleError(Exception):
    """A bundle that cannot be used: missing or unreadable files, a manifest that does not
    parse or lacks what it must say. The message names the file and what is wrong."""


@dataclass(frozen=True)
class Motor:
    """A position motor: `stiffness` (N m/rad) and `damping` (N m s/rad) towards the target,
    torque capped at `max_force` (N m)."""

    stiffness: float = 1000.0
    damping: float = 2.0
    max_force: float = 100.0


@dataclass(frozen=True)
class Joint:
    """A driven joint (its URDF name), the bounds of its gait parameters (rad) and its motor."""

    name: str
    amplitude: tuple
    phase: tuple
    offset: tuple
    motor: Motor


@dataclass(frozen=True)
class Spawn:
    """Where the robot starts: `height` of the root link (m; None: dropped so that its lowest
    shape starts 2 cm above the ground), orientation `rpy` (rad) and the `forward` direction."""

    height: float | None
    rpy: tuple
    forward: tuple


def _smoothstep(u):
    return u * u * (3.0 - 2.0 * u)


@dataclass(frozen=True)
class Safety:
    """robot.toml's `[safety]`: caps on every joint's peak speed `|a| * omega` (`max_speed`,
    rad/s) and peak acceleration `|a| * omega^2` (`max_acceleration`, rad/s^2), None where
    unset; `ramp_in` and `ramp_out` (s); `limits`, each driven joint's angle limits (rad) by
    name, the `[safety]` ones or else the URDF's (a continuous joint without either is absent);
    and `rest`, each driven joint's pose at rest (0 clamped into its limits), in gait order."""

    max_speed: float | None
    max_acceleration: float | None
    ramp_in: float
    ramp_out: float
    limits: dict
    rest: tuple

    def weight(self, t, duration):
        """The ramps' weight on the gait at time t (s) of a window of `duration` s: rising from
        0 to 1 over `ramp_in` and falling back to 0 over the last `ramp_out` (smoothstep)."""
        weight = 1.0
        if self.ramp_in > 0.0 and t < self.ramp_in:
            weight *= _smoothstep(max(t / self.ramp_in, 0.0))
        if self.ramp_out > 0.0 and duration - t < self.ramp_out:
            weight *= _smoothstep(max((duration - t) / self.ramp_out, 0.0))
        return weight

    def ramped(self, angles, t, duration):
        """The gait's `angles` at time t ramped from and to the pose at rest, as trot's episode
        commands them: rest + weight * (angle - rest)."""
        weight = self.weight(t, duration)
        return [rest + weight * (angle - rest) for rest, angle in zip(self.rest, angles)]


@dataclass(frozen=True)
class Robot:
    """An unpacked robot bundle: `folder`, its `manifest` (robot.toml as parsed, unchanged),
    the absolute `urdf` path, and the manifest's fields with their defaults."""

    name: str
    folder: str
    urdf: str
    manifest: dict
    joints: tuple
    spawn: Spawn
    motor: Motor
    friction: float
    omega: tuple
    safety: Safety | None = None

    @property
    def joint_names(self):
        """The driven joints' URDF names, in gait order."""
        return tuple(joint.name for joint in self.joints)

    @staticmethod
    def load(path):
        """The robot of a bundle folder, or of a robot.toml path."""
        manifest_path = path if path.endswith(".toml") else os.path.join(path, MANIFEST_FILE)
        try:
            with open(manifest_path, "rb") as f:
                manifest = tomllib.load(f)
        except OSError as e:
            raise BundleError(f"{manifest_path}: {e.strerror}") from e
        except tomllib.TOMLDecodeError as e:
            raise BundleError(f"{manifest_path}: not TOML: {e}") from e
        try:
            return _from_manifest(manifest, os.path.dirname(os.path.abspath(manifest_path)))
        except (KeyError, TypeError, ValueError) as e:
            raise BundleError(f"{manifest_path}: {_what_is_wrong(e)}") from e


def _what_is_wrong(error):
    if isinstance(error, KeyError):
        return f"the field {error.args[0]!r} is missing"
    return str(error)


def _pair(value, field):
    low, high = (float(v) for v in value)
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise ValueError(f"{field} = {list(value)}: must be finite [min, max] with min <= max")
    return (low, high)


def _motor(table, default):
    if table is None:
        return default
    return Motor(
        stiffness=float(table.get("stiffness", default.stiffness)),
        damping=float(table.get("damping", default.damping)),
        max_force=float(table.get("max_force", default.max_force)),
    )


def _urdf_limits(urdf):
    """The URDF's revolute joints' limits (rad), by name."""
    try:
        root = ElementTree.parse(urdf).getroot()
    except (OSError, ElementTree.ParseError) as e:
        raise ValueError(f"urdf {urdf}: {e}") from e
    limits = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if joint.get("type") == "revolute" and limit is not None:
            lower, upper = float(limit.get("lower", 0.0)), float(limit.get("upper", 0.0))
            if lower <= upper:
                limits[joint.get("name")] = (lower, upper)
    return limits


def _safety(table, joints, urdf):
    if table is None:
        return None
    caps = {}
    for field in ("max_speed", "max_acceleration"):
        value = table.get(field)
        if value is not None and not (math.isfinite(float(value)) and float(value) > 0.0):
            raise ValueError(f"safety.{field} = {value}: must be a finite number > 0")
        caps[field] = None if value is None else float(value)
    urdf_limits = _urdf_limits(urdf)
    names = [joint.name for joint in joints]
    limits = {}
    for name in names:
        if name in table.get("limits", {}):
            limits[name] = _pair(table["limits"][name], f"safety.limits.{name}")
        elif name in urdf_limits:
            limits[name] = urdf_limits[name]
    for name in table.get("limits", {}):
        if name not in names:
            raise ValueError(f"safety.limits.{name}: not a driven joint ({', '.join(names)})")
    rest = tuple(
        min(max(0.0, limits[name][0]), limits[name][1]) if name in limits else 0.0
        for name in names
    )
    return Safety(
        max_speed=caps["max_speed"],
        max_acceleration=caps["max_acceleration"],
        ramp_in=float(table.get("ramp_in", 0.0)),
        ramp_out=float(table.get("ramp_out", 0.0)),
        limits=limits,
        rest=rest,
    )


def _from_manifest(manifest, folder):
    urdf = os.path.normpath(os.path.join(folder, manifest["urdf"]))
    if not os.path.isfile(urdf):
        raise ValueError(f"urdf = {manifest['urdf']!r}: no such file ({urdf})")
    motor = _motor(manifest.get("motor"), Motor())
    joints = tuple(
        Joint(
            name=str(joint["name"]),
            amplitude=_pair(joint["amplitude"], f"joint '{joint['name']}' amplitude"),
            phase=_pair(joint.get("phase", DEFAULT_PHASE), f"joint '{joint['name']}' phase"),
            offset=_pair(joint["offset"], f"joint '{joint['name']}' offset"),
            motor=_motor(joint.get("motor"), motor),
        )
        for joint in manifest.get("joint", [])
    )
    if not joints:
        raise ValueError("no driven joint: list them as [[joint]]")
    spawn = manifest.get("spawn", {})
    height = spawn.get("height")
    return Robot(
        name=str(manifest.get("name") or os.path.splitext(os.path.basename(urdf))[0]),
        folder=folder,
        urdf=urdf,
        manifest=manifest,
        joints=joints,
        spawn=Spawn(
            height=None if height is None else float(height),
            rpy=tuple(float(v) for v in spawn.get("rpy", (0.0, 0.0, 0.0))),
            forward=tuple(float(v) for v in spawn.get("forward", DEFAULT_FORWARD)),
        ),
        motor=motor,
        friction=float(manifest.get("contact", {}).get("friction", DEFAULT_FRICTION)),
        omega=_pair(manifest.get("omega", DEFAULT_OMEGA), "omega"),
        safety=_safety(manifest.get("safety"), joints, urdf),
    )
