"""Fitting a parameter table to labelled clips with Optuna, cross-validated by clip.

The procedure (``docs/evaluation.md``, *afvnn tune*):

1. **The shipped fit.** One study searches the space on *all* clips for
   ``trials`` trials; its best trial is the tuned setting.
2. **Its cross-validation.** The clips are split into ``folds`` folds,
   stratified into collisions and non-collisions. For each fold, a study with the
   same budget searches on the *other* folds' clips only, and its best setting is
   scored on the fold it never saw. The cross-validated (CV) score is the
   objective over those held-out scores pooled: every clip scored once, by a
   setting not tuned on it. It estimates how the tuning procedure does on unseen
   footage, which the shipped fit's own training score overstates. With
   ``repeats`` R > 1 the cross-validation runs R times on other splits (repeat r
   has the folds and fold seeds of ``seed + r - 1``) and the CV score is the mean
   of the R pooled scores: one split's figure moves with where its clips fell.
3. **The choice, by CV score.** The start setting was tuned on none of the clips,
   so its score on them is already a held-out score. The tuned setting is shipped
   only if the CV score beats it; otherwise tuning overfits and the start is
   kept (``keep_tuned`` overrides).

Each study starts with the start setting as its first trial, is seeded, and
lives in an Optuna storage (SQLite by default) so that ``resume`` continues it.
"""

from __future__ import annotations

import json
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from afvnn_cli.errors import ParamError
from afvnn_cli.evaluation.metrics import VideoScore
from afvnn_cli.evaluation.objectives import Objective
from afvnn_cli.params import ParamTable
from afvnn_cli.tuning.clips import Clip
from afvnn_cli.tuning.evaluator import Evaluator
from afvnn_cli.tuning.folds import DEFAULT_GROUP, group_keys, stratified_folds
from afvnn_cli.tuning.space import Dimension, SearchSpace
from afvnn_cli.version import __version__

SAMPLERS = ("tpe", "cmaes")
OPTUNA_EXTRA = "pip install 'afvnn[tune]'"

#: ``progress(label, trials done, trials in all, best value so far)`` after every trial.
Progress = Callable[[str, int, int, "float | None"], None]


class TuneError(ParamError):
    """The tuning cannot start: no optuna, a study that exists, a resume that does not fit."""


def import_optuna() -> Any:
    """Optuna, quiet; a clear error when the optional package is not installed."""
    try:
        import optuna
    except ImportError:
        raise TuneError(f"afvnn tune needs the optional package 'optuna': {OPTUNA_EXTRA}") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


@dataclass(frozen=True)
class TuneConfig:
    """Everything that decides a tuning run's result (``jobs`` and ``storage`` do not)."""

    model: str
    start: ParamTable
    space: SearchSpace
    objective: Objective
    trials: int = 100
    folds: int = 3
    sampler: str = "tpe"
    seed: int = 0
    tolerance: int = 10
    keep_tuned: bool = False
    #: Clips whose names are equal once this is removed share a fold (:mod:`.folds`).
    group: str = DEFAULT_GROUP
    #: Cross-validations on different splits (repeat r: the folds of ``seed + r - 1``).
    repeats: int = 1

    def fingerprint(self, clips: Sequence[Clip]) -> str:
        """What a resumed study must share with the one it continues.

        Not ``repeats``: a repeat's folds follow from the seed and the clips, so a resume
        with more repeats continues the studies there are and adds the others.
        """
        return json.dumps({
            "model": self.model, "start": self.start.to_dict(), "space": self.space.to_json(),
            "objective": [self.objective.name, self.objective.weight,
                          str(self.objective.min_warning)],
            "folds": self.folds, "sampler": self.sampler, "seed": self.seed,
            "tolerance": self.tolerance, "group": self.group,
            "clips": [[c.name, len(c.frames), list(map(list, c.truth))] for c in clips],
        }, sort_keys=True, default=str)


@dataclass
class StudyRun:
    """One study: which clips it trained on, and its best setting."""

    label: str
    study_name: str
    train: list[int]
    held_out: list[int]
    best: ParamTable | None = None
    best_value: float | None = None
    best_trial: int | None = None
    trials: int = 0
    history: list[float | None] = field(default_factory=list)
    #: The sampler's seed: ``--seed`` for the shipped fit, ``--seed + k`` for fold k.
    seed: int = 0
    #: The held-out clips scored by :attr:`best` (empty for the shipped fit).
    held_out_scores: list[VideoScore] = field(default_factory=list)
    #: Which cross-validation the fold belongs to, from 1 (0 for the shipped fit).
    repeat: int = 0


