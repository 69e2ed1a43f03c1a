"""Time to contact with a surface that fills the view (ours, not in the paper).

A camera flying at a wall sees the whole view expand. The medulla's summed output then
barely grows: the wall's texture has detail at every scale, so no edges are added as it
nears, and the correlators' speed tuning levels off as the flow speeds up. The growth
cue (:mod:`~afvnn_cli.avcdm.looming`), which reads ``sum M ~ tau^-3.5``, estimates
2-3.5 s a third of a second before contact (docs/model.md).

The image of a plane approached head-on is scaled about the point it heads for, at the
rate ``1 / tau`` whatever its texture: the flow is ``u = C (x - x_0)`` with ``C`` the
inverse time to contact in steps. With brightness constancy, ``I_t + grad I . u = 0``,
so over the whole view

    I_t + C (x I_x + y I_y) + A I_x + B I_y = 0

is linear in ``C`` and the focus terms ``A = -C x_0``, ``B = -C y_0``, and least
squares gives them directly (Horn, Fang & Masaki 2007, "Time to contact relative to a
planar surface"). Each quadrant of the view gets its own ``C`` and the view one ``A``,
``B``, and the slowest quadrant's rate counts: a surface faced head-on expands alike in
all four, while a facade passed by obliquely expands fast on its side and slowly toward
the far street, and an object before a far background expands in the quadrants it
covers only. A view that translates or pans is fitted by ``A`` and ``B`` with ``C`` near
0, a receding one by ``C < 0``; a change that no expansion explains (a cut, a flicker,
noise, objects moving about) leaves most of ``I_t`` as residual, and the fit's explained
share says so. On a coarse grid the flow stays under a few cells per step up to the
last frames, where the gradients' linearisation holds.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from afvnn_cli.avcdm.looming import NO_CONTACT, RecentValues
from afvnn_cli.core.retina import region_means

#: The point the view expands about must lie this far from the centre at most, in half
#: sides: clear of the outer 0.15 of the side, the band of the leaving and entering gates.
#: A facade passed obliquely by a turning car expands about a point 0.86-1.2 half sides
#: out (docs/model.md).
FOCUS_LIMIT = 0.7
#: Side of the grid the fit runs on: 32 x 32 keeps the flow of a surface 0.2 s away
#: under ~2 cells a step at 30 fps, where the fit still holds (docs/model.md).
SIDE = 32
#: The patch cue's grid: twice the surface cue's, so that each patch, half the view's
#: side, is fitted on as many cells (:data:`SIDE`) as the whole view is.
PATCH_GRID = 2 * SIDE
#: Patches start every this many cells each way: 3 x 3 patches of half the view's side.
PATCH_STRIDE = SIDE // 2
#: A patch must expand about a point within this of its centre, in half sides. Half the
#: stride over half the side: every point of the view's middle lies that close to some
#: patch's centre, so an image on a collision course, which expands about a point inside
#: itself, always has a patch; a near miss's or an overtaking car's expands about a point
#: beside it (docs/model.md).
PATCH_FOCUS_LIMIT = PATCH_STRIDE / SIDE
#: Each patch's expansion rate is the median of its last this many steps: a frame that a
#: rate converter repeated, which the clock did not skip under the codec's noise, fits a
#: rate of 0, and one step's fit swings with the noise (docs/model.md).
PATCH_STEPS = 5


def expansion_fit(before: np.ndarray, now: np.ndarray, side: int = SIDE
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inverse time to contact per step of a pure expansion fitted to two frames.

    Parameters
    ----------
    before, now
        Frames ``(B, H, W)``, one per stream, gray levels.
    side
        Both are resized to ``side x side`` (area mean) and blurred (sigma 1 cell).

    Returns
    -------
    inverse, explained, focus
        The slowest quadrant's ``C`` per stream, ``(B,)``, in 1 / steps (> 0: expanding);
        the share of the frame change's energy the fit explains, in ``(-inf, 1]`` (1
        where the frames are equal); and how far the point the view expands about lies
        from the centre, in half sides along the farther axis (> 1: outside the view;
        inf where the view does not expand).

    Examples
    --------
    A texture scaled by 1.05 about the centre is an approach 1 / ln(1.05) ~ 20.5 steps
    from contact; shifted instead, it does not expand:

    >>> rng = np.random.default_rng(0)
    >>> scene = cv2.GaussianBlur(rng.uniform(0, 255, (256, 256)), (0, 0), 24)
    >>> scene = 128 + 40 * (scene - scene.mean()) / scene.std()
    >>> def warp(M):
    ...     return cv2.warpAffine(scene, np.float32(M), (256, 256), flags=cv2.INTER_CUBIC,
    ...                           borderMode=cv2.BORDER_REFLECT)[None]
    >>> inverse, explained, focus = expansion_fit(scene[None], warp(
    ...     cv2.getRotationMatrix2D((127.5, 127.5), 0, 1.05)))
    >>> bool(abs(1 / inverse[0] - 20.5) < 2), bool(explained[0] > 0.8), bool(focus[0] < 0.1)
    (True, True, True)
    >>> inverse, explained, _ = expansion_fit(scene[None], warp([[1, 0, 3], [0, 1, -2]]))
    >>> bool(abs(inverse[0]) < 0.005), bool(explained[0] > 0.9)
    (True, True)
    """
    return _fit(coarse(before, side), coarse(now, side))


