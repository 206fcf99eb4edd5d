"""The MuJoCo model of a trot robot bundle (the paper's robot by default), built from its URDF
and the URDF's collision meshes, as the side-by-side benchmark simulates it.

What it builds, and why:
- MuJoCo's own URDF import of the manifest's URDF (links, inertias, joint frames and axes),
  with a free joint on the base and a ground plane;
- every collision mesh as its convex hull capped at 48 vertices (MuJoCo's `maxhullvert`), the
  cap trot's simplified hulls have (worker/src/hull.rs, docs/robots.md), so that both
  simulators collide the same kind and size of shape with the ground;
- robot-ground contacts only (contype 1 / conaffinity 0 on the robot, the reverse on the
  ground), as in trot and PyBullet's default for URDFs;
- a position actuator per driven joint with the manifest's damping and force cap; its
  stiffness is an option, since MuJoCo's position gain is explicit and the manifest's
  1000 N m/rad diverged on some gaits of the paper's light legs at 240 Hz;
- 1/step_hz time steps with the implicit-in-velocity integrator.

Usage (writes the compiled model as MJCF, meshes referenced in place):
    python bench/simulators/mujoco_model.py --out /tmp/urdf-assembly.xml
"""

import argparse
import os

import mujoco

from protocol import PAPER_ROBOT, Robot

# The vertex cap of trot's simplified collision hulls (worker/src/hull.rs: MAX_HULL_VERTICES).
MAX_HULL_VERTICES = 48


def spec(robot, step_hz, stiffness):
    """The model's MjSpec: compile it with `.compile()`, or write it with `.to_xml()`."""
    with open(robot.urdf) as f:
        urdf = f.read()
    # MuJoCo reads its compiler options from a <mujoco> element inside the URDF.
    folder = os.path.dirname(robot.urdf)
    options = (
        f'<mujoco><compiler meshdir="{folder}" strippath="false" discardvisual="true" '
        f'fusestatic="false"/></mujoco>'
    )
    head, rest = urdf.split("<robot", 1)
    tag_end = rest.index(">") + 1
    model = mujoco.MjSpec.from_string(head + "<robot" + rest[:tag_end] + options + rest[tag_end:])
    model.option.timestep = 1.0 / step_hz
    model.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for mesh in model.meshes:
        mesh.maxhullvert = MAX_HULL_VERTICES
    model.worldbody.first_body().add_freejoint()
    for geom in model.geoms:
        geom.contype, geom.conaffinity = 1, 0  # robot-ground contacts only
    model.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], contype=0, conaffinity=1
    )
    for name in robot.joint_names:
        actuator = model.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=stiffness, kv=robot.motor.damping)
        actuator.forcelimited = True
        actuator.forcerange = [-robot.motor.max_force, robot.motor.max_force]
    return model


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default=PAPER_ROBOT, help="a robot.toml (default: the paper's robot)")
    parser.add_argument("--step-hz", type=float, default=240.0)
    parser.add_argument("--stiffness", type=float, default=300.0, help="actuator gain (N m/rad)")
    parser.add_argument("--out", required=True, help="where to write the MJCF")
    args = parser.parse_args()
    model = spec(Robot.load(args.robot), args.step_hz, args.stiffness)
    model.compile()
    with open(args.out, "w") as f:
        f.write(model.to_xml())
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
