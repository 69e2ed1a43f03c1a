"""The search space of ``afvnn tune``, read from a model's parameter table.

Every scalar field of the table is searched, within the range that the table's
metadata gives (``lo``/``hi``, ``choices``, bool), so that a field added to the
table joins the space with no change here. Where the table's bounds are limits
of validity rather than sensible ranges (no upper bound, or one far above the
default), :func:`default_range` applies one rule, declared here and nowhere
else: a log-uniform range from a tenth to ten times the default for floats, and
``[lo, 4 x default]`` for integers. :data:`RANGES` overrides it for the few
fields that need another; :data:`NOT_SEARCHED` lists those left at their start
value (frame size, numeric precision, guards).

A ``--space`` YAML narrows the space (``docs/evaluation.md``, *The search space*)::

    tau: [0.1, 0.5]                          # a range for a number
    l: [2, 10]                               # integers stay integers
    A_l: {low: 1, high: 20, log: true}       # a range on a log scale
    alarm_rule: [spikes, direction-or-expansion]   # a subset of the choices
    S_p: {choices: [6, 8, 10]}               # a few values of a number
    fixed: {precision: float64, N_p: 4}      # not searched: these values
    search: [tau, l, alarm_rule]             # optional: search these keys only
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from afvnn_cli.errors import ParamError
from afvnn_cli.params import (
    VIEW_KEYS,
    ParamTable,
    check_value,
    from_mapping,
    read_yaml,
    yaml_key,
)

#: Fields whose decode would change: never searched (the frames are decoded once).
FRAME_SIZE = frozenset({"width", "height", *VIEW_KEYS})
#: Fields never searched by default: the frame size is the decode's, precision and
#: guards do not change what the model means. A ``--space`` entry can still search
#: any but the frame size.
NOT_SEARCHED = FRAME_SIZE | {"precision", "eps", "luminance_scale@lgmd"}

#: Ranges that replace the default rule, by YAML key (``key@model`` for one model only).
RANGES: dict[str, dict[str, Any]] = {
    # Eq. (6'): lambda*l < 1 must hold for l up to about 5; 0 (no decay) is valid.
    "lambda": {"low": 0.0, "high": 0.19},
    # Eq. (6'): the paper's l = 5; beyond 10 frames lambda*l < 1 leaves lambda little room.
    "l": {"low": 1, "high": 10},
    # Network steps the persistence spans; the shipped 0.1 s is 3 frames at 30 fps.
    "ttc_persist_steps": {"low": 0, "high": 3},
}


Repair = Callable[[Mapping[str, Any], Collection[str]], dict[str, Any]]


def _at_most(small: str, large: str) -> Repair:
    """``small <= large``: the searched side moves to the other's value."""
    def repair(v: Mapping[str, Any], searched: Collection[str]) -> dict[str, Any]:
        if v[small] <= v[large]:
            return {}
        return {small: v[large]} if small in searched else {large: v[small]}
    return repair


def _lambda_l(v: Mapping[str, Any], searched: Collection[str]) -> dict[str, Any]:
    """Eq. (6'): lambda * l < 1; lambda moves to 0.95 / l, or l to the largest valid."""
    lam, l = v["lambda"], v["l"]
    if lam * l < 1:
        return {}
    if "lambda" in searched:
        return {"lambda": 0.95 / l}
    return {"l": max(1, math.ceil(1 / lam) - 1)} if lam < 1 else {}


#: Cross-field rules of each model's table that a search would often break (a third of
#: the trials of the default space), so a searched value that breaks one is moved to the
#: nearest valid value instead; the same values always give the same table. Other rules
#: make a trial invalid: it scores below every valid one.
REPAIRS: dict[str, tuple[Repair, ...]] = {
    "afvnn": (_at_most("N_p", "S_p"), _lambda_l),
    "lgmd": (_at_most("n_sp", "n_ts"),),
}


@dataclass(frozen=True)
class Dimension:
    """One searched parameter: a float or int range (perhaps log), or a set of choices."""

    key: str
    kind: str  # "float", "int" or "choice"
    low: float | None = None
    high: float | None = None
    log: bool = False
    choices: tuple[Any, ...] = ()

    def describe(self) -> str:
        if self.kind == "choice":
            return " | ".join(str(c) for c in self.choices)
        scale = ", log" if self.log else ""
        return f"[{self.low:g}, {self.high:g}]{scale}"

    def to_json(self) -> dict[str, Any]:
        if self.kind == "choice":
            return {"key": self.key, "choices": list(self.choices)}
        return {"key": self.key, "kind": self.kind, "low": self.low, "high": self.high,
                "log": self.log}


