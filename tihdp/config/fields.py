"""The one field constructor of every config schema: a default, a one-line description and range rules."""

from __future__ import annotations

from dataclasses import field, fields, is_dataclass
from typing import Any


def _f(default: Any, doc: str, **rules: Any) -> Any:
    """A dataclass field with a default, a one-line description and range rules (``gt``, ``ge``, ``choices``), which
    :func:`tihdp.config.validate.check_rules` enforces."""
    return field(default=default, metadata={"doc": doc, **rules})


def field_differences(a: Any, b: Any, prefix: str = "") -> list[tuple[str, Any, Any]]:
    """``(dotted field, value in a, value in b)`` for every leaf field in which two configs of one schema differ, in
    schema order (nested dataclasses are walked, other values compared with ``==``); empty when they are equal."""
    out: list[tuple[str, Any, Any]] = []
    for f in fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if is_dataclass(x) and is_dataclass(y):
            out += field_differences(x, y, f"{prefix}{f.name}.")
        elif x != y:
            out.append((f"{prefix}{f.name}", x, y))
    return out
