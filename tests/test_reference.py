"""The optimised core against the naive cell-by-cell reference (tests/reference/afvnn.py).

Every record column is compared frame by frame by ``reference.compare``: values
within 1e-9 with ``precision: float64``, 0/1 decisions exactly, the direction block
up to exact ties. The default ``precision: float32`` must give the same decisions
with values within float32 rounding.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import bar_frames, ground_approach_frames, looming_frames
from reference.afvnn import ReferenceModel, compare

from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import CONFIG_DIR, Params, load_params
from afvnn_cli.synth import render

ROOT = Path(__file__).resolve().parents[1]
SMALL = Params(width=64, height=64, precision="float64")
# float32 keeps ~7 significant digits: measured deviations are <= 2e-6. Eq. (8)'s
# Yhat = (Y - Ybar) / (Y + Ybar), and the threshold built from it (Eq. 9), magnify
# them where Y_lob ~ -Ybar near rest (4e-3 measured on the ground approach).
FLOAT32_TOL = 1e-5
FLOAT32_TOLS = {"relative_change": 1e-2, "threshold": 1e-2}

# Every option that changes the numerics, each in at least one configuration.
CONFIGS = {
    "default": SMALL,
    "literal.yaml": load_params(CONFIG_DIR / "literal.yaml").replace(
        width=64, height=64, precision="float64"),
    "literal-shunting-mean-existing": SMALL.replace(shunting="literal", border="mean-existing"),
    "zero-border-rectified-exp1m": SMALL.replace(border="zero", medulla_response="rectified",
                                                 medulla_sigmoid="exp(1-m)"),
    "direction-or-expansion": SMALL.replace(alarm_rule="direction-or-expansion",
                                            expansion_threshold=0.3),
    "8bit-spikes-dt": SMALL.replace(luminance_scale="8bit", alarm_rule="spikes",
                                    spike_at_zero=True, dt=0.5, lam=0.05, l=3, tau=0.4,
                                    S_p=4, N_p=2, eps=1e-3, A_P=1.5, B_P=3.0,
                                    w_uv=[[0.0, 0.1, 0.0], [0.2, 0.4, 0.1], [0.0, 0.3, -0.1]]),
}


def _compare(core_rows: list[dict], ref_rows: list[dict], stream: int = 0,
             tol: float = 1e-9, tols: dict[str, float] | None = None) -> None:
    compare(core_rows, ref_rows, (*AFVNNModel.columns, *AFVNNModel.debug_columns), stream,
            tol, tols)


def _run_both(frames: list[np.ndarray], params: Params) -> tuple[list[dict], list[dict]]:
    core, ref = AFVNNModel(params), ReferenceModel(params)
    return [core.step(f[None]) for f in frames], [ref.step(f) for f in frames]


def _random(n: int, size: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (size, size), dtype=np.uint8) for _ in range(n)]


@pytest.mark.parametrize("name", CONFIGS)
def test_random_frames_match_reference(name):
    _compare(*_run_both(_random(10, 64, seed=7), CONFIGS[name]))


@pytest.mark.parametrize("name", CONFIGS)
def test_looming_frames_match_reference(name):
    _compare(*_run_both(looming_frames(n=24, size=64, contact=22, r0=2.0), CONFIGS[name]))


@pytest.mark.slow
def test_ground_approach_alarms_match_reference():
    core, ref = _run_both(ground_approach_frames(n=54, contact=50), Params(precision="float64"))
    assert any(r["alarm"] for r in ref), "the stimulus must exercise the alarm"
    _compare(core, ref)


@pytest.mark.slow
def test_expansion_rule_alarms_match_reference():
    # A centred looming disc does not move down: the printed rule never alarms on it,
    # the expansion rule does, so the comparison checks I_E and not only I_D.
    frames = looming_frames(n=40, contact=36)
    printed = ReferenceModel(Params(precision="float64"))
    assert not any(printed.step(f)["alarm"] for f in frames)
    core, ref = _run_both(frames, Params(precision="float64", alarm_rule="direction-or-expansion"))
    assert any(r["alarm"] for r in ref), "the stimulus must exercise the expansion rule"
    _compare(core, ref)


def test_reference_refuses_what_it_does_not_cover():
    for option in ({"alarm_rule": "time-to-contact"}, {"windows": "seconds"}):
        with pytest.raises(NotImplementedError, match=next(iter(option))):
            ReferenceModel(Params(**option))


@pytest.mark.parametrize("scenario", ["car-approach", "pan"])
def test_synth_scenarios_match_reference(scenario):
    frames, _ = render(scenario, size=(64, 64), frames=24, seed=1)
    _compare(*_run_both(list(frames), SMALL.replace(alarm_rule="spikes")))


def test_batched_streams_match_one_reference_each():
    streams = [bar_frames(270, n=16, size=64), looming_frames(n=16, size=64, contact=14),
               _random(16, 64, seed=3)]
    params = CONFIGS["literal-shunting-mean-existing"]
    core = AFVNNModel(params, batch=len(streams))
    rows = [core.step(np.stack(frames)) for frames in zip(*streams, strict=True)]
    for i, frames in enumerate(streams):
        ref = ReferenceModel(params)
        _compare(rows, [ref.step(f) for f in frames], stream=i)


@pytest.mark.slow
@pytest.mark.parametrize("stimulus", ["random", "looming", "ground"])
def test_default_float32_core_keeps_the_reference_decisions(stimulus):
    frames = {"random": lambda: _random(16, 128, seed=5),
              "looming": lambda: looming_frames(n=40, contact=36),
              "ground": lambda: ground_approach_frames(n=54, contact=50)}[stimulus]()
    params = Params()
    assert params.precision == "float32"
    _compare(*_run_both(frames, params), tol=FLOAT32_TOL, tols=FLOAT32_TOLS)
