"""The compiled evaluation of one hybrid controller (``controller_step.cpp`` beside this file).

[`HybridController.evaluate`][hybridnn.control.hybrid.HybridController.evaluate] hands its
kinematic pass, both kernels and its model's RNEA to one call of this when the core is built
([`hybridnn.core.load`][]); its settings are handed over once, by name, and each call writes
one input buffer and reads one output buffer, in the layouts this module alone knows.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from hybridnn.exceptions import ConfigurationError

_ZERO6 = np.zeros(6)


class CoreOutput(NamedTuple):
    """One evaluation: the step's buffer (``qr'``, ``qr''``, ``r``, ``tau``, ``h_hat``, rates).

    Attributes:
        buffer: ``qr'``, ``qr''``, ``r``, ``tau``, ``h_hat`` (``nv`` each), the weight rates.
        x: The tool's position rows.
        condition: ``cond J``.
        damping: The damped ``J+``'s ``mu``.
        nullspace_error: ``|J- (q' - qd')|``.
        saturated: Whether the limits cut the command.
    """

    buffer: np.ndarray
    x: np.ndarray
    condition: float
    damping: float
    nullspace_error: float
    saturated: bool


class CoreController:
    """One controller's compiled evaluation.

    Args:
        lib: The loaded core ([`load`][hybridnn.core.load]).
        model: The controller's Pinocchio model (its kinematics).
        dynamics: The model whose ``h`` it adds (``"known"``: the same; a nominal one), or None.
        frame: The tool frame's id.
        rows: The task's rows ``m``; ``position_rows``: its translational rows ``nx``.
        planes: The force directions ``p``.
        settings: The constant settings by name (``controller_step.cpp``'s ``set``): floats,
            vectors, row-major matrices; empty arrays are not handed over (none).

    Raises:
        ConfigurationError: if the core cannot load a model or takes no such setting.
    """

    def __init__(
        self,
        lib: Any,
        model: pin.Model,
        dynamics: pin.Model | None,
        frame: int,
        rows: int,
        position_rows: int,
        planes: int,
        settings: dict[str, Any],
    ) -> None:
        """Hand the models and the settings to the core."""
        self._lib = lib
        data = model.saveToString().encode()
        extra = None if dynamics is None else dynamics.saveToString().encode()
        self._handle = lib.hybridnn_controller_new(
            data,
            len(data),
            extra,
            0 if extra is None else len(extra),
            int(frame),
            int(rows),
            int(position_rows),
            int(planes),
        )
        if not self._handle:
            raise ConfigurationError("the compiled core could not load the controller's model")
        self.nq, self.nv, self.nx = model.nq, model.nv, int(position_rows)
        self._flags: dict[str, bool] = {}
        for name, value in settings.items():
            self.set(name, value)
        self.network: Any = None
        #: The controller's reference gains last handed over (they move in a subclass's step),
        #: and what else it took of the controller (``hybridnn.control.compiled``).
        self.gains: Any = None
        self.key: tuple[Any, ...] = ()
        self.bind(None)

    def set(self, name: str, value: Any) -> None:
        """One setting (an empty array: none; not handed over).

        Raises:
            ConfigurationError: for a name the core does not take.
        """
        a = np.ascontiguousarray(np.atleast_1d(np.asarray(value, dtype=float)))
        if a.size == 0:
            return
        rows, cols = (a.shape[0], a.shape[1]) if a.ndim == 2 else (a.size, 1)
        if self._lib.hybridnn_controller_set(
            self._handle, name.encode(), a.ctypes.data, rows, cols
        ):
            raise ConfigurationError(f"the compiled core takes no setting {name!r}")

    def flag(self, name: str, on: bool) -> None:
        """A setting that is a flag (``measured_wrench``), handed over only when it changes."""
        if self._flags.get(name) != on:
            self.set(name, float(on))
            self._flags[name] = on

    def bind(self, network: Any) -> None:
        """Read this [`Network`][hybridnn.control.network.Network]'s weights at each call."""
        self.network = network
        lib, h = self._lib, self._handle
        if network is None:
            lib.hybridnn_controller_network(h, None, 0, 0)
        else:
            k = network.kernel_settings  # W, V (views of one flat buffer), then the gains
            self._theta = k.W.base if k.W.base is not None else k.W
            for name, value in zip(
                ("scale_aug", "gamma", "fw", "Fw", "gv", "Gv", "law", "kappa"), k[2:], strict=True
            ):
                self.set(name, value)
            lib.hybridnn_controller_network(
                h, self._theta.ctypes.data, network.n_inputs, network.hidden
            )
            self.set("max_norm", network.max_norm or 0.0)
        n_in, n_out = (
            lib.hybridnn_controller_input_size(h),
            lib.hybridnn_controller_output_size(h),
        )
        self._in, self._out = np.zeros(n_in), np.zeros(n_out)
        self._in_ptr, self._out_ptr = self._in.ctypes.data, self._out.ctypes.data
        self._tail = n_out - self.nx - 4  # qr', qr'', r, tau, h_hat, the rates; x; four

    def evaluate(
        self,
        s: tuple[float, float],
        last: np.ndarray | None,
        wrench: np.ndarray | None,
        state: tuple[np.ndarray, np.ndarray, np.ndarray],
        references: tuple[np.ndarray, ...],
        optional: tuple[np.ndarray, ...],
    ) -> CoreOutput:
        """One evaluation.

        Args:
            s: The soft start's ``(s, s')``.
            last: The previous command when the rate limit acts, else None.
            wrench: The measured wrench fed forward ``(6,)``, or None.
            state: ``(q, q', F)``.
            references: ``(Fd, Fd', Fd'', xd, xd', xd'')``.
            optional: ``(Rd, omega_d, alpha_d, qd', qd'', armed, integral)``, each empty where
                the controller has none (as it was set up: a size that does not fit raises
                ``ValueError``).
        """
        buf = self._in
        buf[0], buf[1] = s
        buf[2] = 0.0 if last is None else 1.0
        buf[3] = 0.0 if wrench is None else 1.0
        parts = [*state, _ZERO6 if wrench is None else wrench, *references]
        parts += [a.ravel() for a in optional if a.size]
        if last is not None:
            parts.append(last)
        np.concatenate(parts, out=buf[4 : buf.size - (0 if last is not None else self.nv)])
        self._lib.hybridnn_controller_evaluate(self._handle, self._in_ptr, self._out_ptr)
        return self._output()

    def _output(self) -> CoreOutput:
        """The output buffer's evaluation, copied (the buffer is the next call's)."""
        out = self._out.copy()
        k, nx = self._tail, self.nx
        condition, mu, drift, cut = out[k + nx :].tolist()
        return CoreOutput(out[:k], out[k : k + nx], condition, mu, drift, cut != 0.0)

    def time(self, count: int, floor: bool = False) -> np.ndarray:
        """Each of ``count`` calls' time in C++ [us]: the last evaluation again, or its floor.

        The floor is the Pinocchio calls one evaluation makes (the kinematic pass, the frame's
        Jacobian and its rate, two RNEA passes where a model is added), timed the same way.
        """
        times = np.zeros(int(count))
        self._lib.hybridnn_controller_time(
            self._handle, self._in_ptr, self._out_ptr, int(count), int(floor), times.ctypes.data
        )
        return times

    def continuous_step(
        self, plant: Any, q: np.ndarray, v: np.ndarray, h: float, offsets: np.ndarray
    ) -> tuple[CoreOutput, np.ndarray, np.ndarray]:
        """One continuous-time RK4 step of plant, controller and weights, in C++.

        Its references and state are written beforehand into the arrays of
        [`step_buffers`][hybridnn.core.controller.CoreController.step_buffers].

        Args:
            plant: The plant's core ([`CorePlant`][hybridnn.core.CorePlant]).
            q: The configuration at the step's start; ``v`` the velocity.
            v: The velocity.
            h: The step [s].
            offsets: The surface's displacement at ``t``, ``t + h/2``, ``t + h``.

        Returns:
            The first stage's evaluation (the step's record), and ``(q, q')`` at the end.
        """
        qb, vb, off = self._step[:3]
        qb[:], vb[:], off[:] = q, v, offsets
        self._lib.hybridnn_continuous_step(self._handle, plant.handle, *self._step_ptrs, float(h))
        return self._output(), qb.copy(), vb.copy()

    def step_buffers(self, planes: int) -> tuple[np.ndarray, np.ndarray]:
        """The references (3 rows of ``run``'s layout) and the state a continuous step reads.

        ([`continuous_step`][hybridnn.core.controller.CoreController.continuous_step]).

        The state is ``armed, integral`` (``p`` each), then what an unrated step leaves unread.
        """
        if not hasattr(self, "_step"):
            nq = self.nq
            refs = np.zeros((3, 3 + 3 * planes + 3 * self.nx))
            state = np.zeros(3 * planes + 1 + self.nv)
            self._step = (np.zeros(nq), np.zeros(self.nv), np.zeros(3), refs, state)
            q, v, off = self._step[:3]
            self._step_ptrs = (
                q.ctypes.data,
                v.ctypes.data,
                refs.ctypes.data,
                off.ctypes.data,
                state.ctypes.data,
                self._out_ptr,
            )
        return self._step[3], self._step[4]

    def run(
        self,
        plant: Any,
        q: np.ndarray,
        v: np.ndarray,
        substeps: int,
        references: np.ndarray,
        state: np.ndarray,
    ) -> tuple[int, dict[str, np.ndarray], np.ndarray]:
        """The closed loop with a plant of the core, in C++ without the GIL.

        Args:
            plant: The plant's core ([`CorePlant`][hybridnn.core.CorePlant]).
            q: The start configuration, overwritten with the end's; ``v`` likewise.
            v: The start velocity.
            substeps: The plant's RK4 steps per control period.
            references: Per step ``(steps, 3 + 3 p + 3 nx)``: ``t, s, s'``, ``Fd`` and its two
                rates, ``xd`` and its two rates.
            state: ``armed, integral, engaged`` (``p`` each), ``has_last``, the last command
                (``nv``), updated in place.

        Returns:
            ``(steps made, the log's columns by name, each step's time [us])``: ``q, v, x``,
            ``position`` (the tool's), ``force, tau``, ``saturated``, ``r``, ``condition``,
            ``damping``, ``nullspace_error``, ``weight_norm_W``, ``weight_norm_V`` and
            ``step_us`` (the controller's time), one row (or number) per step made.
        """
        steps = references.shape[0]
        # Written here first, so that the loop meets no page fault: a fresh zeroed array's
        # pages are mapped on first write, a 2 MB huge page zeroed at once (5-7 ms stalls, one
        # every 2 MB of log, measured on the development machine).
        log = np.empty((steps, self._lib.hybridnn_loop_log_size(self._handle)))
        times = np.empty(steps)
        log.fill(0.0)
        times.fill(0.0)
        made = self._lib.hybridnn_loop_run(
            self._handle,
            plant.handle,
            q.ctypes.data,
            v.ctypes.data,
            steps,
            int(substeps),
            np.ascontiguousarray(references).ctypes.data,
            state.ctypes.data,
            log.ctypes.data,
            times.ctypes.data,
        )
        p = (references.shape[1] - 3) // 3 - self.nx
        # The row's order is closed_loops.hpp's (0: one number per step).
        sizes = (
            ("q", self.nq),
            ("v", self.nv),
            ("x", self.nx),
            ("position", 3),
            ("force", p),
            ("tau", self.nv),
            ("saturated", 0),
            ("r", self.nv),
            ("condition", 0),
            ("damping", 0),
            ("nullspace_error", 0),
            ("weight_norm_W", 0),
            ("weight_norm_V", 0),
            ("step_us", 0),
        )
        cols, at = {}, 0
        for name, size in sizes:
            cols[name] = log[:made, at] if size == 0 else log[:made, at : at + size]
            at += max(size, 1)
        return int(made), cols, times[:made]

    def __del__(self) -> None:
        """Free the core's controller."""
        if getattr(self, "_handle", None):
            self._lib.hybridnn_controller_free(self._handle)
            self._handle = None
