"""afvnn tune: the search space, folds, objectives, and the command on tiny synthetic clips."""

from __future__ import annotations

import json
import sqlite3
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner, Result
from helpers import write_bag

from afvnn_cli.batch import VideoTask, evaluate_video
from afvnn_cli.cli.main import cli
from afvnn_cli.errors import ParamError
from afvnn_cli.evaluation.metrics import score_video
from afvnn_cli.evaluation.objectives import Objective, WarningTime, parse_warning
from afvnn_cli.labels import write_labels
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import Params, load_params, yaml_key
from afvnn_cli.synth import render
from afvnn_cli.synth.writer import write_video
from afvnn_cli.tuning.clips import load_clips, pair_sources, plan_clips
from afvnn_cli.tuning.evaluator import Evaluator
from afvnn_cli.tuning.folds import DEFAULT_GROUP, group_keys, stratified_folds
from afvnn_cli.tuning.space import NOT_SEARCHED, build_space
from afvnn_cli.tuning.study import TuneConfig, Tuner
from afvnn_cli.video import resize

SCENES = ("looming", "looming-bright", "ground-approach", "static-noise", "translation-far",
          "pan")


@pytest.fixture(scope="module")
def clips_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Six 64x64 clips of 30 frames (3 collisions, 3 not) and their labels.csv."""
    folder = tmp_path_factory.mktemp("tune-clips")
    labels = {}
    for name in SCENES:
        frames, regions = render(name, size=(64, 64), frames=30, fps=25.0, seed=1)
        write_video(folder / f"{name}.avi", frames, 25.0, (64, 64))
        labels[f"{name}.avi"] = regions
    write_labels(folder / "labels.csv", labels)
    return folder


def invoke(*args: str) -> Result:
    return CliRunner().invoke(cli, ["tune", *args], prog_name="afvnn")


def tune(clips_dir: Path, out: Path, *extra: str) -> Result:
    return invoke(str(clips_dir), "--trials", "4", "--folds", "2", "--seed", "3", "--jobs", "1",
                  "--out", str(out), "--json", str(out.with_suffix(".json")), "-q", *extra)


# --- pieces ---------------------------------------------------------------------------------

def test_default_space_holds_every_scalar_parameter() -> None:
    """A field added to the table joins the space: every scalar field but the listed ones."""
    for model, cls in (("afvnn", Params), ("lgmd", LgmdParams)):
        space = build_space(model, cls, cls())
        scalar = {yaml_key(f) for f in fields(cls) if f.type in ("float", "int", "str", "bool")}
        skipped = {k for k in scalar if k in NOT_SEARCHED or f"{k}@{model}" in NOT_SEARCHED}
        assert set(space.keys()) | set(space.unranged) == scalar - skipped
        for d in space.dims:
            if d.kind != "choice":
                assert d.low < d.high
                assert not d.log or d.low > 0


def test_space_yaml_narrows_and_fixes() -> None:
    spec = {"tau": [0.1, 0.3], "alarm_rule": ["spikes", "direction-or-expansion"],
            "A_l": {"low": 1, "high": 20, "log": True}, "S_p": {"choices": [6, 8]},
            "fixed": {"precision": "float64", "N_p": 4}}
    space = build_space("afvnn", Params, Params(), spec)
    dims = {d.key: d for d in space.dims}
    assert (dims["tau"].low, dims["tau"].high) == (0.1, 0.3)
    assert dims["alarm_rule"].choices == ("spikes", "direction-or-expansion")
    assert dims["A_l"].log and dims["S_p"].choices == (6, 8)
    assert "N_p" not in dims and dict(space.fixed) == {"precision": "float64", "N_p": 4}
    table = space.table(Params(), {"tau": 0.2})
    assert (table.tau, table.N_p, table.precision) == (0.2, 4, "float64")
    only = build_space("afvnn", Params, Params(), {"search": ["tau", "l"]})
    assert only.keys() == ["l", "tau"]


def test_cross_field_rules_are_repaired_on_the_searched_side() -> None:
    space = build_space("afvnn", Params, Params())
    t = space.table(Params(), {"N_p": 9, "S_p": 4, "lambda": 0.19, "l": 8})
    assert (t.N_p, t.S_p, t.l) == (4, 4, 8) and t.lam == pytest.approx(0.95 / 8)
    fixed = build_space("afvnn", Params, Params(), {"fixed": {"N_p": 6, "lambda": 0.3}})
    t = fixed.table(Params(), {"S_p": 4, "l": 5})
    assert (t.N_p, t.S_p, t.l) == (6, 6, 3)  # 0.3 * 3 < 1 <= 0.3 * 4
    lgmd = build_space("lgmd", LgmdParams, LgmdParams()).table(LgmdParams(),
                                                              {"n_sp": 7, "n_ts": 5})
    assert (lgmd.n_sp, lgmd.n_ts) == (5, 5)
    unchanged = space.table(Params(), {"N_p": 3, "S_p": 4})
    assert (unchanged.N_p, unchanged.S_p) == (3, 4)


@pytest.mark.parametrize("spec, needle", [
    ({"nope": [1, 2]}, "unknown afvnn parameter 'nope'"),
    ({"tau": [0.1, 0.9]}, "tau"),             # above the table's bound 0.5
    ({"tau": [0.3, 0.1]}, "low must be below high"),
    ({"alarm_rule": ["sometimes"]}, "not one of"),
    ({"width": [64, 128]}, "cannot be searched"),
    ({"tau": "wide"}, "expected [low, high]"),
    ({"fixed": {"N_p": 0}}, "N_p"),
])
def test_bad_space_entries_are_refused(spec: dict, needle: str) -> None:
    with pytest.raises(ParamError, match=None) as err:
        build_space("afvnn", Params, Params(), spec)
    assert needle in str(err.value)


def test_folds_are_a_stratified_partition() -> None:
    names = [f"c{i:02d}" for i in range(11)]
    positive = [i < 5 for i in range(11)]
    folds = stratified_folds(names, positive, 3, seed=7)
    assert sorted(i for f in folds for i in f) == list(range(11))
    assert sorted(len(f) for f in folds) == [3, 4, 4]
    assert sorted(sum(positive[i] for i in f) for f in folds) == [1, 2, 2]
    assert folds == stratified_folds(names, positive, 3, seed=7)
    # The input order does not matter: the same clips land in the same folds.
    order = list(reversed(range(11)))
    again = stratified_folds([names[i] for i in order], [positive[i] for i in order], 3, 7)
    assert sorted(sorted(names[order[i]] for i in f) for f in again) == \
        sorted(sorted(names[i] for i in f) for f in folds)
    with pytest.raises(ParamError):
        stratified_folds(names, positive, 12, seed=0)


def test_versions_of_a_scene_share_a_fold() -> None:
    """A scene rendered at 30 and 60 fps is never trained on in one version, held out in the
    other; folds stay stratified by (folder, kind)."""
    names = [f"s{i}_{r}fps.mp4" for i in range(6) for r in (30, 60)] + ["real_a.mp4",
                                                                        "real_b.mp4"]
    strata = [("suite", i < 3) for i in range(6) for _ in (30, 60)] + [("real", True)] * 2
    groups = group_keys(names, DEFAULT_GROUP)
    assert groups[:2] == ["s0.mp4", "s0.mp4"] and groups[-1] == "real_b.mp4"
    folds = stratified_folds(names, strata, 2, seed=1, groups=groups)
    fold_of = {names[i]: f for f, fold in enumerate(folds) for i in fold}
    for i in range(6):
        assert fold_of[f"s{i}_30fps.mp4"] == fold_of[f"s{i}_60fps.mp4"]
    assert fold_of["real_a.mp4"] != fold_of["real_b.mp4"]
    assert sorted(len(f) for f in folds) == [7, 7]
    assert group_keys(names, "") == names
    with pytest.raises(ParamError, match="--group"):
        group_keys(names, "(")


def test_objectives_on_hand_made_scores() -> None:
    # A collision 10-20 alarmed from frame 5 (tolerance 10: latency 20 - 5 = 15 frames at
    # 25 fps = 0.6 s), a collision 40-50 never alarmed, a negative with one alarm, a quiet one.
    hit = score_video([(10, 20)], [(5, 12)], 30, 25.0, tolerance=10)
    miss = score_video([(40, 50)], [], 60, 25.0, tolerance=10)
    noisy = score_video([], [(3, 4)], 30, 25.0, tolerance=10)
    quiet = score_video([], [], 30, 25.0, tolerance=10)
    scores = [hit, miss, noisy, quiet]
    assert Objective("hits").value(scores) == pytest.approx(1 / 2 - 1 / 2)
    assert Objective("hits", weight=0.5).value(scores) == pytest.approx(1 / 2 - 1 / 4)
    assert Objective("hits", min_warning=WarningTime(frames=15)).hits(scores) == 1
    assert Objective("hits", min_warning=WarningTime(frames=16)).hits(scores) == 0
    assert Objective("hits", min_warning=WarningTime(seconds=0.6)).hits(scores) == 1
    assert Objective("hits", min_warning=WarningTime(seconds=0.61)).hits(scores) == 0
    # hit: coverage 3/11 >= 20 %, 8 frames of 5-12 inside the widened region: found (1.0).
    assert Objective("success").value(scores) == pytest.approx((1.0 + 0.0) / 2 - 1 / 2)
    # Frames: TP 3 (10-12), FP 5 (5-9) + 2 (3-4), FN 8 + 11; F1 = 2TP / (2TP + FP + FN).
    assert Objective("f1").value(scores) == pytest.approx(2 * 3 / (2 * 3 + 7 + 19))
    assert parse_warning("3") == WarningTime(frames=3)
    assert parse_warning("0.1s") == WarningTime(seconds=0.1)
    for bad in ("-1", "x", "1.5"):
        with pytest.raises(ParamError):
            parse_warning(bad)
    with pytest.raises(ParamError):
        Objective("accuracy")


def test_trial_regions_are_those_of_afvnn_batch(clips_dir: Path) -> None:
    """The tuner's in-memory runs find the regions afvnn batch finds, and --jobs 2 agrees.

    The second setting counts its windows in seconds at the clips' 25 fps, so the
    model must be told the frame rate as the pipeline tells it.
    """
    sources = pair_sources([str(clips_dir)], [])
    clips = load_clips(plan_clips(sources, print), (128, 128), 1, print)
    every = list(range(len(clips)))
    for params in (Params(alarm_rule="spikes", tau=0.05, N_p=2),
                   Params(alarm_rule="spikes", tau=0.05, S_p=4, N_p=3, windows="seconds",
                          reference_fps=10.0)):
        with Evaluator(clips, "afvnn", 10, 1) as one, Evaluator(clips, "afvnn", 10, 2) as two:
            here, pooled = one.regions(params, every), two.regions(params, every)
        assert here == pooled
        assert any(here), "the setting must alarm somewhere for the comparison to mean anything"
        for clip, regions in zip(clips, here, strict=True):
            batch = evaluate_video(VideoTask(clip.name, clip.path, {"afvnn": params}))[0]
            assert (batch.error, batch.regions, batch.frames) == (None, regions,
                                                                  len(clip.frames))


def test_bags_are_clips_as_in_afvnn_batch(tmp_path: Path) -> None:
    """A ROS 2 bag in a folder is tuned on: its frames, header-stamp fps and batch's regions."""
    pytest.importorskip("mcap_ros2")
    folder = tmp_path / "bags"
    folder.mkdir()
    frames, regions = render("looming", size=(64, 64), frames=30, fps=25.0, seed=1)
    frames = list(frames)
    write_bag(folder / "loom.mcap", {"/camera/image_raw": "mono8"}, frames, fps=25.0)
    write_video(folder / "pan.avi", render("pan", size=(64, 64), frames=30, fps=25.0,
                                           seed=1)[0], 25.0, (64, 64))
    write_labels(folder / "labels.csv", {"loom.mcap": regions, "pan.avi": []})
    warnings: list[str] = []
    clips = load_clips(plan_clips(pair_sources([str(folder)], []), warnings.append),
                       (128, 128), 1, warnings.append, str(tmp_path / "cache"))
    assert not warnings and [c.name for c in clips] == ["loom.mcap", "pan.avi"]
    bag = clips[0]
    np.testing.assert_array_equal(bag.frames, [resize(f, (128, 128)) for f in frames])
    assert bag.fps == pytest.approx(25.0)
    params = Params(alarm_rule="spikes", tau=0.05, N_p=2)
    with Evaluator(clips, "afvnn", 10, 1) as one:
        [found] = one.regions(params, [0])
    batch = evaluate_video(VideoTask(bag.name, bag.path, {"afvnn": params}))[0]
    assert found and (batch.error, batch.regions) == (None, found)
    res = tune(folder, tmp_path / "best.yaml", "--cache", str(tmp_path / "cache"))
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "best.json").read_text())
    assert [(c["name"], c["frames"]) for c in doc["clips"]] == [("loom.mcap", 30),
                                                                 ("pan.avi", 30)]


