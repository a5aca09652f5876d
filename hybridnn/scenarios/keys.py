"""How a scenario key is declared: [`key`][], and [`default_of`][] a constructor's default.

A default that a constructor of the library already has is read from it, so it is
written once.
"""

from __future__ import annotations

import inspect
from collections.abc import Collection
from dataclasses import MISSING, field, fields
from typing import Any

from hybridnn.exceptions import ConfigurationError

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
    choices: Collection[str] | None = None,
    param: str | None = None,
    name: str | None = None,
) -> Any:
    """A scenario key.

    Args:
        default: Its default ([`REQUIRED`][] for none; ``None`` for "not given").
        meaning: One line for the docs, units in brackets.
        choices: The names it may take (a tuple, or a registry that grows).
        param: The constructor parameter it feeds (to name the key in a constructor's error).
        name: The key's name in the file if it differs from the field's (``lambda``).
    """
    meta = {"meaning": meaning, "choices": choices, "param": param, "name": name}
    if isinstance(default, list | dict):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


def file_key(section: Any, param: str | None) -> str | None:
    """The key of ``section`` (a configuration object) that feeds the parameter ``param``."""
    if param is None:
        return None
    for f in fields(section):
        if (f.metadata["param"] or f.metadata["name"] or f.name) == param:
            return str(f.metadata["name"] or f.name)
    return None


def file_value(section: Any, key_name: str) -> Any:
    """The value of the key ``key_name`` (as the file spells it) in ``section``."""
    for f in fields(section):
        if (f.metadata["name"] or f.name) == key_name:
            return getattr(section, f.name)
    raise KeyError(key_name)


def constructor_kwargs(section: Any, *, exclude: tuple[str, ...] = ()) -> dict[str, Any]:
    """The section's values by constructor parameter (the fields not excluded)."""
    return {
        f.metadata["param"] or f.metadata["name"] or f.name: getattr(section, f.name)
        for f in fields(section)
        if f.name not in exclude
    }


def word_or_number(value: Any, param: str, words: tuple[str, ...]) -> Any:
    """``value`` if it is a number (or numbers) or one of ``words``.

    Raises:
        ConfigurationError: naming ``param``, for another string.
    """
    if isinstance(value, str) and value not in words:
        allowed = " or ".join(f'"{w}"' for w in words)
        raise ConfigurationError(f"a number, a list of numbers, {allowed}", param=param)
    return value