@dataclass
class TuneResult:
    """What a tuning run found; :mod:`afvnn_cli.tuning.report` renders it."""

    config: TuneConfig
    clips: list[Clip]
    storage: str
    final: StudyRun
    folds: list[StudyRun]
    start_scores: list[VideoScore] = field(default_factory=list)
    final_scores: list[VideoScore] = field(default_factory=list)
    interrupted: bool = False
    seconds: float = 0.0
    trial_seconds: list[float] = field(default_factory=list)

    @property
    def cross_validated(self) -> bool:
        return bool(self.folds) and all(f.held_out_scores for f in self.folds)

    @property
    def repeats(self) -> int:
        return max((f.repeat for f in self.folds), default=0)

    def repeat_folds(self, repeat: int) -> list[StudyRun]:
        """The fold studies of cross-validation ``repeat`` (from 1)."""
        return [f for f in self.folds if f.repeat == repeat]

    def held_out(self, repeat: int = 1) -> dict[int, VideoScore]:
        """Each clip's score by the fold setting of cross-validation ``repeat`` that never
        saw it."""
        return {i: s for f in self.repeat_folds(repeat)
                for i, s in zip(f.held_out, f.held_out_scores, strict=False)}

    def same_splits(self) -> list[tuple[int, int]]:
        """Pairs of repeats whose folds hold the same clips (too few clips per stratum for
        another split): their mean counts that split twice."""
        splits = [sorted(tuple(f.held_out) for f in self.repeat_folds(r))
                  for r in range(1, self.repeats + 1)]
        return [(a + 1, b + 1) for a in range(len(splits)) for b in range(a + 1, len(splits))
                if splits[a] == splits[b]]

    def repeat_score(self, repeat: int) -> float | None:
        """The objective over the held-out scores of one cross-validation, pooled."""
        if not self.cross_validated:
            return None
        held = self.held_out(repeat)
        return self.config.objective.value([held[i] for i in sorted(held)])

    @property
    def cv_score(self) -> float | None:
        """The objective over all held-out scores pooled, averaged over the repeats (None
        if not cross-validated)."""
        if not self.cross_validated:
            return None
        scores = [self.repeat_score(r) for r in range(1, self.repeats + 1)]
        return sum(scores) / len(scores)  # type: ignore[arg-type]

    def fold_score(self, fold: StudyRun) -> float | None:
        return self.config.objective.value(fold.held_out_scores) if fold.held_out_scores else None

    @property
    def start_score(self) -> float | None:
        return self.config.objective.value(self.start_scores) if self.start_scores else None

    @property
    def train_score(self) -> float | None:
        return self.final.best_value

    @property
    def chosen(self) -> str:
        """``"tuned"`` or ``"start"``: the setting written, by cross-validated score."""
        cv, start = self.cv_score, self.start_score
        if self.config.keep_tuned or cv is None or start is None or cv > start:
            return "tuned"
        return "start"

    @property
    def shipped(self) -> ParamTable | None:
        if self.chosen == "start":
            return self.config.start
        return self.final.best

    @property
    def seconds_per_trial(self) -> float | None:
        t = self.trial_seconds
        return sum(t) / len(t) if t else None


def _sampler(optuna: Any, config: TuneConfig, seed: int) -> Any:
    if config.sampler == "cmaes":
        return optuna.samplers.CmaEsSampler(
            seed=seed, with_margin=True, warn_independent_sampling=False,
            independent_sampler=optuna.samplers.TPESampler(seed=seed))
    return optuna.samplers.TPESampler(seed=seed)


def _in_range(dim: Dimension, value: Any) -> bool:
    if dim.kind == "choice":
        return value in dim.choices
    return dim.low <= value <= dim.high  # type: ignore[operator]


def _start_values(config: TuneConfig) -> dict[str, Any]:
    """The start's value of every searched key that lies in its range."""
    values = config.start.to_dict()
    return {d.key: values[d.key] for d in config.space.dims if _in_range(d, values[d.key])}


def _distributions(optuna: Any, dims: Sequence[Dimension]) -> dict[str, Any]:
    d = optuna.distributions
    out: dict[str, Any] = {}
    for dim in dims:
        if dim.kind == "choice":
            out[dim.key] = d.CategoricalDistribution(dim.choices)
        elif dim.kind == "int":
            out[dim.key] = d.IntDistribution(int(dim.low), int(dim.high), log=dim.log)  # type: ignore[arg-type]
        else:
            out[dim.key] = d.FloatDistribution(dim.low, dim.high, log=dim.log)
    return out


