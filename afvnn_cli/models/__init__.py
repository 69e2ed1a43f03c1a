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

MODELS: dict[str, Callable[..., Model]] = {"afvnn": AFVNNModel}


def make_model(name: str, params: Any = None, batch: int = 1) -> Model:
    """Build the model called ``name`` (``"afvnn"``) with its parameter table."""
    try:
        factory = MODELS[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}; choose from {', '.join(MODELS)}") from None
    return factory(params, batch=batch)


__all__ = ["MODELS", "Model", "make_model"]