@dataclass(frozen=True)
class SearchSpace:
    """What is searched (``dims``) over which table (``cls``, ``model``), and what is fixed."""

    model: str
    cls: type[ParamTable]
    dims: tuple[Dimension, ...]
    fixed: tuple[tuple[str, Any], ...] = ()
    #: Scalar fields the default rule cannot range (say, an unbounded default of 0).
    unranged: tuple[str, ...] = ()

    def keys(self) -> list[str]:
        return [d.key for d in self.dims]

    def table(self, start: ParamTable, values: Mapping[str, Any]) -> ParamTable:
        """``start`` with the fixed values and then ``values`` applied, validated.

        A searched value that breaks a cross-field rule of :data:`REPAIRS` is moved
        to the nearest valid one (the same values always give the same table).

        Raises
        ------
        ParamError
            The combination breaks another cross-field rule.
        """
        merged = {**dict(self.fixed), **values}
        current = {**start.to_dict(), **merged}
        for repair in REPAIRS.get(self.model, ()):
            fix = repair(current, values)
            merged.update(fix)
            current.update(fix)
        return from_mapping(merged, base=start)

    def to_json(self) -> dict[str, Any]:
        return {"model": self.model, "dims": [d.to_json() for d in self.dims],
                "fixed": {k: v for k, v in self.fixed}, "unranged": list(self.unranged)}


def _scalar_fields(cls: type[ParamTable]) -> dict[str, Any]:
    return {yaml_key(f): f for f in fields(cls) if f.type in ("float", "int", "str", "bool")}  # type: ignore[arg-type]


def _nudged(meta: Mapping[str, Any]) -> tuple[float | None, float | None]:
    """The table's bounds, open ones moved 1 % of the span inside (a range has closed ends)."""
    lo, hi = meta["lo"], meta["hi"]
    if lo is not None and hi is not None:
        step = 0.01 * (hi - lo)
        return (lo + step if meta["lo_open"] else lo), (hi - step if meta["hi_open"] else hi)
    return lo, hi


def default_range(key: str, f: Any, default: Any, model: str) -> Dimension | None:
    """The search range of one field, from its metadata; None if it has no sensible one."""
    override = RANGES.get(f"{key}@{model}", RANGES.get(key))
    meta = f.metadata
    if override is not None:
        return _dimension(key, f, override, meta)
    if meta["choices"] is not None:
        return Dimension(key, "choice", choices=tuple(meta["choices"]))
    if f.type == "bool":
        return Dimension(key, "choice", choices=(False, True))
    if f.type == "str":
        return None
    lo, hi = _nudged(meta)
    if f.type == "int":
        least = int(lo) if lo is not None else None
        if least is None or default <= 0:
            return None
        top = 4 * default if hi is None else min(int(hi), max(4 * default, least + 1))
        return Dimension(key, "int", low=least, high=top)
    far = hi is None or (default > 0 and hi > 10 * default and (lo is None or lo >= 0))
    if far:
        if default <= 0:
            return None
        low = max(default / 10, meta["lo"] or 0.0)
        high = default * 10 if hi is None else min(default * 10, hi)
        return Dimension(key, "float", low=low, high=high, log=True)
    if lo is None:
        return None
    return Dimension(key, "float", low=lo, high=hi)


def _dimension(key: str, f: Any, spec: Any, meta: Mapping[str, Any]) -> Dimension:
    """A dimension from a ``--space`` entry (or a :data:`RANGES` one); checked against the table.

    Raises
    ------
    ParamError
        The entry's shape does not fit the field, or it leaves the table's bounds.
    """
    where = f"--space '{key}'"
    if isinstance(spec, Mapping):
        unknown = set(spec) - {"low", "high", "log", "choices"}
        if unknown:
            raise ParamError(f"{where}: unknown field(s) {', '.join(sorted(map(str, unknown)))}; "
                             "use low, high, log or choices")
        if "choices" in spec:
            return _choices(key, f, spec["choices"], meta, where)
        if "low" not in spec or "high" not in spec:
            raise ParamError(f"{where}: give both low and high")
        low, high, log = spec["low"], spec["high"], spec.get("log", False)
        if not isinstance(log, bool):
            raise ParamError(f"{where}: log must be true or false, got {log!r}")
    elif isinstance(spec, list):
        numeric = f.type in ("float", "int") and meta["choices"] is None
        if not numeric or len(spec) != 2:
            return _choices(key, f, spec, meta, where)
        (low, high), log = spec, False
    else:
        raise ParamError(f"{where}: expected [low, high], a list of choices or "
                         "{low, high, log}; to fix a value put it under 'fixed'")
    if f.type not in ("float", "int") or meta["choices"] is not None:
        raise ParamError(f"{where}: a range needs a number parameter; give a list of choices")
    for v in (low, high):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ParamError(f"{where}: low and high must be numbers, got {v!r}")
        if f.type == "int" and not float(v).is_integer():
            raise ParamError(f"{where}: '{key}' is an integer; got {v!r}")
    if low >= high:
        raise ParamError(f"{where}: low must be below high, got [{low}, {high}]")
    if log and low <= 0:
        raise ParamError(f"{where}: a log range needs low > 0, got {low}")
    for v in (low, high):
        _check_bounds(key, f, v, where)
    if f.type == "int":
        return Dimension(key, "int", low=int(low), high=int(high), log=log)
    return Dimension(key, "float", low=float(low), high=float(high), log=log)


