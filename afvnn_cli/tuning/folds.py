"""Cross-validation folds by clip, stratified, keeping versions of one scene together."""

from __future__ import annotations

import random
import re
from collections.abc import Hashable, Sequence

from afvnn_cli.errors import ParamError

#: Clips whose names differ only by a frame-rate tag (``ttc_disc_30fps.mp4`` and
#: ``ttc_disc_60fps.mp4``: one scene rendered twice) belong to one group.
DEFAULT_GROUP = r"_\d+fps(?=\.\w+$)"


def group_keys(names: Sequence[str], pattern: str) -> list[str]:
    """Each clip's group: its name with ``pattern`` removed (``""``: every clip its own).

    Raises
    ------
    ParamError
        ``pattern`` is not a regular expression.
    """
    if not pattern:
        return list(names)
    try:
        rx = re.compile(pattern)
    except re.error as exc:
        raise ParamError(f"--group: not a regular expression: {pattern!r} ({exc})") from None
    return [rx.sub("", n) for n in names]


def stratified_folds(names: Sequence[str], strata: Sequence[Hashable], k: int, seed: int,
                     groups: Sequence[str] | None = None) -> list[list[int]]:
    """Split clips into ``k`` folds; returns, per fold, the indices of its clips (sorted).

    The clips of one group (``groups``, default: each clip its own) go to one fold,
    so that no version of a scene is held out while another trains. Within each
    stratum (say, collision or not, and which folder), groups are shuffled by
    ``seed`` from their sorted names (so the input order does not matter) and each
    goes to the fold holding the fewest clips of that stratum, then the fewest
    clips in all: every fold gets about ``1/k`` of each stratum.

    Raises
    ------
    ParamError
        ``k`` below 2 or above the number of groups.
    """
    groups = list(names) if groups is None else list(groups)
    if not len(names) == len(strata) == len(groups):
        raise ValueError("names, strata and groups must have the same length")
    members: dict[str, list[int]] = {}
    for i, g in enumerate(groups):
        members.setdefault(g, []).append(i)
    if not 2 <= k <= len(members):
        raise ParamError(f"--folds: need 2 to {len(members)} folds for {len(members)} "
                         f"clip groups, got {k}")
    rng = random.Random(seed)
    folds: list[list[int]] = [[] for _ in range(k)]
    by_stratum: dict[Hashable, list[str]] = {}
    for g, idx in members.items():
        by_stratum.setdefault(strata[min(idx, key=lambda i: names[i])], []).append(g)
    for stratum in sorted(by_stratum, key=repr):
        order = sorted(by_stratum[stratum])
        rng.shuffle(order)
        here = [0] * k
        for g in order:
            f = min(range(k), key=lambda j: (here[j], len(folds[j]), j))
            folds[f] += members[g]
            here[f] += len(members[g])
    return [sorted(f) for f in folds]
