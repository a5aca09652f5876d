"""A loop of your own: MuJoCo simulates the paper's arm, hybridnn only computes the torques.

No library plant is used: the loop below builds its own MuJoCo model from the shipped
URDF, reads the state and the contact force from MuJoCo every millisecond, calls
``HybridController.step`` and applies the torques, as a real arm's 1 kHz loop would.
A :class:`hybridnn.Recorder` turns the loop's log into the same ``metrics.json`` a
library run writes.

Sign conventions (those of ``hybridnn.control.interface``):

- the surface normal ``n`` points *into* the wall: the direction the tool pushes (+x);
- ``force`` is the compressive normal force, ``>= 0``: what the tool presses with;
- ``wrench`` is what the tool exerts on the wall, world axes, force first; MuJoCo's
  ``mj_contactForce`` gives the force on ``geom2`` from ``geom1`` in the contact frame,
  so the loop turns it into world axes and flips it to point into the wall;
- the controller's ``tau`` goes to ``qfrc_applied`` (joint torques, MuJoCo's joint order,
  which for this arm is the URDF's and Pinocchio's).

Run: ``python examples/own_loop_mujoco.py [--friction 0.3] [--out out/own_loop]``.
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from hybridnn import HybridController, PlaneSurface, Recorder, two_link_planar
from hybridnn.control.references import ExponentialApproach, constant
from hybridnn.model.arms import robots_dir
from hybridnn.scenarios.paper import start_configuration

WALL_X, STIFFNESS, FORCE, RADIUS = 0.61, 1e4, 20.0, 1e-3
DT = 1e-3


def build_world(mu: float) -> tuple[mujoco.MjModel, int, int]:
    """The arm from the URDF, a sphere at its tool and the wall, calibrated to STIFFNESS."""
    spec = mujoco.MjSpec.from_file(str(robots_dir() / "two_link_planar.urdf"))
    spec.compiler.boundinertia = 1e-9  # the URDF's point masses have no rotational inertia
    spec.option.gravity = [0.0, -9.8, 0.0]
    spec.option.timestep = DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 100.0
    link2 = spec.joint("joint2").parent
    tool = link2.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[RADIUS, 0, 0], pos=[0.432, 0, 0])
    # The wall x = WALL_X: MuJoCo's plane normal (its z) points out of the solid (-x).
    wall = spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 1],
        pos=[WALL_X + RADIUS, 0, 0],
        quat=[np.sqrt(0.5), 0.0, -np.sqrt(0.5), 0.0],
    )
    for g in spec.geoms:  # the links' own geoms (the URDF's visuals) never touch the wall
        if g not in (tool, wall):
            g.contype = g.conaffinity = 0
    model = spec.compile()
    # Static stiffness K: solref = (-K (1 - d) A, -b) with impedance d and A the tool body's
    # approximate inverse inertia (see hybridnn.simulation.mujoco_plant for the derivation).
    d = 0.01
    A = model.body_invweight0[model.geom_bodyid[tool.id], 0]
    for g in (tool.id, wall.id):
        model.geom_solimp[g] = [d, d, 0.001, 0.5, 2.0]
        model.geom_solref[g] = [
            -STIFFNESS * (1 - d) * A,
            -0.1 * np.sqrt(STIFFNESS / A) * (1 - d) * A,
        ]
        model.geom_friction[g] = [mu, 0.0, 0.0]
        model.geom_condim[g] = 3 if mu > 0 else 1
    return model, tool.id, wall.id


def contact_wrench(model: mujoco.MjModel, data: mujoco.MjData, tool: int) -> np.ndarray:
    """The wrench the tool exerts on the wall (world axes, force first), from MuJoCo."""
    w, f6 = np.zeros(6), np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if tool not in (c.geom1, c.geom2):
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        world = c.frame.reshape(3, 3).T @ f6[:3]
        w[:3] += world if c.geom1 == tool else -world
    if w[0] < 0:  # make it point into the wall (+x)
        w[:3] = -w[:3]
    return w


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--friction", type=float, default=0.0, help="Coulomb mu of the wall")
    parser.add_argument("--duration", type=float, default=6.0, help="[s]")
    parser.add_argument("--out", default="out/own_loop", help="output folder")
    args = parser.parse_args()

    model, tool, _ = build_world(args.friction)
    data = mujoco.MjData(model)
    arm = two_link_planar()  # the controller's model: the same URDF, in Pinocchio
    wall = PlaneSurface([WALL_X, 0.0], [1.0, 0.0], STIFFNESS)
    q0 = start_configuration()  # tip on the wall, elbow down
    ctrl = HybridController(
        arm,
        wall,
        constant(FORCE),
        ExponentialApproach([WALL_X, 0.0], [WALL_X, 0.5], 1.0),
        compensator="known",
        period=DT,
        rest_posture=q0,  # where the default gains are derived: Kd = k M(q0)
    )  # torque and torque-rate limits: the URDF's efforts, as in a scenario run
    ctrl.warm_up(q0)  # build (or load) the compiled step now, not in the loop's first period
    data.qpos[:] = q0  # at rest
    # The recorder takes the surface, the arm, its limits and the force bound from the
    # controller: the loop is held to what a library run is held to.
    rec = Recorder(ctrl, case="own_loop_mujoco", window_start=1.0, plant={"engine": "mujoco"})
    for k in range(round(args.duration / DT)):
        t = k * DT
        mujoco.mj_forward(model, data)
        w = contact_wrench(model, data, tool)
        force = max(w[0], 0.0)  # the compressive normal force, n = +x
        out = ctrl.step(ctrl.measurement(t, data.qpos, data.qvel, [force], w))
        # (data.geom_xpos is a view MuJoCo overwrites each step: the recorder copies it)
        rec.record(t, data.qpos, data.qvel, out, force=force, position=data.geom_xpos[tool])
        data.qfrc_applied[:] = out.tau
        mujoco.mj_step(model, data)
    m = rec.write(args.out)
    print(
        f"{m['status']}: force error RMS {m['force_error_rms']:.3g} N, position error RMS "
        f"{m['position_error_rms']:.3g} m (from t = {m['window_start']:g} s); "
        f"wrote {args.out}/ (metrics.json, trajectory.npz, figures; hybridnn view draws it)"
    )


if __name__ == "__main__":
    main()
