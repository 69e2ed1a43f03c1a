"""The frame cache: the frames decoding gives, keyed by file and retina size, never trusted
broken."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from helpers import ground_approach_frames, looming_frames, write_video

from afvnn_cli import frame_cache
from afvnn_cli.cli.main import cli
from afvnn_cli.errors import OutputError, VideoTruncatedError
from afvnn_cli.frame_cache import entry_path, load_frames
from afvnn_cli.models import make_model
from afvnn_cli.pipeline import run_clip, run_models
from afvnn_cli.video import VideoSource


@pytest.fixture
def clip(tmp_path: Path) -> Path:
    return write_video(tmp_path / "approach.avi", ground_approach_frames(30, size=160), fps=20.0)


@pytest.fixture
def decodes(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Records every real decode that load_frames does."""
    seen: list[str] = []
    real = frame_cache._decode

    def spy(path, size, threads, view):
        seen.append(os.fspath(path))
        return real(path, size, threads, view)

    monkeypatch.setattr(frame_cache, "_decode", spy)
    return seen


def _decoded(path: Path, size: tuple[int, int]) -> np.ndarray:
    with VideoSource(path, size) as video:
        return np.stack([f.gray for f in video])


def test_cache_returns_the_frames_decoding_gives(clip: Path, tmp_path: Path,
                                                 decodes: list[str]) -> None:
    cache = tmp_path / "cache"
    first = load_frames(clip, cache_dir=cache)
    again = load_frames(clip, cache_dir=cache)
    assert decodes == [str(clip)]  # the second came from the cache
    expected = _decoded(clip, (128, 128))
    for got in (first, again):
        assert got.frames.dtype == np.uint8 and got.frames.shape == (30, 128, 128)
        np.testing.assert_array_equal(got.frames, expected)
        assert (got.fps, got.name, got.input_width, got.input_height, got.frame_count) == (
            20.0, "approach.avi", 160, 160, 30)
        assert not got.frames.flags.writeable
    assert [p.name for p in cache.iterdir()] == [entry_path(clip, (128, 128), cache).name]


def test_entry_is_keyed_by_retina_size_and_file_mtime(clip: Path, tmp_path: Path,
                                                      decodes: list[str]) -> None:
    cache = tmp_path / "cache"
    small = load_frames(clip, size=(64, 32), cache_dir=cache)
    np.testing.assert_array_equal(small.frames, _decoded(clip, (64, 32)))
    load_frames(clip, cache_dir=cache)
    assert len(decodes) == 2 and len(list(cache.iterdir())) == 2
    # The same path rewritten with other content: a new mtime, so decoded again.
    write_video(clip, looming_frames(12, size=160), fps=20.0)
    st = clip.stat()
    os.utime(clip, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    fresh = load_frames(clip, cache_dir=cache)
    assert len(decodes) == 3 and fresh.frames.shape == (12, 128, 128)
    np.testing.assert_array_equal(fresh.frames, _decoded(clip, (128, 128)))


@pytest.mark.parametrize("damage", ["flip a byte", "truncate", "not a zip", "empty"])
def test_corrupt_entry_is_decoded_again_and_replaced(clip: Path, tmp_path: Path,
                                                     decodes: list[str], damage: str) -> None:
    cache = tmp_path / "cache"
    load_frames(clip, cache_dir=cache)
    entry = entry_path(clip, (128, 128), cache)
    data = bytearray(entry.read_bytes())
    if damage == "flip a byte":  # in the frames' data: only the zip's CRC-32 can tell
        data[len(data) // 2] ^= 0xFF
    elif damage == "truncate":
        data = data[: len(data) // 2]
    elif damage == "not a zip":
        data = bytearray(b"garbage" * 100)
    else:
        data = bytearray()
    entry.write_bytes(bytes(data))
    got = load_frames(clip, cache_dir=cache)
    np.testing.assert_array_equal(got.frames, _decoded(clip, (128, 128)))
    assert len(decodes) == 2
    load_frames(clip, cache_dir=cache)  # the re-decode replaced the entry with a good one
    assert len(decodes) == 2


def test_failed_write_leaves_no_entry_and_no_temporary_file(
        clip: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    cache = tmp_path / "cache"

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", full_disk)
    with pytest.raises(OutputError, match=r"cannot write cache entry .*No space left"):
        load_frames(clip, cache_dir=cache)
    assert list(cache.iterdir()) == []


def test_damaged_video_is_not_cached(clip: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.avi"
    data = clip.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    cache = tmp_path / "cache"
    with pytest.raises(VideoTruncatedError):
        load_frames(cut, cache_dir=cache)
    assert not cache.exists() or list(cache.iterdir()) == []


def test_run_over_cached_frames_equals_run_over_the_video(clip: Path, tmp_path: Path) -> None:
    names = ("afvnn", "lgmd")
    cached = load_frames(clip, cache_dir=tmp_path / "cache")
    from_cache = run_clip(cached, [make_model(m) for m in names])
    from_video = run_models(clip, [make_model(m) for m in names])
    for a, b in zip(from_cache, from_video, strict=True):
        assert a.info == b.info
        assert a.rows == b.rows and a.regions == b.regions and len(a.rows) == 30


def test_batch_cache_gives_the_same_results(clip: Path, tmp_path: Path,
                                            decodes: list[str]) -> None:
    folder = clip.parent
    labels = tmp_path / "labels.csv"
    labels.write_text("video,start_frame,end_frame\napproach.avi,20,29\n")
    cache = tmp_path / "cache"
    docs = []
    for i, extra in enumerate(([], ["--cache", str(cache)], ["--cache", str(cache)])):
        out = tmp_path / f"r{i}.json"
        res = CliRunner().invoke(cli, ["batch", str(folder), "--labels", str(labels), "-j", "1",
                                       "-q", "--json", str(out), *extra])
        assert res.exit_code == 0, res.output
        docs.append(json.loads(out.read_text())["videos"])
    assert len(decodes) == 1  # the third run read the cache the second wrote
    for doc in docs[1:]:
        assert [{k: v for k, v in d.items() if k != "seconds"} for d in doc] == [
            {k: v for k, v in d.items() if k != "seconds"} for d in docs[0]]
    assert docs[0][0]["frames"] == 30


def test_batch_cache_that_cannot_be_created_fails_before_any_work(clip: Path,
                                                                   tmp_path: Path) -> None:
    labels = tmp_path / "labels.csv"
    labels.write_text("video,start_frame,end_frame\napproach.avi,20,29\n")
    res = CliRunner().invoke(cli, ["batch", str(clip.parent), "--labels", str(labels),
                                   "--cache", "/proc/afvnn-cache"])
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].endswith(
        "error: cannot create cache folder /proc/afvnn-cache: No such file or directory")
