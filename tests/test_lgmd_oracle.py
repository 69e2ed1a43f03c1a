"""The optimized LGMD equals the implementation it replaced (tests/reference/lgmd.py) to 1e-9."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from helpers import ground_approach_frames, looming_frames
from reference.lgmd import OracleLgmdModel
from reference.lgmd import grouping_layer as oracle_grouping

from afvnn_cli.models.lgmd import LgmdModel, grouping_layer
from afvnn_cli.models.lgmd_params import LgmdParams

COLUMNS = (*LgmdModel.columns, *LgmdModel.debug_columns)
INTEGER = ("spike", "ffi", "alarm", "kept_cells", "raw_spike")


def _frames(kind: str, n: int = 24, b: int = 1, size: int = 64) -> np.ndarray:
    """``(n, b, size, size)`` uint8 stacks; stream ``j`` of a batch is a shifted copy."""
    rng = np.random.default_rng(3)
    if kind == "random":
        return rng.integers(0, 256, (n, b, size, size)).astype(np.uint8)
    if kind == "flicker":
        frames = np.zeros((n, b, size, size), np.uint8)
        frames[1::2] = 255
        return frames
    make = looming_frames if kind == "looming" else ground_approach_frames
    clip = np.array(make(n, size=size))
    return np.stack([np.roll(clip, 3 * j, axis=2) for j in range(b)], axis=1)


def _run(model: object, frames: np.ndarray) -> dict[str, np.ndarray]:
    rows = [model.step(f) for f in frames]  # type: ignore[attr-defined]
    return {k: np.array([r[k] for r in rows]) for k in COLUMNS}


@pytest.mark.parametrize(("kind", "changes"), [
    ("looming", {}),
    ("approach", {}),
    ("random", {}),
    ("flicker", {}),
    ("looming", {"persistence": 0.5}),
    ("random", {"luminance_scale": "unit", "T_de": 15.0 / 255, "T_FFI": 10.0 / 255}),
    ("approach", {"T_de": 0.5, "W_I": 1.3, "C_w": 2.0}),
    ("random", {"inhibition_kernel": [[0.0, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.0]]}),
])
@pytest.mark.parametrize("batch", [1, 3])
def test_optimized_lgmd_equals_the_oracle(kind: str, changes: dict, batch: int) -> None:
    params = LgmdParams(precision="float64", **changes)
    frames = _frames(kind, b=batch)
    got = _run(LgmdModel(params, batch=batch), frames)
    want = _run(OracleLgmdModel(params, batch=batch), frames)
    for k in COLUMNS:
        assert got[k].shape == want[k].shape == (len(frames), batch)
        if k in INTEGER:
            assert np.array_equal(got[k], want[k]), k
        else:
            np.testing.assert_allclose(got[k], want[k], rtol=1e-9, atol=1e-12, err_msg=k)
    # The comparison is not vacuous: cells are kept and kappa moves off 0.5.
    if kind in ("looming", "random") and not changes:
        assert want["kept_cells"].max() > 0 and want["membrane_potential"].max() > 0.6


def test_reset_forgets_the_history() -> None:
    frames = _frames("looming")
    model = LgmdModel(LgmdParams(precision="float64"))
    first = _run(model, frames)
    model.reset()
    again = _run(model, frames)
    for k in COLUMNS:
        assert np.array_equal(first[k], again[k]), k


def test_float32_stays_close_to_float64() -> None:
    frames = np.array(looming_frames(40, contact=36))[:, None]
    a = _run(LgmdModel(LgmdParams(precision="float64")), frames)
    b = _run(LgmdModel(LgmdParams(precision="float32")), frames)
    np.testing.assert_allclose(b["membrane_potential"], a["membrane_potential"], rtol=1e-5)
    assert a["alarm"].any() and np.array_equal(a["alarm"], b["alarm"])


@pytest.mark.parametrize("level", [0.0, 1e-100])
def test_grouping_with_a_vanishing_omega_equals_the_oracle(level: float) -> None:
    # delta_c at the smallest double and a flat S: 1 / omega overflows, so G is divided.
    s = np.full((1, 8, 8), level)
    s[0, 2, 3] = 3 * level
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        g, omega = grouping_layer(s, 4.0, 5e-324, 0.5, 0.0)
        want_g, want_omega = oracle_grouping(s, 4.0, 5e-324, 0.5, 0.0)
    np.testing.assert_allclose(omega, want_omega, rtol=1e-9)
    np.testing.assert_allclose(g, want_g, rtol=1e-9, atol=0)
    assert np.all(np.isfinite(g)) and (level == 0 or g.max() > 0)


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("changes", [{}, {"persistence": 0.5}])
def test_uint8_frames_give_what_their_float_levels_give(precision: str, changes: dict) -> None:
    # 8-bit frames take the gray-level difference; the same levels as floats go through
    # a float luminance. Every value must agree to the last bit.
    frames = _frames("approach", b=2)
    params = LgmdParams(precision=precision, **changes)
    got = _run(LgmdModel(params, batch=2), frames)
    want = _run(LgmdModel(params, batch=2), frames.astype(np.float32))
    for k in COLUMNS:
        assert np.array_equal(got[k], want[k]), k
    assert want["kept_cells"].max() > 0
