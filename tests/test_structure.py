"""The layering the code promises: the library never reaches up into the CLI."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "afvnn_cli"


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, absolute, at any depth of the file."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def _modules() -> dict[str, set[str]]:
    return {p.relative_to(PACKAGE).as_posix(): _imports(p) for p in PACKAGE.rglob("*.py")}


def test_only_the_cli_imports_click_and_only_main_imports_the_cli() -> None:
    modules = _modules()
    assert "cli/main.py" in modules and "batch.py" in modules  # the walk found the package
    outside = {m: names for m, names in modules.items() if not m.startswith("cli/")}
    uses_click = sorted(m for m, names in outside.items()
                        if any(n == "click" or n.startswith("click.") for n in names))
    assert uses_click == []
    uses_cli = sorted(m for m, names in outside.items()
                      if any(n == "afvnn_cli.cli" or n.startswith("afvnn_cli.cli.") for n in names))
    assert uses_cli == ["__main__.py"]


def test_the_import_walk_sees_nested_imports(tmp_path: Path) -> None:
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    import click.testing\n    from afvnn_cli.cli import main\n")
    assert _imports(probe) == {"click.testing", "afvnn_cli.cli"}
