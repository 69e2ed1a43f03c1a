"""The network's layers as 8-bit images, as the paper's figures show them.

Read from an :class:`~afvnn_cli.models.afvnn.AFVNNModel` right after a step, from
the buffers the network works in: nothing is kept or copied unless asked for,
so a run that does not ask costs nothing. Each layer has a FIXED mapping to
gray levels, so that a shade means the same value in every frame:

- ``retina`` (the model-size input, Eq. 1): the gray level itself;
- ``lamina`` (LMC potential x of Eq. 4): ``128 + 127 * x``, clipped (x = +-1 at the
  ends; the bright and dark edges of a moving object);
- ``medulla`` (M of Eq. 6, in (-0.5, 0.5)): ``128 + 508 * M``, clipped (M = +-0.25
  at the ends);
- ``direction`` (Eq. 13, 14): each of the 25 blocks' ``(X_lobh, X_lobv)`` as an
  arrow from the block's centre, full block half-width at ``|X| = B_l``.
"""

from __future__ import annotations

import cv2
import numpy as np

from afvnn_cli.avcdm.direction import block_centres

#: Gray level = 128 + GAIN * value, clipped to 0-255.
LAMINA_GAIN = 127.0
MEDULLA_GAIN = 508.0
#: Pixels per medulla cell in the direction panel.
DIRECTION_SCALE = 8


def to_8bit(values: np.ndarray, gain: float) -> np.ndarray:
    """``128 + gain * values``, rounded and clipped to uint8: a signed layer's fixed mapping."""
    return np.clip(np.rint(128.0 + gain * values), 0, 255).astype(np.uint8)


def direction_image(potentials: np.ndarray, rows: int, cols: int, B_l: float) -> np.ndarray:
    """The blocks' ``(X_lobh, X_lobv)`` as arrows on black, BGR, ``DIRECTION_SCALE`` px a cell.

    ``X_lobv < 0`` is downward motion (Eq. 15); image rows grow downward.
    """
    s = DIRECTION_SCALE
    canvas = np.zeros((rows * s, cols * s, 3), np.uint8)
    for k, (r, c) in enumerate(block_centres(rows, cols)):
        x_h, x_v = float(potentials[0, k]), float(potentials[1, k])
        centre = (int(c * s), int(r * s))
        reach = 4 * s * min(1.0, np.hypot(x_h, x_v) / B_l) / max(np.hypot(x_h, x_v), 1e-12)
        tip = (int(centre[0] + x_h * reach), int(centre[1] - x_v * reach))
        colour = (0, 200, 255) if k < (rows // 8) * (cols // 8) else (255, 160, 0)
        cv2.circle(canvas, centre, 2, colour, -1)
        if tip != centre:
            cv2.arrowedLine(canvas, centre, tip, colour, 1, tipLength=0.3)
    return canvas


def layer_images(model: object, frame: np.ndarray) -> dict[str, np.ndarray]:
    """The four layers after ``model`` (an AFVNNModel) stepped ``frame`` (model-size gray)."""
    buf = model.network._buf  # type: ignore[attr-defined]
    rows, cols = buf.M.shape[-2:]
    return {
        "retina": np.ascontiguousarray(frame, dtype=np.uint8),
        "lamina": to_8bit(buf.front.x[0], LAMINA_GAIN),
        "medulla": to_8bit(buf.M[0], MEDULLA_GAIN),
        "direction": direction_image(model.direction.potentials[0], rows, cols,  # type: ignore[attr-defined]
                                     model.params.B_l),  # type: ignore[attr-defined]
    }
