"""Small frames decoded in a forked child process (afvnn_cli.decoder_process)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Generator, Iterable
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from helpers import child_pids, exited, write_video

from afvnn_cli import decoder_process, pipeline
from afvnn_cli.cli.main import cli
from afvnn_cli.errors import VideoTruncatedError
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.pipeline import run_models
from afvnn_cli.video import Frame, VideoSource

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the decoder process is forked on Linux only")
SIZE = (128, 128)


#: Children of this process that other tests left (a resource tracker, a cluster).
_OTHERS: set[int] = set()


@pytest.fixture(autouse=True)
def _others() -> None:
    _OTHERS.clear()
    _OTHERS.update(child_pids())


def _children() -> list[int]:
    """This test's child processes."""
    return sorted(child_pids() - _OTHERS)


class Counting(VideoSource):
    """A video decoded here that counts the frames it decoded."""

    decoded = 0

    def frames(self, images: Iterable[np.ndarray]) -> Generator[Frame, None, None]:
        for frame in super().frames(images):
            self.decoded += 1
            yield frame


def _clip(tmp_path: Path, n: int, shape: tuple[int, int] = (64, 96), seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    return write_video(tmp_path / "clip.avi",
                       [rng.integers(0, 256, shape, dtype=np.uint8) for _ in range(n)])


def _slowly(frames: Iterable[Frame]) -> list[Frame]:
    """The frames, taken as a model takes them: more slowly than they decode."""
    taken = []
    for frame in frames:
        taken.append(frame)
        time.sleep(0.002)
    return taken


def _same(got: list[Frame], want: list[Frame]) -> bool:
    return len(got) == len(want) and all(
        a.index == b.index and a.time_s == b.time_s and a.gray.dtype == b.gray.dtype
        and np.array_equal(a.gray, b.gray) for a, b in zip(got, want, strict=True))


def test_the_childs_frames_are_those_decoded_here(tmp_path: Path) -> None:
    path = str(_clip(tmp_path, 120))  # 96x64, resized to 128x128 in the child
    here = Counting(path, SIZE, 1)
    got = _slowly(decoder_process.relay(here, lambda: VideoSource(path, SIZE, 1)))
    assert _same(got, list(VideoSource(path, SIZE, 1)))
    assert here.decoded < 60  # most came from the child
    assert sum(frame.gray.base is not None for frame in got) == 120 - here.decoded
    assert _children() == []


def test_a_child_that_dies_midway_is_made_up_for_here(tmp_path: Path) -> None:
    path = str(_clip(tmp_path, 120))

    class Dying(VideoSource):
        def images(self) -> Generator[np.ndarray, None, None]:
            for count, image in enumerate(super().images()):
                if count == 40:
                    os._exit(3)  # a child killed after its first batch (32 frames)
                yield image

    here = Counting(path, SIZE, 1)
    got = _slowly(decoder_process.relay(here, lambda: Dying(path, SIZE, 1)))
    assert _same(got, list(VideoSource(path, SIZE, 1)))
    # The child's frames are views of a batch read from the pipe; it sent one batch (32).
    from_child = [frame.index for frame in got if frame.gray.base is not None]
    assert from_child and from_child == list(range(from_child[0], 32))
    assert _children() == []


def test_the_childs_video_error_is_the_error_decoding_here_gives(tmp_path: Path) -> None:
    whole = _clip(tmp_path, 150)
    cut = tmp_path / "cut.avi"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    path = str(cut)
    want: list[Frame] = []
    with pytest.raises(VideoTruncatedError) as inline:
        want.extend(VideoSource(path, SIZE, 1))
    here = Counting(path, SIZE, 1)
    got: list[Frame] = []
    with pytest.raises(VideoTruncatedError) as child:
        for frame in decoder_process.relay(here, lambda: VideoSource(path, SIZE, 1)):
            got.append(frame)
            time.sleep(0.002)
    assert "decoding stopped at frame" in str(inline.value)
    assert str(child.value) == str(inline.value)
    assert _same(got, want) and here.decoded < len(want)
    assert _children() == []


def test_detect_says_the_childs_video_error_in_one_line(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(decoder_process, "start_method", lambda: "fork")
    monkeypatch.setattr(decoder_process, "core_free", lambda: True)
    whole = _clip(tmp_path, 150)
    cut = tmp_path / "cut.avi"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    with pytest.raises(VideoTruncatedError) as inline:
        list(VideoSource(str(cut), SIZE, 1))
    csv_path = tmp_path / "cut.csv"
    res = CliRunner().invoke(cli, ["detect", str(cut), "--csv", str(csv_path), "-q"],
                             prog_name="afvnn")
    assert res.exit_code == 1 and isinstance(res.exception, SystemExit)
    assert res.stderr == f"afvnn: error: {inline.value}\n"
    frames = int(str(inline.value).split("at frame ")[1].split()[0])
    assert len(csv_path.read_text().splitlines()) == 1 + frames  # the frames before the damage
    assert _children() == []


def test_the_child_leaves_when_the_reader_closes_its_pipe(tmp_path: Path) -> None:
    path = str(_clip(tmp_path, 400, (128, 128)))  # 6.5 MB of frames: more than the pipe holds
    child = decoder_process._Child(lambda: VideoSource(path, SIZE, 1), (128, 128))
    assert next(child.frames(0)).shape == (128, 128)
    os.close(child.fd)  # no kill: the child must see the broken pipe and exit by itself
    deadline = time.monotonic() + 5
    while os.waitpid(child.pid, os.WNOHANG) == (0, 0):
        assert time.monotonic() < deadline, "the child kept running"
        time.sleep(0.02)


def test_closing_early_ends_the_child(tmp_path: Path) -> None:
    path = str(_clip(tmp_path, 400, (128, 128)))
    frames = decoder_process.relay(VideoSource(path, SIZE, 1), lambda: VideoSource(path, SIZE, 1))
    for _ in range(50):
        next(frames)
    assert len(_children()) == 1
    frames.close()
    assert _children() == []


def test_the_child_dies_with_its_parent(tmp_path: Path) -> None:
    path = _clip(tmp_path, 400, (128, 128))
    script = textwrap.dedent(f"""
        import os, sys, time
        from pathlib import Path
        from afvnn_cli import decoder_process
        from afvnn_cli.video import VideoSource
        path = {str(path)!r}
        frames = decoder_process.relay(VideoSource(path, (128, 128), 1),
                                       lambda: VideoSource(path, (128, 128), 1))
        for _ in range(50):
            next(frames)
        pid = os.getpid()
        print(Path(f"/proc/{{pid}}/task/{{pid}}/children").read_text(), flush=True)
        time.sleep(60)
    """)
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert parent.stdout is not None
        children = [int(c) for c in parent.stdout.readline().split()]
        assert len(children) == 1
        parent.send_signal(signal.SIGKILL)  # no finally, no cleanup in the parent
        parent.wait(timeout=10)
        assert exited(children[0])
    finally:
        parent.kill()
        parent.wait()


def test_run_models_decodes_small_frames_in_a_child(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    # Other tests may leave threads in this process; whether fork is safe is
    # start_method's to say (test_batch), that run_models uses it is said here.
    monkeypatch.setattr(decoder_process, "start_method", lambda: "fork")
    monkeypatch.setattr(decoder_process, "core_free", lambda: True)
    clip = _clip(tmp_path, 150, (128, 128))
    children: list[int] = []
    here_too: list[Counting] = []
    parent = os.getpid()

    class Recording(Counting):
        def __init__(self, *args: object, **kwargs: object) -> None:
            super().__init__(*args, **kwargs)  # type: ignore[arg-type]
            here_too.append(self)

        def frames(self, images: Iterable[np.ndarray]) -> Generator[Frame, None, None]:
            # Slow here, not in the forked child (which opens a Recording too): had both
            # slept, the child would be ahead only by the models' time a frame, a race
            # the parent won on a loaded machine, decoding all 150 frames itself.
            for frame in super().frames(images):
                if os.getpid() == parent:
                    time.sleep(0.02)
                yield frame

    class Spy(AFVNNModel):
        def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
            children.append(len(_children()))
            return super().step(frames)

    here, = run_models(clip, [AFVNNModel()], decode_ahead=False, decode_threads=1)
    monkeypatch.setattr(pipeline, "VideoSource", Recording)
    there, = run_models(clip, [Spy()])
    assert there.rows == here.rows and len(there.rows) == 150
    assert children[0] == 1 and _children() == []
    assert sum(v.decoded for v in here_too) < 150  # the rest came from the child
    big = _clip(tmp_path, 5, (512, 512), seed=1)  # more than 4x the pixels: a reader thread
    children.clear()
    run_models(big, [Spy()])
    assert children == [0] * 5


def test_a_child_only_with_a_core_free(monkeypatch: pytest.MonkeyPatch) -> None:
    cores = len(os.sched_getaffinity(0))
    readings = iter([cores + 1, cores - 1, cores])
    monkeypatch.setattr(decoder_process, "_runnable", lambda: next(readings))
    assert decoder_process.core_free()  # one reading saw a core free: the others passed by
    monkeypatch.setattr(decoder_process, "_runnable", lambda: cores)
    assert not decoder_process.core_free()

    def unreadable() -> int:
        raise OSError("no /proc")

    monkeypatch.setattr(decoder_process, "_runnable", unreadable)
    assert decoder_process.core_free()


def test_with_every_core_busy_small_frames_decode_here(tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(decoder_process, "start_method", lambda: "fork")
    monkeypatch.setattr(decoder_process, "_runnable", lambda: len(os.sched_getaffinity(0)))
    clip = _clip(tmp_path, 20, (128, 128))
    children: list[int] = []

    class Spy(AFVNNModel):
        def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
            children.append(len(_children()))
            return super().step(frames)

    run_models(clip, [Spy()])
    assert children == [0] * 20
