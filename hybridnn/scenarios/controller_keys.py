"""The typed configuration of a scenario's controller: ``[controller]`` and ``[network]``.

Each field is a key ([`key`][]); a section checks, when it is made,
what needs only the file.
"""

from __future__ import annotations

from dataclasses import dataclass

from hybridnn._checks import positive
from hybridnn.control.decomposition import Damping
from hybridnn.control.hybrid import COMPENSATORS, Compensator, HybridController
from hybridnn.control.network import LAWS, Network
from hybridnn.control.stiffness import StiffnessAdaptiveController
from hybridnn.control.tuning import INPUT_RATE
from hybridnn.exceptions import ConfigurationError
from hybridnn.scenarios.keys import default_of, key, word_or_number
from hybridnn.scenarios.registry import CONTROLLERS

#: How the network's output is scaled: the paper's, or by the nominal inertia ``M(q0)``.
OUTPUT_SCALES = ("none", "inertia")
#: How the network's inputs are scaled: the force entries by 1 / max Fd, or not at all.
INPUT_SCALES = ("none", "force")


@dataclass(kw_only=True)
class ControllerSection:
    """``[controller]``: the hybrid controller of Eq. (28) and its model."""

    type: str = key(
        "hybridnn",
        'the controller: "hybridnn" (the paper\'s, Eq. 28), "raibert-craig", "impedance" (the '
        "baselines, with the same nominal model), or a registered controller",
        choices=CONTROLLERS,
    )
    lam: float | None = key(
        None,
        "lambda of Eq. (25) [1/s] (default: k = 0.1 / control period, 100 at 1 kHz)",
        name="lambda",
        param="lambda",
    )
    kd: float | list[float] | None = key(
        None, "Kd of Eq. (28): scalar or one value per joint (default: k M(q0))"
    )
    kd_inertia: float | None = key(
        None,
        "Kd = kd_inertia * M(q0) [1/s]: the same decay "
        "rate of r for light and heavy joints (default: k; not with kd)",
    )
    compensator: Compensator = key(
        default_of(HybridController, "compensator"),
        "the estimate of h: the model, a nominal model, the network, or both",
        choices=COMPENSATORS,
    )
    mass_scale: float = key(1.0, "nominal model: all masses and inertias times this")
    link_scales: dict[str, float] = key({}, "nominal model: per-link mass factors")
    nominal_urdf: str | None = key(
        None,
        "nominal model from another URDF (relative path, or "
        "'two_link_planar_incorrect' for the paper's wrong model)",
    )
    damping_threshold: float = key(
        default_of(Damping, "threshold"),
        "smallest singular value of J below which J+ is damped",
        param="threshold",
    )
    max_damping: float = key(default_of(Damping, "max_damping"), "damping at a singularity")
    torque_limit: float | list[float] | str | None = key(
        "urdf",
        'saturate the torques [N m]: a number, one per joint, "urdf" (the URDF effort '
        'limits, on the joints that have one) or "none"',
    )
    torque_rate_limit: float | list[float] | str = key(
        "urdf",
        'largest change of the torque [N m/s] ("sampled" mode): a number, one per joint, '
        '"urdf" (the effort range in 50 control periods, where the URDF has efforts) or "none"',
    )
    soft_start: float | None = key(
        None,
        "ramp time of the reference velocity so the first torque holds the arm [s] "
        "(default: 20 / k, 0.2 s at 1 kHz; 0: none, the paper)",
    )
    touch_speed: float | str = key(
        default_of(HybridController, "touch_speed"),
        'largest speed into the surface at the first touch [m/s]; "none": the paper\'s law',
    )
    braking: float = key(default_of(HybridController, "braking"), "the approach's braking [m/s^2]")
    force_integral: float | str = key(
        default_of(HybridController, "force_integral"),
        "k_i of an integral action on the force error [1/s], so a wrong model leaves no steady "
        'force error ("sampled" mode): a rate, "derived" (lambda / 4) or "none" (the paper)',
    )
    held_torque: list[float] | str = key(
        "gravity",
        "the torque that holds the arm at the start [N m], where a network starts (less "
        "the model's share): one per joint, \"gravity\" (the URDF's gravity at the start) "
        'or "none" (zero weights, the paper)',
    )
    wrench_feedforward: bool = key(
        default_of(HybridController, "wrench_feedforward"),
        "with a 6-axis sensor, tau_e = J^T of the whole measured contact force (friction "
        "drag included); false: the paper's J^T (n F)",
    )
    force_filter: float | None = key(
        None, 'low-pass cutoff on the measured force [Hz] ("sampled" mode)'
    )
    stiffness_estimate: bool | str = key(
        "auto",
        "estimate the surface stiffness online from the force and the penetration rate "
        '(beyond the paper, whose Assumption 2 takes it known; "sampled" mode): true, '
        'false or "auto" (on in "sampled" mode against one plane; off on a curved surface, '
        "several planes, an estimated normal, in continuous time)",
    )
    stiffness_tau: float = key(
        default_of(StiffnessAdaptiveController, "stiffness_tau"),
        "forgetting time of that estimate [s]",
    )
    stiffness_scale: float = key(
        1.0,
        "the controller's surface stiffness is the true one "
        "times this (Assumption 2 broken when != 1)",
    )
    normal_estimate: float | None = key(
        None,
        "the controller is told only the surface's tangent plane at the path's start and "
        "estimates the normal from the 6-axis wrench with this time constant [s] (needs "
        "[faults] wrench_sensor and sampled mode)",
    )

    def __post_init__(self) -> None:
        for name in ("mass_scale", "stiffness_scale", "stiffness_tau", "braking"):
            positive(getattr(self, name), name)
        if self.kd is not None and self.kd_inertia is not None:
            raise ConfigurationError("give kd or kd_inertia, not both", param="kd_inertia")
        if self.kd_inertia is not None:
            positive(self.kd_inertia, "kd_inertia")
        if self.normal_estimate is not None:
            positive(self.normal_estimate, "normal_estimate")
        for name in ("lam", "force_filter"):
            if getattr(self, name) is not None:
                positive(getattr(self, name), "lambda" if name == "lam" else name)
        if self.soft_start is not None:
            positive(self.soft_start, "soft_start", allow_zero=True)
        word_or_number(self.torque_limit, "torque_limit", ("urdf", "none"))
        word_or_number(self.torque_rate_limit, "torque_rate_limit", ("urdf", "none"))
        word_or_number(self.touch_speed, "touch_speed", ("none",))
        word_or_number(self.force_integral, "force_integral", ("derived", "none"))
        word_or_number(self.held_torque, "held_torque", ("gravity", "none"))
        if isinstance(self.stiffness_estimate, str) and self.stiffness_estimate != "auto":
            raise ConfigurationError('true, false or "auto"', param="stiffness_estimate")


