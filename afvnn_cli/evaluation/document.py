"""The batch results document: its types, and how it is built, written, validated and read.

One shape whatever the number of models: each video keeps the facts every model
shares (frames, truth, status) once and each model's own (:class:`ModelResult`:
detected regions, outputs, metrics) under ``models[name]``; the totals are per
model as well. ``afvnn report``, ``--baseline`` and ``--resume`` read it back
(:func:`read_json`), and still read the files of schema versions 1 and 2, where a
one-model run put ``detected`` and ``metrics`` on the video itself.

The metrics are the JSON form of :class:`~afvnn_cli.evaluation.metrics.VideoScore`
(:func:`score_to_dict`) and :class:`~afvnn_cli.evaluation.metrics.Totals`
(:func:`totals_to_dict`): renderers and the regression gate read them as stored.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from afvnn_cli.atomic import atomic_write
from afvnn_cli.errors import OutputError
from afvnn_cli.evaluation.metrics import Totals, VideoScore, totals

FORMAT = "afvnn-batch-results"
#: 3: one shape for any number of models (``models`` on every video and in the
#: totals, ``params`` per model, no ``model``); 2 added ``models``, ``complete``
#: and each video's ``source``. Versions 1 and 2 are still read.
SCHEMA_VERSION = 3
READABLE_VERSIONS = (1, 2, 3)
#: The model of a version 1 document, which does not name it.
_V1_MODEL = "afvnn"

Metrics = dict[str, Any]


class Status(str, enum.Enum):
    """What became of a video of the batch."""

    OK = "ok"
    ERROR = "error"  # could not be opened or decoded, or stopped early: not scored
    MISSING = "missing"  # labelled, but not in the folder
    UNLABELLED = "unlabelled"  # run, not scored

    @property
    def failed(self) -> bool:
        return self in (Status.ERROR, Status.MISSING)


@dataclass
class ModelResult:
    """One model's part of a video: its alarm regions, output files and metrics.

    ``retina_pool`` says which retina it ended on, where the retina may pool
    (``retina_pool_below_fps``; :meth:`afvnn_cli.pipeline.RunResult.retina_pool`).
    """

    detected: list[list[int]] = field(default_factory=list)
    outputs: dict[str, str] = field(default_factory=dict)
    metrics: Metrics | None = None
    retina_pool: dict[str, int] | None = None


@dataclass
class VideoRecord:
    """One video of the batch; ``models`` holds each model's :class:`ModelResult`.

    ``source`` is the file's size and mtime when every model really ran (the key
    ``--resume`` checks), else None.
    """

    name: str
    status: Status = Status.OK
    frames: int = 0
    fps: float | None = None
    seconds: float = 0.0
    truth: list[list[int]] | None = None
    error: str | None = None
    models: dict[str, ModelResult] = field(default_factory=dict)
    source: dict[str, int] | None = None


@dataclass
class Document:
    """The results of a batch: how it ran, every video, and each model's totals."""

    models: list[str]
    videos: list[VideoRecord]
    totals: dict[str, dict[str, Any]]
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    version: str = "?"
    command: str = ""
    folder: str = ""
    labels: str = ""
    tolerance: int = 0
    executor: str = "local"
    jobs: int | None = None
    interrupted: bool = False
    complete: bool = True
    created: str | None = None
    seconds: float | None = None

    @property
    def errors(self) -> int:
        """Videos missing or not decodable."""
        return sum(v.status.failed for v in self.videos)

    @property
    def unlabelled(self) -> int:
        return sum(v.status is Status.UNLABELLED for v in self.videos)

    def only(self, model: str) -> Document:
        """The document of ``model`` alone, as if the batch had run it by itself."""
        return dataclasses.replace(
            self, models=[model], params={model: self.params.get(model, {})},
            totals={model: self.totals[model]},
            videos=[dataclasses.replace(v, models={model: v.models[model]}) for v in self.videos])

    def to_json(self) -> dict[str, Any]:
        """The JSON form (schema version :data:`SCHEMA_VERSION`)."""
        return {
            "format": FORMAT, "schema_version": SCHEMA_VERSION, "version": self.version,
            "command": self.command, "folder": self.folder, "labels": self.labels,
            "models": list(self.models), "params": self.params, "tolerance": self.tolerance,
            "executor": self.executor, "jobs": self.jobs, "interrupted": self.interrupted,
            "complete": self.complete, "created": self.created, "seconds": self.seconds,
            "videos": [_video_json(v) for v in self.videos],
            "totals": {"errors": self.errors, "unlabelled": self.unlabelled,
                       "models": self.totals},
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Document:
        """A document from its JSON form, of any readable schema version."""
        models = list(data.get("models") or [data.get("model", _V1_MODEL)])
        if data["schema_version"] >= 3:
            params = dict(data["params"])
            totals_ = dict(data["totals"]["models"])
        else:  # the primary table was "params", another model's "<name>_params"
            params = {m: data.get("params" if m == _V1_MODEL else f"{m}_params", {})
                      for m in models}
            t = data["totals"]
            totals_ = (dict(t["models"]) if "models" in t else
                       {models[0]: {k: v for k, v in t.items() if k not in _COUNTS}})
        return cls(
            models=models, params=params, totals=totals_,
            videos=[_video_from(v, models) for v in data["videos"]],
            **{k: data[k] for k in _META if k in data})


_COUNTS = ("errors", "unlabelled")
_META = ("version", "command", "folder", "labels", "tolerance", "executor", "jobs",
         "interrupted", "complete", "created", "seconds")
_PER_MODEL = ("detected", "outputs", "metrics")


def _video_json(v: VideoRecord) -> dict[str, Any]:
    return {"name": v.name, "status": v.status.value, "frames": v.frames, "fps": v.fps,
            "seconds": v.seconds, "truth": v.truth, "error": v.error,
            "models": {m: _model_json(r) for m, r in v.models.items()},
            "source": v.source}


def _model_json(r: ModelResult) -> dict[str, Any]:
    mine: dict[str, Any] = {"detected": r.detected, "outputs": r.outputs, "metrics": r.metrics}
    if r.retina_pool is not None:  # as in detect --json: only where the retina may pool
        mine["retina_pool"] = r.retina_pool
    return mine


def _video_from(v: Mapping[str, Any], models: Sequence[str]) -> VideoRecord:
    # Before version 3 a one-model document kept the model's fields on the video.
    per_model = v["models"] if "models" in v else {models[0]: v}
    return VideoRecord(
        name=v["name"], status=Status(v["status"]), frames=v["frames"], fps=v["fps"],
        seconds=v["seconds"], truth=v["truth"], error=v["error"], source=v.get("source"),
        models={m: ModelResult(**{k: r[k] for k in _PER_MODEL}, retina_pool=r.get("retina_pool"))
                for m, r in per_model.items()})


# --- building ---------------------------------------------------------------------------

def score_to_dict(score: VideoScore) -> Metrics:
    """The JSON form of one video's metrics."""
    return {
        "success": score.success,
        "precision": score.precision,
        "recall": score.recall,
        "f1": score.f1,
        "tp": score.tp,
        "fp": score.fp,
        "fn": score.fn,
        "alarmed": score.alarmed,
        "false_alarms": [list(r) for r in score.false_alarms],
        "regions": [
            {
                "start": r.start, "end": r.end, "outcome": r.outcome, "score": r.score,
                "coverage": r.coverage, "detected": [list(d) for d in r.detected],
                "latency_frames": r.latency_frames, "latency_s": r.latency_s,
            }
            for r in score.regions
        ],
    }


def totals_to_dict(t: Totals) -> dict[str, Any]:
    """The JSON form of the summed counts and the ratios of the sums."""
    return {
        "videos": t.videos, "regions": t.regions, "found": t.found, "partial": t.partial,
        "missed": t.missed, "success": t.success, "negatives": t.negatives,
        "negatives_alarmed": t.negatives_alarmed, "false_alarms": t.false_alarms,
        "tp": t.tp, "fp": t.fp, "fn": t.fn,
        "precision": t.precision, "recall": t.recall, "f1": t.f1,
        "median_latency_frames": t.median_latency_frames,
    }


def build_document(videos: Sequence[VideoRecord], scores: Mapping[str, Sequence[VideoScore]],
                   models: Sequence[str], **meta: Any) -> Document:
    """The document of ``videos``, with each model's totals summed from its ``scores``.

    ``meta`` are the run's fields of :class:`Document` (version, command, params, ...).
    """
    return Document(models=list(models), videos=list(videos),
                    totals={m: totals_to_dict(totals(scores.get(m, ()))) for m in models},
                    **meta)


# --- JSON ----------------------------------------------------------------------------------

def write_json(doc: Document, path: str | os.PathLike[str]) -> None:
    with atomic_write(path, "w", encoding="utf-8") as f:
        json.dump(doc.to_json(), f, indent=2, allow_nan=False)
        f.write("\n")


def read_json(path: str | os.PathLike[str]) -> Document:
    """Load a results document written by ``afvnn batch --json`` (schema version 1 to 3).

    Raises
    ------
    OutputError
        Unreadable file, invalid JSON, or not a results document.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise OutputError(f"results file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise OutputError(f"cannot read results file {path}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise OutputError(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    if (not isinstance(data, dict) or data.get("format") != FORMAT
            or not isinstance(data.get("videos"), list)
            or not isinstance(data.get("totals"), dict)):
        raise OutputError(f"{path}: not an afvnn batch results file (write one with --json)")
    if data.get("schema_version") not in READABLE_VERSIONS:
        raise OutputError(f"{path}: results schema version {data.get('schema_version')!r}, "
                          f"this afvnn reads versions "
                          f"{', '.join(map(str, READABLE_VERSIONS))}")
    try:
        return Document.from_json(data)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise OutputError(f"{path}: malformed results file ({type(exc).__name__}: {exc})") \
            from None
