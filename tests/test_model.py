"""The AFVNN model end to end on in-memory stimuli: invariants and the paper's behaviour."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from helpers import bar_frames, ground_approach_frames, looming_frames, run_model

from afvnn_cli.params import Params, load_params
from afvnn_cli.regions import regions_from_flags

LITERAL = Params().replace(correlator_sign=1, lobula_input="difference",
                           direction_input="difference", direction_sign=1)


def _inputs() -> dict[str, list[np.ndarray]]:
    rng = np.random.default_rng(3)
    return {
        "random": [rng.integers(0, 256, (128, 128), dtype=np.uint8) for _ in range(30)],
        "flicker": [np.full((128, 128), 255 * (i % 2), dtype=np.uint8) for i in range(30)],
        "noise": [np.clip(128 + rng.normal(0, 5, (128, 128)), 0, 255).astype(np.uint8)
                  for _ in range(30)],
        "checker": [np.kron((np.indices((16, 16)).sum(0) + i) % 2 * 255,
                            np.ones((8, 8))).astype(np.uint8) for i in range(30)],
    }


@pytest.mark.parametrize("params", [Params(), LITERAL,
                                    Params().replace(medulla_response="rectified"),
                                    Params().replace(shunting="literal"),
                                    load_params("forward-camera")],
                         ids=["default", "literal", "rectified", "literal-shunting",
                              "forward-camera"])
@pytest.mark.parametrize("name", ["random", "flicker", "noise", "checker"])
def test_outputs_finite_and_potential_within_B_P(name, params):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any NumPy overflow or invalid-value warning fails
        out = run_model(_inputs()[name], params)
    for key, values in out.items():
        assert np.all(np.isfinite(values)), key
    assert np.all(np.abs(out["membrane_potential"]) <= params.B_P)
    assert set(np.unique(out["alarm"])) <= {0, 1}


def test_constant_scene_gives_exactly_zero_response():
    frame = np.random.default_rng(0).integers(0, 256, (128, 128), dtype=np.uint8)
    out = run_model([frame] * 20)
    for key in ("membrane_potential", "threshold", "spike", "direction_h", "direction_v",
                "direction_ok", "spike_ok", "alarm", "lobula_input", "medulla_sum"):
        assert np.all(out[key] == 0), key


# The rounding left of an exact cancellation: float32's ulp (~1e-7 of LMC values
# up to B_l = 10, squared by Eq. 5, over 1,024 medulla cells); a bar moving down
# drives the medulla sum to ~1.2.
_ROUNDING = {"float64": 1e-9, "float32": 1e-3}


@pytest.mark.parametrize("precision", _ROUNDING)
def test_uniform_flicker_does_not_drive_the_correlators(precision):
    # a spatially uniform change reaches every LMC alike, and Eq. (5) is antisymmetric
    frames = [np.full((128, 128), 60 + 150 * ((i // 3) % 2), dtype=np.uint8) for i in range(24)]
    out = run_model(frames, Params(precision=precision))
    assert np.abs(out["medulla_sum"]).max() < _ROUNDING[precision]
    assert not out["spike"].any() and not out["alarm"].any()


@pytest.mark.parametrize("angle", range(0, 360, 45))
def test_direction_of_a_translating_bar_within_45_degrees(angle):
    out = run_model(bar_frames(angle))
    h, v = out["direction_h"], out["direction_v"]
    moving = np.abs(h) + np.abs(v) > 1e-3
    assert moving.sum() >= 30
    err = (np.degrees(np.arctan2(v[moving], h[moving])) - angle + 180) % 360 - 180
    assert np.mean(np.abs(err) <= 45) >= 0.9
    mean = np.degrees(np.angle(np.mean(np.exp(1j * np.radians(err)))))
    assert abs(mean) <= 45


def test_ground_approach_alarms_before_contact_and_not_after():
    out = run_model(ground_approach_frames(contact=50))
    regions = regions_from_flags(out["alarm"])
    assert regions, "no alarm on an approaching ball"
    assert all(a >= 40 and b <= 52 for a, b in regions)
    y = out["membrane_potential"]
    assert y[40:50].max() > 0.5 > y[:30].max()


def test_static_noisy_scene_never_alarms_or_spikes():
    rng = np.random.default_rng(5)
    base = rng.integers(60, 200, (128, 128)).astype(np.float64)
    frames = [np.clip(base + rng.normal(0, 3, base.shape), 0, 255).astype(np.uint8)
              for _ in range(60)]
    out = run_model(frames)
    assert not out["spike"].any() and not out["alarm"].any()
    assert np.abs(out["membrane_potential"]).max() < 0.1


def test_looming_potential_rises_toward_contact():
    out = run_model(looming_frames(n=40, contact=36))
    y = out["membrane_potential"]
    assert y[30:37].max() > 0.5
    assert y[30:37].max() > 5 * np.abs(y[:20]).max()
    assert out["spike"][28:38].sum() >= 2


def test_literal_reading_misses_the_approach():
    # documented in docs/model.md: the printed Eq. (5)-(7) signs give no alarm
    out = run_model(ground_approach_frames(contact=50), LITERAL)
    assert not out["alarm"].any()


@pytest.mark.parametrize("params", [Params(), load_params("forward-camera")],
                         ids=["default", "forward-camera"])
def test_batched_step_equals_independent_streams(params):
    from afvnn_cli.models.afvnn import AFVNNModel

    a, b = ground_approach_frames(seed=0), bar_frames(30, n=60)
    batched = AFVNNModel(params, batch=2)
    rows = [batched.step(np.stack([fa, fb])) for fa, fb in zip(a, b, strict=True)]
    for i, frames in enumerate((a, b)):
        single = run_model(frames, params)
        for key in single:
            # rtol: a time to contact n / g magnifies the last bits of a small growth rate.
            np.testing.assert_allclose([r[key][i] for r in rows], single[key], rtol=1e-9,
                                       atol=1e-12, err_msg=key)


def test_expansion_option_catches_a_centred_approach_without_new_alarms_on_translation():
    from afvnn_cli.synth import render

    frames, truth = render("looming", size=(128, 128), frames=80, fps=25.0, seed=0)
    option = Params().replace(alarm_rule="direction-or-expansion")
    out = run_model(list(frames), option)
    regions = regions_from_flags(out["alarm"])
    (a, b), = truth
    assert regions and all(a <= s and e <= b + 2 for s, e in regions)
    # the option only adds alarms to Eq. (17)'s
    default = run_model(list(render("looming", size=(128, 128), frames=80, fps=25.0,
                                    seed=0)[0]))["alarm"]
    assert np.all(out["alarm"] >= default) and out["alarm"].sum() > default.sum()
    for angle in (0, 45, 90, 135, 180):
        assert not run_model(bar_frames(angle, n=60), option)["alarm"].any()


@pytest.mark.parametrize("frames", [ground_approach_frames(), looming_frames(n=40, contact=36),
                                    bar_frames(270, n=40)], ids=["ground", "looming", "bar-down"])
def test_float32_precision_keeps_every_decision(frames):
    f64 = run_model(frames, Params(precision="float64"))
    f32 = run_model(frames)  # the default
    for key in ("spike", "direction_ok", "spike_ok", "alarm", "direction_block"):
        np.testing.assert_array_equal(f32[key], f64[key], err_msg=key)
    np.testing.assert_allclose(f32["membrane_potential"], f64["membrane_potential"], atol=1e-4)
    assert f32["membrane_potential"].dtype == np.float64  # the lobula stays float64
