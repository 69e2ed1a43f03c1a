"""The one registry of models: name -> model class, and what is built from it.

Everything outside ``models/`` asks this registry for a model's parameter
table, frame size and plot style, so a new model is one module that defines a
:class:`~afvnn_cli.models.base.Model` and calls :func:`register`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from afvnn_cli.errors import ParamError
from afvnn_cli.models.base import Model
from afvnn_cli.params import ParamTable, from_mapping, load_params, parse_assignment

#: The model run by default; ``--params`` and bare ``--set`` keys apply to it.
PRIMARY = "afvnn"
#: Every model by name, in registration order (the order of ``--help`` and errors).
MODELS: dict[str, type[Model]] = {}

M = TypeVar("M", bound=type)


def register(cls: M) -> M:
    """Add a model class to :data:`MODELS` under its ``name`` (usable as a decorator)."""
    MODELS[cls.name] = cls  # type: ignore[attr-defined]
    return cls


def model_class(name: str) -> type[Model]:
    """The class registered as ``name``.

    Raises
    ------
    ValueError
        No model of that name.
    """
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}; choose from {', '.join(MODELS)}") from None


def make_model(name: str, params: Any = None, batch: int = 1) -> Model:
    """Build the model called ``name`` with its own parameter table (``None``: its defaults)."""
    return model_class(name)(params, batch=batch)


def build_models(names: Sequence[str], tables: Mapping[str, Any]) -> list[Model]:
    """One model per name, each with its table from ``tables`` (absent: its defaults)."""
    return [make_model(name, tables.get(name)) for name in names]


def parse_model_names(text: str) -> list[str]:
    """``"afvnn,lgmd"`` -> ``["afvnn", "lgmd"]``.

    Raises
    ------
    ValueError
        An unknown or repeated name.
    """
    names = [n.strip() for n in text.split(",")]
    for name in names:
        if name not in MODELS:
            raise ValueError(f"unknown model {name!r}; choose from {', '.join(MODELS)} "
                             f"(several: comma-separated, e.g. {','.join(list(MODELS)[:2])})")
    if len(set(names)) != len(names):
        raise ValueError(f"a model is named twice in {text!r}")
    return names


def resolve_tables(names: Sequence[str], files: Mapping[str, str | Path | None] | None = None,
                   assignments: Sequence[str] = (), primary: str = PRIMARY
                   ) -> dict[str, ParamTable]:
    """The parameter table of ``primary`` and of every model in ``names``.

    Each table starts from its defaults, then its YAML file (``files[name]``),
    then the ``KEY=VALUE`` assignments: ``tau=0.3`` (or ``afvnn.tau=0.3``) sets
    the primary model's ``tau``, ``lgmd.T_s=0.8`` the LGMD table's ``T_s``.

    >>> resolve_tables(["lgmd"], assignments=["lgmd.T_s=0.8"])["lgmd"].T_s
    0.8

    Raises
    ------
    ParamError
        A bad file, key or value, or a key of a model that is not run (a bare key
        when ``primary`` is not among ``names``: it would be silently ignored).
    """
    wanted = list(dict.fromkeys([primary, *names]))
    files = files or {}
    tables: dict[str, ParamTable] = {m: load_params(files.get(m), cls=MODELS[m].table)
                                     for m in wanted}
    changes: dict[str, dict[str, Any]] = {m: {} for m in wanted}
    for text in assignments:
        key, value = parse_assignment(text)
        model, dot, short = key.partition(".")
        if not dot:
            model, short = primary, key
            if model not in names:
                hint = f"; {names[0]}'s keys are {names[0]}.KEY" if names else ""
                raise ParamError(f"--set {key}: a bare key is {primary}'s, and {primary} is "
                                 f"not run (--model {','.join(names)}){hint}")
        elif model not in MODELS:
            raise ParamError(f"--set {key}: unknown model {model!r}; choose from "
                             f"{', '.join(MODELS)}")
        elif model not in names:
            raise ParamError(f"--set {key}: model {model} is not run (--model "
                             f"{','.join([*names, model])})")
        changes[model][short] = value
    for m, mine in changes.items():
        if mine:
            try:
                tables[m] = from_mapping(mine, tables[m])
            except ParamError as exc:
                raise ParamError(f"--set: {exc}" if m == primary else f"--set: {m} {exc}") from None
    return tables


def as_table(name: str, params: Any) -> ParamTable | None:
    """Model ``name``'s table from what a notebook hands over.

    ``params`` is that table itself, a mapping of its YAML keys (``{"tau": 0.3}``,
    over the defaults), a YAML path or a shipped table's name, or ``None`` (the
    defaults, returned as ``None``).

    Raises
    ------
    TypeError
        ``params`` is another model's table or of another kind.
    ParamError
        A bad file, key or value.
    """
    table = model_class(name).table
    if params is None or isinstance(params, table):
        return params
    if isinstance(params, ParamTable):
        raise TypeError(f"params is a {type(params).__name__}, but model {name!r} reads "
                        f"{table.__name__}")
    if isinstance(params, Mapping):
        return from_mapping(params, cls=table)
    if isinstance(params, (str, Path)):
        return load_params(params, cls=table)
    raise TypeError(f"params must be a {table.__name__}, a dict of its keys or a YAML path, "
                    f"got {type(params).__name__}")
