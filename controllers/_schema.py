"""Validation shared by the controller configs: one error type, field checks, dict round trip.

Configs arrive as plain dicts (parsed YAML, ROS parameters). A mistake there must
fail at load time naming the key, not show up as a wrong winch command forty
seconds into a run. The dataclasses check their own fields in ``__post_init__``
so a config built directly in Python obeys the same rules as one read from YAML.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar

__all__ = ["ControllerConfigError", "ConfigBase", "join", "mapping", "list_of",
           "real", "integer", "boolean", "string", "instances"]


class ControllerConfigError(ValueError):
    """A controller config that cannot be used; ``str()`` reads ``key.path: reason``."""

    def __init__(self, key_path: str, reason: str):
        self.key_path = key_path
        self.reason = reason
        super().__init__(f"{key_path or '<config>'}: {reason}")

    def under(self, prefix: str) -> ControllerConfigError:
        """The same error with its key path placed below ``prefix``."""
        return ControllerConfigError(join(prefix, self.key_path), self.reason)


def join(path: str, key: str) -> str:
    return f"{path}.{key}" if path and key else path or key


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) <= 60 else text[:57] + '...'}"


def mapping(d: Any, path: str) -> Mapping:
    """``d`` as a mapping; ``None`` (an empty YAML section) means all defaults."""
    if d is None:
        return {}
    if not isinstance(d, Mapping):
        raise ControllerConfigError(path, f"expected a mapping, got {_kind(d)}")
    return d


def list_of(cls: type[ConfigBase]) -> Callable[[Any, str], tuple]:
    """Parser of a YAML list whose items are ``cls`` sections."""
    def parse(value: Any, path: str) -> tuple:
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ControllerConfigError(path, f"expected a list, got {_kind(value)}")
        return tuple(cls.from_dict(item, f"{path}[{i}]") for i, item in enumerate(value))
    return parse


class ConfigBase:
    """Mixin for frozen config dataclasses: strict ``from_dict`` and its inverse ``to_dict``.

    ``_NESTED`` maps a field name to the parser of its sub-section.
    """

    _NESTED: ClassVar[Mapping[str, Callable[[Any, str], Any]]] = {}

    @classmethod
    def from_dict(cls, d: Mapping | None, path: str = ""):
        d = mapping(d, path)
        names = [f.name for f in dataclasses.fields(cls)]
        for key in d:
            if key not in names:
                raise ControllerConfigError(
                    join(path, str(key)), f"unknown key (expected one of: {', '.join(names)})")
        kwargs = {k: cls._NESTED[k](v, join(path, k)) if k in cls._NESTED else v
                  for k, v in d.items()}
        try:
            return cls(**kwargs)
        except ControllerConfigError as err:
            raise err.under(path) from None

    def to_dict(self) -> dict[str, Any]:
        """Plain dict that ``from_dict`` reads back to an equal config (unset optionals omitted)."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)
                if getattr(self, f.name) is not None}


def _plain(value: Any) -> Any:
    if isinstance(value, ConfigBase):
        return value.to_dict()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


MAX_INTEGER = 2**31 - 1
"""The largest count a configuration may give: more than any count here needs, and small
enough for every float and C int it becomes."""


# Field checks, called from __post_init__ of frozen dataclasses (hence object.__setattr__).

def real(obj: Any, name: str, *, gt: float | None = None, ge: float | None = None,
         optional: bool = False) -> None:
    """``obj.name`` must be a finite real number (a bool is not) within bounds; stored as float."""
    value = getattr(obj, name)
    if value is None and optional:
        return
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ControllerConfigError(name, f"expected a number, got {_kind(value)}")
    try:
        value = float(value)
    except OverflowError:      # an integer past any float
        raise ControllerConfigError(name, f"must be finite, got {_kind(value)}") from None
    if not math.isfinite(value):
        raise ControllerConfigError(name, f"must be finite, got {value}")
    if gt is not None and not value > gt:
        raise ControllerConfigError(name, f"must be > {gt}, got {value}")
    if ge is not None and not value >= ge:
        raise ControllerConfigError(name, f"must be >= {ge}, got {value}")
    object.__setattr__(obj, name, value)


def integer(obj: Any, name: str, *, ge: int) -> None:
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ControllerConfigError(name, f"expected an integer, got {_kind(value)}")
    if value < ge:
        raise ControllerConfigError(name, f"must be >= {ge}, got {value}")
    if value > MAX_INTEGER:
        raise ControllerConfigError(name, f"must be <= {MAX_INTEGER}, got {_kind(value)}")
    object.__setattr__(obj, name, int(value))


def boolean(obj: Any, name: str) -> None:
    value = getattr(obj, name)
    if not isinstance(value, bool):
        raise ControllerConfigError(name, f"expected true or false, got {_kind(value)}")


def string(obj: Any, name: str, choices: Sequence[str] | None = None) -> None:
    value = getattr(obj, name)
    if not isinstance(value, str) or not value:
        raise ControllerConfigError(name, f"expected a non-empty string, got {_kind(value)}")
    if choices is not None and value not in choices:
        raise ControllerConfigError(name, f"must be one of {', '.join(choices)}; got {value!r}")


def instances(obj: Any, name: str, cls: type) -> None:
    """``obj.name`` must be a sequence of ``cls``; stored as a tuple (frozen, hashable)."""
    value = getattr(obj, name)
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ControllerConfigError(name, f"expected a list, got {_kind(value)}")
    for i, item in enumerate(value):
        if not isinstance(item, cls):
            raise ControllerConfigError(f"{name}[{i}]",
                                        f"expected a {cls.__name__}, got {_kind(item)}")
    object.__setattr__(obj, name, tuple(value))