# --- the procedure ----------------------------------------------------------------------------

class Spy(Tuner):
    """Records which clips every evaluation scored, and why."""

    calls: list[tuple[tuple[str, str], list[int]]]

    def evaluate(self, params, indices, purpose):  # type: ignore[no-untyped-def]
        self.calls.append((purpose, list(indices)))
        return super().evaluate(params, indices, purpose)


def _tuner(clips_dir: Path, tmp_path: Path, cls: type[Tuner] = Tuner, trials: int = 3,
           seed: int = 5, repeats: int = 1, db: str = "s.db") -> Tuner:
    clips = load_clips(plan_clips(pair_sources([str(clips_dir)], []), print), (128, 128), 1,
                       print)
    config = TuneConfig("afvnn", Params(), build_space("afvnn", Params, Params()),
                        Objective("hits"), trials=trials, folds=3, seed=seed, repeats=repeats)
    evaluator = Evaluator(clips, "afvnn", 10)
    return cls(config, clips, evaluator, f"sqlite:///{tmp_path / db}", "s")


def test_cross_validation_never_scores_a_clip_with_a_setting_tuned_on_it(
        clips_dir: Path, tmp_path: Path) -> None:
    tuner = _tuner(clips_dir, tmp_path, Spy)
    tuner.calls = []
    result = tuner.run()
    assert result.cross_validated and not result.interrupted
    seen: dict[str, set[int]] = {}
    for (what, label), indices in tuner.calls:
        if what == "train":
            seen.setdefault(label, set()).update(indices)
    held = result.held_out()
    assert sorted(held) == list(range(len(result.clips)))  # every clip held out once
    for fold in result.folds:
        assert seen[fold.label] == set(fold.train)  # the fold's study saw its training clips
        assert not seen[fold.label] & set(fold.held_out)  # and none of the held-out ones
        assert ((("held-out", fold.label), fold.held_out) in tuner.calls)
    assert seen["all clips"] == set(range(len(result.clips)))
    # The study records which clips it trained on, for a later inspection.
    with sqlite3.connect(tmp_path / "s.db") as db:
        rows = db.execute("SELECT s.study_name, a.value_json FROM study_user_attributes a "
                          "JOIN studies s USING (study_id) WHERE a.key = 'held_out'").fetchall()
    stored = {name: json.loads(v) for name, v in rows}
    for fold in result.folds:
        assert stored[fold.study_name] == [result.clips[i].name for i in fold.held_out]