def coarse(frames: np.ndarray, side: int = SIDE) -> np.ndarray:
    """Frames ``(B, H, W)`` resized to ``side x side`` by area means, blurred (sigma 1 cell)."""
    # The means are float32 values (region_means resizes in float32), so the blur is too.
    means = region_means(frames, side).astype(np.float32).reshape(len(frames), side, side)
    return np.stack([cv2.GaussianBlur(m, (0, 0), 1.0) for m in means]).astype(np.float64)


@lru_cache(maxsize=4)
def _layout(side: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell coordinates from the view's centre, x and y."""
    y, x = np.mgrid[0:side, 0:side].astype(np.float64) - (side - 1) / 2
    return x, y


def _quadrant_sums(image: np.ndarray) -> np.ndarray:
    """``(B, side, side)`` to the sums over its quadrants, ``(B, 4)``: top left, top right,
    bottom left, bottom right."""
    n, side = len(image), image.shape[-1]
    return image.reshape(n, 2, side // 2, 2, side // 2).sum(axis=(2, 4)).reshape(n, 4)


def _fit(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`expansion_fit` on frames already made :func:`coarse`."""
    x, y = _layout(a.shape[-1])
    mean = (a + b) / 2
    # Sobel / 8: the central difference per cell, smoothed across it.
    gx = np.stack([cv2.Sobel(m, cv2.CV_64F, 1, 0, ksize=3) for m in mean]) / 8
    gy = np.stack([cv2.Sobel(m, cv2.CV_64F, 0, 1, ksize=3) for m in mean]) / 8
    radial, it = x * gx + y * gy, b - a
    # One expansion rate per quadrant, one translation for the view: a surface faced
    # head-on expands alike in all four, a slanted one (a facade passed by) or an
    # object before a far background does not. The unknowns (C_1..C_4, A, B); the
    # quadrants are disjoint, so the normal equations are sums over them.
    n = len(a)
    normal = np.zeros((n, 6, 6))
    quadrant = np.arange(4)
    normal[:, quadrant, quadrant] = _quadrant_sums(radial * radial)
    normal[:, quadrant, 4] = normal[:, 4, quadrant] = _quadrant_sums(radial * gx)
    normal[:, quadrant, 5] = normal[:, 5, quadrant] = _quadrant_sums(radial * gy)
    normal[:, 4, 4] = (gx * gx).sum(axis=(1, 2))
    normal[:, 5, 5] = (gy * gy).sum(axis=(1, 2))
    normal[:, 4, 5] = normal[:, 5, 4] = (gx * gy).sum(axis=(1, 2))
    right = -np.concatenate([_quadrant_sums(radial * it), (gx * it).sum(axis=(1, 2))[:, None],
                             (gy * it).sum(axis=(1, 2))[:, None]], axis=1)
    # A blank quadrant has no gradient to fit: the ridge makes its rate 0.
    ridge = 1e-9 * (np.trace(normal, axis1=1, axis2=2) + 1e-12)
    solution = np.linalg.solve(normal + ridge[:, None, None] * np.eye(6), right[..., None])[..., 0]
    energy = (it * it).sum(axis=(1, 2))
    # Least squares leaves |I_t|^2 - solution . right of the change unexplained.
    left = energy - (solution * right).sum(axis=1)
    explained = np.where(energy > 0, 1 - left / np.where(energy > 0, energy, 1), 1.0)
    rates = solution[:, :4]
    # The point the view expands about, x0 = -A / C, in half sides from the centre.
    mean_rate = rates.mean(axis=1)
    safe = np.where(mean_rate > 0, mean_rate, 1.0)
    focus = np.where(mean_rate > 0, np.abs(solution[:, 4:]).max(axis=1) / safe
                     / (a.shape[-1] / 2), np.inf)
    return rates.min(axis=1), explained, focus


class _BetweenSteps:
    """A reading fitted between the frames of two network steps and held between them.

    Subclasses make a step's frames into what they fit (:meth:`_prepare`), and read the
    time to contact, seconds per stream, from two steps' prepared frames that lie
    ``frames`` source frames apart (:meth:`_read`).
    """

    def __init__(self, fps: float, min_fit: float, batch: int = 1):
        self.fps, self.min_fit, self.batch = fps, min_fit, batch
        self._before: np.ndarray | None = None
        self._since = 0  # frames since the last step
        self._ttc = np.full(batch, NO_CONTACT)

    def step(self, frames: np.ndarray, stepped: bool) -> np.ndarray:
        """Feed one frame per stream ``(B, H, W)``; ``stepped``: the network stepped on it."""
        self._since += 1
        if not stepped:
            return self._ttc
        now = self._prepare(frames)
        if self._before is not None:
            self._ttc = np.minimum(self._read(self._before, now, self._since), NO_CONTACT)
        self._before, self._since = now, 0
        return self._ttc

    def _prepare(self, frames: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _read(self, before: np.ndarray, now: np.ndarray, frames: int) -> np.ndarray:
        raise NotImplementedError


class SurfaceApproach(_BetweenSteps):
    """Time to contact of the whole view as a surface, seconds, one value per stream.

    Fitted (:func:`expansion_fit`) between the frames of two network steps, and held
    on the frames between them; :data:`NO_CONTACT` where the view does not expand, the
    fit explains less than ``min_fit`` of the change, or the point the view expands about
    lies farther than :data:`FOCUS_LIMIT` from its centre.

    Examples
    --------
    >>> surface = SurfaceApproach(fps=30.0, min_fit=0.5)
    >>> still = np.full((1, 64, 64), 128, np.uint8)
    >>> [float(surface.step(still, True)[0]) for _ in range(2)]
    [1000.0, 1000.0]
    """

    def _prepare(self, frames: np.ndarray) -> np.ndarray:
        return coarse(frames)

    def _read(self, before: np.ndarray, now: np.ndarray, frames: int) -> np.ndarray:
        inverse, explained, focus = _fit(before, now)
        seconds = frames / self.fps  # the steps' time apart
        # A surface met head-on expands about a point well inside the view; one passed
        # obliquely, as a facade beside a turning car, about one at its edge or beyond.
        ok = (inverse > 0) & (explained >= self.min_fit) & (focus <= FOCUS_LIMIT)
        return np.where(ok, seconds / np.where(ok, inverse, 1.0), NO_CONTACT)


def patches(image: np.ndarray, side: int = SIDE, stride: int = PATCH_STRIDE) -> np.ndarray:
    """The ``side x side`` patches of ``(B, n, n)`` images, every ``stride`` cells each way,
    row-major: ``(B, patches, side, side)``.

    Examples
    --------
    >>> image = np.arange(64 * 64, dtype=float).reshape(1, 64, 64)
    >>> windows = patches(image)
    >>> windows.shape, bool((windows[0, 4] == image[0, 16:48, 16:48]).all())
    ((1, 9, 32, 32), True)
    """
    starts = _starts(image.shape[-1], side, stride)
    return np.stack([image[:, y:y + side, x:x + side] for y in starts for x in starts], axis=1)


def _starts(n: int, side: int = SIDE, stride: int = PATCH_STRIDE) -> range:
    """Where :func:`patches` of ``side`` cells start, every ``stride``, along ``n`` cells."""
    return range(0, n - side + 1, stride)


class PatchApproach(_BetweenSteps):
    """Time to contact of the nearest patch of the view fitted as a surface, seconds.

    The surface cue (:class:`SurfaceApproach`) fitted on each of 3 x 3 patches of half the
    view's side (:func:`patches` of the frames made :func:`coarse` on :data:`PATCH_GRID`
    cells): an object that fills part of the view, as a car ahead does, expands as a
    surface there while the rest of the view does not. A patch counts where its fit
    explains at least ``min_fit`` of its change, expands in all four of its quadrants and
    about a point within :data:`PATCH_FOCUS_LIMIT` of its centre; its rate is the median
    of its last :data:`PATCH_STEPS` steps (none until that many), and the fastest patch's
    gives the time to contact (:data:`NO_CONTACT` where none expands).

    Examples
    --------
    >>> patch = PatchApproach(fps=30.0, min_fit=0.5)
    >>> still = np.full((1, 128, 128), 128, np.uint8)
    >>> [float(patch.step(still, True)[0]) for _ in range(2)]
    [1000.0, 1000.0]
    """

    def __init__(self, fps: float, min_fit: float, batch: int = 1):
        super().__init__(fps, min_fit, batch)
        self._count = len(_starts(PATCH_GRID)) ** 2
        self._rates = RecentValues(PATCH_STEPS, batch * self._count)

    def _prepare(self, frames: np.ndarray) -> np.ndarray:
        return patches(coarse(frames, PATCH_GRID)).reshape(-1, SIDE, SIDE)

    def _read(self, before: np.ndarray, now: np.ndarray, frames: int) -> np.ndarray:
        inverse, explained, focus = _fit(before, now)
        ok = (inverse > 0) & (explained >= self.min_fit) & (focus <= PATCH_FOCUS_LIMIT)
        # Per frame, whatever the steps' time apart: the median must not mix units.
        recent = self._rates.step(np.where(ok, inverse, 0.0) / frames)
        # No reading until the median spans its steps: the first fits of a stream would
        # rest on one or two.
        if len(recent) < PATCH_STEPS:
            return np.full(self.batch, NO_CONTACT)
        middle = PATCH_STEPS // 2  # an odd count: the median is the middle value
        fastest = np.partition(recent, middle, axis=0)[middle].reshape(
            self.batch, self._count).max(axis=1)
        return np.where(fastest > 0, 1 / (np.where(fastest > 0, fastest, 1.0) * self.fps),
                        NO_CONTACT)
