"""Numerical safety: any uint8 frames and any valid parameter table give finite, bounded output.

The parameter tables are drawn from the fields' own metadata (bounds, choices),
so a new parameter is covered without touching this file. Fields bounded only
below are drawn up to ``_CAP``; the cross-field rules (lambda*l < 1, N_p <= S_p,
n_sp <= n_ts) are met by construction; the retina size is the frames' size.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from afvnn_cli.models import make_model
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import FACTOR_GATES, Params, ParamTable, yaml_key

_CAP = 1e6  # upper end for floats without an upper bound
_INT_CAP = 1000  # and for integers (windows longer than the run behave alike)
_ULP = float(np.finfo(np.float64).eps)

# Derandomized so that CI runs the same examples every time; set AFVNN_HYPOTHESIS_RANDOM=1
# to explore new ones (with --hypothesis-seed to replay one).
SETTINGS = settings(max_examples=120, deadline=None, database=None,
                    derandomize=not os.environ.get("AFVNN_HYPOTHESIS_RANDOM"),
                    suppress_health_check=[HealthCheck.too_slow])


def _field(f: dataclasses.Field[Any]) -> st.SearchStrategy[Any]:
    meta = f.metadata
    if meta["choices"] is not None:
        return st.sampled_from(meta["choices"])
    if f.type == "bool":
        return st.booleans()
    if f.type == "int":
        lo = int(meta["lo"]) + (1 if meta["lo_open"] else 0) if meta["lo"] is not None else 0
        hi = min(int(meta["hi"]), _INT_CAP) if meta["hi"] is not None else _INT_CAP
        return st.integers(lo, max(lo, hi))
    if f.type == "float":
        lo = meta["lo"] if meta["lo"] is not None else -_CAP
        hi = meta["hi"] if meta["hi"] is not None else _CAP
        return st.floats(lo, hi, exclude_min=meta["lo_open"], exclude_max=meta["hi_open"],
                         allow_nan=False)
    # a 3x3 weight table
    row = st.lists(st.floats(-1, 1, allow_nan=False), min_size=3, max_size=3)
    return st.lists(row, min_size=3, max_size=3)


@st.composite
def tables(draw: st.DrawFn, cls: type[ParamTable], size: int) -> Any:
    """A valid ``cls`` table for frames of ``size`` x ``size``."""
    values = {f.name: draw(_field(f)) for f in dataclasses.fields(cls)
              if yaml_key(f) not in ("width", "height")}
    values["width"] = values["height"] = size
    if cls is Params:
        # lambda*l < 1 with margin against rounding; N_p <= S_p; weights not summing to 0.
        values["lam"] = draw(st.floats(0, 0.999)) / values["l"]
        values["N_p"] = draw(st.integers(1, values["S_p"]))
        if abs(sum(map(sum, values["w_uv"]))) < 1e-6:
            values["w_uv"][1][1] += 1.0
        if size % 64:  # the pooled retina must stay a multiple of 32
            values["retina_pool_below_fps"] = 0.0
        for key in FACTOR_GATES:
            if values[key] <= 1:  # a factor: 0 (off) or more than 1
                values[key] = 0.0
        # One direction block (a 32 x 32 retina, pooled or not) has no expansion index.
        if size == 32 or (size == 64 and values["retina_pool_below_fps"] > 0):
            if values["alarm_rule"] == "direction-or-expansion":
                values["alarm_rule"] = "direction-and-spikes"
            if values["ttc_local_threshold"] <= 0:
                values["ttc_expansion_gate"] = -1.0
    if cls is LgmdParams:
        values["n_sp"] = draw(st.integers(1, values["n_ts"]))
    return cls(**values)


def _frame(kind: str, size: int, k: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if kind == "constant":
        return np.full((size, size), seed % 256, np.uint8)
    if kind == "alternating":
        return np.full((size, size), 255 * (k % 2), np.uint8)
    if kind == "spike":  # one bright pixel on black, somewhere new each frame
        f = np.zeros((size, size), np.uint8)
        f[tuple(rng.integers(0, size, 2))] = 255
        return f
    if kind == "checker":  # the strongest local contrast, flipping every frame
        yy, xx = np.mgrid[0:size, 0:size]
        return (255 * ((xx + yy + k) % 2)).astype(np.uint8)
    return rng.integers(0, 256, (size, size), dtype=np.uint8)


@st.composite
def videos(draw: st.DrawFn, size: int) -> list[np.ndarray]:
    kinds = st.sampled_from(["constant", "alternating", "spike", "checker", "noise"])
    plan = draw(st.lists(st.tuples(kinds, st.integers(0, 2**32 - 1)), min_size=2, max_size=12))
    return [_frame(kind, size, k, seed) for k, (kind, seed) in enumerate(plan)]


def run_strict(model: Any, frames: list[np.ndarray]) -> dict[str, np.ndarray]:
    """Step ``model`` over ``frames`` with every NumPy warning (overflow, 0/0) an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rows = [model.step(f[None]) for f in frames]
    return {k: np.concatenate([r[k] for r in rows]) for k in rows[0]}


def assert_finite_and_flags(out: dict[str, np.ndarray], flags: tuple[str, ...],
                            n: int) -> None:
    for key, values in out.items():
        assert values.shape == (n,), key
        assert np.all(np.isfinite(values)), (key, values)
    for key in flags:
        assert set(np.unique(out[key])) <= {0, 1}, (key, out[key])


sizes = st.sampled_from([32, 64])


@pytest.mark.slow
@SETTINGS
@given(data=st.data(), size=sizes)
def test_afvnn_is_finite_and_bounded(data: st.DataObject, size: int) -> None:
    params = data.draw(tables(Params, size))
    frames = data.draw(videos(size))
    out = run_strict(AFVNNModel(params), frames)
    assert_finite_and_flags(out, ("spike", "direction_ok", "spike_ok", "alarm"), len(frames))
    # Eq. (7) keeps the lobula inside (-B_P, B_P), exactly so only in real arithmetic: the
    # literal form reaches the bound by its clip, and when |drive| >> A_P the bounded form's
    # B u (1 - e^{-r dt}) / r rounds to B_P or one ulp past it (docs/errors.md).
    assert np.all(np.abs(out["membrane_potential"]) <= params.B_P * (1 + 4 * _ULP))
    assert np.all(out["threshold"] >= 0)
    assert np.all(np.abs(out["lobula_input_norm"]) <= 1)


@SETTINGS
@given(data=st.data(), size=sizes)
def test_lgmd_is_finite_and_bounded(data: st.DataObject, size: int) -> None:
    params = data.draw(tables(LgmdParams, size))
    frames = data.draw(videos(size))
    out = run_strict(make_model("lgmd", params), frames)
    assert_finite_and_flags(out, ("spike", "ffi", "alarm", "raw_spike"), len(frames))
    kappa = out["membrane_potential"]
    assert np.all((kappa >= 0.5) & (kappa < 1.0)), kappa  # a sigmoid of K >= 0
    assert np.all(out["spike"] <= out["raw_spike"])  # FFI only removes spikes

