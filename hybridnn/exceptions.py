"""Errors raised by hybridnn.

Every error derives from [`HybridNNError`][], so a caller can catch one type.
Subclasses carry the offending value and, where there is a finite set of valid
choices, list them.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterable, Iterator


class HybridNNError(Exception):
    """Base class of every error hybridnn raises on purpose."""


class RobotLoadError(HybridNNError):
    """A robot description could not be found or parsed."""


class UnknownRobotError(RobotLoadError, KeyError):
    """An example-robot-data name that does not exist."""

    def __init__(self, name: str, valid: Iterable[str]) -> None:
        self.name = name
        self.valid = sorted(valid)
        super().__init__(
            f"unknown example-robot-data robot {name!r}; valid names: {', '.join(self.valid)}"
        )

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])


class InvalidFrameError(HybridNNError, KeyError):
    """A frame name the model does not have."""

    def __init__(self, frame: str, valid: Iterable[str]) -> None:
        self.frame = frame
        self.valid = list(valid)
        super().__init__(f"no frame {frame!r} in the model; frames: {', '.join(self.valid)}")

    def __str__(self) -> str:
        return str(self.args[0])


class InvalidJointError(HybridNNError, KeyError):
    """A joint name the model does not have."""

    def __init__(self, joint: str, valid: Iterable[str]) -> None:
        self.joint = joint
        self.valid = list(valid)
        super().__init__(f"no joint {joint!r} in the model; joints: {', '.join(self.valid)}")

    def __str__(self) -> str:
        return str(self.args[0])


class ConfigurationError(HybridNNError, ValueError):
    """A setting outside what is allowed (a negative gain, a zero stiffness, ...).

    Attributes:
        param: The name of the offending parameter, where one is to blame (a scenario
            names its key from it).
    """

    def __init__(self, message: str, *, param: str | None = None) -> None:
        """Store the message and the parameter's name."""
        super().__init__(message)
        self.param = param


class ShapeError(ConfigurationError):
    """An array argument of the wrong shape or with non-finite entries."""


class ScenarioError(ConfigurationError):
    """A scenario file with a bad key, type or value."""


class OutputError(HybridNNError):
    """An output path that cannot be written (checked before anything is simulated)."""


class RunFileError(HybridNNError):
    """A file that is not what a reader of run files expected."""


class PluginError(HybridNNError):
    """A plugin that did not load: no such module or file, or its import raised.

    A plugin is a module (``--plugin``, ``HYBRIDNN_PLUGINS``, an installed package's
    ``hybridnn.plugins`` entry point) that registers controllers, plants or surfaces.
    """


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: stop, keep what was done, say so.

    A subclass of `KeyboardInterrupt`, so code that keeps its work on Ctrl-C
    keeps it on SIGTERM too.

    Attributes:
        signum: The signal's number.
        detail: What was kept and how to go on, for the message.
    """

    def __init__(self, signum: int = signal.SIGINT, detail: str = "") -> None:
        """Store the signal and the detail."""
        super().__init__(signum)
        self.signum = int(signum)
        self.detail = detail

    @property
    def signame(self) -> str:
        """``SIGINT`` or ``SIGTERM``."""
        return signal.Signals(self.signum).name

    @staticmethod
    @contextlib.contextmanager
    def on_signals() -> Iterator[None]:
        """Within, SIGINT and SIGTERM raise [`Interrupted`][] in the main thread."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def handler(signum: int, frame: object) -> None:
            raise Interrupted(signum)

        old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for s, h in old.items():
                signal.signal(s, h)
