"""Models behind one small interface, so the pipeline, writers and evaluation are shared.

A model turns a stack of gray frames into one record per stream. Adding a model
means one module here that defines a :class:`~afvnn_cli.models.base.Model` and one
entry in :data:`MODELS`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.models.base import Model
from afvnn_cli.models.lgmd import LgmdModel
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import Params

MODELS: dict[str, Callable[..., Model]] = {"afvnn": AFVNNModel, "lgmd": LgmdModel}
#: Each model's parameter table, for ``afvnn params show --model NAME``.
PARAM_TABLES: dict[str, type] = {"afvnn": Params, "lgmd": LgmdParams}


def make_model(name: str, params: Any = None, batch: int = 1) -> Model:
    """Build the model called ``name`` (``"afvnn"``, ``"lgmd"``) with its own parameter table.

    ``params`` is that model's table (:class:`~afvnn_cli.params.Params` for afvnn,
    :class:`~afvnn_cli.models.lgmd_params.LgmdParams` for lgmd); ``None`` means its defaults.
    """
    try:
        factory = MODELS[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}; choose from {', '.join(MODELS)}") from None
    return factory(params, batch=batch)


__all__ = ["MODELS", "PARAM_TABLES", "Model", "make_model"]
