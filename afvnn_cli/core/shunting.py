"""The shunting membrane equation shared by Eq. (4), (7), (13) and (14)."""

from __future__ import annotations

import numpy as np


def shunting_step(
    x: np.ndarray, u: np.ndarray, A: float, B: float, dt: float, form: str
) -> np.ndarray:
    """Advance a shunting neuron by one frame, holding its input constant over ``dt``.

    The paper's equations read ``dx/dt = -A x + (B - x) u`` (``form="literal"``).
    That is a linear ODE ``dx/dt = -r x + B u`` with rate ``r = A + u``; its exact
    solution over one step is used instead of Euler (Euler with ``dt = 1`` and
    ``A = 5`` oscillates and diverges). For ``u < -A`` the rate is negative and
    the literal equation diverges, so the literal form is clipped to ``[-B, B]``,
    the bound the paper asserts.

    ``form="bounded"`` is the usual two-sided shunting neuron
    ``dx/dt = -A x + (B - x)[u]+ - (B + x)[u]-``, i.e. rate ``r = A + |u|``; it
    stays inside ``(-B, B)`` for any input, as the paper claims.

    Parameters
    ----------
    x, u
        State and input, same shape.
    A, B
        Decay coefficient and maximal activity.
    dt
        Time step in frames.
    form
        ``"bounded"`` or ``"literal"``.

    Returns
    -------
    numpy.ndarray
        The new state.
    """
    rate = A + (np.abs(u) if form == "bounded" else u)
    decay = np.exp(-np.clip(rate * dt, -50.0, 700.0))
    # (1 - e^{-r dt}) / r, continued by dt where r is ~0 (only in the literal form).
    small = np.abs(rate) < 1e-9
    growth = -np.expm1(-np.clip(rate * dt, -50.0, 700.0))
    gain = np.where(small, dt, growth / np.where(small, 1.0, rate))
    new = x * decay + B * u * gain
    if form == "literal":
        np.clip(new, -B, B, out=new)
    return new
