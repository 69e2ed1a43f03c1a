"""The shunting membrane equation shared by Eq. (4), (7), (13) and (14)."""

from __future__ import annotations

import numpy as np

# exp(-700) ~ 1e-304 is still a normal double; beyond it the decay is treated as that.
_MAX_RATE_DT = 700.0
# Below this rate the gain (1 - e^{-r dt}) / r is continued by its limit dt.
_SMALL_RATE = 1e-9


def shunting_step(
    x: np.ndarray,
    u: np.ndarray,
    A: float,
    B: float,
    dt: float,
    form: str,
    out: np.ndarray | None = None,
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
    out
        Where to write the new state; may be ``x`` itself (updated in place).

    Returns
    -------
    numpy.ndarray
        The new state, ``x * e^{-r dt} + B u (1 - e^{-r dt}) / r``.
    """
    if form == "bounded" and A >= _SMALL_RATE:
        return _bounded_step(x, u, A, B, dt, out)
    rate = A + (np.abs(u) if form == "bounded" else u)
    decay = np.exp(-np.clip(rate * dt, -50.0, _MAX_RATE_DT))
    # (1 - e^{-r dt}) / r, continued by dt where r is ~0.
    small = np.abs(rate) < _SMALL_RATE
    growth = -np.expm1(-np.clip(rate * dt, -50.0, _MAX_RATE_DT))
    gain = np.where(small, dt, growth / np.where(small, 1.0, rate))
    new = x * decay + B * u * gain
    if form == "literal":
        np.clip(new, -B, B, out=new)
    if out is None:
        return new
    out[...] = new
    return out


def _bounded_step(
    x: np.ndarray, u: np.ndarray, A: float, B: float, dt: float, out: np.ndarray | None
) -> np.ndarray:
    """The bounded form as ``s + (x - s) e^{-r dt}``, ``s = B u / r`` its fixed point.

    The general formula ``x e^{-r dt} + B u (1 - e^{-r dt}) / r`` rearranged so that
    it needs no ``expm1`` (the slowest pass): with ``A >= 1e-9`` the rate
    ``r = A + |u|`` is never small, so ``s`` is finite, and a large ``r dt`` only
    lets ``e^{-r dt}`` underflow to 0, leaving ``s``.
    """
    t = np.abs(u)
    np.subtract(-A, t, out=t)  # t = -r: the sign folds into B below and into exp's argument
    s = np.divide(u, t)
    s *= -B
    if dt != 1.0:
        t *= dt
    decay = np.exp(t, out=t)
    out = np.subtract(x, s, out=out)
    out *= decay
    out += s
    return out
