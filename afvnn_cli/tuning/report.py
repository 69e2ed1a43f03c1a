"""What ``afvnn tune`` writes: the parameter YAML (with its provenance in comments),
a Markdown report and a JSON document, all from one :class:`~afvnn_cli.tuning.study.TuneResult`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from datetime import datetime, timezone
from typing import Any

import yaml

from afvnn_cli.atomic import atomic_write
from afvnn_cli.evaluation.metrics import VideoScore, totals
from afvnn_cli.evaluation.objectives import alarmed_share
from afvnn_cli.params import ParamTable, format_value
from afvnn_cli.tuning.study import StudyRun, TuneResult
from afvnn_cli.version import __version__

FORMAT = "afvnn-tune-results"


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def _clip_counts(result: TuneResult, indices: Sequence[int]) -> str:
    pos = sum(result.clips[i].positive for i in indices)
    return f"{len(indices)} clips ({pos} collisions, {len(indices) - pos} non-collisions)"


def _objective_line(result: TuneResult) -> str:
    o = result.config.objective
    return f"{o.name}: {o.describe()}; tolerance {result.config.tolerance} frames"


def _choice_line(result: TuneResult) -> str:
    cv, start = result.cv_score, result.start_score
    if result.interrupted:
        return "INTERRUPTED: the best setting found so far, not cross-validated"
    if cv is None:
        return "the tuned setting (not cross-validated: --folds 1)"
    if result.chosen == "start":
        return (f"the START setting: tuning did not beat it on held-out clips "
                f"(CV {_num(cv)} <= start {_num(start)})")
    if result.config.keep_tuned and start is not None and cv <= start:
        return (f"the tuned setting, kept by --keep-tuned although the start scores higher "
                f"(CV {_num(cv)} <= start {_num(start)})")
    same = " = the start: no trial beat it on all clips" if (
        result.final.best == result.config.start) else ""
    return f"the tuned setting (CV {_num(cv)} > start {_num(start)}){same}"


def summary_lines(result: TuneResult) -> list[str]:
    """The facts a reader of the YAML or the terminal needs, one per line."""
    c, final = result.config, result.final
    lines = [
        f"model: {c.model}; {_clip_counts(result, final.train)}",
        f"objective: {_objective_line(result)}",
        f"search: {c.sampler} sampler, seed {c.seed}, {c.trials} trials per study, "
        f"{len(c.space.dims)} parameters; storage {result.storage}",
        f"studies: {final.study_name} (the shipped fit, on all clips)"
        + (f", {result.folds[0].study_name} ... {result.folds[-1].study_name} "
           f"(cross-validation)" if result.folds else ""),
    ]
    R = result.repeats
    if result.folds:
        seeds = (f"seed {c.seed}" if R == 1 else
                 f"{R} repeats on other splits, seeds {c.seed}-{c.seed + R - 1}")
        lines.append(f"folds: {c.folds} by clip, stratified into collisions and "
                     f"non-collisions ({seeds})")
        for f in result.folds:
            lines.append(f"  {f.label}: " + ", ".join(result.clips[i].name for i in f.held_out))
    folds = ", ".join(_num(result.fold_score(f)) for f in result.folds)
    if R > 1:
        per_repeat = ", ".join(_num(result.repeat_score(r)) for r in range(1, R + 1))
        how = (f" (mean of {R} repeats, held-out clips pooled in each: {per_repeat}; "
               f"per fold {folds})")
    else:
        how = f" (held-out clips pooled; per fold {folds})"
    lines += [
        f"cross-validated score: {_num(result.cv_score)}"
        + (how if result.cv_score is not None else ""),
        f"training score of the shipped fit: {_num(result.train_score)} "
        f"(study {final.study_name}, trial {final.best_trial}, {final.trials} trials)",
        f"start setting, untuned: {_num(result.start_score)}",
        f"written: {_choice_line(result)}",
    ]
    return lines


def params_yaml(result: TuneResult, command: str) -> str:
    """The shipped table as YAML, its provenance in comments; loads with ``load_params``."""
    shipped = result.shipped
    assert shipped is not None
    model_opt = f" --model {result.config.model}" if result.config.model != "afvnn" else ""
    created = datetime.now(timezone.utc).isoformat(timespec="seconds")
    head = [f"Fitted by afvnn tune (afvnn {__version__}) on {created}.",
            f"command: {command}", *summary_lines(result),
            f"check: afvnn params validate{model_opt} FILE"]
    body = yaml.safe_dump(shipped.to_dict(), sort_keys=False)
    return "".join(f"# {line}\n" for line in head) + body


# --- per-clip cells ------------------------------------------------------------------------

def clip_cell(result: TuneResult, score: VideoScore | None) -> str:
    """A clip's outcome: ``hit 12 f`` / ``late 2 f`` / ``missed`` or ``quiet`` / ``alarmed``."""
    if score is None:
        return "-"
    if score.negative:
        return f"alarmed ({len(score.detected)})" if score.alarmed else "quiet"
    w = result.config.objective.min_warning
    parts = []
    for r in score.regions:
        if r.warned(w.frames, w.seconds):
            parts.append(f"hit {r.latency_frames} f")
        elif r.latency_frames is not None:
            parts.append(f"late {r.latency_frames} f")
        else:
            parts.append("missed")
    extra = f" +{len(score.false_alarms)} fa" if score.false_alarms else ""
    return ", ".join(parts) + extra


