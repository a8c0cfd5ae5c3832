"""The one field constructor of every config schema: a default, a one-line description and range rules."""

from __future__ import annotations

from dataclasses import field
from typing import Any


def _f(default: Any, doc: str, **rules: Any) -> Any:
    """A dataclass field with a default, a one-line description and range rules (``gt``, ``ge``, ``choices``), which
    :func:`tihdp.config.validate.check_rules` enforces."""
    return field(default=default, metadata={"doc": doc, **rules})
