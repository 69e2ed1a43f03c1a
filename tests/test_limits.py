"""Numbers as Python reads them; bounded reads of parameter and labels files, bounded messages."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from click.testing import CliRunner

from afvnn_cli.cli.main import cli
from afvnn_cli.errors import LabelsError, ParamError
from afvnn_cli.labels import read_labels
from afvnn_cli.models import PRIMARY, resolve_tables
from afvnn_cli.params import load_params, parse_assignment


def _yaml(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "p.yaml"
    f.write_text(text)
    return f


def test_numbers_without_a_dot_are_numbers(tmp_path: Path) -> None:
    p = load_params(_yaml(tmp_path, "eps: 1e-6\nB_l: 1e308\ntau: 25E-2\nA_l: 5\n"
                                    "w_uv: [[1e-1, 1e-1, 1e-1], [1e-1, 2e-1, 1e-1], "
                                    "[1e-1, 1e-1, 1e-1]]\nl: 4e0\n"))
    assert (p.eps, p.B_l, p.tau, p.A_l, p.l) == (1e-6, 1e308, 0.25, 5.0, 4)
    assert p.w_uv[1] == [0.1, 0.2, 0.1]
    assert resolve_tables([PRIMARY], assignments=("tau=1e-9", "dt=2E0"))[PRIMARY].tau == 1e-9


@pytest.mark.parametrize("value", ["nan", ".nan", "inf", "-Infinity", ".inf", "1e309"])
def test_nan_and_infinity_are_still_refused(tmp_path: Path, value: str) -> None:
    with pytest.raises(ParamError, match="parameter 'B_l': must be finite"):
        load_params(_yaml(tmp_path, f"B_l: {value}\n"))
    with pytest.raises(ParamError, match="parameter 'B_l': must be finite"):
        resolve_tables([PRIMARY], assignments=(f"B_l={value}",))


def test_a_word_is_still_not_a_number(tmp_path: Path) -> None:
    with pytest.raises(ParamError, match="expected a number, got 'big'"):
        load_params(_yaml(tmp_path, "tau: big\n"))


def _feed_forever(fifo: Path, stop: threading.Event) -> None:
    with fifo.open("wb") as f:
        try:
            while not stop.is_set():
                f.write(b"a" * 65536)
        except BrokenPipeError:
            pass


def test_an_endless_parameter_source_is_refused_after_1_mib(tmp_path: Path) -> None:
    fifo = tmp_path / "zero.yaml"
    os.mkfifo(fifo)
    stop = threading.Event()
    writer = threading.Thread(target=_feed_forever, args=(fifo, stop), daemon=True)
    writer.start()
    try:
        with pytest.raises(ParamError, match=r"larger than 1 MiB; not a parameter file"):
            load_params(fifo)
    finally:
        stop.set()
        writer.join(5)


def test_large_files_are_refused(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * (1 << 20) + "\ntau: 0.3\n")
    with pytest.raises(ParamError, match="larger than 1 MiB"):
        load_params(big)
    labels = tmp_path / "labels.csv"
    labels.write_text("video,start_frame,end_frame,notes\n" + f"a.mp4,1,2,{'x' * 100}\n" * 11000)
    with pytest.raises(LabelsError, match="larger than 1 MiB; not a labels file"):
        read_labels(labels)


# Nine levels of nine: the first row defines the anchors, 9**9 values a row once expanded.
_LEVELS = ["&a [" + ", ".join(["1"] * 9) + "]"] + [
    f"&{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]" for i in range(8)]
BOMB = f"w_uv: [[{', '.join(_LEVELS)}], *i, *i]\n"


def test_an_alias_bomb_is_refused_quickly_with_a_short_message(tmp_path: Path) -> None:
    bomb = _yaml(tmp_path, BOMB)
    # In a child with 1 GiB of address space: formatting the expanded value needs far more.
    code = ("import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30)); "
            "from afvnn_cli.cli.main import cli; cli(['params', 'validate', sys.argv[1]])")
    res = subprocess.run([sys.executable, "-c", code, str(bomb)], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 2, res.stderr[-500:]
    assert res.stderr.startswith(f"afvnn: error: {bomb}: ") and len(res.stderr) < 300


def test_messages_never_hold_a_whole_value(tmp_path: Path) -> None:
    with pytest.raises(ParamError) as err:
        load_params(_yaml(tmp_path, f"border: {'w' * 100000}\n"))
    assert len(str(err.value)) < 300
    with pytest.raises(ParamError) as err:
        parse_assignment("x" * 100000)
    assert len(str(err.value)) < 300


def test_deep_nesting_is_one_error_line(tmp_path: Path) -> None:
    deep = _yaml(tmp_path, "w_uv: " + "[" * 100000 + "\n")
    res = CliRunner().invoke(cli, ["params", "validate", str(deep)], prog_name="afvnn")
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert res.output.startswith("afvnn: error: ") and len(res.output) < 300
