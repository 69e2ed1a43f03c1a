"""Models behind one small interface, so the pipeline, writers and evaluation are shared.

A model turns a stack of gray frames into one record per stream. Adding a model
means one module that defines a :class:`~afvnn_cli.models.base.Model` (its name,
parameter table, frame size and plot style) and registers it with
:func:`~afvnn_cli.models.registry.register`; nothing outside ``models/`` names it.
"""

from __future__ import annotations

from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.models.base import Model, PlotStyle
from afvnn_cli.models.lgmd import LgmdModel
from afvnn_cli.models.registry import (
    MODELS,
    PRIMARY,
    build_models,
    make_model,
    model_class,
    parse_model_names,
    register,
    resolve_tables,
)

register(AFVNNModel)
register(LgmdModel)

__all__ = ["MODELS", "PRIMARY", "Model", "PlotStyle", "build_models", "make_model",
           "model_class", "parse_model_names", "register", "resolve_tables"]
