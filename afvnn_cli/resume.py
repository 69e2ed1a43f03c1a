"""``afvnn batch --resume``: reuse the videos an earlier, interrupted run finished.

The earlier run's ``--json`` results (written after every video) say which
videos were done and with what. A video is reused when the run used the same
models and parameter tables, the file still has the size and mtime it had
(``source`` in its record) and the outputs asked for now are the ones it wrote
and still exist; anything else is run again. Scores are always recomputed from
the reused regions, so labels and ``--tolerance`` may change between the runs.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from afvnn_cli.batch import VideoResult, VideoTask, source_stat, task_outputs
from afvnn_cli.evaluation.document import Document


def run_settings(models: Sequence[str], tables: Mapping[str, Any]) -> dict[str, Any]:
    """What makes two runs' results interchangeable, as stored in the results document.

    ``tables`` maps each model to its parameter table; every model run is
    stored alike, under ``params[name]``.
    """
    return {"models": list(models), "params": {m: tables[m].to_dict() for m in models}}


def _same(doc: Document, settings: Mapping[str, Any]) -> bool:
    # Compare in JSON form: tuples in a parameter table come back from the file as lists.
    wanted = json.loads(json.dumps(settings))
    return doc.models == wanted["models"] and doc.params == wanted["params"]


def reusable(doc: Document, tasks: Sequence[VideoTask],
             settings: Mapping[str, Any]) -> dict[str, list[VideoResult]]:
    """The results of ``tasks`` that ``doc`` (an earlier run's results) already holds."""
    if not _same(doc, settings):
        return {}
    videos = {v.name: v for v in doc.videos}
    out: dict[str, list[VideoResult]] = {}
    for task in tasks:
        old = videos.get(task.name)
        if old is None or not old.source or old.source != source_stat(task.path):
            continue
        expected = task_outputs(task)
        mine = [old.models[m] for m in task.models]
        if any(r.outputs != expected[m] or not all(Path(p).exists() for p in r.outputs.values())
               for m, r in zip(task.models, mine, strict=True)):
            continue
        out[task.name] = [
            VideoResult(task.name, task.path, frames=old.frames, fps=old.fps,
                        regions=[(a, b) for a, b in r.detected], seconds=old.seconds,
                        outputs=dict(r.outputs), retina_pool=r.retina_pool,
                        error=old.error, model=m)
            for m, r in zip(task.models, mine, strict=True)]
    return out