@pytest.mark.slow
def test_repeats_cross_validate_on_other_splits(clips_dir: Path, tmp_path: Path) -> None:
    """Repeat r is the cross-validation of --seed + r - 1, held out as strictly as one; the
    score is the mean of the repeats' pooled scores."""
    tuner = _tuner(clips_dir, tmp_path, Spy, trials=2, repeats=2)
    tuner.calls = []
    result = tuner.run()
    assert result.repeats == 2 and len(result.folds) == 6 and result.cross_validated
    splits = []
    for r in (1, 2):
        folds = [f for f in result.folds if f.repeat == r]
        assert sorted(i for f in folds for i in f.held_out) == list(range(len(result.clips)))
        splits.append(sorted(tuple(f.held_out) for f in folds))
        for f in folds:
            trained = {i for (what, label), ix in tuner.calls if (what, label) == ("train", f.label)
                       for i in ix}
            assert trained == set(f.train) and not trained & set(f.held_out)
    assert splits[0] != splits[1]  # another split, not the same one again
    assert result.same_splits() == []
    scores = [result.repeat_score(r) for r in (1, 2)]
    assert result.cv_score == pytest.approx(sum(scores) / 2)  # type: ignore[arg-type]
    # Repeat 2 is what a run of one repeat with the next seed holds out.
    alone = _tuner(clips_dir, tmp_path, trials=2, seed=6, db="alone.db").run()
    second = [f for f in result.folds if f.repeat == 2]
    assert [f.held_out for f in second] == [f.held_out for f in alone.folds]
    assert [f.history for f in second] == [f.history for f in alone.folds]
    assert result.repeat_score(2) == alone.cv_score
    assert [f.study_name for f in second] == [f"s.rep2.fold{i}of3" for i in (1, 2, 3)]


