"""Foxglove's rule for JSON Schemas, as its app applies it before it will show a topic.

Foxglove (and its open-source fork Lichtblick, ``parseJsonSchema`` in
``packages/mcap-support``) turns a channel's JSON Schema into message
definitions. It reads ``type`` as ONE name and throws on anything else (a
union like ``["number", "null"]``, ``"null"``, a missing type), and the app then
drops the topic with "Error in topic ...". This module states that rule in
Python so that a test can apply it to every schema afvnn writes.
"""

from __future__ import annotations

from typing import Any

SCALARS = ("boolean", "number", "integer")


def foxglove_errors(schema: dict[str, Any], path: str = "") -> list[str]:
    """Every place where ``schema`` breaks Foxglove's rule; ``[]`` when it is accepted."""
    where = path or "<root>"
    if schema.get("type") != "object":
        return [f"{where}: expected \"type\": \"object\", got {schema.get('type')!r}"]
    errors = []
    for name, field in (schema.get("properties") or {}).items():
        errors += _field_errors(field, f"{path}.{name}" if path else name)
    return errors


def _field_errors(field: dict[str, Any], path: str) -> list[str]:
    if isinstance(field.get("oneOf"), list):
        # Foxglove's one form of alternatives: an enum of numeric constants.
        ok = all(isinstance(a.get("const"), (int, float)) for a in field["oneOf"])
        return [] if ok else [f"{path}: oneOf alternatives must be numeric constants"]
    kind = field.get("type")
    if kind in SCALARS:
        return []
    if kind == "string":
        enc = field.get("contentEncoding")
        return [] if enc in (None, "base64") else [f"{path}: unsupported contentEncoding {enc!r}"]
    if kind == "object":
        return foxglove_errors(field, path)
    if kind == "array":
        items = field.get("items") or {}
        item = items.get("type")
        if item in SCALARS or (item == "string" and "contentEncoding" not in items):
            return []
        if item == "object":
            return foxglove_errors(items, path)
        return [f"{path}[]: unsupported item type {item!r}"]
    return [f"{path}: unsupported type {kind!r} (Foxglove takes one type name)"]
