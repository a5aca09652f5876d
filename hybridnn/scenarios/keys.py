"""How a scenario key is declared: :func:`key`, and :func:`default_of` a constructor's default.

A default that a constructor of the library already has is read from it, so it is
written once.
"""

from __future__ import annotations

import inspect
from dataclasses import MISSING, field
from typing import Any

#: Marks a key without a default.
REQUIRED: Any = MISSING


def default_of(target: Any, parameter: str) -> Any:
    """The default of ``parameter`` in ``target``'s signature (a class or a function)."""
    if isinstance(target, type) and hasattr(target, "__dataclass_fields__"):
        f = target.__dataclass_fields__[parameter]
        return f.default
    return inspect.signature(target).parameters[parameter].default


def key(
    default: Any,
    meaning: str,
    *,
    choices: tuple[str, ...] | None = None,
    param: str | None = None,
    name: str | None = None,
) -> Any:
    """A scenario key.

    Args:
        default: Its default (:data:`REQUIRED` for none; ``None`` for "not given").
        meaning: One line for the docs, units in brackets.
        choices: The names it may take.
        param: The constructor parameter it feeds (to name the key in a constructor's error).
        name: The key's name in the file if it differs from the field's (``lambda``).
    """
    meta = {"meaning": meaning, "choices": choices, "param": param, "name": name}
    if isinstance(default, list | dict):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)
