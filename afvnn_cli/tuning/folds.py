"""Cross-validation folds by clip, stratified into collisions and non-collisions."""

from __future__ import annotations

import random
from collections.abc import Sequence

from afvnn_cli.errors import ParamError


def stratified_folds(names: Sequence[str], positive: Sequence[bool], k: int,
                     seed: int) -> list[list[int]]:
    """Split clips into ``k`` folds; returns, per fold, the indices of its clips (sorted).

    Collisions and non-collisions are each shuffled (by ``seed``, from the clips
    sorted by name, so the input order does not matter) and dealt round-robin,
    the non-collisions continuing where the collisions stopped, so every fold
    holds about ``1/k`` of each kind and the folds' sizes differ by at most one.

    Raises
    ------
    ParamError
        ``k`` below 2 or above the number of clips.
    """
    if len(names) != len(positive):
        raise ValueError("names and positive must have the same length")
    if not 2 <= k <= len(names):
        raise ParamError(f"--folds: need 2 to {len(names)} folds for {len(names)} clips, got {k}")
    rng = random.Random(seed)
    folds: list[list[int]] = [[] for _ in range(k)]
    dealt = 0
    for kind in (True, False):
        group = sorted((i for i, p in enumerate(positive) if p == kind), key=lambda i: names[i])
        rng.shuffle(group)
        for i in group:
            folds[dealt % k].append(i)
            dealt += 1
    return [sorted(f) for f in folds]
