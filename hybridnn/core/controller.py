"""The compiled evaluation of one hybrid controller (``controller_step.cpp`` beside this file).

[`HybridController.evaluate`][hybridnn.control.hybrid.HybridController.evaluate] hands its
kinematic pass, both kernels and its model's RNEA to one call of this when the core is built
([`hybridnn.core.load`][]). The core's classes have named fields (``settings.hpp``,
``bindings.cpp``): its ``ControllerSettings`` is made from
[`hybridnn.control.settings.ControllerSettings`][] ([`hybridnn.control.compiled`][]), each
call takes one ``Inputs`` and gives one ``Evaluation``, a loop its ``LoopLog`` by column.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin

from hybridnn.exceptions import ConfigurationError

#: The closed loop's record, by name (``LoopLog``'s columns; one row per period made).
LOG_COLUMNS = (
    "q",
    "v",
    "x",
    "position",
    "force",
    "tau",
    "saturated",
    "r",
    "condition",
    "damping",
    "nullspace_error",
    "weight_norm_W",
    "weight_norm_V",
    "step_us",
)


class CoreController:
    """One controller's compiled evaluation: the core's ``ControllerCore`` and its network.

    Args:
        lib: The loaded core ([`load`][hybridnn.core.load]).
        model: The controller's Pinocchio model (its kinematics).
        dynamics: The model whose ``h`` it adds (``"known"``: the same; a nominal one), or None.
        frame: The tool frame's id.
        rows: The task's rows ``m``; ``position_rows``: its translational rows ``nx``.
        position_rows: The task's translational rows.
        settings: The core's ``ControllerSettings``.
        free_gap: The touch latch's gap off a plane that arms it [m].

    Raises:
        ConfigurationError: if the core cannot load a model or refuses a setting (named).
    """

    def __init__(
        self,
        lib: ModuleType,
        model: pin.Model,
        dynamics: pin.Model | None,
        frame: int,
        rows: int,
        position_rows: int,
        settings: Any,
        free_gap: float,
    ) -> None:
        """Hand the models and the settings to the core."""
        self.lib = lib
        extra = "" if dynamics is None else dynamics.saveToString()
        try:
            self.native = lib.ControllerCore(
                model.saveToString(), extra, frame, rows, position_rows, settings, free_gap
            )
        except (ValueError, RuntimeError) as exc:
            raise ConfigurationError(
                f"the compiled core could not take the controller: {exc}"
            ) from exc
        self.nq, self.nv, self.nx = model.nq, model.nv, position_rows
        self.inputs = lib.Inputs()
        #: The inputs handed over that stay put (a constant rotation, empty arrays), by name.
        self.constants: dict[str, np.ndarray | None] = {}
        #: The network whose weights it reads (None: none), and what it was made from
        #: (``hybridnn.control.compiled`` keeps them current).
        self.network: Any = None
        self.source: Any = None
        self.gains: Any = None
        self._theta: np.ndarray | None = None

    def configure(self, settings: Any) -> None:
        """New settings (the core's ``ControllerSettings``), checked by the core.

        Raises:
            ConfigurationError: for a setting whose size does not fit (named).
        """
        try:
            self.native.configure(settings)
        except ValueError as exc:
            raise ConfigurationError(str(exc)) from exc

    def bind(
        self, network: Any, theta: np.ndarray | None, inputs: int, hidden: int, gains: Any
    ) -> None:
        """Read the weights ``theta`` (``W`` then ``V``, row-major) at each call (None: none).

        ``gains``: the core's ``NetworkSettings``. The weights stay the caller's: the core
        reads them, and its loops step them in place.
        """
        self.network = network
        if theta is None:
            self._theta = None
            self.native.unbind_network()
            return
        self._theta = theta  # kept alive as long as the core reads it
        self.native.bind_network(theta, inputs, hidden, gains)

    def evaluate(self, inputs: Any) -> Any:
        """One evaluation of these ``Inputs``: its ``Evaluation``.

        Raises:
            ValueError: for an input whose size does not fit the controller (named).
        """
        return self.native.evaluate(inputs)

    def time(self, count: int, floor: bool = False) -> np.ndarray:
        """Each of ``count`` calls' time in C++ [us]: the last evaluation again, or its floor.

        The floor is the Pinocchio calls one evaluation makes (the kinematic pass, the frame's
        Jacobian and its rate, two RNEA passes where a model is added), timed the same way.
        """
        return self.native.time(int(count), bool(floor))  # type: ignore[no-any-return]

    def run(
        self,
        plant: Any,
        q: np.ndarray,
        v: np.ndarray,
        substeps: int,
        refs: Any,
        state: Any,
        limits: Any,
    ) -> tuple[int, dict[str, np.ndarray], np.ndarray]:
        """The closed loop with a plant of the core, in C++ without the GIL.

        Args:
            plant: The plant's core ([`CorePlant`][hybridnn.core.CorePlant]).
            q: The start configuration, overwritten with the end's; ``v`` likewise.
            v: The start velocity.
            substeps: The plant's RK4 steps per control period.
            refs: The core's ``References``, one row per period.
            state: The core's ``LoopState``, updated in place.
            limits: The core's ``LoopLimits``.

        Returns:
            ``(periods made, the log's columns by name, each period's time [us])``: the
            columns of [`LOG_COLUMNS`][], one row (or number) per period made.
        """
        log, q_end, v_end = self.native.run(plant.native, q, v, int(substeps), refs, state, limits)
        q[:], v[:] = q_end, v_end
        made = int(log.made)
        cols = {name: np.asarray(getattr(log, name))[:made] for name in LOG_COLUMNS}
        return made, cols, np.asarray(log.times)[:made]