Purpose = tuple[str, str]  # (what, study label): ("train", "fold 1"), ("held-out", "fold 1")


class Tuner:
    """Runs the studies of :class:`TuneConfig` over ``clips`` with ``evaluator``.

    ``storage`` is an Optuna storage URL; ``name`` prefixes the study names
    (``NAME.all``, ``NAME.fold1of3``, ...). Without ``resume`` a study that already
    exists is an error; with it, each study continues up to ``trials`` trials.
    """

    def __init__(self, config: TuneConfig, clips: Sequence[Clip], evaluator: Evaluator,
                 storage: str, name: str, resume: bool = False):
        if not any(c.positive for c in clips):
            raise TuneError("the labels hold no collision: nothing to tune a detector for")
        self.optuna = import_optuna()
        self.config = config
        self.clips = list(clips)
        self.evaluator = evaluator
        self.storage = storage
        self.name = name
        self.resume = resume
        self.fingerprint = config.fingerprint(self.clips)
        self.distributions = _distributions(self.optuna, config.space.dims)
        self.backend = open_storage(self.optuna, storage)

    # --- evaluation -------------------------------------------------------------------------

    def evaluate(self, params: ParamTable, indices: Sequence[int],
                 purpose: Purpose) -> list[VideoScore]:
        """Score ``params`` on the clips ``indices``; ``purpose`` says why (for tests)."""
        return self.evaluator.scores(params, indices)

    # --- the procedure ----------------------------------------------------------------------

    def plan(self) -> tuple[StudyRun, list[StudyRun]]:
        """The shipped fit's study and one study per fold, none run yet."""
        every = list(range(len(self.clips)))
        final = StudyRun("all clips", f"{self.name}.all", every, [], seed=self.config.seed)
        k = self.config.folds
        if k < 2:
            return final, []
        names = [c.name for c in self.clips]
        strata = [(c.source, c.positive) for c in self.clips]
        groups = group_keys(names, self.config.group)
        runs = []
        repeats = self.config.repeats
        for r in range(1, repeats + 1):
            # Repeat r is the cross-validation a run with --seed + r - 1 makes: its folds
            # and its samplers' seeds; repeat 1's studies keep their names of one repeat.
            seed = self.config.seed + r - 1
            label = f"repeat {r}, fold" if repeats > 1 else "fold"
            prefix = f"{self.name}.rep{r}" if r > 1 else self.name
            for i, held in enumerate(stratified_folds(names, strata, k, seed, groups)):
                runs.append(StudyRun(f"{label} {i + 1}", f"{prefix}.fold{i + 1}of{k}",
                                     [j for j in every if j not in held], list(held),
                                     seed=seed + i + 1, repeat=r))
        return final, runs

    def run(self, progress: Progress | None = None) -> TuneResult:
        """Run every study, then score; a Ctrl-C keeps what was found (``interrupted``)."""
        started = time.perf_counter()
        final, folds = self.plan()
        result = TuneResult(self.config, self.clips, self.storage, final, folds)
        studies = [self._open(run) for run in (final, *folds)]
        total = self.config.trials * len(studies)
        done = sum(min(run.trials, self.config.trials) for run in (final, *folds))
        try:
            for run, study in zip((final, *folds), studies, strict=True):
                done = self._optimize(study, run, result, done, total, progress)
            for run in folds:
                assert run.best is not None
                run.held_out_scores = self.evaluate(run.best, run.held_out,
                                                    ("held-out", run.label))
            result.start_scores = self.evaluate(self.config.start, final.train,
                                                ("start", final.label))
            assert final.best is not None
            result.final_scores = self.evaluate(final.best, final.train, ("final", final.label))
        except KeyboardInterrupt:
            result.interrupted = True
        result.seconds = time.perf_counter() - started
        return result

    def _open(self, run: StudyRun) -> tuple[Any, Any]:
        """The study of ``run``: a working copy in memory, and its record in the storage.

        The sampler works on the in-memory copy; every finished trial is then added
        to the stored study. Optuna's SQLite storage costs ~0.2 s per trial of 20-odd
        parameters when the sampler reads it directly, as much as a trial itself.
        """
        optuna = self.optuna
        exists = run.study_name in optuna.study.get_all_study_names(self.backend)
        if exists and not self.resume:
            raise TuneError(f"study '{run.study_name}' already exists in {self.storage}; pass "
                            "--resume to continue it, or another --study or --storage")
        record = optuna.create_study(storage=self.backend, study_name=run.study_name,
                                     direction="maximize", load_if_exists=True)
        if exists:
            theirs = record.user_attrs.get("afvnn")
            if theirs != self.fingerprint:
                why = _differences(theirs, self.fingerprint)
                raise TuneError(f"--resume: study '{run.study_name}' in {self.storage} was "
                                f"started with other settings ({why})")
        else:
            record.set_user_attr("afvnn", self.fingerprint)
            record.set_user_attr("version", __version__)
            record.set_user_attr("train", [self.clips[i].name for i in run.train])
            record.set_user_attr("held_out", [self.clips[i].name for i in run.held_out])
        study = optuna.create_study(direction="maximize",
                                    sampler=_sampler(optuna, self.config, run.seed))
        finished = [t for t in record.get_trials(deepcopy=False) if t.state.is_finished()]
        study.add_trials(finished)
        start = _start_values(self.config)
        if not finished and start:
            study.enqueue_trial(start)
        self._collect(study, run)
        return study, record

    def _collect(self, study: Any, run: StudyRun) -> None:
        """Fill ``run`` from the study's finished trials."""
        complete = self.optuna.trial.TrialState.COMPLETE
        trials = [t for t in study.get_trials(deepcopy=False) if t.state == complete]
        run.trials = len(trials)
        run.history = [t.value for t in trials]
        valid = [t for t in trials if "invalid" not in t.user_attrs]
        if valid:
            best = max(valid, key=lambda t: (t.value, -t.number))
            run.best_value, run.best_trial = best.value, best.number
            run.best = self.config.space.table(self.config.start, best.params)

    def _optimize(self, studies: tuple[Any, Any], run: StudyRun, result: TuneResult,
                  done: int, total: int, progress: Progress | None) -> int:
        study, record = studies
        cache: dict[str, float] = {}
        for _ in range(max(0, self.config.trials - run.trials)):
            trial = study.ask(self.distributions)
            t0 = time.perf_counter()
            try:
                value = self._trial_value(trial, run, cache)
            except BaseException:
                study.tell(trial, state=self.optuna.trial.TrialState.FAIL)
                raise
            result.trial_seconds.append(time.perf_counter() - t0)
            frozen = study.tell(trial, value)
            record.add_trial(frozen)
            self._collect(study, run)
            done += 1
            if progress is not None:
                progress(run.label, done, total, run.best_value)
        if progress is not None:
            progress(run.label, done, total, run.best_value)
        return done

    def _trial_value(self, trial: Any, run: StudyRun, cache: dict[str, float]) -> float:
        values = {k: trial.params[k] for k in self.distributions}
        try:
            table = self.config.space.table(self.config.start, values)
        except ParamError as exc:
            trial.set_user_attr("invalid", str(exc))
            return self.config.objective.worst
        key = json.dumps(table.to_dict(), sort_keys=True, default=str)
        if key not in cache:
            scores = self.evaluate(table, run.train, ("train", run.label))
            cache[key] = self.config.objective.value(scores)
        return cache[key]


