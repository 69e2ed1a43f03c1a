"""Which outputs, where, for which models: the one place that names files and builds sinks.

``afvnn detect`` and ``afvnn batch`` both describe their outputs as an
:class:`Outputs`: a path per kind (:data:`SUFFIX`) as it would be for one
model, the models run over the decode, and what the writers need to know
(true regions, the plot title's note, whether the MCAP logs frames).
:meth:`Outputs.files` names every model's files and :meth:`Outputs.sinks`
builds the writers that fill them. A new kind of output is one entry in
:data:`SUFFIX` and one branch in :meth:`Outputs.sinks`.

Naming rule: with one model a file is the path itself; with several the CSV and
the MCAP are per model (``run.csv`` -> ``run.afvnn.csv``, ``run.lgmd.csv``) and
the plot is one PNG with a panel per model.

:func:`output_dir` is the one rule of ``--out`` (and of ``synth``'s OUTDIR), and
:func:`check_clashes` the one check that no output replaces an input or another output.
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from afvnn_cli.atomic import check_writable
from afvnn_cli.errors import OutputError
from afvnn_cli.writers.base import Sink
from afvnn_cli.writers.csv_writer import CSVWriter
from afvnn_cli.writers.mcap_writer import MCAPWriter
from afvnn_cli.writers.plot import MultiPlotWriter, PlotWriter, Region, TitleNote
from afvnn_cli.writers.video_writer import AnnotatedVideo

#: Every kind of output, in the order its writers are built, and its file suffix.
SUFFIX = {"csv": ".csv", "mcap": ".mcap", "plot": ".png", "video": ".webm"}
#: Kinds with one file shared by every model of the run (a panel, a band each).
SHARED = frozenset({"plot", "video"})


def per_model_path(path: str | Path, model: str, n_models: int) -> Path:
    """Output path for ``model``: ``path`` itself for one model, else ``stem.model.suffix``.

    >>> per_model_path("out/run.csv", "lgmd", 2).as_posix()
    'out/run.lgmd.csv'
    >>> per_model_path("out/run.csv", "lgmd", 1).as_posix()
    'out/run.csv'
    """
    p = Path(path)
    if n_models == 1:
        return p
    return p.with_name(f"{p.stem}.{model}{p.suffix}")


def file_stem(name: str) -> str:
    """An output file stem from a video's name (``camera 0`` -> ``camera_0``).

    >>> file_stem("clips/a b.mp4")
    'a_b'
    """
    return re.sub(r"[^\w.-]+", "_", Path(name).stem) or "afvnn"


def output_stems(names: Sequence[str], out: Path) -> dict[str, str]:
    """Where each video of a batch writes: ``out/<path under the folder without extension>``.

    Videos that would share a stem (``clip.mp4`` and ``clip.avi``) keep their
    extension in it instead (``clip.mp4.csv``), so no output overwrites another.
    """
    stems = {name: Path(name).with_suffix("").as_posix() for name in names}
    taken: dict[str, int] = {}
    for stem in stems.values():
        taken[stem] = taken.get(stem, 0) + 1
    return {name: str(out / (stem if taken[stem] == 1 else name)) for name, stem in stems.items()}


@contextlib.contextmanager
def output_dir(path: str | Path | None, what: str = "--out") -> Iterator[Path | None]:
    """The one rule of an output directory: an existing one, or a new one in an existing parent.

    It must be writable. A directory created here is removed again if the
    command fails while it is still empty (say, the video cannot be opened).
    ``what`` names the option in the messages.

    Raises
    ------
    OutputError
        ``path`` is a file, its parent is missing, or it cannot be created or written.
    """
    if path is None:
        yield None
        return
    d = Path(path)
    if d.exists() and not d.is_dir():
        raise OutputError(f"{what} is not a directory: {d}")
    created = not d.exists()
    if created:
        if not d.parent.exists():
            raise OutputError(f"{what}: parent directory does not exist: {d.parent}")
        try:
            d.mkdir()
        except OSError as exc:
            why = exc.strerror or exc
            raise OutputError(f"cannot create output directory {d}: {why}") from None
    try:
        check_writable(d / "probe")
        yield d
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                d.rmdir()  # succeeds only while empty
        raise


def named_paths(stem: str, out: Path | None, given: Mapping[str, str | None]) -> dict[str, Path]:
    """The path of each kind: as ``given``, else ``<out>/<stem><suffix>`` when ``out`` is set.

    ``given`` maps a kind to its option's value (None: not given).

    Raises
    ------
    OutputError
        Two kinds would write the same file.
    """
    chosen = {kind: Path(p) for kind, p in given.items() if p}
    if out is not None:
        for kind in given:
            chosen.setdefault(kind, out / f"{stem}{SUFFIX[kind]}")
    seen: dict[Path, str] = {}
    for kind, p in chosen.items():
        if p.resolve() in seen:
            raise OutputError(f"the {seen[p.resolve()]} and {kind} outputs are the same file: {p}")
        seen[p.resolve()] = kind
    return chosen


#: Option label (``--csv``, ``SOURCE``) -> the files it names.
Named = Mapping[str, Iterable[str | os.PathLike[str]]]


def _identity(path: str | os.PathLike[str]) -> tuple[Any, ...] | None:
    """What makes two paths one file: device and inode when it exists, else the real path.

    None for a character device (``/dev/null``): writing it destroys nothing, so
    two outputs may share it.
    """
    real = os.path.realpath(path)  # symlinks and ".." resolved
    try:
        st = os.stat(real)
    except OSError:
        return ("path", real)
    if stat.S_ISCHR(st.st_mode):
        return None
    return ("inode", st.st_dev, st.st_ino)  # a hard link is the same file too


def check_clashes(outputs: Named, inputs: Named) -> None:
    """Refuse, before anything runs, an output that is an input or another output.

    Both map an option's label (``--csv``, ``--out``, ``SOURCE``, ``--labels``) to
    the files it names; paths are compared once resolved (symlinks, ``..``, hard
    links). A file a command reads and rewrites by design (``batch --resume`` and
    its ``--json``) is left out of ``inputs`` by the caller.

    Raises
    ------
    OutputError
        Exit 2, naming both options and the path.
    """
    seen: dict[tuple[Any, ...], tuple[str, bool]] = {}
    for label, paths in inputs.items():
        for p in paths:
            key = _identity(p)
            if key is not None:
                seen.setdefault(key, (label, True))
    for label, paths in outputs.items():
        for p in paths:
            key = _identity(p)
            if key is None:
                continue
            if key in seen:
                other, is_input = seen[key]
                if is_input:
                    raise OutputError(f"{label} would overwrite the input {other}: {p}")
                raise OutputError(f"{other} and {label} name the same output file: {p}")
            seen[key] = (label, False)


@dataclass(frozen=True)
class Outputs:
    """A run's outputs: a path per kind (as for one model), for the models of one decode.

    ``paths`` keeps its order in :meth:`written`. ``truth`` (true regions) and
    ``note`` (the title's figures) go to the plot, ``mcap_frames`` to the MCAP.
    """

    paths: Mapping[str, Path]
    models: tuple[str, ...]
    truth: list[Region] | None = None
    note: TitleNote | None = None
    mcap_frames: bool = False
    #: Per model, what draws its layers into its MCAP (``--mcap-layers``); absent: none.
    mcap_layers: Mapping[str, Any] | None = None

    @classmethod
    def at_stem(cls, stem: str | None, kinds: Sequence[str], models: Sequence[str],
                truth: list[Region] | None = None) -> Outputs:
        """``stem + suffix`` for each kind (none when ``stem`` is None), as in a batch."""
        paths = {} if stem is None else {k: Path(stem + SUFFIX[k]) for k in kinds}
        return cls(paths, tuple(models), truth)

    def _shared(self, kind: str) -> bool:
        return kind in SHARED and (len(self.models) > 1 or kind == "video")

    def files(self) -> dict[str, dict[str, str]]:
        """Per model, its files by kind (a shared plot is listed under every model)."""
        n = len(self.models)
        return {m: {kind: str(p if kind in SHARED else per_model_path(p, m, n))
                    for kind, p in self.paths.items()}
                for m in self.models}

    def by_option(self, given: Iterable[str] = ()) -> dict[str, list[Path]]:
        """Every file of :meth:`written` under the option naming it, for :func:`check_clashes`.

        Kinds in ``given`` were named by their own option (``--csv``); the others
        come from ``--out``.
        """
        files = self.files()
        named: dict[str, list[Path]] = {}
        for kind in self.paths:
            label = f"--{kind}" if kind in given else "--out"
            paths = {Path(files[m][kind]) for m in self.models}
            named.setdefault(label, []).extend(sorted(paths))
        return named

    def written(self) -> list[Path]:
        """Every file, once: the shared ones first, then each model's."""
        shared = [p for kind, p in self.paths.items() if self._shared(kind)]
        files = self.files()
        return shared + [Path(p) for m in self.models for kind, p in files[m].items()
                         if not self._shared(kind)]

    def sinks(self) -> list[list[Sink]]:
        """One sink list per model, in :data:`SUFFIX` order; every path is checked now.

        Raises
        ------
        OutputError
            An output cannot be written (checked before a single frame is decoded).
        """
        shared: dict[str, Any] = {}
        if "video" in self.paths:  # one video whatever the number of models
            shared["video"] = AnnotatedVideo(self.paths["video"], self.models, self.truth)
        if self._shared("plot") and "plot" in self.paths:
            shared["plot"] = MultiPlotWriter(self.paths["plot"], self.models, self.truth,
                                             self.note)
        files = self.files()
        out: list[list[Sink]] = []
        for m in self.models:
            mine: list[Sink] = [shared[k].sink(m) for k in SUFFIX if k in shared]
            for kind in SUFFIX:
                if kind in shared or kind not in files[m]:
                    continue
                path = files[m][kind]
                if kind == "csv":
                    mine.append(CSVWriter(path))
                elif kind == "mcap":
                    mine.append(MCAPWriter(path, frames=self.mcap_frames,
                                           layers=(self.mcap_layers or {}).get(m)))
                else:
                    mine.append(PlotWriter(path, self.truth, self.note))
            out.append(mine)
        return out
