"""The package as installed: shipped parameter tables by name, wheel contents, --version."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from click.testing import CliRunner

import afvnn_cli
from afvnn_cli.cli.main import cli
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import CONFIG_DIR, Params, load_params, packaged_configs

ROOT = Path(__file__).resolve().parents[1]


def test_shipped_tables_load_by_name() -> None:
    assert sorted(packaged_configs()) == ["forward-camera", "lgmd", "literal", "table1"]
    literal = load_params("literal")
    assert literal == load_params(CONFIG_DIR / "literal.yaml") == load_params("literal.yaml")
    assert literal != Params() and literal.correlator_sign == 1
    assert load_params("table1") == Params()
    assert load_params("lgmd", cls=LgmdParams) == LgmdParams()


def test_a_file_of_ones_own_wins_over_a_shipped_name(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    Path("literal").write_text("tau: 0.3\n")
    assert load_params("literal") == Params().replace(tau=0.3)


def test_params_list_and_show_by_name() -> None:
    runner = CliRunner()
    listed = runner.invoke(cli, ["params", "--list"])
    assert listed.exit_code == 0
    rows = [line.split("\t") for line in listed.output.splitlines()]
    assert [r[0] for r in rows] == ["forward-camera", "lgmd", "literal", "table1"]
    assert rows[2][1].startswith("The equations exactly as printed")
    assert Path(rows[2][2]) == CONFIG_DIR / "literal.yaml"
    shown = runner.invoke(cli, ["params", "show", "--yaml", "--params", "literal"])
    assert shown.exit_code == 0 and "correlator_sign: 1\n" in shown.output


@pytest.mark.parametrize("flag", ["-V", "--version"])
def test_version_flag(flag: str) -> None:
    res = CliRunner().invoke(cli, [flag])
    assert res.exit_code == 0 and res.output == f"afvnn, version {afvnn_cli.__version__}\n"


@pytest.mark.slow
def test_wheel_ships_the_tables_the_license_and_its_metadata(tmp_path: Path) -> None:
    """A plain ``pip install .`` gets the tables that ``--params NAME`` reads."""
    # Built from a copy of what the wheel is made of: setuptools leaves build/ in the tree.
    src = tmp_path / "src"
    shutil.copytree(ROOT / "afvnn_cli", src / "afvnn_cli",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                           str(tmp_path), str(src)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (wheel,) = tmp_path.glob("afvnn-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        (meta,) = [n for n in names if n.endswith(".dist-info/METADATA")]
        metadata = z.read(meta).decode()
    assert {f"afvnn_cli/configs/{n}.yaml" for n in packaged_configs()} <= names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "License-Expression: MIT\n" in metadata
    assert "Classifier: Programming Language :: Python :: 3.10\n" in metadata


def test_csv_floats_read_back_bit_exact(tmp_path: Path) -> None:
    """pandas 2.x's default parser (Python 3.10) rounds such floats in the last digits."""
    from afvnn_cli.writers.csv_writer import format_cell

    values = [-0.0023366780295931574, 0.1 + 0.2, 1 / 3, 0.9446916052939697, 5e-324,
              1.7976931348623157e308, 9.542409190832585e-05, 0.0]
    path = tmp_path / "f.csv"
    path.write_text("x\n" + "".join(format_cell(v) + "\n" for v in values))
    got = afvnn_cli.read_csv(path)["x"].tolist()
    assert [v.hex() for v in got] == [v.hex() for v in values]
