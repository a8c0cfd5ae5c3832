"""Which JSON Schemas Foxglove (and its open-source fork Lichtblick) can load for a ``json`` channel.

Foxglove turns a channel's JSON Schema into message datatypes (``parseJsonSchema`` in its ``mcap-support``
package) and rejects the whole channel when one property does not fit. Its rules, mirrored by
:func:`foxglove_schema_problems`:

- every (nested) object schema has ``"type": "object"`` and a ``"properties"`` mapping (``{}`` is fine);
- every property has exactly one ``type`` string: ``boolean``, ``string`` (``contentEncoding`` absent or
  ``base64``), ``number``, ``integer``, ``object`` (same rules, recursively) or ``array``; or a ``oneOf`` whose
  alternatives all have a numeric ``const`` (an enum);
- an ``array`` has ``items`` of type ``boolean``, ``string``, ``number``, ``integer`` or ``object``: arrays of
  arrays (e.g. ``[[x, y, yaw], ...]``) are not supported; use arrays of objects or flat arrays;
- no type unions (``["number", "null"]``) and no ``"null"`` type. A ``null`` *value* in a message is fine (a Plot
  skips it); only the schema may not say so.

Other keywords (``title``, ``description``, ``required``, ``enum``, ``additionalProperties``) are ignored by
Foxglove and allowed here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

_SCALAR_TYPES = ("boolean", "string", "number", "integer")


def foxglove_schema_problems(schema: Mapping[str, Any]) -> list[str]:
    """Why Foxglove would reject ``schema`` (empty when it loads); each problem names the property path."""
    problems: list[str] = []
    _check_object(schema, "<root>", problems)
    return problems


def _check_object(schema: Any, path: str, problems: list[str]) -> None:
    """Check an object schema: ``type: object``, ``properties``, and each property."""
    if not isinstance(schema, Mapping) or schema.get("type") != "object":
        problems.append(f"{path}: expected an object schema with \"type\": \"object\"")
        return
    properties = schema.get("properties")
    if not isinstance(properties, Mapping):
        problems.append(f"{path}: an object schema needs a \"properties\" mapping")
        return
    for name, field in properties.items():
        _check_field(field, f"{name}" if path == "<root>" else f"{path}.{name}", problems)


def _check_field(field: Any, path: str, problems: list[str]) -> None:
    """Check one property schema."""
    if not isinstance(field, Mapping):
        problems.append(f"{path}: a property schema must be a mapping")
        return
    one_of = field.get("oneOf")
    if isinstance(one_of, list):
        if not all(isinstance(alt, Mapping) and isinstance(alt.get("const"), int | float) for alt in one_of):
            problems.append(f"{path}: oneOf alternatives must all have a numeric const")
        return
    kind = field.get("type")
    if kind == "string":
        if field.get("contentEncoding") not in (None, "base64"):
            problems.append(f"{path}: contentEncoding must be absent or base64")
    elif kind in _SCALAR_TYPES:
        return
    elif kind == "object":
        _check_object(field, path, problems)
    elif kind == "array":
        items = field.get("items")
        item_kind = items.get("type") if isinstance(items, Mapping) else None
        if item_kind == "object":
            _check_object(items, f"{path}[]", problems)
        elif item_kind not in _SCALAR_TYPES:
            problems.append(f"{path}: array items need one type of {_SCALAR_TYPES + ('object',)}, got {item_kind!r}")
        elif item_kind == "string" and items.get("contentEncoding") is not None:
            problems.append(f"{path}: array items of type string cannot have a contentEncoding")
    else:
        problems.append(f"{path}: type must be one of {_SCALAR_TYPES + ('object', 'array')}, got {kind!r}")
