"""Outputs never replace a FIFO, a device or a symlink; temporary names are short and cleaned."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from helpers import ground_approach_frames, write_video

from afvnn_cli import atomic
from afvnn_cli.cli.main import cli


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("clip") / "clip.avi"
    return write_video(path, ground_approach_frames(n=12, size=64, contact=10))


def _detect(*args: str) -> None:
    res = CliRunner().invoke(cli, ["detect", *args, "--quiet"], prog_name="afvnn")
    assert res.exit_code == 0, res.output


def test_fifo_is_written_directly_and_stays_a_fifo(clip: Path, tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    try:
        _detect(str(clip), "--csv", str(fifo))
        out, _ = reader.communicate(timeout=10)
    finally:
        reader.kill()
    assert stat.S_ISFIFO(fifo.lstat().st_mode)
    lines = out.decode().splitlines()
    assert lines[0].startswith("frame,time_s,membrane_potential") and len(lines) == 13
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe.csv"]  # no temporary left


def test_symlink_target_is_written_atomically_and_the_link_stays(clip: Path,
                                                                 tmp_path: Path) -> None:
    real = tmp_path / "data" / "real.csv"
    real.parent.mkdir()
    real.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    _detect(str(clip), "--csv", str(link))
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text().startswith("frame,time_s,")
    assert sorted(p.name for p in real.parent.iterdir()) == ["real.csv"]


def test_an_aborted_write_through_a_symlink_keeps_the_target(tmp_path: Path) -> None:
    real = tmp_path / "real.txt"
    real.write_text("keep")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    with pytest.raises(RuntimeError), atomic.atomic_write(link) as f:
        f.write("new")
        raise RuntimeError
    assert real.read_text() == "keep" and link.is_symlink()


def test_a_244_character_file_name_can_be_written(clip: Path, tmp_path: Path) -> None:
    name = "a" * 240 + ".csv"
    _detect(str(clip), "--csv", str(tmp_path / name))
    assert (tmp_path / name).read_text().startswith("frame,")


def test_temporary_files_of_a_killed_run_are_removed_by_the_next(clip: Path,
                                                                 tmp_path: Path) -> None:
    code = ("import os, sys; from afvnn_cli.atomic import AtomicFile; "
            "f = AtomicFile(sys.argv[1]); f.file.write('half'); f.file.flush(); "
            "print(f.tmp, flush=True); os.kill(os.getpid(), 9)")
    killed = subprocess.run([sys.executable, "-c", code, str(tmp_path / "x.csv")],
                            capture_output=True, text=True, timeout=60)
    left = Path(killed.stdout.strip())
    assert killed.returncode == -9 and left.exists() and len(left.name) < 40
    _detect(str(clip), "--csv", str(tmp_path / "y.csv"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["y.csv"]
    live = atomic.AtomicFile(tmp_path / "mine.csv")  # a running process's temporary file stays
    assert atomic.remove_stale(tmp_path) == [] and live.tmp is not None and live.tmp.exists()
    live.abort()


def test_a_file_that_cannot_open_leaves_no_temporary_file(tmp_path: Path) -> None:
    # The temporary file exists before it is opened as a stream: a failure there (here an
    # unknown encoding) must take it away, since no caller holds it yet.
    with pytest.raises(LookupError):
        atomic.AtomicFile(tmp_path / "out.csv", "w", encoding="no-such-codec")
    assert not list(tmp_path.iterdir())
