"""Speed of afvnn, every figure of docs/performance.md from one run on one machine.

    python benchmarks/bench.py [--json PATH] [--quick] [--only SECTION,...]

Measures, each as the median over repeats (the competing variants interleaved,
so that load from other processes hits them alike):

1. core frames/s of AFVNN (default float32, and float64) and LGMD on 128x128
   frames in memory (random, looming), by wall clock and by CPU time;
2. the core against the naive reference (tests/reference/afvnn.py): float64
   within 1e-9, float32 with the same decisions, and the speed-ups;
3. ``afvnn detect`` end to end (in-process ``pipeline.run`` with a CSV sink,
   the same with decode-ahead off, and the CLI in a subprocess) on a 640x480
   video, against bare OpenCV decode + gray + INTER_AREA resize of that file;
4. ``afvnn batch`` over 8 videos, ``--jobs 1`` against ``--jobs 2``;
5. peak RSS of a detect run on a short and a 10x longer video;
6. the batched core, B = 16 streams, against one stream, per precision, in CPU time
   with OpenCV on one thread;
7. ``afvnn detect`` in-process on a 3,000-frame 128x128 video (no output, CSV, MCAP)
   against the core alone on its frames;
8. ``afvnn,lgmd`` against ``afvnn``: cores (frame by frame, in chunks, LGMD's chunks in
   one ``step_chunk`` call), and runs on the 128x128 (LGMD in a child process, and in
   this one) and 640x480 videos; LGMD's ``step_chunk`` against its ``step``;
9. a live camera (a thread delivering 640x480 frames at 30 fps): delivery -> decision
   latency p50 / p99 / max, frames dropped and queued, for afvnn and afvnn,lgmd;
10. one AFVNN evaluation of the real clips from the frame cache, in CPU time.

The CLI runs as ``sys.executable -m afvnn_cli``, so no ``afvnn`` on PATH is needed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from afvnn_cli import lane_process
from afvnn_cli.batch import find_videos
from afvnn_cli.decoder_process import core_free
from afvnn_cli.evaluation.metrics import score_video
from afvnn_cli.frame_cache import load_frames
from afvnn_cli.labels import read_labels, write_labels
from afvnn_cli.models import make_model
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import Params
from afvnn_cli.pipeline import CHUNK_FRAMES, run, run_clip, run_live, run_models
from afvnn_cli.synth import render
from afvnn_cli.video import VideoSource
from afvnn_cli.writers.csv_writer import CSVWriter
from afvnn_cli.writers.mcap_writer import MCAPWriter

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
# The oracles live with the tests, outside the package.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference.afvnn import ReferenceModel, compare
from reference.lgmd import OracleLgmdModel

from benchmarks.camera import paced

#: The CLI, run by this interpreter: no need for ``afvnn`` on PATH (an unactivated venv).
AFVNN = (sys.executable, "-m", "afvnn_cli")
SIDE = 128
VIDEO_SIZE = (640, 480)
BATCH_SCENARIOS = ("looming", "ground-approach", "car-approach", "looming-bright",
                   "receding", "translation-near", "pan", "static-noise")


def machine() -> dict[str, Any]:
    """Cores, CPU model, library versions and the load when the run started."""
    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cores": os.cpu_count(),
        "cpu": model,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "opencv": cv2.__version__,
        "opencv_threads": cv2.getNumThreads(),
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "load_average_at_start": list(os.getloadavg()),
    }


def interleaved(variants: dict[str, Callable[[], Any]], repeats: int,
                clock: Callable[[], float] = time.perf_counter) -> dict[str, float]:
    """Median time in seconds of each variant, the variants run in turn per repeat.

    ``clock`` is wall time by default; ``time.process_time`` gives this process's
    CPU time, less disturbed by other processes on a shared machine.
    """
    times: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(repeats):
        for name, fn in variants.items():
            start = clock()
            fn()
            times[name].append(clock() - start)
    return {name: statistics.median(ts) for name, ts in times.items()}


def _feed(name: str, stacks: list[np.ndarray], batch: int = 1,
          params: Any = None) -> Callable[[], None]:
    def go() -> None:
        model = make_model(name, params, batch=batch)
        for stack in stacks:
            model.step(stack)
    return go


def _feed_oracle(stacks: list[np.ndarray]) -> Callable[[], None]:
    def go() -> None:
        model = OracleLgmdModel(LgmdParams(precision="float64"))
        for stack in stacks:
            model.step(stack)
    return go


def two_models(frames: list[np.ndarray], small: Path, big: Path, repeats: int
               ) -> dict[str, float]:
    """``afvnn,lgmd`` against ``afvnn``: the cores on frames in memory, and whole runs.

    A run is ``run_models`` with a CSV sink per model, as ``afvnn detect --csv``
    does, on the 3,000-frame 128x128 video and on the 640x480 one. On the 128x128
    one LGMD steps in a child process that also decodes, where a core is free at
    the run's start (:mod:`afvnn_cli.lane_process`); "models here" is the same run with
    ``model_process=False``, both models in this process (rounds 6-8), and "child
    forced" forks the child whether a core is free or not. ``lane process`` is the
    share of the runs as built that used the child.
    """
    stacks = [f[None] for f in frames]
    stream = np.stack(frames)

    def core(names: tuple[str, ...], chunk: int = 1, at_once: bool = False
             ) -> Callable[[], None]:
        """Each model steps ``chunk`` frames before the next one steps them; ``at_once``: a
        model with a ``step_chunk`` (LGMD) steps them in one call, as the pipeline does."""
        def go() -> None:
            models = [make_model(n) for n in names]
            steppers = [getattr(m, "step_chunk", None) if at_once else None for m in models]
            for start in range(0, len(stacks), chunk):
                for model, step_chunk in zip(models, steppers, strict=True):
                    if step_chunk is not None:
                        step_chunk(stream[start:start + chunk])
                        continue
                    for stack in stacks[start:start + chunk]:
                        model.step(stack)
        return go

    forked: list[bool] = []

    def whole(video: Path, names: tuple[str, ...], model_process: bool = True,
              forced: bool = False) -> Callable[[], None]:
        def go() -> None:
            children = lane_process.LaneChild.forked
            free = lane_process.core_free
            if forced:
                lane_process.core_free = lambda: True
            try:
                run_models(video, [make_model(n) for n in names],
                           [[CSVWriter(video.with_suffix(f".{n}.csv"))] for n in names],
                           model_process=model_process)
            finally:
                lane_process.core_free = free
            if model_process and not forced and len(names) > 1 and video == small:
                forked.append(lane_process.LaneChild.forked > children)
        return go

    one, two = ("afvnn",), ("afvnn", "lgmd")
    t = interleaved({"core afvnn": core(one), "core afvnn,lgmd": core(two),
                     "core afvnn,lgmd chunked": core(two, CHUNK_FRAMES),
                     "core afvnn,lgmd chunked, lgmd at once": core(two, CHUNK_FRAMES, True),
                     "core lgmd": core(("lgmd",)),
                     "core lgmd at once": core(("lgmd",), CHUNK_FRAMES, True),
                     "128 afvnn": whole(small, one), "128 afvnn,lgmd": whole(small, two),
                     "128 afvnn,lgmd, models here": whole(small, two, model_process=False),
                     "128 afvnn,lgmd, child forced": whole(small, two, forced=True),
                     "640 afvnn": whole(big, one), "640 afvnn,lgmd": whole(big, two)}, repeats)
    return {"core": t["core afvnn,lgmd"] / t["core afvnn"],
            "core_chunked": t["core afvnn,lgmd chunked"] / t["core afvnn"],
            "core_at_once": t["core afvnn,lgmd chunked, lgmd at once"] / t["core afvnn"],
            "lgmd_at_once": t["core lgmd at once"] / t["core lgmd"],
            "lgmd_us": t["core lgmd"] / len(frames) * 1e6,
            "afvnn_us": t["core afvnn"] / len(frames) * 1e6,
            "run_128": t["128 afvnn,lgmd"] / t["128 afvnn"],
            "run_128_here": t["128 afvnn,lgmd, models here"] / t["128 afvnn"],
            "run_128_forced": t["128 afvnn,lgmd, child forced"] / t["128 afvnn"],
            "lane_process": sum(forked) / max(1, len(forked)),
            "run_640": t["640 afvnn,lgmd"] / t["640 afvnn"]}


def small_video(video: Path, tmp: Path, repeats: int) -> dict[str, float]:
    """End to end on a 128x128 video against the core alone on its frames, side by side.

    Every variant is ``pipeline.run_models`` as ``afvnn detect`` calls it (decode
    ahead: in a child process for such small frames, when a core is free): no
    output, a CSV, an MCAP; "detect, decoded here" decodes on the models' thread,
    as rounds 5 and 6 did; "core" steps the model over the decoded frames in memory.
    ``core free`` is the share of those runs before which
    ``decoder_process.core_free`` found a core free (sampled just before each run;
    the run itself looks again, a moment later).
    """
    with VideoSource(video) as source:
        stacks = [frame.gray[None] for frame in source]
    free: list[bool] = []

    def run_with(*sinks: Callable[[], Any]) -> Callable[[], None]:
        def go() -> None:
            free.append(core_free())
            run_models(video, [make_model("afvnn")], [[s() for s in sinks]])
        return go

    t = interleaved({"core": _feed("afvnn", stacks),
                     "detect": run_with(),
                     "detect, decoded here": lambda: run_models(
                         video, [make_model("afvnn")], decode_ahead=False, decode_threads=1),
                     "detect --csv": run_with(lambda: CSVWriter(tmp / "s.csv")),
                     "detect --mcap": run_with(lambda: MCAPWriter(tmp / "s.mcap")),
                     "decode only": lambda: decode_only(video)}, repeats)
    n = len(stacks)
    out: dict[str, float] = {"frames": n, "core free": sum(free) / len(free)}
    for key, seconds in t.items():
        out[f"{key} fps"] = n / seconds
        out[f"{key} / core"] = t["core"] / seconds
    return out


def live_latency(frames: int, names: tuple[str, ...], fps: float = 30.0) -> dict[str, float]:
    """A camera thread delivering 640x480 BGR frames at ``fps``; delivery -> decision.

    The camera (benchmarks/camera.py) stamps each frame as it hands it over; a
    sink after the last model's stamps it when its record arrives, i.e. when
    every model's decision for that frame has reached the sinks.
    """
    looped, _ = render("ground-approach", size=VIDEO_SIZE, frames=150, seed=0)
    bgr = [cv2.cvtColor(f, cv2.COLOR_GRAY2BGR) for f in looped]
    delivered: dict[int, float] = {}
    decided: dict[int, float] = {}

    class Stamp:
        def open(self, info: Any) -> None: ...
        def write(self, record: dict[str, Any], frame: Any = None) -> None:
            decided[record["frame"]] = time.perf_counter()
        def close(self, partial: bool = False) -> None: ...
        def abort(self) -> None: ...

    camera = paced((bgr[i % len(bgr)] for i in range(frames)), fps, delivered)
    models = [make_model(n) for n in names]
    sinks: list[list[Any]] = [[] for _ in names]
    sinks[-1].append(Stamp())
    result = run_live(camera, models, sinks, fps=fps, name="camera")[0]
    ms = np.array([decided[i] - delivered[i] for i in decided]) * 1000
    return {"frames": frames, "processed": result.frames, "dropped": result.dropped,
            "queued": result.queued, "p50_ms": float(np.percentile(ms, 50)),
            "p99_ms": float(np.percentile(ms, 99)), "max_ms": float(ms.max()),
            "interval_ms": 1000 / fps}


def cache_evaluation(real: Path, repeats: int) -> dict[str, float] | None:
    """One AFVNN evaluation of the real clips from the frame cache, in CPU time."""
    if not (real / "labels.csv").exists():
        return None
    labels = read_labels(real / "labels.csv")
    videos = find_videos(real)
    with tempfile.TemporaryDirectory(prefix="afvnn-frames-") as cache:
        start = time.process_time()
        clips = {v.name: load_frames(v, cache_dir=cache) for v in videos}
        decode = time.process_time() - start

        def evaluate() -> None:
            for video in videos:
                clip = load_frames(video, cache_dir=cache)
                result, = run_clip(clip, [make_model("afvnn")])
                if video.name in labels:
                    score_video(labels[video.name], result.regions, result.frames, clip.fps)

        cpu = interleaved({"evaluate": evaluate}, repeats, time.process_time)["evaluate"]
    return {"clips": len(clips), "frames": sum(len(c.frames) for c in clips.values()),
            "decode_and_fill_cpu_s": decode, "evaluation_cpu_s": cpu}


def random_frames(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return list(rng.integers(0, 256, (n, SIDE, SIDE), dtype=np.uint8))


def looming(n: int) -> list[np.ndarray]:
    frames, _ = render("looming", size=(SIDE, SIDE), frames=n, seed=0)
    return list(frames)


F64 = Params(precision="float64")


def core_fps(n: int, repeats: int) -> dict[str, float]:
    """AFVNN (default float32, and float64) and LGMD, one stream, frames in memory."""
    inputs = {"random": random_frames(n), "looming": looming(n)}
    variants = {}
    for label, model, params in (("afvnn", "afvnn", None), ("afvnn float64", "afvnn", F64),
                                 ("lgmd", "lgmd", None),
                                 ("lgmd float64", "lgmd", LgmdParams(precision="float64"))):
        for kind, frames in inputs.items():
            variants[f"{label}/{kind}"] = _feed(model, [f[None] for f in frames], params=params)
    for kind, frames in inputs.items():  # the LGMD this round replaced (tests/reference/lgmd.py)
        variants[f"lgmd before (round 3)/{kind}"] = _feed_oracle([f[None] for f in frames])
    wall = interleaved(variants, repeats)
    cpu = interleaved(variants, repeats, time.process_time)
    return {**{key: n / t for key, t in wall.items()},
            **{f"{key} (CPU time)": n / t for key, t in cpu.items()}}


def batched_core(n: int, repeats: int, batch: int = 16) -> dict[str, Any]:
    """Per-stream cost of B streams in one step against one stream, per precision.

    The ratio is taken in CPU time with OpenCV's pool at one thread: on a 16-stream
    stack OpenCV would otherwise split its filters over both cores, a wall-clock
    gain that costs the same CPU per frame (the wall-clock ratio is kept beside it).
    """
    rng = np.random.default_rng(1)
    stacks = list(rng.integers(0, 256, (n, batch, SIDE, SIDE), dtype=np.uint8))
    singles = [s[:1] for s in stacks]
    out: dict[str, Any] = {"batch": batch}
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        for label, params in (("float32", None), ("float64", F64)):
            variants = {"single": _feed("afvnn", singles, 1, params),
                        "batched": _feed("afvnn", stacks, batch, params)}
            cpu = interleaved(variants, repeats, time.process_time)
            wall = interleaved(variants, repeats)
            single, per_stream = n / cpu["single"], n * batch / cpu["batched"]
            out[label] = {"single_fps": single, "batched_fps_per_stream": per_stream,
                          "per_frame_cost_ratio": per_stream / single,
                          "wall_clock_ratio": wall["single"] * batch / wall["batched"]}
    finally:
        cv2.setNumThreads(threads)
    return out


def reference_ratio(n: int, repeats: int) -> dict[str, Any]:
    """The naive reference against the core: float64 within 1e-9, float32 decisions equal."""
    frames = looming(n)
    ref = ReferenceModel(F64)
    start = time.perf_counter()
    ref_rows = [ref.step(f) for f in frames]
    ref_s = time.perf_counter() - start
    columns = (*AFVNNModel.columns, *AFVNNModel.debug_columns)
    out: dict[str, Any] = {"frames": n, "reference_fps": n / ref_s}
    for label, params, tol in (("float64", F64, 1e-9), ("float32", None, 1e-2)):
        core = AFVNNModel(params)
        worst = compare([core.step(f[None]) for f in frames], ref_rows, columns, tol=tol)
        core_s = interleaved({"core": _feed("afvnn", [f[None] for f in frames], params=params)},
                             repeats)["core"]
        out[label] = {"core_fps": n / core_s, "speedup": ref_s / core_s,
                      "max_relative_deviation": worst}
    return out


def write_video(path: Path, frames: Iterable[np.ndarray], size: tuple[int, int],
                times: int = 1) -> Path:
    frames = list(frames)
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, size)
    for _ in range(times):
        for f in frames:
            out.write(cv2.cvtColor(f, cv2.COLOR_GRAY2BGR))
    out.release()
    return path


def decode_only(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    n = 0
    while True:
        ok, image = cap.read()
        if not ok:
            break
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        cv2.resize(gray, (SIDE, SIDE), interpolation=cv2.INTER_AREA)
        n += 1
    cap.release()
    return n


def pipeline_ratio(video: Path, tmp: Path, repeats: int) -> dict[str, float]:
    csv = tmp / "out.csv"

    def in_process() -> None:
        run(video, Params(), [CSVWriter(csv)])

    def no_prefetch() -> None:
        run_models(video, [make_model("afvnn", None)], [[CSVWriter(csv)]], decode_ahead=False)

    def cli() -> None:
        subprocess.run([*AFVNN, "detect", str(video), "--csv", str(tmp / "cli.csv"), "-q"],
                       check=True, capture_output=True)

    def cli_startup() -> None:
        subprocess.run([sys.executable, "-c", "import afvnn_cli.cli.main"], check=True)

    t = interleaved({"decode_only": lambda: decode_only(video), "pipeline": in_process,
                     "pipeline_no_prefetch": no_prefetch, "cli": cli,
                     "cli_import_only": cli_startup}, repeats)
    frames = decode_only(video)
    # How many cores each keeps busy: what the decode alone leaves for the model.
    cpu = interleaved({"decode_only": lambda: decode_only(video), "pipeline": in_process},
                      repeats, time.process_time)
    return {"frames": frames, **{f"{k}_s": v for k, v in t.items()},
            "decode_only_cores": cpu["decode_only"] / t["decode_only"],
            "decode_only_cpu_s": cpu["decode_only"], "pipeline_cpu_s": cpu["pipeline"],
            "decode_fps": frames / t["decode_only"], "pipeline_fps": frames / t["pipeline"],
            "ratio_pipeline": t["pipeline"] / t["decode_only"],
            "ratio_pipeline_no_prefetch": t["pipeline_no_prefetch"] / t["decode_only"],
            "ratio_cli": t["cli"] / t["decode_only"]}


def batch_scaling(tmp: Path, frames: int, repeats: int) -> dict[str, float]:
    folder = tmp / "batch"
    folder.mkdir()
    labels = {}
    for name in BATCH_SCENARIOS:
        images, regions = render(name, size=VIDEO_SIZE, frames=frames, seed=0)
        write_video(folder / f"{name}.mp4", images, VIDEO_SIZE)
        labels[f"{name}.mp4"] = regions
    write_labels(folder / "labels.csv", labels)

    cpu: dict[str, list[float]] = {"jobs1": [], "jobs2": []}

    def jobs(n: int) -> Callable[[], None]:
        def go() -> None:
            before = _children_cpu()
            subprocess.run([*AFVNN, "batch", str(folder), "--labels",
                            str(folder / "labels.csv"), "--jobs", str(n)],
                           check=True, capture_output=True)
            cpu[f"jobs{n}"].append(_children_cpu() - before)
        return go

    t = interleaved({"jobs1": jobs(1), "jobs2": jobs(2)}, repeats)
    # Cores kept busy: CPU seconds of the command and its workers over its wall time.
    return {"videos": len(BATCH_SCENARIOS), "frames_each": frames, "jobs1_s": t["jobs1"],
            "jobs2_s": t["jobs2"], "speedup": t["jobs1"] / t["jobs2"],
            "jobs1_cores": statistics.median(cpu["jobs1"]) / t["jobs1"],
            "jobs2_cores": statistics.median(cpu["jobs2"]) / t["jobs2"]}


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


_PEAK_RSS = """
import sys
from pathlib import Path
from afvnn_cli.pipeline import run, run_models
from afvnn_cli.writers.csv_writer import CSVWriter
result = run(sys.argv[1], None, [CSVWriter(sys.argv[2])])
status = Path("/proc/self/status").read_text().splitlines()
print(result.frames, next(l.split()[1] for l in status if l.startswith("VmHWM")))
"""


def peak_memory(short: Path, long: Path, tmp: Path) -> dict[str, float]:
    out = {}
    for key, video in (("short", short), ("long", long)):
        proc = subprocess.run([sys.executable, "-c", _PEAK_RSS, str(video), str(tmp / "m.csv")],
                              check=True, capture_output=True, text=True)
        frames, kib = proc.stdout.split()
        out[f"{key}_frames"] = int(frames)
        out[f"{key}_peak_rss_mib"] = int(kib) / 1024
    out["growth_mib"] = out["long_peak_rss_mib"] - out["short_peak_rss_mib"]
    return out


def markdown(res: dict[str, Any]) -> str:
    """The table of the figures in ``res``; sections left out by ``--only`` have no rows."""
    m = res["machine"]
    rows: list[str] = []
    if "core_fps" in res:
        rows += [f"| core {k} (128x128, frames/s) | {v:,.0f} |" for k, v in res["core_fps"].items()]
    if "reference" in res:
        r = res["reference"]
        rows += [f"| reference / core {label} ({r['frames']} looming frames) | reference "
                 f"{r['reference_fps']:.1f} f/s, core {r[label]['core_fps']:,.0f} f/s: "
                 f"**{r[label]['speedup']:,.0f}x**; max relative deviation "
                 f"{r[label]['max_relative_deviation']:.1e} |" for label in ("float64", "float32")]
    if "pipeline" in res:
        p = res["pipeline"]
        rows += [
            f"| decode only ({p['frames']} frames 640x480) | {p['decode_only_s']:.3f} s "
            f"({p['decode_fps']:.0f} f/s), {p['decode_only_cpu_s']:.3f} CPU s: "
            f"{p['decode_only_cores']:.2f} cores busy |",
            f"| pipeline.run + CSV | {p['pipeline_s']:.3f} s, {p['pipeline_cpu_s']:.3f} CPU s: "
            f"**{p['ratio_pipeline']:.2f}x** decode-only |",
            f"| same, decode-ahead off | {p['pipeline_no_prefetch_s']:.3f} s: "
            f"{p['ratio_pipeline_no_prefetch']:.2f}x |",
            f"| `afvnn detect` subprocess | {p['cli_s']:.2f} s: {p['ratio_cli']:.2f}x (of which "
            f"interpreter + imports {p['cli_import_only_s']:.2f} s) |",
        ]
    if "batch" in res:
        b = res["batch"]
        rows.append(
            f"| batch, {b['videos']} videos x {b['frames_each']} frames, --jobs 1 / --jobs 2 | "
            f"{b['jobs1_s']:.2f} s / {b['jobs2_s']:.2f} s: **{b['speedup']:.2f}x** "
            f"(cores busy {b['jobs1_cores']:.2f} / {b['jobs2_cores']:.2f}) |")
    if "memory" in res:
        mem = res["memory"]
        rows.append(
            f"| peak RSS, {mem['short_frames']} / {mem['long_frames']} frames | "
            f"{mem['short_peak_rss_mib']:.0f} / {mem['long_peak_rss_mib']:.0f} MiB "
            f"(+{mem['growth_mib']:.1f}) |")
    if "batched_core" in res:
        bc = res["batched_core"]
        rows += [
            f"| batched core {label}, B = {bc['batch']}, per stream / single, CPU time, "
            f"OpenCV on one thread | {bc[label]['batched_fps_per_stream']:,.0f} / "
            f"{bc[label]['single_fps']:,.0f} f/s: **{bc[label]['per_frame_cost_ratio']:.2f}x** "
            f"(wall clock {bc[label]['wall_clock_ratio']:.2f}x) |"
            for label in ("float32", "float64")]
    if "small_video" in res:
        sv = res["small_video"]
        rows.append(
            f"| `afvnn detect` in-process on {sv['frames']} frames 128x128: core alone / detect / "
            f"--csv / --mcap / decode only | {sv['core fps']:,.0f} / {sv['detect fps']:,.0f} / "
            f"{sv['detect --csv fps']:,.0f} / {sv['detect --mcap fps']:,.0f} / "
            f"{sv['decode only fps']:,.0f} f/s: detect **{sv['detect / core']:.2f}x** core "
            f"(--csv {sv['detect --csv / core']:.2f}x, --mcap {sv['detect --mcap / core']:.2f}x; "
            f"decoded on the models' thread {sv['detect, decoded here / core']:.2f}x; a core "
            f"free at {sv['core free']:.0%} of the starts) |")
    if "two_models" in res:
        two = res["two_models"]
        rows += [
            f"| `afvnn,lgmd` / `afvnn`: cores, run on 128x128, run on 640x480 | "
            f"{two['core']:.2f}x (in chunks {two['core_chunked']:.2f}x, LGMD's chunks at once "
            f"{two['core_at_once']:.2f}x), **{two['run_128']:.2f}x** (LGMD in a child process at "
            f"{two['lane_process']:.0%} of the runs; both models in this process "
            f"{two['run_128_here']:.2f}x, the child forced {two['run_128_forced']:.2f}x), "
            f"**{two['run_640']:.2f}x** |",
            f"| LGMD core: a chunk at once (`step_chunk`) / frame by frame; AFVNN, LGMD a frame | "
            f"**{two['lgmd_at_once']:.2f}x**; {two['afvnn_us']:.0f} us, {two['lgmd_us']:.0f} us |"]
    rows += [
        f"| live camera, {lv['frames']} frames 640x480 at 30 fps, `--model {name}` | "
        f"delivery -> decision p50 {lv['p50_ms']:.1f} ms, **p99 {lv['p99_ms']:.1f} ms**, max "
        f"{lv['max_ms']:.1f} ms; {lv['dropped']} dropped, {lv['queued']} queued |"
        for name, lv in res.get("live", {}).items()]
    if res.get("cache") is not None:
        ch = res["cache"]
        rows.append(f"| frame cache, {ch['clips']} real clips ({ch['frames']} frames): decode and "
                    "fill / one AFVNN evaluation from the cache | "
                    f"{ch['decode_and_fill_cpu_s']:.2f} / **{ch['evaluation_cpu_s']:.2f} CPU s** |")
    return "\n".join([
        f"Machine: {m['cores']} cores, {m['cpu']}, Python {m['python']}, NumPy {m['numpy']}, "
        f"OpenCV {m['opencv']}; load average at start {m['load_average_at_start'][0]:.1f}.",
        "",
        "| figure | value |",
        "|---|---|",
        *rows,
    ])


#: What ``--only`` can pick, in the order a full run measures them.
SECTIONS = ("core", "batched", "reference", "pipeline", "memory", "batch", "small", "two",
            "live", "cache")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="also write the figures here")
    ap.add_argument("--quick", action="store_true", help="fewer frames and repeats")
    ap.add_argument("--only", default=",".join(SECTIONS),
                    help="comma-separated sections to measure, of: " + ", ".join(SECTIONS)
                    + " (default: all); e.g. --only pipeline,small,two")
    ap.add_argument("--real", type=Path,
                    default=Path(__file__).resolve().parents[2] / "shared" / "data" / "real-clips",
                    help="real clips for the frame-cache figure (skipped when absent)")
    args = ap.parse_args(argv)
    only = set(args.only.split(","))
    if only - set(SECTIONS):
        ap.error(f"--only: unknown sections {', '.join(sorted(only - set(SECTIONS)))}")
    q = args.quick
    repeats = 3 if q else 7
    video_frames = 100 if q else 300
    res: dict[str, Any] = {"machine": machine(), "quick": q}
    if "core" in only:
        print("core ...", file=sys.stderr)
        res["core_fps"] = core_fps(200 if q else 600, repeats)
    if "batched" in only:
        res["batched_core"] = batched_core(50 if q else 150, repeats)
    if "reference" in only:
        print("reference ...", file=sys.stderr)
        res["reference"] = reference_ratio(5 if q else 12, repeats)
    with tempfile.TemporaryDirectory(prefix="afvnn-bench-") as name:
        tmp = Path(name)
        images, _ = render("ground-approach", size=VIDEO_SIZE, frames=video_frames, seed=0)
        images = list(images)
        short = write_video(tmp / "short.mp4", images, VIDEO_SIZE)
        long = write_video(tmp / "long.mp4", images, VIDEO_SIZE, times=10) \
            if "memory" in only else short
        del images
        if "pipeline" in only:
            print("pipeline ...", file=sys.stderr)
            res["pipeline"] = pipeline_ratio(short, tmp, 3 if q else 5)
        if "memory" in only:
            print("memory ...", file=sys.stderr)
            res["memory"] = peak_memory(short, long, tmp)
        if "batch" in only:
            print("batch ...", file=sys.stderr)
            res["batch"] = batch_scaling(tmp, 40 if q else 300, 1 if q else 3)
        small_frames, _ = render("ground-approach", size=(SIDE, SIDE), frames=300, seed=0)
        small = write_video(tmp / "small.mp4", list(small_frames), (SIDE, SIDE),
                            times=1 if q else 10)
        if "small" in only:
            print("small video ...", file=sys.stderr)
            res["small_video"] = small_video(small, tmp, 3 if q else 5)
        if "two" in only:
            print("two models ...", file=sys.stderr)
            res["two_models"] = two_models(looming(200 if q else 600), small, short, repeats)
    if "live" in only:
        print("live ...", file=sys.stderr)
        res["live"] = {",".join(names): live_latency(300 if q else 3000, names)
                       for names in (("afvnn",), ("afvnn", "lgmd"))}
    if "cache" in only:
        print("frame cache ...", file=sys.stderr)
        res["cache"] = cache_evaluation(args.real, 3)
    res["machine"]["load_average_at_end"] = list(os.getloadavg())
    print(markdown(res))
    if args.json:
        args.json.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
