"""Plain JSON data from the harness's results: one conversion for every file it writes."""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import field, fields, is_dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Optional

import numpy as np


def jsonable(x: Any, nonfinite: Optional[Callable[[float], Any]] = None) -> Any:
    """`x` with numpy scalars and arrays as Python numbers and lists, paths as text, keys as
    text, and every non-finite float replaced by nonfinite(value) (default None: JSON has no
    inf or nan; verify passes str to keep 'inf' readable in its tables)."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v, nonfinite) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v, nonfinite) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist(), nonfinite)
    if isinstance(x, np.generic):
        return jsonable(x.item(), nonfinite)
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, float) and not math.isfinite(x):
        return nonfinite(x) if nonfinite is not None else None
    return x


# ---- frozen result types and their files ---------------------------------------------------
# A result type is a frozen dataclass whose fields are, in order, the keys of its JSON record;
# a field marked in_memory() (the time histories the figures draw) is left out of the file,
# one marked omit_when_none() is written only when it holds a value (a point whose figures
# were not drawn has no "figures" key, as before the types).

class FrozenMap(Mapping):
    """A read-only mapping for a frozen result's fields keyed by name (FMU values, counts):
    it reads like the dict it is made from, in that dict's order, and compares equal to it;
    assigning into it raises TypeError. It pickles, as types.MappingProxyType does not: the
    results cross the process pool."""

    __slots__ = ("_items",)

    def __init__(self, items: Any = (), /, **more: Any):
        object.__setattr__(self, "_items", dict(items, **more))

    def __getitem__(self, key: Any) -> Any:
        return self._items[key]

    def __iter__(self) -> Iterator:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._items!r})"

    def __reduce__(self):
        return type(self), (self._items,)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")


def in_memory(default: Any = None) -> Any:
    """A field kept in memory only: not written, not read, not compared."""
    return field(default=default, repr=False, compare=False, metadata={"json": False})


def omit_when_none(default: Any = None) -> Any:
    """A field written only when it is not None."""
    return field(default=default, metadata={"omit_none": True})


def record(obj: Any) -> dict:
    """The JSON record of a result dataclass: its written fields in order, nested result
    dataclasses as records (values otherwise as they are: jsonable converts numbers)."""
    out = {}
    for f in fields(obj):
        value = getattr(obj, f.name)
        if f.metadata.get("json") is False or (value is None and f.metadata.get("omit_none")):
            continue
        out[f.name] = _written(value)
    return out


def _written(value: Any) -> Any:
    if is_dataclass(value) and not isinstance(value, type):
        return record(value)
    if isinstance(value, (list, tuple)) and any(is_dataclass(v) for v in value):
        return [_written(v) for v in value]
    return value


def from_record(cls: type, data: Mapping[str, Any]) -> Any:
    """The result dataclass `cls` from its JSON record: the written fields by name (the
    in-memory ones keep their defaults; keys the type does not know are ignored)."""
    names = {f.name for f in fields(cls) if f.metadata.get("json") is not False}
    return cls(**{k: v for k, v in data.items() if k in names})