@dataclass(kw_only=True)
class NetworkSection:
    """``[network]``: the two-layer network of Eq. (23) and its tuning law (Eq. 38)."""

    hidden: int = key(default_of(Network, "hidden"), "hidden units")
    fw: float | None = key(
        None,
        f"output-layer learning rate Fw (default: k^2 / (hidden + 1); "
        f"the paper: {default_of(Network, 'Fw'):g})",
        param="Fw",
    )
    gv: float | None = key(
        None,
        f"input-layer learning rate Gv (default: {INPUT_RATE:g}; the paper: "
        f"{default_of(Network, 'Gv'):g})",
        param="Gv",
    )
    init_scale: float = key(
        default_of(Network, "init_scale"),
        "std of the initial input weights (0: all zero, the paper)",
    )
    seed: int = key(default_of(Network, "seed"), "seed of the initial weights")
    law: str = key(
        default_of(Network, "law"),
        "tuning law: the paper's Eq. (38), sigma- or e-modification",
        choices=LAWS,
    )
    kappa: float = key(default_of(Network, "kappa"), "leakage gain of the sigma- or e-modification")
    max_norm: float | None = key(None, "bound on each weight matrix's Frobenius norm (projection)")
    output_scale: str = key(
        "inertia",
        '"inertia": h_hat = M(q0) W^T sigma (the nominal model\'s M(q0) where there is '
        'one), the same learning rate on light and heavy joints; or "none" (the paper)',
        choices=OUTPUT_SCALES,
    )
    weights: str | None = key(
        None,
        "start from the weights a run learned: its folder, its weights.json or its "
        "trajectory.npz (relative to the scenario file; the same arm and network shape)",
    )
    input_scale: str = key(
        "force",
        '"force": the force inputs divided by the largest desired force, so they do not '
        'saturate the sigmoids; or "none" (the paper)',
        choices=INPUT_SCALES,
    )