def open_storage(optuna: Any, url: str) -> Any:
    """The Optuna storage at ``url`` (one connection for every study of the run).

    Raises
    ------
    TuneError
        The URL is not one Optuna opens (a bad scheme, an unreachable database).
    """
    try:
        storage = optuna.storages.get_storage(url)
    except Exception as exc:  # SQLAlchemy and drivers raise many kinds
        raise TuneError(f"cannot open study storage {url}: {type(exc).__name__}: "
                        f"{str(exc).splitlines()[0] if str(exc) else ''}") from None
    engine = getattr(getattr(storage, "_backend", storage), "engine", None)
    if url.startswith("sqlite:") and engine is not None:
        _sqlite_fast(engine)
    return storage


def _sqlite_fast(engine: Any) -> None:
    """Write-ahead log and fewer fsyncs: a crash of afvnn loses nothing, a power cut the last
    trials at most (a resumed study runs them again)."""
    import sqlalchemy

    def on_connect(connection: Any, record: Any) -> None:
        cursor = connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=NORMAL")
        cursor.close()

    sqlalchemy.event.listen(engine, "connect", on_connect)
    engine.dispose()  # connections opened so far did not run the pragmas


def _differences(theirs: str | None, ours: str) -> str:
    if theirs is None:
        return "not an afvnn tune study"
    a, b = json.loads(theirs), json.loads(ours)
    keys = [k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    return "different " + ", ".join(keys)
