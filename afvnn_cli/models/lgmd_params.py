"""The parameter table of the LGMD baseline (Yue & Rind 2006).

The same machinery as :class:`~afvnn_cli.params.Params` (bounds, help, source,
YAML loading) applies: ``load_params(path, cls=LgmdParams)``,
``describe(LgmdParams)``. Values and where they come from: ``afvnn_cli/configs/lgmd.yaml``
and ``docs/lgmd.md``. Gray levels are used as 0-255 by default because ``T_de``,
``T_FFI`` and ``delta_c`` are stated on that scale.
"""

from __future__ import annotations

from dataclasses import dataclass

from afvnn_cli.errors import ParamError
from afvnn_cli.params import (
    BARS_CHOICES,
    BARS_HELP,
    STABILISATION_CHOICES,
    STABILISATION_HELP,
    ParamTable,
    _p,
)

#: The I layer's 3x3 weights on the delayed P layer (Yue & Rind 2006).
INHIBITION_KERNEL = [[1 / 8, 1 / 4, 1 / 8], [1 / 4, 0.0, 1 / 4], [1 / 8, 1 / 4, 1 / 8]]

_PUBLIC = "public code"


@dataclass(frozen=True)
class LgmdParams(ParamTable):
    """LGMD (Yue & Rind 2006) parameters; see the shipped ``lgmd`` table and ``docs/lgmd.md``."""

    luminance_scale: str = _p(
        "8bit", "P layer: gray levels g as L = g ('8bit', the scale of T_de and T_FFI) or "
        "L = g/255 ('unit': then scale T_de and T_FFI by 1/255 too)", choices=("8bit", "unit"))
    persistence: float = _p(
        0.0, "P layer: P_f = L_f - L_(f-1) + persistence * P_(f-1); 0 = plain frame difference",
        lo=0, hi=1, hi_open=True)
    # _p builds a field with a default_factory for lists, so the default is not shared.
    inhibition_kernel: list[list[float]] = _p(  # noqa: RUF009
        INHIBITION_KERNEL, "I layer: 3x3 weights on the delayed P layer", source="Yue & Rind 2006")
    W_I: float = _p(0.6, "S layer: S = E - W_I * I (0.3-0.8 in public code)", source=_PUBLIC,
                    lo=0, hi=2)
    # A divisor: below ~1e-300 max|Ce| / C_w overflows; 1e-6 leaves room and loses nothing.
    C_w: float = _p(4.0, "G layer: omega = delta_c + max|Ce| / C_w", source=_PUBLIC, lo=1e-6)
    delta_c: float = _p(0.01, "G layer: the small constant of omega (keeps omega > 0)",
                        source=_PUBLIC, lo=0, lo_open=True)
    C_de: float = _p(0.5, "G layer: decay coefficient in the test G * C_de >= T_de",
                     source=_PUBLIC, lo=0, hi=1, lo_open=True)
    T_de: float = _p(15.0, "G layer: cells with G * C_de < T_de are dropped (0-255 scale)",
                     source=_PUBLIC, lo=0)
    T_s: float = _p(0.88, "Spike when kappa >= T_s (kappa is >= 0.5 by construction)",
                    source="paper", lo=0.5, hi=1, lo_open=True, hi_open=True)
    n_sp: int = _p(4, "Collision when at least n_sp spikes fall in the last n_ts frames",
                   source=_PUBLIC, lo=1, hi=1000)
    n_ts: int = _p(4, "Collision window: the last n_ts frames, this one included",
                   source=_PUBLIC, lo=1, hi=1000)
    T_FFI: float = _p(10.0, "FFI: spikes are suppressed while mean |P_(f-1)| >= T_FFI "
                            "(0-255 scale)", source=_PUBLIC, lo=0, lo_open=True)
    precision: str = _p(
        "float32", "Array precision of the P, I, S and G layers (K, kappa and FFI are summed in "
        "float64): 'float32' is ~1.5x faster and changed no decision on 82 clips; 'float64' "
        "matches the former implementation to 1e-9, see docs/performance.md",
        choices=("float64", "float32"))
    width: int = _p(128, "Input width in pixels (the same frames as AFVNN by default)",
                    lo=3, hi=4096)
    height: int = _p(128, "Input height in pixels", lo=3, hi=4096)
    gaze_stabilisation: str = _p("none", STABILISATION_HELP, choices=STABILISATION_CHOICES)
    black_bars: str = _p("keep", BARS_HELP, choices=BARS_CHOICES)

    def check(self) -> None:
        """The collision window must be able to hold ``n_sp`` spikes."""
        if self.n_sp > self.n_ts:
            raise ParamError(f"parameter 'n_sp': must be <= n_ts ({self.n_ts}), got {self.n_sp}")
