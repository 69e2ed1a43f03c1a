"""Time to contact from the growth of the medulla's summed output (ours, not in the paper).

An object approaching at constant speed subtends an angle ``theta ~ 1 / (t_c - t)``;
whatever its size and contrast, its relative growth rate ``d ln theta / dt`` is the
inverse time to contact (Lee's tau). The medulla's summed output grows as a power of
it, ``sum M ~ (t_c - t)^-n`` (``n`` about 3.5 on constant-speed approaches, because the
correlator is steeply speed-tuned: docs/model.md), so

    g = d ln(sum M) / dt = n / (t_c - t),   time to contact = n / g.

A scale factor of ``sum M`` (object size, contrast, the luminance scale) drops out of
the logarithm's slope; that is why this cue transfers between clips where a threshold
on the membrane potential does not.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from afvnn_cli.avcdm.direction import (
    COARSE_SIDE,
    block_sums,
    coarse_block_sums,
    local_expansion,
)
from afvnn_cli.core.retina import region_means


def window_frames(seconds: float, fps: float, least: int = 1) -> int:
    """Frames needed to cover ``seconds`` at ``fps`` (rounded up), at least ``least``."""
    return max(least, math.ceil(seconds * fps - 1e-9))


def slope_span(seconds: float, fps: float) -> int:
    """Frame instants a slope over ``seconds`` spans: its frames plus one, at least 2."""
    return max(2, round(seconds * fps) + 1)


def slope_weights(span: int, fps: float) -> np.ndarray:
    """Weights of a least-squares slope per second over ``span`` values, oldest first.

    Examples
    --------
    >>> float(slope_weights(3, 10.0) @ np.array([0.0, 1.0, 2.0]))
    10.0
    """
    t = np.arange(span, dtype=np.float64) - (span - 1) / 2
    return t / (t @ t) * fps


class Slope:
    """The least-squares slope per second of the last ``span`` values fed, per element.

    ``values`` holds them oldest first, zeros in place of those not yet fed (so the first
    slopes rise from 0); ``seen`` counts them.

    Examples
    --------
    >>> slope = Slope(span=3, fps=10.0, shape=(1,))
    >>> [float(slope.step(np.array([v]))[0]) for v in (1.0, 2.0, 3.0)]
    [5.0, 10.0, 10.0]
    """

    def __init__(self, span: int, fps: float, shape: tuple[int, ...]):
        self._weights = slope_weights(span, fps)
        self.values = np.zeros((span, *shape))
        self.seen = 0

    @property
    def full(self) -> bool:
        """Whether ``span`` values have come, so the slope spans only values fed."""
        return self.seen >= len(self.values)

    def step(self, value: np.ndarray) -> np.ndarray:
        """Feed one value per element; the slope over the window, per element."""
        self.values[:-1] = self.values[1:]  # oldest first, shifted in place
        self.values[-1] = value
        self.seen += 1
        span = len(self.values)
        return (self._weights @ self.values.reshape(span, -1)).reshape(self.values.shape[1:])


class GrowthRate:
    """``g = d ln(max(sum M, 0) + floor) / dt``: least-squares slope over the last frames.

    The slope of a straight line fitted to the last ``span`` log values, times the
    frame rate, so ``g`` is per second. Until ``span`` frames have been seen it is 0.
    ``floor`` keeps a near-zero sum, where the log is all noise, from reading as growth.

    Examples
    --------
    >>> g = GrowthRate(span=3, fps=10.0, floor=1e-12)
    >>> [round(float(g.step(np.array([np.e ** k]))[0]), 6) for k in range(4)]
    [0.0, 0.0, 10.0, 10.0]
    """

    def __init__(self, span: int, fps: float, floor: float, batch: int = 1):
        if span < 2:
            raise ValueError(f"the growth slope needs at least 2 frames, got {span}")
        self._slope = Slope(span, fps, (batch,))
        # A subnormal floor scaled to a block's share underflows to 0, and log(0) is -inf.
        self._floor = max(floor, np.finfo(np.float64).tiny)

    def step(self, medulla_sum: np.ndarray) -> np.ndarray:
        """Feed ``sum M`` per stream, shape ``(B,)``; returns ``g`` in 1/s, shape ``(B,)``."""
        g = self._slope.step(np.log(np.maximum(medulla_sum, 0.0) + self._floor))
        return g if self._slope.full else np.zeros_like(g)

    @property
    def _logs(self) -> np.ndarray:
        """The logs of the window fed so far, oldest first, ``(frames, B)``."""
        return self._slope.values[len(self._slope.values) - min(self._slope.seen,
                                                                len(self._slope.values)):]

    def largest_step(self) -> np.ndarray:
        """The largest rise of the log from one frame to the next in the window, ``(B,)``.

        0 until two frames have been seen.
        """
        logs = self._logs
        if len(logs) < 2:
            return np.zeros(logs.shape[1])
        return np.diff(logs, axis=0).max(axis=0)

    def latest_change(self) -> np.ndarray:
        """The change of the log at the latest network step, ``(B,)``: the last difference
        in the window that is not 0, since a frame the network's clock holds repeats the
        sum. 0 until there is one.

        Examples
        --------
        >>> g = GrowthRate(span=4, fps=10.0, floor=1e-12)
        >>> changes = []
        >>> for v in (1.0, 4.0, 4.0, 1.0, 1.0):
        ...     _ = g.step(np.array([v]))
        ...     changes.append(round(float(g.latest_change()[0]), 3))
        >>> changes  # ln 4, held, -ln 4, held
        [0.0, 1.386, 1.386, -1.386, -1.386]
        """
        logs = self._logs
        if len(logs) < 2:
            return np.zeros(logs.shape[1])
        diffs = np.diff(logs, axis=0)[::-1]  # newest first
        moved = diffs != 0
        newest = moved.argmax(axis=0)  # the first moved row, or 0 where none moved
        return np.where(moved.any(axis=0), diffs[newest, np.arange(diffs.shape[1])], 0.0)

    def falling(self, frames: int) -> np.ndarray:
        """Whether the sum fell over the last ``frames`` frames and rose on none, ``(B,)``.

        A frame the network's clock holds repeats the sum, neither rise nor fall. False
        until ``frames + 1`` sums have been seen.

        Examples
        --------
        >>> g = GrowthRate(span=5, fps=10.0, floor=1e-12)
        >>> falls = []
        >>> for v in (1.0, 3.0, 2.0, 2.0, 1.0, 1.5):
        ...     _ = g.step(np.array([v]))
        ...     falls.append(bool(g.falling(2)[0]))
        >>> falls  # 3 -> 2 -> 2 and 2 -> 2 -> 1 fell without a rise
        [False, False, False, True, True, False]
        """
        logs = self._logs[-(frames + 1):]
        if len(logs) < frames + 1:
            return np.zeros(logs.shape[1], dtype=bool)
        return (np.diff(logs, axis=0) <= 0).all(axis=0) & (logs[-1] < logs[0])


class LeavingView:
    """How soon the medulla's activity leaves its view, where it is about to (ours).

    An object on a collision course keeps its bearing: its image grows about a point
    that stays put. One passing by drifts outward ever faster, and the correlators'
    steep speed tuning reads that rising image speed as growth (a sum M that grows
    about as fast as an approach's, docs/model.md). Where the centre of activity
    (:func:`~afvnn_cli.avcdm.direction.medulla_centre`) lies within ``margin`` of the
    side from an edge and its least-squares velocity over ``span`` frames carries it
    toward that edge, the time it takes to reach the edge at that velocity; elsewhere
    infinite. A frame with no activity at all (the network's priming steps) keeps the
    last centre; sensor noise is activity, centred in the middle of the view.

    Examples
    --------
    >>> from afvnn_cli.avcdm.direction import medulla_centre
    >>> leaving = LeavingView(span=2, fps=10.0, margin=0.15)
    >>> M = np.zeros((1, 10, 10))
    >>> times = []
    >>> for col in (7, 8, 9):  # the activity steps a tenth of the side outward a frame
    ...     M[:] = 0; M[0, 5, col] = 1.0
    ...     times.append(round(float(leaving.step(*medulla_centre(M))[0]), 3))
    >>> times  # the centre 0.25, 0.35, 0.45 of the side out, at 1 side a second
    [inf, inf, 0.05]
    """

    def __init__(self, span: int, fps: float, margin: float, batch: int = 1):
        self.margin = margin
        self._centres = Slope(span, fps, (batch, 2))

    def step(self, c: np.ndarray, total: np.ndarray) -> np.ndarray:
        """Feed the centre of activity ``(B, 2)`` and its total ``(B,)``, as
        :func:`~afvnn_cli.avcdm.direction.medulla_centre` gives them; seconds to leave the
        view, ``(B,)``."""
        now = np.where((total > 0)[:, None], c, self._centres.values[-1])
        velocity = self._centres.step(now)
        if not self._centres.full:
            return np.full(len(now), np.inf)
        room = 0.5 - np.abs(now)
        outward = np.sign(now) * velocity > 0
        # Outward means a velocity that is not 0, so the quotient is taken only there.
        seconds = np.where(outward & (room < self.margin),
                           room / np.where(outward, np.abs(velocity), 1.0), np.inf)
        return seconds.min(axis=-1)


#: The time to contact reported where the sum does not grow, seconds: "not approaching",
#: finite so that every per-frame value stays a plottable number.
NO_CONTACT = 1000.0


def time_to_contact(g: np.ndarray, exponent: float) -> np.ndarray:
    """``n / g`` in seconds, at most :data:`NO_CONTACT` (also where ``g <= 0``)."""
    # Divide only where the quotient is below the cap: ``n / NO_CONTACT`` underflows to 0
    # for a subnormal n, and dividing by that floor would give inf, not the cap.
    g = np.asarray(g)
    approaching = g * NO_CONTACT > exponent
    out = np.full(g.shape, NO_CONTACT, dtype=np.result_type(g, np.float32))
    np.divide(exponent, g, out=out, where=approaching)
    return out


class Persistence:
    """True where a condition has held for the last ``span`` frames in a row, and since it
    began over at least ``steps`` network steps (at most ``span``; 0: frames alone).

    Between its steps the network's outputs are held (:mod:`afvnn_cli.models.clock`), so
    a frame without a step repeats the last measurement instead of confirming it.

    A run may be refused its start (``start`` False, as across a cut to another shot);
    once begun it goes on while the condition holds.

    With ``share`` > 0, a frame's time to contact shortens the wait: the run needs only
    ``ceil(share * ttc * fps)`` frames where that is fewer than ``span``, and never
    fewer than ``steps`` (nor than 1). A wait that is a fixed time costs a warning more of
    what is left the nearer the contact: 0.1 s is a third of 0.3 s.

    Examples
    --------
    >>> p = Persistence(span=3, steps=2)
    >>> [bool(p.step(np.array([True]), stepped)[0]) for stepped in (True, False, False, True)]
    [False, False, False, True]
    >>> p = Persistence(span=2)
    >>> [bool(p.step(np.array([True]), start=np.array([ok]))[0]) for ok in (False, True, False)]
    [False, False, True]
    >>> p = Persistence(span=6, steps=2, share=0.25, fps=60.0)
    >>> [bool(p.step(np.array([True]), ttc=np.array([t]))[0]) for t in (0.3, 0.2, 0.1)]
    [False, False, True]
    """

    def __init__(self, span: int, batch: int = 1, steps: int = 0, share: float = 0.0,
                 fps: float = 30.0):
        self.span, self.steps = span, min(steps, span)
        self.share, self.fps = share, fps
        self._run = np.zeros(batch, dtype=np.int64)
        self._stepped = np.zeros(batch, dtype=np.int64)

    def step(self, condition: np.ndarray, stepped: bool = True,
             start: np.ndarray | None = None, ttc: np.ndarray | None = None) -> np.ndarray:
        """Feed one frame's condition per stream; ``stepped``: whether the network stepped;
        ``start``: where a run may begin on this frame (None: everywhere); ``ttc``: the
        time to contact the condition read, seconds, for ``share`` (None: ``span``)."""
        if start is not None:
            condition = condition & ((self._run > 0) | start)
        self._run = np.where(condition, self._run + 1, 0)
        self._stepped = np.where(condition, self._stepped + stepped, 0)
        need: np.ndarray | int = self.span
        if self.share > 0 and ttc is not None:
            need = np.clip(np.ceil(self.share * ttc * self.fps - 1e-9), max(1, self.steps),
                           self.span)
        return (self._run >= need) & (self._stepped >= self.steps)


class RecentValues:
    """The values fed over the last ``span`` frames, per stream (fewer until ``span`` came).

    Examples
    --------
    >>> recent = RecentValues(span=2)
    >>> [recent.step(np.array([v])).mean(axis=0).tolist() for v in (1.0, 3.0, 5.0)]
    [[1.0], [2.0], [4.0]]
    """

    def __init__(self, span: int, batch: int = 1):
        self._values = np.zeros((max(1, span), batch))
        self._next = 0
        self._seen = 0

    def step(self, value: np.ndarray) -> np.ndarray:
        """Feed one value per stream, shape ``(B,)``; returns ``(frames, B)``, in no order."""
        self._values[self._next] = value
        self._next = (self._next + 1) % len(self._values)
        self._seen = min(self._seen + 1, len(self._values))
        return self._values[:self._seen]


class EnteringView:
    """Whether the medulla's activity has kept clear of the view's edges (ours).

    An object that comes into the view across its edge raises ``sum M`` as more of it
    comes in, not as it nears: over the network steps of its entry the sum grows as
    steeply as an approach's, and the log slope reads a time to contact of 0.1-0.3 s
    that no onset gate sees when the entry takes more than one step. While it enters,
    the centre of activity (:func:`~afvnn_cli.avcdm.direction.medulla_centre`) lies at
    that edge. So a growth slope counts only once the centre has lain at least
    ``margin`` of the side from every edge on each of the last ``span`` frames, the
    frames the slope spans; a frame with no activity at all keeps that clear.

    Examples
    --------
    >>> from afvnn_cli.avcdm.direction import medulla_centre
    >>> entering = EnteringView(span=2, margin=0.15)
    >>> M = np.zeros((1, 10, 10))
    >>> clear = []
    >>> for col in (0, 3, 4):  # the activity comes in at the left edge, then moves in
    ...     M[:] = 0; M[0, 5, col] = 1.0
    ...     clear.append(bool(entering.step(*medulla_centre(M))[0]))
    >>> clear  # the first two frames' window holds the edge
    [False, False, True]
    """

    def __init__(self, span: int, margin: float, batch: int = 1):
        self.margin = margin
        self._recent = RecentValues(span, batch)

    def step(self, c: np.ndarray, total: np.ndarray) -> np.ndarray:
        """Feed the centre of activity ``(B, 2)`` and its total ``(B,)``, as for
        :class:`LeavingView`; ``(B,)``: True where the window is clear."""
        at_edge = (np.abs(c).max(axis=-1) > 0.5 - self.margin) & (total > 0)
        return np.logical_not(self._recent.step(at_edge).any(axis=0))


class ViewChange:
    """The largest change of the whole view over the last ``span`` frames, per stream.

    Each frame's :func:`~afvnn_cli.core.retina.region_means` on a ``grid x grid`` tiling
    is compared with the last frame's by ``measure(now, before)``, ``(B,)``: a step of
    every region's brightness (``shared_change``, the flicker gate) or a new layout
    (``layout_change``, a cut). Across either, sum M jumps, and a log slope across the
    jump reads as an approach that is not there.
    """

    def __init__(self, measure: Callable[[np.ndarray, np.ndarray], np.ndarray], grid: int,
                 span: int, batch: int = 1):
        self.measure, self.grid = measure, grid
        self._recent = RecentValues(span, batch)
        self._last: np.ndarray | None = None

    def step(self, frames: np.ndarray) -> np.ndarray:
        """Feed one frame per stream, ``(B, H, W)``; the window's largest change, ``(B,)``."""
        regions = region_means(frames, self.grid)
        before = regions if self._last is None else self._last
        self._last = regions
        return self._recent.step(self.measure(regions, before)).max(axis=0)


class BlockLooming:
    """The time-to-contact cue on each direction block's own sum M (ours, not in the paper).

    The whole view's ``sum M`` holds whatever else moves: a street flowing past a moving
    camera, whose own sum rises and falls as much as an obstacle grows, or sensor noise
    spread over every cell. One block of :func:`~afvnn_cli.avcdm.direction.block_sums`
    holds a small object's image with 1/16 of that background. A block's sum grows as
    an object there looms, but also as a texture enters it; so the block counts only
    while the medulla's directions around its centre of activity point outward
    (:func:`~afvnn_cli.avcdm.direction.local_expansion`, averaged over
    ``expansion_frames``), as they do about an expanding image and not in a flow.

    A frame is alarmed once some block has given a time to contact of at most
    ``threshold`` seconds, with its sum at least ``level`` and its expansion above
    ``gate``, for ``persist_frames`` frames in a row (not necessarily the same block).

    With ``coarse``, the blocks of :func:`~afvnn_cli.avcdm.direction.coarse_block_sums`
    count too, 16x16 cells every 8, with their neighbourhood twice ``radius``. An object
    straight ahead, where a collision course puts it, images where four 8x8 blocks meet,
    and outgrows the central offset block once it spans a quarter of the view: its edges
    leave that block, whose sum stops growing where the object's face is uniform, and
    each plain block holds a corner, whose edges sweep through it one way, as a flow's
    do. A coarse block holds the image whole until it spans half the view.
    Their sums are taken per 64 cells, so that one ``floor`` and ``level`` serve both.

    Parameters
    ----------
    span, fps, floor
        Of each block's :class:`GrowthRate`; ``floor`` and ``level`` are for one block.
    level, threshold, exponent, gate, radius
        As above; ``exponent`` is ``n`` of :func:`time_to_contact`.
    expansion_frames, persist_frames, persist_steps, persist_share
        Frames the expansion is averaged over, frames the cue must hold, network steps it
        must hold over, and the share of the time to contact that is wait enough
        (:class:`Persistence`).
    batch, blocks
        Streams, and blocks per stream (the coarse ones included).
    coarse
        Whether the coarse blocks count.
    onset
        A block counts only while no step of its growth window raised its sum (with
        ``floor``) by more than this factor; 0: no such limit. Its sum leaps where an
        object drives into it, and a log slope across the leap reads as an approach.
    """

    def __init__(self, *, span: int, fps: float, floor: float, level: float, threshold: float,
                 exponent: float, gate: float, radius: float, expansion_frames: int,
                 persist_frames: int, persist_steps: int, persist_share: float, batch: int,
                 blocks: int, coarse: bool = False, onset: float = 0.0):
        self.level, self.threshold, self.exponent = level, threshold, exponent
        self.coarse = coarse
        # The largest allowed rise of a block's log sum in one step (None: no limit).
        self._onset = math.log(onset) if onset > 0 else None
        self.gate, self.radius = gate, radius
        self.batch, self.blocks = batch, blocks
        self.growth = GrowthRate(span, fps, floor, batch * blocks)
        self.expansion = RecentValues(expansion_frames, batch * blocks)
        self.persistence = Persistence(persist_frames, batch, persist_steps, persist_share, fps)

    def step(self, M: np.ndarray, m2: np.ndarray, primed: bool, allowed: np.ndarray,
             stepped: bool = True, start: np.ndarray | None = None,
             leave: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Feed one network output per stream.

        Parameters
        ----------
        M, m2
            Medulla output ``(B, R, S)`` and direction potentials ``(B, 2, R, S)``.
        primed
            Whether the network's output measures motion yet (its priming steps are
            zero by construction and are not fed to the growth slope).
        allowed
            ``(B,)``: False where another gate (a flicker) refuses the frame.
        stepped
            Whether the network stepped on this frame (else ``M`` and ``m2`` are held).
        start
            ``(B,)``: where the cue may begin to hold on this frame (:class:`Persistence`).
        leave
            ``(B,)``: seconds until the activity leaves the view (:class:`LeavingView`);
            a block's time to contact must be no longer. None: no such limit.

        Returns
        -------
        alarm, least
            ``(B,)``: the cue's alarm, and the least time to contact over the blocks
            that pass the level and the expansion gate (:data:`NO_CONTACT` if none).
        """
        M64 = M.astype(np.float64)
        sums = block_sums(M64)  # (B, blocks)
        index = local_expansion(m2, M, self.radius)
        if self.coarse:
            sums = np.concatenate([sums, coarse_block_sums(M64) * (64 / COARSE_SIDE ** 2)],
                                  axis=-1)
            index = np.concatenate([index, local_expansion(m2, M, 2 * self.radius, True)],
                                   axis=-1)
        g = (self.growth.step(sums.ravel()) if primed
             else np.zeros(self.batch * self.blocks)).reshape(sums.shape)
        expansion = self.expansion.step(index.ravel())
        outward = expansion.mean(axis=0).reshape(sums.shape) > self.gate
        counts = (sums >= self.level) & outward
        if self._onset is not None:
            counts &= (self.growth.largest_step() <= self._onset).reshape(sums.shape)
        ttc = np.where(counts, time_to_contact(g, self.exponent), NO_CONTACT)
        least = ttc.min(axis=1)
        arrives = least <= self.threshold if leave is None else least <= np.minimum(
            self.threshold, leave)
        alarm = self.persistence.step(arrives & allowed, stepped, start, least)
        return alarm, least
