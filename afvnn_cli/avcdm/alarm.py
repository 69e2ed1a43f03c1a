"""Collision alarm: Eq. (15), (16), (17)."""

from __future__ import annotations

import enum

import numpy as np


class AlarmRule(str, enum.Enum):
    """What raises the collision alarm: Eq. (17) as printed, or one of our named options.

    The values are those of ``Params.alarm_rule``, whose validation is the one
    place a rule is checked; code compares members, never strings.
    """

    PRINTED = "direction-and-spikes"  # Eq. (17): C = I_D and I_P
    SPIKES = "spikes"  # C = I_P
    DIRECTION_OR_EXPANSION = "direction-or-expansion"  # C = (I_D or I_E) and I_P
    TIME_TO_CONTACT = "time-to-contact"  # the growth of sum M (models/afvnn.py)

    @property
    def uses_expansion(self) -> bool:
        """Whether the rule needs the expansion index of the block directions."""
        return self in (AlarmRule.DIRECTION_OR_EXPANSION, AlarmRule.TIME_TO_CONTACT)


def direction_indicator(x_h: np.ndarray, x_v: np.ndarray) -> np.ndarray:
    """Eq. (15): ``I_D = 1`` when ``|X_lobv / X_lobh| >= 1`` and ``X_lobv < 0``.

    Written as ``|X_lobv| >= |X_lobh|`` so that ``X_lobh = 0`` needs no division:
    the object moves down the image, steeper than 45 degrees.
    """
    return (np.abs(x_v) >= np.abs(x_h)) & (x_v < 0)


class SpikeWindow:
    """Eq. (16): ``I_P(k) = 1`` when at least ``N_p`` spikes fall in frames ``k - S_p .. k``.

    The printed sum runs from ``k - S_p`` to ``k``, i.e. ``S_p + 1`` frames.
    """

    def __init__(self, S_p: int, N_p: int, batch: int = 1):
        self.N_p = N_p
        self.window = np.zeros((S_p + 1, batch), dtype=np.int64)
        self._pos = 0

    def step(self, spike: np.ndarray) -> np.ndarray:
        self.window[self._pos] = spike
        self._pos = (self._pos + 1) % self.window.shape[0]
        return self.window.sum(axis=0) >= self.N_p


def collision_alarm(i_d: np.ndarray, i_p: np.ndarray, rule: str = AlarmRule.PRINTED,
                    i_e: np.ndarray | None = None) -> np.ndarray:
    """Eq. (17): ``C = I_D and I_P``.

    Our options: ``rule="spikes"`` gives ``C = I_P``; ``rule="direction-or-expansion"``
    gives ``C = (I_D or I_E) and I_P`` with ``I_E`` the expansion indicator.
    """
    rule = AlarmRule(rule)
    if rule is AlarmRule.SPIKES:
        return i_p.copy()
    if rule is AlarmRule.DIRECTION_OR_EXPANSION:
        if i_e is None:
            raise ValueError("rule 'direction-or-expansion' needs the expansion indicator")
        return (i_d | i_e) & i_p
    return i_d & i_p