def _check_bounds(key: str, f: Any, value: Any, where: str) -> None:
    try:
        check_value(f, value)
    except ParamError as exc:
        raise ParamError(f"{where}: {exc}") from None


def _choices(key: str, f: Any, values: Any, meta: Mapping[str, Any], where: str) -> Dimension:
    if not isinstance(values, list) or not values:
        raise ParamError(f"{where}: expected [low, high] or a non-empty list of choices")
    checked = []
    for v in values:
        try:
            checked.append(check_value(f, v))
        except ParamError as exc:
            raise ParamError(f"{where}: {exc}") from None
    if len(set(map(repr, checked))) != len(checked):
        raise ParamError(f"{where}: a choice is given twice")
    return Dimension(key, "choice", choices=tuple(checked))


def build_space(model: str, cls: type[ParamTable], start: ParamTable,
                spec: Mapping[str, Any] | None = None) -> SearchSpace:
    """The search space of ``cls`` around ``start``, narrowed by a ``--space`` mapping.

    Raises
    ------
    ParamError
        An unknown key, a bad entry, a fixed value out of bounds, or nothing left to search.
    """
    spec = dict(spec or {})
    by_key = _scalar_fields(cls)
    every = {yaml_key(f): f for f in fields(cls)}  # type: ignore[arg-type]
    fixed_spec = spec.pop("fixed", None) or {}
    only = spec.pop("search", None)
    if not isinstance(fixed_spec, Mapping):
        raise ParamError("--space 'fixed': expected a mapping of parameter names to values")
    if only is not None and (not isinstance(only, list)
                             or not all(isinstance(k, str) for k in only)):
        raise ParamError("--space 'search': expected a list of parameter names")
    for key in [*spec, *fixed_spec, *(only or [])]:
        if key not in every:
            raise ParamError(f"--space: unknown {model} parameter '{key}' "
                             f"(see 'afvnn params show --model {model}')")
        if key in FRAME_SIZE and key not in fixed_spec:
            raise ParamError(f"--space: '{key}' cannot be searched: clips are decoded once "
                             "at the start's frame size, stabilisation and black bars")
    for key in spec:
        if key not in by_key:
            raise ParamError(f"--space '{key}': only scalar parameters can be searched; "
                             "put it under 'fixed'")
        if key in fixed_spec:
            raise ParamError(f"--space '{key}': both searched and fixed")
    fixed: dict[str, Any] = {}
    for key, value in fixed_spec.items():
        try:
            fixed[key] = check_value(every[key], value)
        except ParamError as exc:
            raise ParamError(f"--space 'fixed': {exc}") from None
    dims, unranged = [], []
    for key, f in by_key.items():
        if key in fixed or (only is not None and key not in only):
            continue
        if key in spec:
            dims.append(_dimension(key, f, spec[key], f.metadata))
            continue
        if only is None and (key in NOT_SEARCHED or f"{key}@{model}" in NOT_SEARCHED):
            continue
        dim = default_range(key, f, getattr(start, f.name), model)
        if dim is None:
            unranged.append(key)
        else:
            dims.append(dim)
    if not dims:
        raise ParamError("--space leaves nothing to search")
    space = SearchSpace(model, cls, tuple(dims), tuple(fixed.items()), tuple(unranged))
    space.table(start, {})  # the fixed values must make a valid table with the start's
    return space


def load_space_spec(path: str | Path | None) -> dict[str, Any]:
    """Read a ``--space`` YAML into a mapping (empty for None).

    Raises
    ------
    ParamError
        Missing, unreadable, not YAML, or not a mapping.
    """
    if path is None:
        return {}
    path = Path(path)
    data = read_yaml(path, "search space file")
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParamError(f"{path}: expected a mapping of parameter names to ranges")
    return data