def totals_cell(result: TuneResult, scores: Sequence[VideoScore]) -> str:
    if not scores:
        return "-"
    o, t = result.config.objective, totals(scores)
    regions = sum(len(v.regions) for v in scores)
    success = "-" if t.success is None else f"{100 * t.success:.0f} %"
    return (f"hits {o.hits(scores)}/{regions}, alarmed {t.negatives_alarmed}/{t.negatives} "
            f"neg., success {success}, F1 {_num(t.f1)}")


# --- Markdown -----------------------------------------------------------------------------

def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A Markdown table, then a blank line."""
    def row(cells: Sequence[str]) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

    return [row(header), "|" + "---|" * len(header), *(row(r) for r in rows), ""]


def _changed(result: TuneResult) -> list[str]:
    start = result.config.start.to_dict()
    tables = [result.final.best, *(f.best for f in result.folds)]
    keys = {k for t in tables if t is not None for k, v in t.to_dict().items() if v != start[k]}
    return [k for k in start if k in keys]


def _value(table: ParamTable | None, key: str) -> str:
    return "-" if table is None else format_value(table.to_dict()[key])


def render_markdown(result: TuneResult, command: str) -> str:
    """The report: scores side by side (start, training, held out), per fold and per clip."""
    c, final = result.config, result.final
    R = result.repeats
    held = [result.held_out(r) for r in range(1, R + 1)]
    fold_of = {i: f.label for f in result.repeat_folds(1) for i in f.held_out}
    out = ["# afvnn tune", "", "```", command, "```", ""]
    out += [f"  - {line.strip()}" if line.startswith("  ") else f"- {line}"
            for line in summary_lines(result)]
    spt = result.seconds_per_trial
    out += [f"- time: {result.seconds:.0f} s in all, "
            + (f"{spt:.2f} s per trial" if spt is not None else "no trial run"), ""]
    out += ["## Scores", "",
            f"Objective: {_objective_line(result)}. The start setting was fitted on none of "
            "the clips, so its score is already a held-out one; the cross-validated score "
            "pools every clip scored by the fold setting that never saw it (with --repeats, "
            "each cross-validation on its own split, and the score is their mean); the training "
            "score is the shipped fit's on the clips it was fitted on.", ""]
    all_clips = final.train
    rows = [["start (untuned), all clips", _num(result.start_score),
             totals_cell(result, result.start_scores)],
            ["shipped fit, training (all clips)", _num(result.train_score),
             totals_cell(result, result.final_scores)]]
    if result.cross_validated:
        for r, scores in enumerate(held, 1):
            what = f"cross-validation {r}" if R > 1 else "cross-validated"
            rows.append([f"{what} (held-out clips pooled)", _num(result.repeat_score(r)),
                         totals_cell(result, [scores[i] for i in sorted(scores)])])
        if R > 1:
            rows.append([f"cross-validated: mean of the {R}", _num(result.cv_score), ""])
    out += _table(["setting", "score", "counts"], rows)
    if result.folds:
        out += ["## Folds", "",
                "Per fold: the fold's own study (tuned on the other folds) scored on its "
                "training clips and on the held-out fold, and the shipped fit (tuned on all "
                "clips, so a training score) on the same fold.", ""]
        by_index = dict(zip(all_clips, result.final_scores, strict=False))
        rows = []
        for f in result.folds:
            shipped_here = [by_index[i] for i in f.held_out if i in by_index]
            rows.append([f.label, _clip_counts(result, f.held_out), _num(f.best_value),
                         _num(result.fold_score(f)),
                         _num(c.objective.value(shipped_here)) if shipped_here else "-",
                         f"{f.trials} (best #{f.best_trial})"])
        out += _table(["fold", "held-out clips", "fold setting, training",
                       "fold setting, held out", "shipped fit on the fold (training)",
                       "trials"], rows)
    out += ["## Clips", "",
            "`hit N f`: an alarm N frames before contact (at least the minimum warning); "
            "`late`: an alarm before contact but later than the minimum warning; `fa`: "
            "false-alarm regions; negatives are `quiet` or `alarmed (regions)`.", ""]
    by_start = dict(zip(all_clips, result.start_scores, strict=False))
    by_final = dict(zip(all_clips, result.final_scores, strict=False))
    rows = [[clip.name, "collision" if clip.positive else "none", fold_of.get(i, "-"),
             clip_cell(result, by_start.get(i)), clip_cell(result, by_final.get(i)),
             *(clip_cell(result, h.get(i)) for h in held)]
            for i, clip in enumerate(result.clips)]
    held_heads = ([f"held out, repeat {r}" for r in range(1, R + 1)] if R > 1
                  else ["held out"])
    out += _table(["clip", "truth", "fold", "start", "shipped fit (training)", *held_heads],
                  rows)
    keys = _changed(result)
    out += ["## Parameters", "", "Keys where a fitted setting differs from the start.", ""]
    if keys:
        rows = [[k, _value(c.start, k), _value(final.best, k),
                 *(_value(f.best, k) for f in result.folds)] for k in keys]
        out += _table(["key", "start", "shipped fit", *(f.label for f in result.folds)],
                      rows)
    else:
        out += ["None: every fit kept the start's values.", ""]
    out += ["## Search space", ""]
    out += [f"- `{d.key}`: {d.describe()}" for d in c.space.dims]
    if c.space.fixed:
        out.append("- fixed: " + ", ".join(f"`{k}` = {v}" for k, v in c.space.fixed))
    if c.space.unranged:
        out.append("- not searched (no default range; give one in --space): "
                   + ", ".join(f"`{k}`" for k in c.space.unranged))
    return "\n".join(out) + "\n"


# --- JSON ---------------------------------------------------------------------------------

def _scores_json(result: TuneResult, indices: Sequence[int],
                 scores: Sequence[VideoScore]) -> dict[str, Any]:
    o = result.config.objective
    return {result.clips[i].name: {
        "detected": [list(r) for r in s.detected],
        "hits": o.hits([s]), "regions": len(s.regions), "alarmed": s.alarmed,
        "latency_frames": [r.latency_frames for r in s.regions],
        "success": s.success, "false_alarms": len(s.false_alarms)}
        for i, s in zip(indices, scores, strict=False)}


def _run_json(result: TuneResult, run: StudyRun) -> dict[str, Any]:
    return {
        "label": run.label, "study": run.study_name, "repeat": run.repeat,
        "trials": run.trials,
        "train": [result.clips[i].name for i in run.train],
        "held_out": [result.clips[i].name for i in run.held_out],
        "best_trial": run.best_trial, "train_score": run.best_value,
        "held_out_score": result.fold_score(run) if run.held_out else None,
        "best": run.best.to_dict() if run.best is not None else None,
        "held_out_clips": _scores_json(result, run.held_out, run.held_out_scores),
        "history": run.history,
    }


def result_document(result: TuneResult, command: str) -> dict[str, Any]:
    """Everything of the run, JSON-ready."""
    c = result.config
    t = totals(result.start_scores) if result.start_scores else None
    return {
        "format": FORMAT, "version": __version__, "command": command,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "model": c.model, "objective": {"name": c.objective.name,
                                        "weight": c.objective.weight,
                                        "min_warning": str(c.objective.min_warning),
                                        "description": c.objective.describe()},
        "tolerance": c.tolerance, "sampler": c.sampler, "seed": c.seed, "trials": c.trials,
        "folds": c.folds, "repeats": c.repeats, "storage": result.storage,
        "space": c.space.to_json(),
        "interrupted": result.interrupted, "seconds": round(result.seconds, 3),
        "seconds_per_trial": result.seconds_per_trial,
        "clips": [{"name": x.name, "path": x.path, "frames": len(x.frames), "fps": x.fps,
                   "truth": [list(r) for r in x.truth]} for x in result.clips],
        "scores": {"start": result.start_score, "train": result.train_score,
                   "cross_validated": result.cv_score,
                   "cross_validated_per_repeat": [result.repeat_score(r)
                                                  for r in range(1, result.repeats + 1)],
                   "start_negatives_alarmed": alarmed_share(t) if t else None},
        "chosen": result.chosen,
        "shipped": result.shipped.to_dict() if result.shipped is not None else None,
        "start_clips": _scores_json(result, result.final.train, result.start_scores),
        "final_clips": _scores_json(result, result.final.train, result.final_scores),
        "studies": [_run_json(result, r) for r in (result.final, *result.folds)],
    }


def write_text(path: str | os.PathLike[str], text: str) -> None:
    with atomic_write(path, "w", encoding="utf-8") as f:
        f.write(text)


def write_outputs(result: TuneResult, command: str, out: str, report: str | None,
                  json_path: str | None) -> None:
    """The YAML, and the Markdown and JSON when asked, each written atomically."""
    write_text(out, params_yaml(result, command))
    if report:
        write_text(report, render_markdown(result, command))
    if json_path:
        write_text(json_path, json.dumps(result_document(result, command), indent=2) + "\n")
