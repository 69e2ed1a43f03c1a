"""Scenario parameters: typed dataclass fields with bounds, help text and string coercion.

Every scenario is a frozen dataclass whose fields are declared with :func:`param`,
the typed-table machinery of :mod:`afvnn_cli.table` that the models' parameter
tables use too.
The metadata serves the validator, ``afvnn synth --list``, ``--set KEY=VALUE``
parsing and ``docs/stimuli.md``. Conventions: lengths and positions are fractions
of the frame's shorter side (so a scene looks the same at any size), times are in
frames, gray levels are 0-255.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from afvnn_cli.errors import AfvnnError
from afvnn_cli.table import bound_violation, bounds_text, entry


class SynthError(AfvnnError):
    """A scenario name, parameter or render setting is invalid (exit 2)."""


def param(
    default: Any,
    help: str,
    *,
    kind: type = float,
    lo: float | None = None,
    hi: float | None = None,
    choices: tuple[str, ...] | None = None,
    optional: bool = False,
) -> Any:
    """Declare a scenario parameter (a :func:`afvnn_cli.table.entry`).

    Parameters
    ----------
    default
        Default value (``None`` only when ``optional``: resolved from the clip length).
    help
        One line for ``--list`` and the docs.
    kind
        ``int``, ``float`` or ``str``: how ``--set`` text is parsed.
    lo, hi
        Inclusive numeric bounds.
    choices
        Allowed strings.
    optional
        ``None`` (or the text ``auto``) is allowed and means "derive from the clip".
    """
    return entry(default, help, kind=kind, lo=lo, hi=hi, choices=choices, optional=optional)


def _parse(text: str, kind: type, key: str) -> Any:
    if kind is str:
        return text
    try:
        return kind(text)
    except ValueError:
        raise SynthError(f"{key} must be {'an integer' if kind is int else 'a number'}, "
                         f"got {text!r}") from None


def _check(value: Any, meta: Mapping[str, Any], key: str) -> Any:
    if value == "auto" and meta["optional"]:
        value = None
    if value is None:
        if meta["optional"]:
            return None
        raise SynthError(f"{key} needs a value")
    kind = meta["kind"]
    if isinstance(value, str) and kind is not str:
        value = _parse(value, kind, key)
    if kind is str:
        if not isinstance(value, str):
            raise SynthError(f"{key} must be text, got {value!r}")
        if meta["choices"] and value not in meta["choices"]:
            raise SynthError(f"{key} must be one of {', '.join(meta['choices'])}, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SynthError(f"{key} must be a number, got {value!r}")
    if kind is int:
        if float(value) != int(value):
            raise SynthError(f"{key} must be an integer, got {value!r}")
        value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            raise SynthError(f"{key} must be finite, got {value!r}")
    if bound_violation(value, meta) is not None:
        raise SynthError(f"{key} must be in [{meta['lo']}, {meta['hi']}], got {value!r}")
    return value


def build(cls: type, values: Mapping[str, Any], scenario: str) -> Any:
    """Make ``cls`` from ``values`` (text or numbers), checking names, types and bounds.

    Raises
    ------
    SynthError
        An unknown key, or a value of the wrong type or out of bounds.
    """
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise SynthError(f"{scenario}: unknown parameter(s) {', '.join(unknown)} "
                         f"(known: {', '.join(known)})")
    checked = {k: _check(v, known[k].metadata, f"{scenario}.{k}") for k, v in values.items()}
    return cls(**checked)


def describe(cls: type) -> list[tuple[str, str, str]]:
    """``(name, default, help)`` rows for a scenario dataclass, in declaration order."""
    rows = []
    for f in fields(cls):
        meta = f.metadata
        text = bounds_text(meta)
        bounds = f" ({text})" if meta["choices"] else f" {text}" if text else ""
        rows.append((f.name, "auto" if f.default is None else repr(f.default),
                     meta["help"] + bounds))
    return rows


@dataclass(frozen=True)
class Clip:
    """The render settings shared by every scenario."""

    width: int
    height: int
    frames: int
    fps: float

    @property
    def side(self) -> float:
        """Pixels per unit length (the shorter side)."""
        return float(min(self.width, self.height))


FrameFn = Callable[[Any, Clip, np.random.Generator], Iterator[np.ndarray]]
RegionFn = Callable[[Any, Clip], list[tuple[int, int]]]


@dataclass(frozen=True)
class ScenarioSpec:
    """One scenario: its parameter dataclass, its frame generator and its label rule."""

    name: str
    params: type
    frames: FrameFn
    regions: RegionFn
    summary: str

    @property
    def positive(self) -> bool:
        """True for approaches (a collision region), False for the negatives."""
        return self.regions is not no_regions


def no_regions(p: Any, clip: Clip) -> list[tuple[int, int]]:
    """The label of a negative scenario: no collision region."""
    return []
