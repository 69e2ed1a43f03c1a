"""The LGMD baseline (Yue & Rind 2006): layers by hand, FFI, collision window, multi-model runs."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from helpers import looming_frames

import afvnn_cli
from afvnn_cli.cli.main import cli
from afvnn_cli.errors import ParamError
from afvnn_cli.models import make_model
from afvnn_cli.models.lgmd import (
    LgmdModel,
    conv3x3,
    excitation_layer,
    ffi_value,
    grouping_layer,
    inhibition_layer,
    lgmd_potential,
    photoreceptor_layer,
    summation_layer,
)
from afvnn_cli.models.lgmd_params import INHIBITION_KERNEL, LgmdParams
from afvnn_cli.params import CONFIG_DIR, Params, describe, from_mapping, load_params
from afvnn_cli.pipeline import run, run_models

ROOT = Path(__file__).resolve().parents[1]
KERNEL = np.array(INHIBITION_KERNEL)
LGMD_COLUMNS = ["frame", "time_s", "membrane_potential", "threshold", "spike", "ffi", "alarm"]


def pan_frames(n: int = 40, size: int = 128, shift: int = 2, seed: int = 0) -> list[np.ndarray]:
    """A random texture sliding left by ``shift`` pixels per frame: whole-field motion."""
    rng = np.random.default_rng(seed)
    wide = (rng.random((size, size + shift * n)) * 80 + 100).astype(np.uint8)
    return [wide[:, t * shift : t * shift + size].copy() for t in range(n)]


def run_lgmd(frames: list[np.ndarray], **changes: object) -> dict[str, np.ndarray]:
    model = LgmdModel(LgmdParams(**changes))  # type: ignore[arg-type]
    rows = [model.step(f[None]) for f in frames]
    return {k: np.array([r[k][0] for r in rows]) for k in rows[0]}


def stack(a: list[list[float]]) -> np.ndarray:
    return np.array(a, dtype=np.float64)[None]


# --- layers, by hand ----------------------------------------------------------------------


def test_conv3x3_impulse_and_replicated_border() -> None:
    impulse = np.zeros((1, 3, 3))
    impulse[0, 1, 1] = 8.0
    # An impulse at the centre reaches each neighbour with that neighbour's kernel weight.
    assert np.array_equal(conv3x3(impulse, KERNEL)[0], [[1, 2, 1], [2, 0, 2], [1, 2, 1]])
    # A constant image stays constant times the weight sum (1.5) up to the border.
    assert np.allclose(conv3x3(np.full((2, 4, 5), 10.0), KERNEL), 15.0)


def test_photoreceptor_excitation_inhibition_summation_by_hand() -> None:
    prev = stack([[0, 0, 0, 0], [0, 100, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    cur = stack([[0, 0, 0, 0], [0, 100, 40, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    prev_p = stack([[0, 0, 0, 0], [0, 100, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    p = photoreceptor_layer(cur, prev, prev_p, persistence=0.0)
    assert np.array_equal(p[0], [[0, 0, 0, 0], [0, 0, 40, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    p_half = photoreceptor_layer(cur, prev, prev_p, persistence=0.5)
    assert p_half[0, 1, 1] == 50.0 and p_half[0, 1, 2] == 40.0
    assert excitation_layer(p) is p
    i = inhibition_layer(prev_p, KERNEL)
    assert np.array_equal(i[0], [[12.5, 25, 12.5, 0], [25, 0, 25, 0], [12.5, 25, 12.5, 0],
                                 [0, 0, 0, 0]])
    s = summation_layer(p, 0.6 * i)
    # (1, 2): 40 - 0.6 * 25 = 25; (0, 0): 0 - 0.6 * 12.5 = -7.5
    assert s[0, 1, 2] == pytest.approx(25.0) and s[0, 0, 0] == pytest.approx(-7.5)


def test_grouping_threshold_on_uniform_summation() -> None:
    # Uniform S = s: Ce = s, omega = 0.01 + s / 4, G = s^2 / omega; kept when G * 0.5 >= 15.
    for s, kept in ((7.6, True), (7.5, False)):
        g, omega = grouping_layer(np.full((1, 4, 4), s), 4.0, 0.01, 0.5, 15.0)
        expected = s * s / (0.01 + s / 4)
        assert omega[0] == pytest.approx(0.01 + s / 4)
        assert np.allclose(g, expected if kept else 0.0)


def test_grouping_drops_an_isolated_cell_less_than_a_cluster() -> None:
    s = np.zeros((1, 4, 4))
    s[0, 1, 1] = 100.0
    g, omega = grouping_layer(s, 4.0, 0.01, 0.5, 15.0)
    ce = 100 / 9
    assert omega[0] == pytest.approx(0.01 + ce / 4)
    assert g[0, 1, 1] == pytest.approx(100 * ce / (0.01 + ce / 4))
    assert np.count_nonzero(g) == 1


def test_potential_and_spike_threshold() -> None:
    g = np.full((1, 4, 4), 2.0)  # K = 32, K / n_cell = 2
    k, kappa = lgmd_potential(g)
    assert k[0] == 32.0
    assert kappa[0] == pytest.approx(1 / (1 + math.exp(-2)))
    assert kappa[0] >= 0.88 > lgmd_potential(np.full((1, 4, 4), 1.99))[1][0]
    assert lgmd_potential(np.zeros((1, 4, 4)))[1][0] == 0.5


def test_ffi_value_is_mean_absolute_p() -> None:
    assert ffi_value(stack([[10, -30], [0, 20]]))[0] == 15.0


def test_first_steps_of_the_model_match_the_layers() -> None:
    f0 = np.zeros((4, 4), np.uint8)
    f1 = f0.copy()
    f1[1, 1] = 100
    model = LgmdModel()
    first = model.step(f0[None])
    assert first["membrane_potential"][0] == 0.5 and first["K"][0] == 0.0
    second = model.step(f1[None])
    ce = 100 / 9
    assert second["K"][0] == pytest.approx(100 * ce / (0.01 + ce / 4))
    assert second["ffi_value"][0] == 0.0  # FFI reads the delayed P layer: still 0
    assert second["kept_cells"][0] == 1
    assert second["threshold"][0] == 0.88


# --- behaviour ----------------------------------------------------------------------------


def test_looming_kappa_rises_and_alarm_comes_before_contact() -> None:
    out = run_lgmd(looming_frames(n=40, contact=36))
    kappa, spike, alarm = out["membrane_potential"], out["spike"], out["alarm"]
    assert kappa[:10].max() < 0.7 and kappa[25:34].max() >= 0.88
    first_spike = int(np.argmax(spike))
    assert spike.any() and first_spike < 36
    assert alarm.any() and int(np.argmax(alarm)) < 36


def test_unit_scale_never_passes_t_de() -> None:
    # On 0-1, |S| <= 1.9 and G <= 4|S| < 30, so no cell passes G * 0.5 >= 15.
    out = run_lgmd(looming_frames(), luminance_scale="unit")
    assert np.all(out["kept_cells"] == 0) and np.all(out["membrane_potential"] == 0.5)


def test_ffi_suppresses_a_pan() -> None:
    out = run_lgmd(pan_frames())
    assert out["raw_spike"][1:].sum() >= 30  # kappa alone would fire on every frame
    assert np.all(out["ffi"][2:] == 1)
    # FFI reads the previous P layer, so only the pan's first frame can leak a spike.
    assert out["spike"][2:].sum() == 0 and not out["alarm"].any()
    no_ffi = run_lgmd(pan_frames(), T_FFI=1e9)
    assert no_ffi["alarm"].any()


@pytest.mark.parametrize(("n_sp", "n_ts", "expected"), [
    (3, 5, [0, 0, 0, 1, 1, 0, 0, 1]),
    (4, 4, [0, 0, 0, 0, 0, 0, 0, 0]),
    (2, 2, [0, 1, 0, 0, 0, 0, 0, 1]),
])
def test_collision_window(n_sp: int, n_ts: int, expected: list[int]) -> None:
    model = LgmdModel(LgmdParams(n_sp=n_sp, n_ts=n_ts))
    spikes = [1, 1, 0, 1, 0, 0, 1, 1]
    got = [int(model.window.step(np.array([s]))[0]) for s in spikes]
    assert got == expected


def test_alarm_column_is_four_successive_spikes() -> None:
    out = run_lgmd(looming_frames())
    spike = out["spike"]
    for t, alarm in enumerate(out["alarm"]):
        assert alarm == int(t >= 3 and spike[t - 3 : t + 1].sum() == 4)


@pytest.mark.parametrize("kind", ["random", "constant", "flicker"])
def test_kappa_in_open_interval_and_batch_equals_single(kind: str) -> None:
    rng = np.random.default_rng(1)
    n, b = 12, 3
    if kind == "random":
        frames = rng.integers(0, 256, (n, b, 16, 16)).astype(np.uint8)
    elif kind == "constant":
        frames = np.full((n, b, 16, 16), 77, np.uint8)
    else:
        frames = np.zeros((n, b, 16, 16), np.uint8)
        frames[1::2] = 255
    model = LgmdModel(batch=b)
    kappas = np.array([model.step(f)["membrane_potential"] for f in frames])
    assert np.all(np.isfinite(kappas)) and np.all((kappas > 0) & (kappas < 1))
    single = LgmdModel()
    alone = np.array([single.step(f[:1])["membrane_potential"][0] for f in frames])
    assert np.array_equal(kappas[:, 0], alone)
    if kind == "constant":
        assert np.all(kappas == 0.5)


# --- parameters ---------------------------------------------------------------------------


def test_config_file_holds_the_defaults_and_every_key() -> None:
    assert load_params(CONFIG_DIR / "lgmd.yaml", cls=LgmdParams) == LgmdParams()
    keys = {row[0] for row in describe(LgmdParams)}
    text = (CONFIG_DIR / "lgmd.yaml").read_text()
    assert all(f"\n{k}:" in text for k in keys)


def test_lgmd_params_validation_and_shared_machinery() -> None:
    with pytest.raises(ParamError, match="n_sp"):
        LgmdParams(n_sp=5, n_ts=4)
    with pytest.raises(ParamError, match="T_s"):
        from_mapping({"T_s": 1.0}, cls=LgmdParams)
    with pytest.raises(ParamError, match="unknown parameter 'tau'"):
        from_mapping({"tau": 0.3}, LgmdParams())
    assert from_mapping({"W_I": 0.3}, LgmdParams()).W_I == 0.3
    assert from_mapping({"tau": 0.3}, Params()).tau == 0.3  # the AFVNN table as before
    assert load_params(None) == Params()


def test_make_model_takes_each_models_own_table() -> None:
    assert make_model("lgmd").params == LgmdParams()
    assert make_model("afvnn", Params()).name == "afvnn"
    with pytest.raises(TypeError, match="LgmdParams"):
        make_model("lgmd", Params())


# --- pipeline and CLI ---------------------------------------------------------------------


def test_decode_once_equals_separate_runs(make_video) -> None:
    video = make_video(looming_frames(n=24, contact=22))
    both = run_models(video, [make_model("afvnn"), make_model("lgmd")])
    alone = [run(video), run(video, model="lgmd")]
    assert [r.info.model for r in both] == ["afvnn", "lgmd"]
    for joint, single in zip(both, alone, strict=True):
        pd.testing.assert_frame_equal(joint.table, single.table)
        assert joint.regions == single.regions


def test_run_models_needs_one_frame_size(make_video) -> None:
    video = make_video(looming_frames(n=3))
    with pytest.raises(ParamError, match="frame size"):
        run_models(video, [make_model("afvnn"), make_model("lgmd", LgmdParams(width=96))])


def test_cli_lgmd_csv_columns(make_video, tmp_path: Path) -> None:
    video = make_video(looming_frames(n=40, contact=36))
    out = tmp_path / "run.csv"
    result = CliRunner().invoke(cli, ["detect", str(video), "--model", "lgmd", "--csv", str(out)])
    assert result.exit_code == 0, result.output
    with out.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == LGMD_COLUMNS and len(rows) == 41
    assert any(r[6] == "1" for r in rows[1:36])


def test_cli_two_models_write_one_csv_each(make_video, tmp_path: Path) -> None:
    video = make_video(looming_frames(n=10))
    out = tmp_path / "run.csv"
    result = CliRunner().invoke(cli, ["detect", str(video), "--model", "afvnn,lgmd", "--csv",
                                      str(out)])
    assert result.exit_code == 0, result.output
    assert not out.exists()
    afvnn = afvnn_cli.read_csv(tmp_path / "run.afvnn.csv")
    lgmd = afvnn_cli.read_csv(tmp_path / "run.lgmd.csv")
    assert list(lgmd.columns) == LGMD_COLUMNS and "direction_h" in afvnn.columns
    assert len(afvnn) == len(lgmd) == 10
    assert "model afvnn" in result.output and "model lgmd" in result.output


@pytest.mark.parametrize("args", [["--model", "lgmd,nope"], ["--model", "lgmd,lgmd"],
                                  ["--lgmd-params", "x.yaml"]])
def test_cli_bad_model_options_are_one_line(make_video, args: list[str]) -> None:
    video = make_video(looming_frames(n=3))
    result = CliRunner().invoke(cli, ["detect", str(video), *args])
    assert result.exit_code == 2
    assert "Traceback" not in result.output and "error:" in result.output