@pytest.mark.slow
def test_tuning_is_deterministic_for_a_seed(clips_dir: Path, tmp_path: Path) -> None:
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    cache = tmp_path / "frames"
    for out, extra in ((a, ()), (b, ("--cache", str(cache)))):
        res = tune(clips_dir, out, *extra)
        assert res.exit_code == 0, res.output
    assert len(list(cache.glob("*.npz"))) == len(SCENES)  # b's frames came through the cache
    ja, jb = (json.loads(p.with_suffix(".json").read_text()) for p in (a, b))
    assert [s["history"] for s in ja["studies"]] == [s["history"] for s in jb["studies"]]
    assert [s["best"] for s in ja["studies"]] == [s["best"] for s in jb["studies"]]
    assert len(ja["studies"]) == 3 and all(len(s["history"]) == 4 for s in ja["studies"])
    body = [[ln for ln in p.read_text().splitlines() if not ln.startswith("#")] for p in (a, b)]
    assert body[0] == body[1]
    other = tmp_path / "c.yaml"
    assert tune(clips_dir, other, "--seed", "4").exit_code == 0
    jc = json.loads(other.with_suffix(".json").read_text())
    assert [s["history"] for s in jc["studies"]] != [s["history"] for s in ja["studies"]] or \
        [s["best"] for s in jc["studies"]] != [s["best"] for s in ja["studies"]]


