"""Black bars around the picture: found on a stream's first lit frame and cropped (ours).

Web footage is often boxed: 4:3 shown in a 16:9 file, a wide film in a 16:9 one. The
bars are no part of the scene, but resized with it they take an eighth of the retina
or more on two sides, and every configuration then hits fewer real collisions and
alarms on more negatives (docs/evaluation.md, *Filmed differently*). The paper's
camera had none; ``black_bars: crop`` removes them before the resize (and before the
gaze stabiliser, which would otherwise read the bars as part of the view).

Bars are told from a dark scene by three things: every gray level of a bar's row (or
column) is dark, the bars come in pairs of about the same size on opposite sides, and
what they leave is most of the frame. A night sky is dark at the top only; a fade in
from black is dark everywhere, so the decision waits for a lit frame.
"""

from __future__ import annotations

import numpy as np

from afvnn_cli.stabilise import DEFAULT_FPS

#: The brightest gray level a bar holds (codecs leave a black bar at 0-20).
DARK = 24
#: A frame is lit, and bars are looked for, once this share of its pixels is brighter
#: than :data:`DARK` (a fade in from black is not yet).
LIT = 0.25
#: Seconds a stream's first lit frame is waited for before it is kept whole
#: (:data:`~afvnn_cli.stabilise.DEFAULT_FPS` frames a second when it states no rate).
WAIT = 1.0
#: Opposite bars may differ by this share of the side (odd pixel counts, codec rounding),
#: and a bar narrower than it is no bar (a one-pixel border changes nothing).
SLACK = 0.02


def _run(lines: np.ndarray) -> int:
    """How many of ``lines`` (rows of a 2-D array), from the first, are wholly dark."""
    dark = lines.max(axis=1) <= DARK
    return int(dark.argmin()) if not dark.all() else len(dark)


def _pair(first: int, last: int, side: int) -> tuple[int, int]:
    """The bars at both ends of one axis, or none: they must match and leave half."""
    slack = max(2, round(SLACK * side))
    if min(first, last) < slack or abs(first - last) > slack or first + last > side // 2:
        return 0, 0
    return first, last


def find_bars(gray: np.ndarray) -> tuple[int, int, int, int] | None:
    """The black bars of one gray frame: rows at the top and bottom, columns at the left
    and right, each 0 where there is none; None while the frame is not lit.

    Parameters
    ----------
    gray
        A ``(H, W)`` uint8 gray frame at its own size.

    Examples
    --------
    >>> frame = np.zeros((90, 160), np.uint8); frame[:, 20:140] = 128  # bars at the sides
    >>> find_bars(frame)
    (0, 0, 20, 20)
    >>> frame[:30] = 0  # dark at the top only, as a night sky is: no bars there
    >>> find_bars(frame)
    (0, 0, 20, 20)
    >>> find_bars(np.zeros((90, 160), np.uint8)) is None  # a black frame
    True
    """
    if np.count_nonzero(gray > DARK) < LIT * gray.size:
        return None
    h, w = gray.shape
    top, bottom = _pair(_run(gray), _run(gray[::-1]), h)
    left, right = _pair(_run(gray.T), _run(gray.T[::-1]), w)
    return top, bottom, left, right


class BarCrop:
    """One stream's crop of its black bars, decided on its first lit frame and kept.

    Frames before that (a fade in from black) pass whole (:attr:`decided` False): dark,
    they look the same either way. The decision waits :data:`WAIT` seconds at most; a
    stream still unlit by then is kept whole to its end. A crop held for the whole
    stream keeps the image's scale fixed: a crop found later, in mid-scene, would
    change it at once, and every edge would move.
    """

    def __init__(self, fps: float | None = None):
        self.wait = max(1, round(WAIT * (fps or DEFAULT_FPS)))
        self.bars: tuple[int, int, int, int] | None = None
        self.seen = 0

    @property
    def decided(self) -> bool:
        """Whether the crop is fixed for the rest of the stream."""
        return self.bars is not None

    def step(self, gray: np.ndarray) -> np.ndarray:
        """The frame ``(H, W)`` without its bars (a view, not a copy)."""
        if self.bars is None:
            self.seen += 1
            self.bars = find_bars(gray)
            if self.bars is None:
                if self.seen < self.wait:
                    return gray
                self.bars = (0, 0, 0, 0)
        top, bottom, left, right = self.bars
        h, w = gray.shape
        return gray[top:h - bottom, left:w - right]
