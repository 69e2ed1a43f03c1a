"""Decode-ahead (afvnn_cli.video.prefetch) and its use by the pipeline."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

from afvnn_cli.errors import OutputError, VideoError, VideoTruncatedError
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.pipeline import run, run_models
from afvnn_cli.video import View, prefetch


def _prefetch_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "afvnn-prefetch"]


class Source:
    """Counts what the reader pulled and whether it was closed."""

    def __init__(self, n: int | None = None, fail_after: int | None = None,
                 error: BaseException | None = None):
        self.n, self.fail_after, self.error = n, fail_after, error
        self.produced = 0
        self.closed = False

    def __iter__(self) -> Iterator[int]:
        try:
            i = 0
            while self.n is None or i < self.n:
                if self.fail_after is not None and i == self.fail_after:
                    assert self.error is not None
                    raise self.error
                self.produced += 1
                yield i
                i += 1
        finally:
            self.closed = True


def test_order_is_preserved():
    assert list(prefetch(Source(200), depth=3)) == list(range(200))
    assert not _prefetch_threads()


@pytest.mark.parametrize("error", [VideoTruncatedError("cut at 5"), VideoError("bad"),
                                   ZeroDivisionError("boom")])
def test_error_is_raised_after_the_good_items(error):
    got = []
    with pytest.raises(type(error), match=str(error)):
        for item in prefetch(Source(fail_after=5, error=error), depth=2):
            got.append(item)
    assert got == [0, 1, 2, 3, 4]
    assert not _prefetch_threads()


def test_early_close_joins_the_thread_and_closes_the_source():
    source = Source()  # endless
    gen = prefetch(source, depth=2)
    assert [next(gen) for _ in range(3)] == [0, 1, 2]
    gen.close()
    assert not _prefetch_threads()
    assert source.closed


def test_break_out_of_a_loop_on_interrupt_joins_the_thread():
    source = Source()
    gen = prefetch(source, depth=2)
    with pytest.raises(KeyboardInterrupt):
        try:
            for item in gen:
                if item == 4:
                    raise KeyboardInterrupt
        finally:
            gen.close()
    assert not _prefetch_threads() and source.closed


def test_queue_is_bounded():
    source = Source(1000)
    gen = prefetch(source, depth=3)
    assert next(gen) == 0
    time.sleep(0.3)  # let the reader run ahead as far as it can
    # one item taken, three queued, at most one more held by the blocked reader
    assert source.produced <= 1 + 3 + 1
    gen.close()
    assert source.closed


def test_depth_must_be_positive():
    with pytest.raises(ValueError, match="depth"):
        next(prefetch([1], depth=0))
    with pytest.raises(ValueError, match="batch"):
        next(prefetch([1], batch=0))


def test_batched_hand_overs_keep_order_errors_and_the_bound():
    assert list(prefetch(Source(203), depth=2, batch=8)) == list(range(203))
    got = []
    with pytest.raises(VideoTruncatedError):
        for item in prefetch(Source(fail_after=13, error=VideoTruncatedError("cut")), batch=4):
            got.append(item)
            time.sleep(0.01)  # a busy caller: the reader gathers items
    assert got == list(range(13))
    source = Source(1000)
    gen = prefetch(source, depth=2, batch=8)
    assert next(gen) == 0
    time.sleep(0.3)
    # the first hand-over, two queued of at most 8, the group the blocked reader holds
    assert source.produced <= 1 + 2 * 8 + 8
    gen.close()
    assert source.closed and not _prefetch_threads()


class _InterruptAt(AFVNNModel):
    """AFVNN that raises Ctrl-C at one frame, as a user would."""

    def __init__(self, at: int):
        super().__init__()
        self.at, self.seen = at, 0

    def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        if self.seen == self.at:
            raise KeyboardInterrupt
        self.seen += 1
        return super().step(frames)


def _clip(make_video, n: int = 30):
    # Over 4x the model's 128x128 pixels: smaller frames decode inline, with no reader.
    rng = np.random.default_rng(0)
    return make_video([rng.integers(0, 256, (256, 320), dtype=np.uint8) for _ in range(n)])


def test_pipeline_interrupt_keeps_frames_and_joins_reader(make_video):
    path = _clip(make_video)
    result = run_models(path, [_InterruptAt(7)])[0]
    assert result.interrupted and result.frames == 7
    assert result.table["frame"].tolist() == list(range(7))
    assert not _prefetch_threads()


def test_pipeline_output_error_joins_reader(make_video):
    class Broken:
        def open(self, info):
            pass

        def write(self, record, frame):
            if record["frame"] == 3:
                raise OSError(28, "No space left on device")

        def close(self, partial=False):
            pass

        def abort(self):
            pass

    with pytest.raises(OutputError, match="No space left"):
        run(_clip(make_video), sinks=[Broken()])
    assert not _prefetch_threads()


def test_pipeline_reads_every_frame_in_order(make_video):
    result = run(_clip(make_video, n=25))
    assert result.table["frame"].tolist() == list(range(25))
    assert not result.partial and not _prefetch_threads()


def test_decoding_on_the_callers_thread_gives_the_same_table(make_video):
    # what a batch worker does (decode_ahead=False) against the decode-ahead default
    clip = _clip(make_video, n=25)
    reader_alive: list[bool] = []

    class Spy(AFVNNModel):
        def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
            reader_alive.append(bool(_prefetch_threads()))
            return super().step(frames)

    ahead, = run_models(clip, [AFVNNModel()])
    here, = run_models(clip, [Spy()], decode_ahead=False)
    assert here.table.equals(ahead.table) and len(here.table) == 25
    assert reader_alive == [False] * 25 and not _prefetch_threads()


def test_run_seconds_time_the_frames_not_finishing_the_outputs(make_video):
    # a plot renders in close(); the rate `afvnn detect` prints must not include it
    class SlowToFinish:
        def open(self, info):
            pass

        def write(self, record, frame=None):
            pass

        def close(self, partial=False):
            time.sleep(0.5)

        def abort(self):
            pass

    start = time.perf_counter()
    result = run(_clip(make_video, n=10), sinks=[SlowToFinish()])
    assert time.perf_counter() - start >= 0.5 and result.frames == 10
    assert 0 < result.seconds < 0.5


@pytest.mark.parametrize(("shape", "ahead", "asked", "opened", "reader"), [
    ((64, 96), True, None, [None, 1], False),   # small frames: inline, one FFmpeg thread
    ((256, 320), True, None, [None], True),     # 5x the model's pixels: a reader thread
    ((64, 96), False, None, [None], False),     # on the caller's thread, as asked
    ((64, 96), True, 2, [2], False),            # inline, the caller's thread count kept
])
def test_small_frames_decode_inline_on_one_decoder_thread(make_video, monkeypatch, shape,
                                                          ahead, asked, opened, reader):
    import afvnn_cli.pipeline as pipeline

    rng = np.random.default_rng(3)
    clip = make_video([rng.integers(0, 256, shape, dtype=np.uint8) for _ in range(12)])
    seen: list[int | None] = []
    reader_alive: list[bool] = []

    class Recording(pipeline.VideoSource):
        def __init__(self, source, size=(128, 128), decode_threads=None, colour=False,
                     view=View()):
            seen.append(decode_threads)
            super().__init__(source, size, decode_threads, colour, view)

    class Spy(AFVNNModel):
        def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
            reader_alive.append(bool(_prefetch_threads()))
            return super().step(frames)

    prefetched: list[int] = []

    def counting_prefetch(*args, **kwargs):
        prefetched.append(1)
        return prefetch(*args, **kwargs)

    baseline, = run_models(clip, [AFVNNModel()], decode_ahead=False, decode_threads=2)
    monkeypatch.setattr(pipeline, "VideoSource", Recording)
    monkeypatch.setattr(pipeline, "prefetch", counting_prefetch)
    result, = run_models(clip, [Spy()], decode_ahead=ahead, decode_threads=asked)
    assert seen == opened and len(prefetched) == reader
    if not reader:  # inline: no reader thread at any frame
        assert reader_alive == [False] * 12
    assert result.rows == baseline.rows and not _prefetch_threads()
