"""Turn arbitrary Python objects (configs, tensors, dataclasses) into strict-JSON-safe values.

MCAP messages here are JSON; Foxglove parses them with a strict JSON parser, which rejects the ``NaN`` /
``Infinity`` tokens that :func:`json.dumps` writes by default. :func:`to_jsonable` therefore maps non-finite
floats to ``None`` and everything it does not know to ``str(obj)``, so that
``json.dumps(to_jsonable(x), allow_nan=False)`` never fails.

Conversions, in order:

- ``None``, ``bool``, ``int``, ``str``: unchanged; finite ``float``: unchanged, non-finite: ``None``;
- :class:`enum.Enum`: its value (converted);
- dataclass instances: ``{field name: converted value}`` (fields with ``repr=False`` included);
- mappings (``dict``, OmegaConf ``DictConfig``, ...): ``{str(key): converted value}``;
- ``list`` / ``tuple`` / ``set`` / ``frozenset`` and other non-string sequences: lists;
- objects with ``tolist()`` (numpy arrays and scalars, torch tensors): ``tolist()`` converted;
- :class:`os.PathLike`: ``os.fspath``; ``bytes``: decoded as UTF-8 with replacement;
- anything else (classes, functions, modules, ...): ``str(obj)``.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
from collections.abc import Mapping, Sequence, Set
from typing import Any

_MAX_DEPTH = 64


def to_jsonable(obj: Any, *, _depth: int = 0) -> Any:
    """Return a value built from dicts, lists, str, int, finite float, bool and None that mirrors ``obj``.

    Non-finite floats become ``None``; unknown objects become ``str(obj)``; nesting deeper than 64 levels (a
    reference cycle, say) is cut off with ``str``.
    """
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if _depth > _MAX_DEPTH:
        return str(obj)
    depth = _depth + 1
    if isinstance(obj, enum.Enum):
        return to_jsonable(obj.value, _depth=depth)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name, None), _depth=depth) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(key): to_jsonable(value, _depth=depth) for key, value in obj.items()}
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, bytes | bytearray):
        return bytes(obj).decode("utf-8", errors="replace")
    if isinstance(obj, Sequence | Set):
        return [to_jsonable(item, _depth=depth) for item in obj]
    tolist = getattr(obj, "tolist", None)
    if callable(tolist) and not isinstance(obj, type):
        try:
            return to_jsonable(tolist(), _depth=depth)
        except Exception:  # a tolist() that needs arguments or fails: fall back to str
            return str(obj)
    return str(obj)
