"""Gaze stabilisation: a shaking camera's image shifts undone before the resize (ours).

Not in the paper. A fly holds its gaze steady with head movements; a hand-held or
vehicle-mounted camera does not, and its image shifts by a pixel or two from frame
to frame, back and forth. Every textured cell's correlator answers such a shift as
strongly as a small looming object's edges, so a shaken approach is missed
(``docs/model.md``, *Gaze stabilisation*). A :class:`GazeStabiliser` estimates the
whole image's translation from each frame to the next and warps the frame back.

The shift is estimated on the frame shrunk to the model's size, but undone on the
decoded gray frame at its own resolution (a large one first shrunk by a whole factor,
:data:`WORK_SCALE`), before the resize to the model's frames
(:func:`afvnn_cli.video.make_frame`), because a warp resamples: on the model's
128 x 128 frames the resampling blurs the texture by a different amount in every
frame, and the correlators read that as motion. At the source's resolution the
resize averages it away. This module knows nothing of the model.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Sequence

import cv2
import numpy as np

#: Choices of the tables' ``gaze_stabilisation``.
CHOICES = ("none", "translation")
#: The shift is estimated on the model's own frame size, accurate to ~0.01 px there (ECC
#: costs 4x as much at twice the size), and judged (:func:`explains`) on the frame shrunk
#: to this many times the model's size, where the resampling of the shift's own warp does
#: not hide how much of the change it explains.
JUDGE_SCALE = 2
#: Both frames are blurred by this Gaussian sigma, in pixels of the judged frame (one
#: pixel of the model's), for :func:`explains` to compare: sensor noise changes
#: every pixel of every frame, and no shift explains it. Unblurred, a small true shift's
#: change is mostly noise, and a fifth of the shaken disc's shifts were refused; each
#: refusal leaves a jump of the whole image in the model's frames (docs/model.md).
JUDGE_BLUR = 2.0
#: A source at least twice this many times the model's size on both sides is first
#: shrunk by a whole factor, to no less than this on either, and warped there. At the
#: suite's 320 x 240 (2.5 and 1.9 times the model's sides) the final resize already
#: averages the warp's resampling away; stabilising a 1920 x 1080 frame at its own size
#: cost 2.5x as much (docs/performance.md). A source under 512 pixels on either side
#: (the suites', 18 of the 24 shared real clips) is left as it was.
WORK_SCALE = 2
#: A shift is undone only where it explains the frame's change: the mean |difference|
#: from the last frame, once shifted, below this fraction of what it was. A forward
#: camera's flow or a loom is not a translation, and undoing a shift read from it
#: adds motion instead of removing it (real clips measured in docs/model.md).
EXPLAINED = 0.3
#: Seconds over which the undone offset decays (0.95 a frame at 30 fps), so that a
#: pan, a steady shift, passes after a while instead of being held off forever.
MEMORY_S = 0.65
#: Seconds' worth of frames (at the source's rate) of the last shifts that explained their
#: frames; they must go back and forth for the latest to be undone.
SHAKE_WINDOW_S = 0.3
#: ... their mean at most this fraction of their root mean square. A shake's shifts
#: cancel over a few frames (for the suite's AR(1) shake the ratio is about 0.2 over
#: 0.3 s); a pan's, or a turning camera's, all point one way (ratio 1). Undoing a pan's
#: start and then letting it go makes the image's speed ramp up over MEMORY_S, and a
#: correlator's output that grows as its speed does reads as a loom.
SHAKE_RATIO = 0.5
#: Larger shifts a frame, as a fraction of the width, are refused: no shake, a cut.
MAX_SHIFT = 1 / 16
#: The border left out of the comparison, a fraction of the width: the warp
#: reflects the image into it.
MARGIN = 1 / 16
#: The frame rate assumed for a source that states none (the models' reference_fps).
DEFAULT_FPS = 30.0

_ECC_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 50, 1e-4)
_ECC_BLUR = 5


def translation(before: np.ndarray, after: np.ndarray) -> tuple[float, float] | None:
    """The whole image's shift ``(dx, dy)`` in pixels from ``before`` to ``after``.

    OpenCV's ECC alignment (``findTransformECC``, translation only) on float32 gray
    images of one size. None where it does not converge (images unrelated, uniform).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> scene = cv2.GaussianBlur(rng.random((80, 80), dtype=np.float32), (0, 0), 2)
    >>> before, after = scene[4:68, 4:68], scene[3:67, 2:66]  # 2 px right, 1 px down
    >>> [round(v, 1) for v in translation(before, after)]
    [2.0, 1.0]
    """
    warp = np.eye(2, 3, dtype=np.float32)
    try:
        # inputMask None (no mask) works, but OpenCV's stubs leave None out.
        _, warp = cv2.findTransformECC(  # type: ignore[call-overload]
            before, after, warp, cv2.MOTION_TRANSLATION, _ECC_CRITERIA, None, _ECC_BLUR)
    except cv2.error:
        return None
    return float(warp[0, 2]), float(warp[1, 2])


def shifted(image: np.ndarray, shift: Sequence[float] | np.ndarray) -> np.ndarray:
    """``image`` moved by ``shift`` = (dx, dy) pixels, sub-pixel, edges reflected.

    Also the synthetic stimuli's camera shake (:mod:`afvnn_cli.synth`).
    """
    m = np.array([[1, 0, shift[0]], [0, 1, shift[1]]], dtype=np.float32)
    height, width = image.shape
    return cv2.warpAffine(image, m, (width, height), flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REFLECT)


def explains(before: np.ndarray, after: np.ndarray, shift: tuple[float, float]) -> bool:
    """Whether ``shift`` explains the change from ``before`` to ``after`` (:data:`EXPLAINED`).

    Away from the border; the stabiliser gives it both frames blurred by :data:`JUDGE_BLUR`.
    """
    m = max(1, round(before.shape[1] * MARGIN))
    inner = (slice(m, -m), slice(m, -m))
    change = np.abs(after - before)[inner].mean()
    left = np.abs(after - shifted(before, shift))[inner].mean()
    return bool(left < EXPLAINED * change)


def back_and_forth(shifts: np.ndarray) -> bool:
    """Whether ``(n, 2)`` recent shifts cancel as a shake's do (:data:`SHAKE_RATIO`).

    Examples
    --------
    >>> back_and_forth(np.array([[1.0, 0.0], [-1.0, 0.5], [0.5, -0.5]]))
    True
    >>> back_and_forth(np.array([[1.0, 0.1], [0.9, 0.0], [1.1, -0.1]]))  # a pan
    False
    """
    mean = np.hypot(*shifts.mean(axis=0))
    return bool(mean <= SHAKE_RATIO * np.sqrt((shifts ** 2).sum(axis=1).mean()))


def shrink_factor(source: tuple[int, int], least: tuple[float, float]) -> int:
    """The whole factor a ``source`` (width, height) is shrunk by, to no less than ``least``.

    Examples
    --------
    >>> shrink_factor((1920, 1080), (256, 256)), shrink_factor((640, 480), (256, 256))
    (4, 1)
    """
    return int(max(1, min(source[0] // least[0], source[1] // least[1])))


class GazeStabiliser:
    """Per stream: each gray frame warped back by the camera's shake so far.

    The offset undone is the sum of the accepted frame-to-frame shifts, each
    decaying with :data:`MEMORY_S`: ``o_t = leak * o_(t-1) + d_t``. A shift is
    accepted where it explains the frame's change (:func:`explains`) and the
    accepted shifts of the last :data:`SHAKE_WINDOW_S` go back and forth
    (:func:`back_and_forth`): a shake's offset follows it about its resting
    point, while a pan's shifts, all one way, are not undone and it goes
    through as filmed. A refused shift adds nothing.

    Parameters
    ----------
    size
        The model's frame ``(width, height)``; the shift is estimated at that size,
        judged at :data:`JUDGE_SCALE` times it (at most the source's own size) and undone
        on the source shrunk as :data:`WORK_SCALE` says.
    fps
        The source's frame rate, for :data:`MEMORY_S` (None: :data:`DEFAULT_FPS`).
    work_scale
        :data:`WORK_SCALE`, for measuring what it saves.
    """

    def __init__(self, size: tuple[int, int], fps: float | None,
                 work_scale: float = WORK_SCALE):
        self._size = size
        self._judge = (size[0] * JUDGE_SCALE, size[1] * JUDGE_SCALE)
        self._work = (size[0] * work_scale, size[1] * work_scale)
        self._leak = math.exp(-1.0 / ((fps or DEFAULT_FPS) * MEMORY_S))
        self._offset = np.zeros(2)
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        # The last shifts that explained their frames, as many as SHAKE_WINDOW_S holds.
        span = max(2, round((fps or DEFAULT_FPS) * SHAKE_WINDOW_S))
        self._recent: collections.deque[tuple[float, float]] = collections.deque(maxlen=span)

    def step(self, image: np.ndarray) -> np.ndarray:
        """The uint8 gray ``image`` stabilised (the first frame unwarped).

        Returned at its own size, or shrunk by a whole factor (:data:`WORK_SCALE`).
        """
        height, width = image.shape
        factor = shrink_factor((width, height), self._work)
        if factor > 1:
            width, height = width // factor, height // factor
            image = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)
        judge = (min(width, self._judge[0]), min(height, self._judge[1]))
        judged: np.ndarray = (cv2.resize(image, judge, interpolation=cv2.INTER_AREA)
                              if judge != (width, height) else image).astype(np.float32)
        estimated = cv2.resize(judged, self._size, interpolation=cv2.INTER_AREA)
        # Blurred once here, as the next frame's "before" too.
        judged = cv2.GaussianBlur(judged, (0, 0), JUDGE_BLUR)
        last, self._last = self._last, (judged, estimated)
        if last is None or last[0].shape != judged.shape:
            return image
        self._offset *= self._leak
        shift = translation(last[1], estimated)
        if shift is not None:  # in the judged frame's pixels
            shift = (shift[0] * judge[0] / self._size[0], shift[1] * judge[1] / self._size[1])
        if (shift is not None and max(map(abs, shift)) <= MAX_SHIFT * judge[0]
                and explains(last[0], judged, shift)):
            self._recent.append(shift)
            if back_and_forth(np.array(self._recent)):
                self._offset += (shift[0] * width / judge[0], shift[1] * height / judge[1])
        if not self._offset.any():
            return image
        return shifted(image, -self._offset)