def test_output_validates_and_records_its_provenance(clips_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "best.yaml"
    res = tune(clips_dir, out, "--report", str(tmp_path / "t.md"))
    assert res.exit_code == 0, res.output
    doc = json.loads(out.with_suffix(".json").read_text())
    assert load_params(out).to_dict() == doc["shipped"]
    text = out.read_text()
    for needle in ("# objective: hits", "# folds: 2 by clip", "# cross-validated score: ",
                   "# studies: best.all", f"sqlite:///{tmp_path / 'best.optuna.db'}"):
        assert needle in text
    assert invoke_params_validate(out).exit_code == 0
    report = (tmp_path / "t.md").read_text()
    assert "## Folds" in report and "| looming.avi | collision |" in report
    twice = tmp_path / "twice.yaml"
    res = tune(clips_dir, twice, "--trials", "2", "--repeats", "2", "--report",
               str(tmp_path / "twice.md"))
    assert res.exit_code == 0, res.output
    doc = json.loads(twice.with_suffix(".json").read_text())
    per_repeat = doc["scores"]["cross_validated_per_repeat"]
    assert len(per_repeat) == 2 and doc["repeats"] == 2
    assert doc["scores"]["cross_validated"] == pytest.approx(sum(per_repeat) / 2)
    assert "mean of 2 repeats" in twice.read_text()
    assert "held out, repeat 2" in (tmp_path / "twice.md").read_text()
    # Three clips of a kind fall into two folds as 2 + 1 in three ways, seen from the
    # fold of one: seeds 3 and 4 may split alike, and a user is told so.
    doc_folds = [sorted(map(tuple, (s["held_out"] for s in doc["studies"] if s["repeat"] == r)))
                 for r in (1, 2)]
    assert ("split the clips the same way" in res.stderr) == (doc_folds[0] == doc_folds[1])


def invoke_params_validate(path: Path, *extra: str) -> Result:
    return CliRunner().invoke(cli, ["params", "validate", *extra, str(path)], prog_name="afvnn")


def test_cmaes_sampler_runs_quietly(clips_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "cma.yaml"
    res = tune(clips_dir, out, "--sampler", "cmaes", "--trials", "3", "--keep-tuned")
    assert res.exit_code == 0, res.output
    assert res.stderr == ""  # no Optuna warning leaks
    assert "# search: cmaes sampler" in out.read_text()


def test_lgmd_is_tuned_in_its_own_table(clips_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "lgmd.yaml"
    res = tune(clips_dir, out, "--model", "lgmd", "--trials", "2", "--keep-tuned")
    assert res.exit_code == 0, res.output
    doc = json.loads(out.with_suffix(".json").read_text())
    assert load_params(out, cls=LgmdParams).to_dict() == doc["shipped"]
    assert {d["key"] for d in doc["space"]["dims"]} >= {"T_s", "n_sp", "W_I"}
    assert invoke_params_validate(out, "--model", "lgmd").exit_code == 0


@pytest.mark.slow
def test_resume_continues_the_studies(clips_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.yaml"
    assert tune(clips_dir, out, "--trials", "2").exit_code == 0
    first = json.loads(out.with_suffix(".json").read_text())
    again = tune(clips_dir, out, "--trials", "2")
    assert again.exit_code == 2 and "--resume" in again.stderr
    res = tune(clips_dir, out, "--trials", "5", "--resume")
    assert res.exit_code == 0, res.output
    later = json.loads(out.with_suffix(".json").read_text())
    for before, after in zip(first["studies"], later["studies"], strict=True):
        assert len(before["history"]) == 2 and len(after["history"]) == 5
        assert after["history"][:2] == before["history"]  # continued, not restarted
    with sqlite3.connect(tmp_path / "r.optuna.db") as db:
        assert db.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 15
    changed = tune(clips_dir, out, "--trials", "6", "--resume", "--objective", "f1")
    assert changed.exit_code == 2 and "other settings (different objective)" in changed.stderr


def test_ctrl_c_writes_the_best_setting_so_far(clips_dir: Path, tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []

    def interrupted(self, params, indices, purpose):  # type: ignore[no-untyped-def]
        calls.append(purpose)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return self.evaluator.scores(params, indices)

    monkeypatch.setattr(Tuner, "evaluate", interrupted)
    out = tmp_path / "i.yaml"
    # Only tau is searched, so every trial is a valid table and runs the clips: a setting
    # that breaks a cross-field rule would finish without evaluating and add a trial.
    space = tmp_path / "tau-only.yaml"
    space.write_text("search: [tau]\n")
    res = tune(clips_dir, out, "--space", str(space))
    assert res.exit_code == 130
    assert "interrupted" in res.stderr and out.exists()
    assert "# written: INTERRUPTED" in out.read_text()
    load_params(out)
    with sqlite3.connect(tmp_path / "i.optuna.db") as db:  # the two finished trials are kept
        assert db.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 2


@pytest.mark.parametrize("args, needle", [
    (["/nonexistent/clips"], "folder not found"),
    (["CLIPS", "--space", "SPACE"], "unknown afvnn parameter 'bogus'"),
    (["CLIPS", "--space", "NOTYAML"], "not valid YAML"),
    (["CLIPS", "--objective", "accuracy"], "accuracy"),
    (["CLIPS", "--labels", "/nonexistent/labels.csv"], "labels file not found"),
    (["EMPTY"], "labels file not found"),
    (["CLIPS", "--min-warning", "soon"], "--min-warning"),
    (["CLIPS", "--folds", "7"], "--folds 7"),
    (["CLIPS", "--folds", "1", "--repeats", "2"], "--repeats needs --folds 2"),
    (["CLIPS", "--params", "SPACE"], "unknown parameter 'bogus'"),
    (["CLIPS", "--json", "LABELS"], "--json would overwrite the input --labels"),
])
def test_bad_input_is_one_line_and_exit_2(clips_dir: Path, tmp_path: Path, args: list[str],
                                          needle: str) -> None:
    (tmp_path / "space.yaml").write_text("bogus: [1, 2]\n")
    (tmp_path / "bad.yaml").write_text("tau: [0.1\n")
    (tmp_path / "empty").mkdir()
    subst = {"CLIPS": str(clips_dir), "SPACE": str(tmp_path / "space.yaml"),
             "NOTYAML": str(tmp_path / "bad.yaml"), "EMPTY": str(tmp_path / "empty"),
             "LABELS": str(clips_dir / "labels.csv")}
    res = invoke(*(subst.get(a, a) for a in args), "--out", str(tmp_path / "o.yaml"), "-q")
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in res.output
    assert not (tmp_path / "o.yaml").exists()
