"""Typed parameter tables: frozen dataclasses whose fields carry bounds, choices and help.

The one machinery behind every table of the package: a model's parameters
(:mod:`afvnn_cli.params`) and a stimulus scenario's (:mod:`afvnn_cli.synth.spec`).
A field declared with :func:`entry` keeps in its metadata its help line, where
its value comes from, its bounds (each open or closed), its allowed values, its
YAML name and the type ``--set`` text is read as. Each table's loader turns the
checks' findings into its own error messages.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import field, fields
from typing import Any


def entry(
    default: Any,
    help: str,
    *,
    source: str = "ours",
    kind: type | None = None,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    choices: tuple[Any, ...] | None = None,
    key: str | None = None,
    optional: bool = False,
) -> Any:
    """A field of a table.

    Parameters
    ----------
    default
        The default value; a list is copied for every instance.
    help
        One line for ``--help``, ``params show`` and the docs.
    source
        ``"paper"``, ``"ours"`` or where else the value comes from.
    kind
        The type text is parsed as (``int``, ``float``, ``str``), for tables set from text.
    lo, hi, lo_open, hi_open
        Numeric bounds, closed unless marked open.
    choices
        The allowed values.
    key
        The YAML name, when it differs from the field's (``lambda`` for ``lam``).
    optional
        ``None`` is allowed (a value derived elsewhere).
    """
    meta = {"help": help, "source": source, "kind": kind, "lo": lo, "hi": hi,
            "lo_open": lo_open, "hi_open": hi_open, "choices": choices, "key": key,
            "optional": optional}
    if isinstance(default, list):
        return field(default_factory=lambda: [list(r) for r in default], metadata=meta)
    return field(default=default, metadata=meta)


def key_of(f: dataclasses.Field[Any]) -> str:
    """The name of a field in files and on the command line."""
    return f.metadata["key"] or f.name


def fields_by_key(cls: type) -> dict[str, dataclasses.Field[Any]]:
    """A table's fields by :func:`key_of`, in declaration order."""
    return {key_of(f): f for f in fields(cls)}


def bound_violation(value: float, meta: Mapping[str, Any]) -> str | None:
    """Why ``value`` breaks the field's bounds (``"must be > 0"``), or None when it does not.

    >>> bound_violation(0.0, {"lo": 0, "lo_open": True, "hi": None, "hi_open": False})
    'must be > 0'
    """
    lo, hi = meta["lo"], meta["hi"]
    if lo is not None and (value < lo or (meta["lo_open"] and value == lo)):
        return f"must be {'>' if meta['lo_open'] else '>='} {lo}"
    if hi is not None and (value > hi or (meta["hi_open"] and value == hi)):
        return f"must be {'<' if meta['hi_open'] else '<='} {hi}"
    return None


def bounds_text(meta: Mapping[str, Any]) -> str:
    """The allowed values as text: ``a | b`` for choices, ``(0, 0.5]`` for bounds, else ``""``.

    >>> bounds_text({"choices": None, "lo": 0, "hi": 0.5, "lo_open": True, "hi_open": False})
    '(0, 0.5]'
    """
    if meta["choices"] is not None:
        return " | ".join(str(c) for c in meta["choices"])
    if meta["lo"] is None and meta["hi"] is None:
        return ""
    lo = "(-inf" if meta["lo"] is None else ("(" if meta["lo_open"] else "[") + f"{meta['lo']:g}"
    hi = "inf)" if meta["hi"] is None else f"{meta['hi']:g}" + (")" if meta["hi_open"] else "]")
    return f"{lo}, {hi}"
