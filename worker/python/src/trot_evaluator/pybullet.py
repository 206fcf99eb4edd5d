"""The paper's simulator as a trot evaluator: `evaluate` runs the paper's protocol
(trot_evaluator.protocol) in PyBullet on any bundle's URDF and robot.toml, and returns the
forward displacement as the fitness.

    trot-evaluator --coordinator URL --slots 2 --processes trot_evaluator.pybullet:evaluate

What it takes from robot.toml: the driven joints in gait order; the spawn pose (height, or
dropped so that the lowest shape starts 2 cm above the ground; roll, pitch, yaw; the forward
axis); each joint's motor force cap; the contact friction, of the robot and the ground. Its
motors are PyBullet's position motors, as the paper's code drives them: PyBullet's gains are
factors of its constraint solver, not the springs (N m/rad) of robot.toml's stiffness and
damping, which are for trot's own simulator, so they are left at PyBullet's defaults. Collision
shapes are PyBullet's convex hull of each mesh; contacts are robot-ground only (PyBullet's
default for a URDF). Each robot is loaded once per thread (or evaluator process) into a world
of its own, and reset before each episode.

A PyBullet run is outside trot's bit-identical contract: PyBullet's results depend on its
build and the machine, and nothing checks them across workers; the fingerprint (this module,
the SDK's version and PyBullet's) only keeps one run on one such evaluator.
"""

import threading
from importlib.metadata import version

import pybullet as bullet

from .protocol import run_episode

GRAVITY = 9.81
# Clearance of the lowest shape above the ground for a robot.toml without spawn.height (m).
DROP_CLEARANCE = 0.02


class PyBullet:
    """One robot in a PyBullet world of its own, with a ground plane."""

    def __init__(self, robot, step_hz):
        self.client = client = bullet.connect(bullet.DIRECT)
        bullet.setGravity(0, 0, -GRAVITY, physicsClientId=client)
        bullet.setTimeStep(1.0 / step_hz, physicsClientId=client)
        plane = bullet.createCollisionShape(bullet.GEOM_PLANE, physicsClientId=client)
        ground = bullet.createMultiBody(0, plane, physicsClientId=client)
        self.orientation = bullet.getQuaternionFromEuler(robot.spawn.rpy)
        self.body = bullet.loadURDF(robot.urdf, [0, 0, 0], self.orientation, physicsClientId=client)
        joints = bullet.getNumJoints(self.body, physicsClientId=client)
        names = {
            bullet.getJointInfo(self.body, i, physicsClientId=client)[1].decode(): i
            for i in range(joints)
        }
        missing = [j for j in robot.joint_names if j not in names]
        if missing:
            raise ValueError(f"the URDF {robot.urdf} has no joint {', '.join(missing)}")
        self.joints = [names[j] for j in robot.joint_names]
        self.links = [-1, *range(joints)]
        self.forces = [j.motor.max_force for j in robot.joints]
        self.height = robot.spawn.height
        for link in self.links:
            bullet.changeDynamics(
                self.body, link, lateralFriction=robot.friction, physicsClientId=client
            )
        bullet.changeDynamics(ground, -1, lateralFriction=robot.friction, physicsClientId=client)

    def reset(self, pose):
        c = self.client
        bullet.resetBasePositionAndOrientation(
            self.body, [0, 0, 0], self.orientation, physicsClientId=c
        )
        bullet.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        for joint, angle in zip(self.joints, pose):
            bullet.resetJointState(self.body, joint, angle, 0.0, physicsClientId=c)
        height = self.height
        if height is None:
            bullet.performCollisionDetection(physicsClientId=c)
            lowest = min(
                bullet.getAABB(self.body, link, physicsClientId=c)[0][2] for link in self.links
            )
            height = DROP_CLEARANCE - lowest
        bullet.resetBasePositionAndOrientation(
            self.body, [0, 0, height], self.orientation, physicsClientId=c
        )

    def drive(self, targets, velocities):
        bullet.setJointMotorControlArray(
            self.body,
            self.joints,
            bullet.POSITION_CONTROL,
            targetPositions=targets,
            targetVelocities=velocities,
            forces=self.forces,
            physicsClientId=self.client,
        )

    def step(self):
        bullet.stepSimulation(physicsClientId=self.client)

    def joint_angles(self):
        states = bullet.getJointStates(self.body, self.joints, physicsClientId=self.client)
        return [s[0] for s in states]

    def base(self):
        return bullet.getBasePositionAndOrientation(self.body, physicsClientId=self.client)[0]

    def base_orientation(self):
        return bullet.getBasePositionAndOrientation(self.body, physicsClientId=self.client)[1]


_loaded = threading.local()


def simulator(robot, step_hz):
    """This thread's PyBullet world of `robot` at `step_hz`, loaded the first time."""
    worlds = _loaded.__dict__.setdefault("worlds", {})
    key = (robot.urdf, robot.joint_names, step_hz)
    if key not in worlds:
        worlds[key] = PyBullet(robot, step_hz)
    return worlds[key]


def evaluate(robot, gait, settings):
    """The paper's protocol in PyBullet: the Outcome of `gait` on `robot` by `settings`."""
    return run_episode(simulator(robot, settings.step_hz), gait, settings, robot.spawn.forward)


evaluate.capabilities = ["simulator=pybullet"]
evaluate.identity = (
    f"trot_evaluator.pybullet {version('trot-evaluator')} pybullet {version('pybullet')}"
)
