"""Naive reference of AFVNN + AVCDM: the equations written out cell by cell.

The oracle for the optimised core (``afvnn_cli/core``, ``afvnn_cli/avcdm``):
``tests/test_reference.py`` checks every record column against it, and
``benchmarks/bench.py`` times it. It shares no code with the package, only the
parameter table (:class:`afvnn_cli.params.Params`), and favours the shape of the
paper's sums (Zhang, Yue & Zhang 2015; ``../shared/paper/MODEL-NOTES.md`` from a
checkout) over speed: one Python loop per sum over cells, Python floats throughout.

Every ``alarm_rule`` of Eq. (17) is covered except ``time-to-contact``, and only
``windows: frames``; the model refuses the options it does not cover rather than
silently reading them as the printed ones.

The readings are the package's (``docs/model.md``): delayed = current at the
first frame, the exact exponential step of the shunting equations with the
rate-times-dt clipped to [-50, 700], the literal form clipped to [-B, B], and
the sigmoid argument clipped to [-700, 700].
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from afvnn_cli.params import Params

# Fig. 3: the angle of each neighbour (row offset du, downward; column offset dv).
ANGLES = {
    (-1, -1): 3 * math.pi / 4, (-1, 0): math.pi / 2, (-1, 1): math.pi / 4,
    (0, 1): 0.0, (1, 1): -math.pi / 4, (1, 0): -math.pi / 2,
    (1, -1): -3 * math.pi / 4, (0, -1): math.pi,
}
NEIGHBOURS = [(du, dv) for du in (-1, 0, 1) for dv in (-1, 0, 1) if (du, dv) != (0, 0)]

Grid = list[list[float]]
#: The options whose every value the transcription does not cover: name -> the values it does.
COVERED = {"alarm_rule": ("direction-and-spikes", "spikes", "direction-or-expansion"),
           "windows": ("frames",)}


def shunt(x: float, u: float, A: float, B: float, dt: float, form: str) -> float:
    """Eq. (4), (7), (13), (14): one exact step of dx/dt = -(A + |u| or u) x + B u."""
    rate = A + (abs(u) if form == "bounded" else u)
    rd = min(max(rate * dt, -50.0), 700.0)
    gain = dt if abs(rate) < 1e-9 else -math.expm1(-rd) / rate
    new = x * math.exp(-rd) + B * u * gain
    return min(max(new, -B), B) if form == "literal" else new


def zeros(rows: int, cols: int) -> Grid:
    return [[0.0] * cols for _ in range(rows)]


class ReferenceModel:
    """One stream of AFVNN + AVCDM; :meth:`step` returns the record of one frame."""

    def __init__(self, params: Params | None = None):
        self.P = params or Params()
        P = self.P
        for key, values in COVERED.items():
            if getattr(P, key) not in values:
                raise NotImplementedError(f"the reference does not cover {key}="
                                          f"{getattr(P, key)!r}")
        raw = [1.0 - P.lam * i for i in range(1, P.l + 1)]
        self.weights = [r / sum(raw) for r in raw]  # Eq. (6'), newest first
        self.history = [0.0] * P.l
        self.spike_log: list[int] = []
        self.first = True
        self.y_lob = 0.0

    def step(self, gray: np.ndarray) -> dict[str, Any]:
        P = self.P
        H, W = gray.shape
        scale = 1.0 / 255.0 if P.luminance_scale == "unit" else 1.0
        L = [[float(g) * scale for g in row] for row in gray.tolist()]
        if self.first:
            self.L_prev = L
        # Eq. (1)
        p = [[(L[i][j] + self.L_prev[i][j]) / 2 for j in range(W)] for i in range(H)]
        self.L_prev = L
        # Eq. (2): each 8x8 block feeds 6x6 cartridges
        R, S = 6 * H // 8, 6 * W // 8
        X = zeros(R, S)
        for i in range(H // 8):
            for j in range(W // 8):
                for k in range(6):
                    for l_ in range(6):
                        X[6 * i + k][6 * j + l_] = sum(
                            P.w_uv[u][v] * p[8 * i + k + u][8 * j + l_ + v]
                            for u in range(3) for v in range(3))
        if self.first:
            self.X_prev, self.E_prev, self.x = X, zeros(R, S), zeros(R, S)
        E = [[X[r][s] - self.X_prev[r][s] for s in range(S)] for r in range(R)]
        self.X_prev = X
        # Eq. (3), (4)
        x_prev = self.x
        x = zeros(R, S)
        for r in range(R):
            for s in range(S):
                Y = E[r][s] - self.neighbour_mean(self.E_prev, r, s)
                x[r][s] = shunt(x_prev[r][s], Y, P.A_l, P.B_l, P.dt, P.shunting)
        self.E_prev, self.x = E, x
        # Eq. (5), (6), (11), (12) per 3x3 block of LMCs
        m2h, m2v = zeros(R // 3, S // 3), zeros(R // 3, S // 3)
        total = 0.0
        for pp in range(R // 3):
            for q in range(S // 3):
                cr, cc = 3 * pp + 1, 3 * q + 1
                c, c_prev = x[cr][cc], x_prev[cr][cc]
                m = h = v = 0.0
                for du, dv in NEIGHBOURS:
                    term = c * x_prev[cr + du][cc + dv] - x[cr + du][cc + dv] * c_prev
                    m += term
                    h += term * math.cos(ANGLES[du, dv])
                    v += term * math.sin(ANGLES[du, dv])
                m *= P.correlator_sign
                if P.medulla_response == "rectified":
                    m = abs(m)
                z = -m if P.medulla_sigmoid == "exp(-m)" else 1.0 - m
                total += 1.0 / (1.0 + math.exp(min(max(z, -700.0), 700.0))) - 0.5
                m2h[pp][q], m2v[pp][q] = P.direction_sign * h, P.direction_sign * v
        # Eq. (7)
        if self.first:
            self.total_prev = total
        drive = total - self.total_prev if P.lobula_input == "difference" else total
        self.total_prev = total
        self.y_lob = shunt(self.y_lob, drive, P.A_P, P.B_P, P.dt, P.shunting)
        x_h, x_v, block, sizes = self.direction(m2h, m2v)
        record = self.avcdm(self.y_lob, x_h, x_v, self.expansion())
        record.update(direction_h=x_h, direction_v=x_v, direction_block=block,
                      lobula_input=drive, lobula_input_norm=drive / (P.A_P + abs(drive)),
                      medulla_sum=total, block_sizes=sizes)
        self.first = False
        return record

    def neighbour_mean(self, E: Grid, r: int, s: int) -> float:
        """Eq. (3): the mean of the delayed change of the 8 neighbours, per border rule."""
        R, S = len(E), len(E[0])
        total, count = 0.0, 0
        for du, dv in NEIGHBOURS:
            rr, ss = r + du, s + dv
            inside = 0 <= rr < R and 0 <= ss < S
            if inside:
                total += E[rr][ss]
                count += 1
            elif self.P.border == "replicate":
                total += E[min(max(rr, 0), R - 1)][min(max(ss, 0), S - 1)]
        return total / (count if self.P.border == "mean-existing" else 8)

    def direction(self, m2h: Grid, m2v: Grid) -> tuple[float, float, int, list[float]]:
        """Eq. (13), (14) over the plain and the offset-by-4 tilings of 8x8 cells."""
        P = self.P
        R, S = len(m2h), len(m2h[0])
        corners = [(r, s) for r in range(0, R, 8) for s in range(0, S, 8)]
        corners += [(r, s) for r in range(4, R - 8, 8) for s in range(4, S - 8, 8)]
        sums = [(sum(m2h[r + a][s + b] for a in range(8) for b in range(8)),
                 sum(m2v[r + a][s + b] for a in range(8) for b in range(8)))
                for r, s in corners]
        if self.first:
            self.block_prev = sums
            self.blocks = [(0.0, 0.0)] * len(sums)
        new = []
        for (h, v), (hp, vp), (Xh, Xv) in zip(sums, self.block_prev, self.blocks, strict=True):
            uh, uv = (h - hp, v - vp) if P.direction_input == "difference" else (h, v)
            new.append((shunt(Xh, uh, P.A_l, P.B_l, P.dt, P.shunting),
                        shunt(Xv, uv, P.A_l, P.B_l, P.dt, P.shunting)))
        self.block_prev, self.blocks = sums, new
        self.centres = [(r + 4.0, s + 4.0) for r, s in corners]
        sizes = [abs(h) + abs(v) for h, v in new]
        best = sizes.index(max(sizes))
        return new[best][0], new[best][1], best, sizes

    def expansion(self) -> float:
        """Our expansion index: the mean outward cosine of the block directions, in [-1, 1].

        With weights ``w_b = |X_b|``, the centre of activity ``c = sum w_b p_b / sum w_b``
        over the block centres ``p_b`` and ``r_b`` the unit vector from ``c`` to ``p_b``
        (v upward): ``sum_b X_b . r_b / sum_b w_b``; 0 when no block is active.
        """
        weights = [math.hypot(h, v) for h, v in self.blocks]
        total = sum(weights)
        if total <= 0:
            return 0.0
        c_row = sum(w * p[0] for w, p in zip(weights, self.centres, strict=True)) / total
        c_col = sum(w * p[1] for w, p in zip(weights, self.centres, strict=True)) / total
        radial = 0.0
        for (h, v), (row, col) in zip(self.blocks, self.centres, strict=True):
            dx, dy = col - c_col, c_row - row  # rows grow downward, v upward
            radial += (h * dx + v * dy) / (math.hypot(dx, dy) or 1.0)
        return radial / total

    def avcdm(self, y: float, x_h: float, x_v: float, expansion: float) -> dict[str, Any]:
        """Eq. (6'), (8)-(10) and (15)-(17)."""
        P = self.P
        y_bar = sum(w * h for w, h in zip(self.weights, self.history, strict=True))
        den = y + y_bar
        if abs(den) < P.eps:
            den = -P.eps if den < 0 else P.eps
        y_hat = (y - y_bar) / den
        if y <= 0:
            sigma = 0.0
        elif y_hat <= 0:
            sigma = y + P.tau
        elif y_hat > P.tau:
            sigma = abs(y_hat) + P.tau
        else:
            sigma = P.tau
        spike = int(y >= sigma and (P.spike_at_zero or y > 0))
        self.history = [y, *self.history[:-1]]
        self.spike_log = [*self.spike_log, spike][-(P.S_p + 1):]
        i_p = int(sum(self.spike_log) >= P.N_p)
        i_d = int(abs(x_v) >= abs(x_h) and x_v < 0)
        if P.alarm_rule == "spikes":
            alarm = i_p
        elif P.alarm_rule == "direction-or-expansion":
            alarm = (i_d | int(expansion > P.expansion_threshold)) & i_p
        else:
            alarm = i_d & i_p
        return {"membrane_potential": y, "threshold": sigma, "spike": spike,
                "direction_ok": i_d, "spike_ok": i_p, "alarm": alarm,
                "relative_change": y_hat, "history_mean": y_bar}


DECISIONS = ("spike", "direction_ok", "spike_ok", "alarm")


def compare(core_rows: list[dict[str, Any]], ref_rows: list[dict[str, Any]], columns: Any,
            stream: int = 0, tol: float = 1e-9, tols: dict[str, float] | None = None) -> float:
    """Check the core's records (stream ``stream`` of each) against the reference's.

    Values must agree within ``tol`` (relative, or absolute near 0: Eq. 8's
    Yhat = (Y - Ybar)/(Y + Ybar) magnifies rounding where Y is close to -Ybar),
    or within ``tols[column]`` for the columns it names,
    the 0/1 decisions exactly. The winning direction block may differ only where
    blocks tie to within rounding: the core's block must be one of the
    reference's maxima.

    Returns
    -------
    float
        The largest deviation seen, relative to ``max(1, |reference|)``.

    Raises
    ------
    AssertionError
        Naming the column and the frame that disagree.
    """
    worst = 0.0
    for frame, (core, ref) in enumerate(zip(core_rows, ref_rows, strict=True)):
        for col in columns:
            got, want = core[col][stream].item(), ref[col]
            if col in DECISIONS:
                assert got == want, f"{col} differs at frame {frame}: {got} vs {want}"
            elif col == "direction_block":
                sizes = ref["block_sizes"]
                top = max(sizes)
                assert sizes[got] >= top - tol * max(1.0, top), f"{col} at frame {frame}"
            else:
                dev = abs(got - want) / max(1.0, abs(want))
                bound = (tols or {}).get(col, tol)
                assert dev <= bound, f"{col} differs at frame {frame}: {got!r} vs {want!r}"
                worst = max(worst, dev)
    return worst
