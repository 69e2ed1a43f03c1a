"""``LgmdModel.step_chunk``: a chunk of one stream's frames at once equals frame by frame."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner
from helpers import ground_approach_frames

from afvnn_cli import lane_process, pipeline
from afvnn_cli.cli.main import cli
from afvnn_cli.models import lgmd
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.models.lgmd import LgmdModel
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import Params
from afvnn_cli.pipeline import frames_from_arrays, run_frames_multi, run_live
from afvnn_cli.writers.base import RunInfo
from benchmarks.camera import paced

ROOT = Path(__file__).resolve().parents[1]
SIDE = 32
#: Chunk lengths crossing chunk boundaries: whole chunks, a chunk of 1, uneven ones.
CHUNKS = (16, 1, 7, 16, 2)


def _frames(n: int = sum(CHUNKS), size: int = SIDE) -> np.ndarray:
    """A ball rolling toward the camera over texture: spikes, FFI-free, every layer moving."""
    return np.stack(ground_approach_frames(n=n, size=size, contact=n - 6))


def _params(precision: str, scale: str, persistence: float) -> LgmdParams:
    # At the unit scale T_de and T_FFI are scaled by 1/255 too (their help says so).
    unit = {"T_de": 15.0 / 255, "T_FFI": 10.0 / 255} if scale == "unit" else {}
    return LgmdParams(precision=precision, luminance_scale=scale, persistence=persistence,
                      width=SIDE, height=SIDE, **unit)


def _one_by_one(model: LgmdModel, frames: np.ndarray) -> dict[str, np.ndarray]:
    rows = [model.step(frame[None]) for frame in frames]
    return {key: np.concatenate([r[key] for r in rows]) for key in rows[0]}


def _in_chunks(model: LgmdModel, frames: np.ndarray, sizes: tuple[int, ...] = CHUNKS
               ) -> dict[str, np.ndarray]:
    bounds = np.cumsum((0, *sizes))
    assert bounds[-1] == len(frames)
    parts = [model.step_chunk(frames[a:b]) for a, b in itertools.pairwise(bounds)]
    for part, size in zip(parts, sizes, strict=True):
        assert all(column.shape == (size,) for column in part.values())
    return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}


def _assert_same(got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> None:
    assert got.keys() == want.keys()
    for key in want:
        assert got[key].dtype == want[key].dtype, key
        # The same OpenCV and NumPy operations on the same values: equal to the last bit.
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("scale", ["8bit", "unit"])
@pytest.mark.parametrize("persistence", [0.0, 0.6])
def test_chunks_equal_frame_by_frame(precision: str, scale: str, persistence: float) -> None:
    frames = _frames()
    params = _params(precision, scale, persistence)
    want = _one_by_one(LgmdModel(params), frames)
    _assert_same(_in_chunks(LgmdModel(params), frames), want)
    # What is compared moves: the potential, the kept cells and, at the 8-bit scale, spikes
    # and alarms (at the unit scale K / n_cell is 255x smaller, so kappa stays near 0.5).
    assert np.ptp(want["K"]) > 0 and np.ptp(want["kept_cells"]) > 0
    assert np.ptp(want["ffi_value"]) > 0 and np.ptp(want["omega"]) > 0
    if scale == "8bit":
        assert 0 < want["spike"].sum() < len(frames) and want["alarm"].any()


def test_float_frames_step_the_float_luminance_path() -> None:
    frames = _frames().astype(np.float32) + 0.25  # not whole gray levels
    params = _params("float64", "8bit", 0.3)
    _assert_same(_in_chunks(LgmdModel(params), frames), _one_by_one(LgmdModel(params), frames))


def test_blocks_of_a_long_chunk_and_mixing_with_step(monkeypatch: pytest.MonkeyPatch) -> None:
    frames = _frames()
    params = _params("float32", "8bit", 0.5)
    want = _one_by_one(LgmdModel(params), frames)
    # Room for 3 frames' stacks: the chunk of 16 steps as blocks of 2, 3, 3, 2, 3, 3.
    monkeypatch.setattr(lgmd, "_BLOCK_BYTES", 3 * (SIDE + 2) * SIDE * 9)
    _assert_same(_in_chunks(LgmdModel(params), frames), want)
    # step and step_chunk share the model's state: they may follow each other.
    model = LgmdModel(params)
    mixed = [model.step(frames[0][None]), model.step_chunk(frames[1:20]),
             model.step(frames[20][None]), model.step_chunk(frames[21:])]
    _assert_same({key: np.concatenate([m[key] for m in mixed]) for key in want}, want)


def test_a_new_frame_size_starts_afresh_in_both() -> None:
    small, large = _frames(20), _frames(12, size=48)[:, :40]
    params = _params("float64", "8bit", 0.4)
    a, b = LgmdModel(params), LgmdModel(params)
    want = [_one_by_one(a, small), _one_by_one(a, large), _one_by_one(a, small[:5])]
    got = [_in_chunks(b, small, (16, 4)), _in_chunks(b, large, (5, 7)), b.step_chunk(small[:5])]
    for g, w in zip(got, want, strict=True):
        _assert_same(g, w)
    assert want[1]["K"][0] == 0.0  # the first frame at the new size has no difference


def test_reset_forgets_the_delayed_frame() -> None:
    frames = _frames(20)
    model = LgmdModel(_params("float32", "8bit", 0.0))
    first = model.step_chunk(frames)
    model.reset()
    _assert_same(model.step_chunk(frames), first)


@pytest.mark.parametrize("frames", [np.zeros((SIDE, SIDE), np.uint8),
                                    np.zeros((0, SIDE, SIDE), np.uint8),
                                    [[[0] * SIDE] * SIDE],
                                    np.zeros((2, SIDE, SIDE), complex)])
def test_step_chunk_rejects_what_is_not_one_stream_of_frames(frames: Any) -> None:
    with pytest.raises(ValueError, match=r"lgmd\.step"):
        LgmdModel().step_chunk(frames)


def test_step_chunk_steps_one_stream_only() -> None:
    with pytest.raises(ValueError, match="one stream"):
        LgmdModel(batch=2).step_chunk(_frames(4))


# --- the pipeline ----------------------------------------------------------------------------


def _forbid(model: LgmdModel, method: str) -> LgmdModel:
    def fail(frames: np.ndarray) -> dict[str, np.ndarray]:
        raise AssertionError(f"{method} called")

    setattr(model, method, fail)
    return model


def _info(model: Any, n: int | None) -> RunInfo:
    return RunInfo("mem", 25.0, SIDE, SIDE, n, model.name, {},
                   ("frame", "time_s", *model.columns), model.debug_columns)


def test_a_file_steps_lgmd_in_chunks_and_a_live_feed_frame_by_frame() -> None:
    frames = list(_frames())
    params = _params("float32", "8bit", 0.0)
    model = _forbid(LgmdModel(params), "step")
    (chunked,) = run_frames_multi(frames_from_arrays(frames, 25.0), [_info(model, len(frames))],
                                  [model], [[]])
    live_model = _forbid(LgmdModel(params), "step_chunk")
    # Room for every frame: a loaded machine's stall must not drop one (the pace is not
    # what is tested).
    (live,) = run_live(paced(frames, 100.0), [live_model], [[]], fps=25.0, depth=len(frames))
    assert live.dropped == 0
    assert chunked.rows == live.rows and len(chunked.rows) == len(frames)


def test_detect_csv_is_that_of_frame_by_frame_stepping(tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    video = ROOT / "sample_videos" / "looming_disc.mp4"
    calls: list[int] = []
    step_chunk = LgmdModel.step_chunk

    def counted(self: LgmdModel, frames: np.ndarray) -> dict[str, np.ndarray]:
        calls.append(len(frames))
        return step_chunk(self, frames)

    def detect(name: str) -> tuple[bytes, bytes]:
        out = tmp_path / f"{name}.csv"
        result = CliRunner().invoke(cli, ["detect", str(video), "--model", "afvnn,lgmd",
                                          "--csv", str(out), "--quiet"])
        assert result.exit_code == 0, result.output
        return ((tmp_path / f"{name}.afvnn.csv").read_bytes(),
                (tmp_path / f"{name}.lgmd.csv").read_bytes())

    monkeypatch.setattr(LgmdModel, "step_chunk", counted)
    # LGMD steps in this process, where its calls can be counted: with a core free at the
    # start, detect steps the second model in a forked child (lane_process), whose calls
    # this list never sees (CI's stop 34 met that on a quiet machine).
    monkeypatch.setattr(lane_process, "available", lambda source: False)
    chunked = detect("chunked")
    assert calls and max(calls) == pipeline.CHUNK_FRAMES
    # The same run with LGMD stepped one frame at a time, as before step_chunk.
    monkeypatch.delattr(LgmdModel, "step_chunk")
    assert detect("frames") == chunked
    lgmd_rows = chunked[1].decode().splitlines()
    assert len(lgmd_rows) == sum(calls) + 1 and any(r.endswith(",1") for r in lgmd_rows[1:])


def test_a_ctrl_c_inside_step_chunk_keeps_the_frames_every_model_stepped() -> None:
    """A second Ctrl-C (the first waits for the chunk's end) landing in LGMD's step_chunk."""
    frames = list(_frames(3 * pipeline.CHUNK_FRAMES))
    afvnn = AFVNNModel(Params(width=SIDE, height=SIDE))
    model = LgmdModel(_params("float32", "8bit", 0.0))
    step_chunk, calls = model.step_chunk, [0]

    def interrupted(chunk: np.ndarray) -> dict[str, np.ndarray]:
        calls[0] += 1
        if calls[0] == 2:
            raise KeyboardInterrupt
        return step_chunk(chunk)

    model.step_chunk = interrupted  # type: ignore[method-assign]
    results = run_frames_multi(frames_from_arrays(frames, 25.0),
                               [_info(afvnn, len(frames)), _info(model, len(frames))],
                               [afvnn, model], [[], []])
    assert all(r.interrupted and r.partial for r in results)
    # AFVNN stepped the second chunk, LGMD did not: both tables end with the first chunk.
    assert [len(r.rows) for r in results] == [pipeline.CHUNK_FRAMES] * 2
