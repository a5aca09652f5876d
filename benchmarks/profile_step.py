"""Where one controller update's time goes: each part of it timed alone.

Times, for one arm and compensator (default: the paper's two-link arm, the network), the
update as a whole and the pieces :meth:`HybridController.evaluate` is made of: the input
checks, the kinematic pass, the references, the two kernels, the model's RNEA, the
output record, the weights' step. The pieces are timed one at a time on the same state,
so they add up to about the whole, not exactly.
Run: ``python benchmarks/profile_step.py [two_link|ur5|panda|chain30] [COMPENSATOR]``.
"""

from __future__ import annotations

import sys

import numpy as np
from run import arms, controller, floor_call, timeit

from hybridnn.control.hybrid import HybridOutput
from hybridnn.control.interface import Measurement
from hybridnn.control.kernels import hybrid_command, hybrid_reference
from hybridnn.control.network import NO_NETWORK
from hybridnn.control.shaping import soft_ramp


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "two_link"
    comp = sys.argv[2] if len(sys.argv) > 2 else "nn"
    robot, surface, q = arms()[name]
    v = np.random.default_rng(0).uniform(-0.5, 0.5, robot.nv)
    F = np.array([5.0])
    c = controller(robot, surface, q, comp)
    m = Measurement(0.1, q, v, F, None)
    J, Jdot, position, rotation = c.robot.task_kinematics(q, v)
    x = position[:2] if robot.task == "planar" else position
    fd, xd = c.force_ref(0.1), c.motion_ref(0.1)
    R, Rd = (np.zeros((0, 0)),) * 2 if c.orientation is None else (rotation, c.orientation)
    net = c.network
    settings = NO_NETWORK if net is None else net.kernel_settings
    nv, none = robot.nv, np.zeros(0)
    buf = np.empty(5 * nv + (0 if net is None else net.size))
    ref_args = (
        J, Jdot, v, x, F, *fd, *xd, R, Rd, none, none, *c.gains, none, none, 0.5, 1.0,
        c.touch.armed, c.integral.value, buf,
    )  # fmt: skip
    cmd_args = (
        J, np.zeros(nv), c.Kd, F, c.force_directions, none, q, v, *c.limits.bounds, *settings,
        buf,
    )  # fmt: skip
    out = c.evaluate(m)
    model = {"known": c.robot, "nominal": c.nominal, "nominal-nn": c.nominal}.get(comp)
    parts = {
        "update (whole)": lambda: c.update(0.1, q, v, F),
        "  input checks (measurement)": lambda: c.measurement(0.1, q, v, F),
        "  evaluate": lambda: c.evaluate(m),
        "    kinematic pass (task_kinematics)": lambda: c.robot.task_kinematics(q, v),
        "    references (force, motion)": lambda: (c.force_ref(0.1), c.motion_ref(0.1)),
        "    soft start": lambda: soft_ramp(0.1, 0.2),
        "    kernel: hybrid_reference": lambda: hybrid_reference(*ref_args),
        "    model h (RNEA x 2, or none)": lambda: (
            model.h(q, v, v, v, check=False) if model else None
        ),
        "    kernel: hybrid_command": lambda: hybrid_command(*cmd_args),
        "    output record": lambda: HybridOutput(
            tau=buf[:nv],
            state_rate=buf[5 * nv :],
            r=buf[:nv],
            qr_dot=buf[:nv],
            qr_ddot=buf[:nv],
            h_hat=buf[:nv],
            force_desired=F,
            x=x,
            x_desired=x,
            condition=1.0,
            damping=0.0,
            nullspace_error=0.0,
            saturated=False,
        ),  # fmt: skip
        "  the weights' step (advance)": lambda: c.advance(out.state_rate, 1e-3),
        "  the command's limits (record)": lambda: c.limits.record(out.tau),
        "  the touch latch (record)": lambda: c.touch.record(F, out.force_desired, out.x),
        "  the force integral (record)": lambda: c.integral.record(F, out.force_desired, False),
        "floor (its Pinocchio calls)": floor_call(robot, q, v, comp),
    }
    print(f"{name}, {comp}: median [us] of each part, timed alone")
    for label, fn in parts.items():
        print(f"{label:40s} {timeit(fn)['median_us']:7.2f}")


if __name__ == "__main__":
    main()
