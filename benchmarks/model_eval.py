"""The robot model against the closed form, and the cost of one model evaluation.

Prints the largest difference between Pinocchio's model of the shipped two-link URDF and
the paper's closed form over 2000 random states (M, C, G, J, J', x), and the time of one
``RobotModel.terms(q, v)`` call (M, C, G, J, J' and the tool pose, with input checks) for
the two-link arm, ur5 and panda. Run: ``python benchmarks/model_eval.py``.
"""

from __future__ import annotations

import numpy as np
from run import timeit

from hybridnn import RobotModel, TwoLinkClosedForm, two_link_planar


def main() -> None:
    arm, cf = two_link_planar(), TwoLinkClosedForm()
    rng = np.random.default_rng(0)
    worst = dict.fromkeys(["M", "C", "G", "J", "Jdot", "x"], 0.0)
    for _ in range(2000):
        q, v = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5, 5, 2)
        a, b = arm.terms(q, v), cf.terms(q, v)
        for key in worst:
            worst[key] = max(worst[key], float(np.abs(getattr(a, key) - getattr(b, key)).max()))
    print(
        "largest |Pinocchio - closed form| over 2000 states: "
        + ", ".join(f"{k} {v:.2g}" for k, v in worst.items())
    )
    arms = {
        "two_link": two_link_planar(),
        "ur5": RobotModel.from_example_robot_data("ur5", "tool0", "pose"),
        "panda": RobotModel.from_example_robot_data(
            "panda",
            "panda_hand_tcp",
            "pose",
            locked_joints=["panda_finger_joint1", "panda_finger_joint2"],
        ),
    }
    for name, robot in arms.items():
        q = robot.reference_configuration
        v = rng.uniform(-0.5, 0.5, robot.nv)
        t = timeit(lambda r=robot, q=q, v=v: r.terms(q, v))
        print(f"{name}: terms(q, v) {t['median_us']:.1f} +- {t['iqr_us']:.1f} us")


if __name__ == "__main__":
    main()
