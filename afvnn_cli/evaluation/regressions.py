"""The CI gate of ``afvnn batch --baseline``: what got worse since earlier results."""

from __future__ import annotations

from afvnn_cli.evaluation.document import Document
from afvnn_cli.evaluation.render import format_regions, pct


def regressions(doc: Document, baseline: Document) -> list[str]:
    """What got worse since ``baseline``: one line per lower success or new false alarm.

    Compared model by model (lines are prefixed ``MODEL: `` when either document
    has several); a model of the baseline absent from ``doc`` is one line. A video
    of the baseline that is now missing or failed counts as a drop to 0 %; videos
    new since the baseline cannot regress.
    """
    prefixed = len(doc.models) > 1 or len(baseline.models) > 1
    out = []
    for m in baseline.models:
        prefix = f"{m}: " if prefixed else ""
        if m not in doc.models:
            out.append(f"{m}: model not in these results (baseline has "
                       f"{', '.join(baseline.models)})")
            continue
        out += [prefix + line for line in _regressions(doc, baseline, m)]
    return out


def _regressions(doc: Document, baseline: Document, model: str) -> list[str]:
    now = {v.name: v for v in doc.videos}
    out = []
    for old in baseline.videos:
        old_m = old.models[model].metrics
        if not old_m:
            continue
        new = now.get(old.name)
        new_m = new.models[model].metrics if new else None
        if not new_m:
            why = ("absent from these results" if new is None
                   else f"{new.status.value}: {new.error}")
            out.append(f"{old.name}: {why} (was success {pct(old_m['success'])})")
            continue
        if old_m["success"] is not None and (new_m["success"] or 0.0) < old_m["success"] - 1e-9:
            out.append(f"{old.name}: success {pct(old_m['success'])} -> {pct(new_m['success'])}")
        new_fa = {tuple(r) for r in new_m["false_alarms"]}
        old_fa = {tuple(r) for r in old_m["false_alarms"]}
        if len(new_fa) > len(old_fa):
            out.append(f"{old.name}: false alarms {format_regions(sorted(old_fa))} -> "
                       f"{format_regions(sorted(new_fa))}")
    return out
