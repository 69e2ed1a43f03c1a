"""Bounds on what afvnn reads and prints: no input may exhaust the memory or flood stderr."""

from __future__ import annotations

import reprlib
from pathlib import Path
from typing import Any

_repr = reprlib.Repr()
_repr.maxstring, _repr.maxother, _repr.maxlist, _repr.maxdict, _repr.maxlevel = 60, 60, 6, 6, 3


def show(value: Any) -> str:
    """``repr(value)`` cut short, for error messages: a value may be arbitrarily large.

    >>> show("x" * 1000)[-8:]
    "...xxxx'"
    """
    return _repr.repr(value)


def read_bounded(path: Path, limit: int, what: str, error: type[Exception]) -> bytes:
    """The bytes of ``path``; more than ``limit`` is refused, without reading past it.

    A device or a pipe that never ends (``/dev/zero``) stops at ``limit + 1`` bytes.

    Raises
    ------
    error
        ``path`` is missing, a directory, unreadable, or larger than ``limit``; the
        message names ``what`` (e.g. "parameter file").
    """
    try:
        with path.open("rb") as f:
            data = f.read(limit + 1)
    except FileNotFoundError:
        raise error(f"{what} not found: {path}") from None
    except IsADirectoryError:
        raise error(f"{what} is a directory: {path}") from None
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise error(f"{path}: larger than {limit >> 20} MiB; not a {what}")
    return data


def count_values(data: Any, budget: int) -> int:
    """Values in ``data``, a shared (YAML-aliased) part counted every time it is reached.

    Stops counting past ``budget``, so an alias bomb that expands to billions costs
    ``budget`` steps.
    """
    stack, seen = [data], 0
    while stack and seen <= budget:
        item = stack.pop()
        seen += 1
        if isinstance(item, dict):
            stack.extend(item.keys())
            stack.extend(item.values())
        elif isinstance(item, list):
            stack.extend(item)
    return seen
