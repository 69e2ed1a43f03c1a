"""Retina: the luminance scale of Eq. (1).

The stepper (:class:`~afvnn_cli.core.network.AFVNN`) takes Eq. (1) and (2)
together, by linearity, in :class:`~afvnn_cli.core.lamina.CartridgeChange`; the
equations as printed are the tests' oracle (``tests/reference/as_written.py``).
"""

from __future__ import annotations


def luminance_gain(scale: str) -> float:
    """Luminance per gray level: ``1/255`` for ``scale="unit"``, ``1`` for ``"8bit"``."""
    return 1.0 / 255.0 if scale == "unit" else 1.0
