"""The LGMD baseline of Yue & Rind (2006) as a :class:`~afvnn_cli.models.base.Model`.

Layers P -> E, I -> S -> G -> K -> kappa, a spike threshold, the n_sp-of-n_ts
collision rule and feed-forward inhibition (FFI). Each layer is a small pure
function on ``(B, H, W)`` stacks so that it can be checked by hand; the model
only keeps the two delayed quantities (last luminance, last P layer). A chunk of
one stream's frames can also be stepped at once (:meth:`LgmdModel.step_chunk`): every
layer but the P layer's persistence is feed-forward in time, so the frames of a chunk
form one ``(T, H, W)`` stack.
Reading of the equations and measured behaviour: ``docs/lgmd.md``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import cv2
import numpy as np

from afvnn_cli.avcdm.alarm import SpikeWindow
from afvnn_cli.models.base import PlotStyle, check_frames
from afvnn_cli.models.lgmd_params import LgmdParams

# float64 rounds 1/(1+exp(-x)) to exactly 1 for x > ~36.7; kappa is kept in the
# open interval (0, 1) that the sigmoid promises, so a threshold T_s < 1 stays meaningful.
_KAPPA_MAX = float(np.nextafter(1.0, 0.0))


# Below this omega (a tiny delta_c over a flat S) G is S * Ce divided by omega, not
# multiplied by 1 / omega: S times a huge 1 / omega could overflow float32 before Ce
# brings it back; G itself stays within |S| * C_w.
_SCALE_FLOOR = 1e-30
# OpenCV's output depth for each array precision.
_DEPTH = {np.dtype(np.float64): cv2.CV_64F, np.dtype(np.float32): cv2.CV_32F}
# step_chunk's stacks hold at most this many bytes: a chunk steps in blocks of frames whose
# layers stay in the core's 2 MiB L2 cache. At 128x128 (150 kB a frame in float32) a chunk
# of 16 frames steps as 5 + 5 + 6: ~0.8x the cost of stepping frame by frame, against ~1.0x
# for all 16 at once, whose 2.4 MB of layers spill (docs/performance.md, round 8).
_BLOCK_BYTES = 1 << 20


def _float(x: np.ndarray) -> np.ndarray:
    """``x`` as a float array OpenCV can filter (float64 unless already float32)."""
    if x.dtype in (np.float32, np.float64):
        return x
    return np.asarray(x, dtype=np.float64)


def _like(x: np.ndarray, out: np.ndarray | None) -> np.ndarray:
    return np.empty(x.shape, dtype=x.dtype) if out is None else out


def conv3x3(x: np.ndarray, kernel: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """3x3 correlation of every image of a ``(B, H, W)`` stack, borders replicated.

    Parameters
    ----------
    x
        Stack ``(B, H, W)`` (float32 stays float32, anything else becomes float64).
    kernel
        ``(3, 3)`` weights; ``kernel[1 + du, 1 + dv]`` weighs pixel ``(r + du, c + dv)``.
    out
        Optional array of ``x``'s shape and float dtype to write into.
    """
    x = _float(x)
    out = _like(x, out)
    kernel = np.asarray(kernel, dtype=out.dtype)
    for image, dst in zip(x, out, strict=True):
        cv2.filter2D(image, _DEPTH[out.dtype], kernel, dst=dst, borderType=cv2.BORDER_REPLICATE)
    return out


def pad_rows(x: np.ndarray) -> np.ndarray:
    """Fill the margin rows of a ``(B, H + 2, W)`` stack with copies of each image's edge rows.

    A stack so padded can be filtered by ONE OpenCV call over its ``(B * (H + 2), W)``
    view: an image's inner rows see their replicated neighbours, never the next image.
    Returns ``x``, changed in place.
    """
    x[:, 0] = x[:, 1]
    x[:, -1] = x[:, -2]
    return x


def inner(x: np.ndarray) -> np.ndarray:
    """The images of a padded ``(B, H + 2, W)`` stack without their margin rows, a view."""
    return x[:, 1:-1]


def _rows(x: np.ndarray) -> np.ndarray:
    # A padded stack as one tall image; x is always a whole-image slice of a C-ordered
    # buffer, so this is a view (a copy would lose what OpenCV writes into it).
    return x.reshape(-1, x.shape[-1])


def conv3x3_padded(x: np.ndarray, kernel: np.ndarray, out: np.ndarray) -> np.ndarray:
    """:func:`conv3x3` of every image of a :func:`pad_rows`-padded stack, in one call.

    The inner rows of ``out`` (same shape and float dtype as ``x``) get exactly what
    :func:`conv3x3` gives each inner image alone (OpenCV's 3x3 filter computes each
    pixel from its 3x3 neighbourhood only); its margin rows are left meaningless.
    """
    cv2.filter2D(_rows(x), _DEPTH[out.dtype], np.asarray(kernel, dtype=out.dtype),
                 dst=_rows(out), borderType=cv2.BORDER_REPLICATE)
    return out


def photoreceptor_layer(
    lum: np.ndarray, prev_lum: np.ndarray, prev_p: np.ndarray, persistence: float,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """P layer: ``P_f = L_f - L_(f-1) + persistence * P_(f-1)``.

    Parameters
    ----------
    lum, prev_lum
        Luminance of this and the previous frame, ``(B, H, W)``.
    prev_p
        The P layer of the previous frame (the persistence term), ``(B, H, W)``.
    persistence
        Weight of the previous P layer, in ``[0, 1)``; 0 is a plain frame difference.
    out
        Optional array to write into (not ``prev_p``); the difference is taken in its
        dtype, so ``lum`` and ``prev_lum`` may be uint8 gray levels with a float ``out``.
    """
    p = np.subtract(lum, prev_lum, out=out, dtype=None if out is None else out.dtype)
    if persistence:
        p += persistence * prev_p
    return p


def photoreceptor_chunk(lum: np.ndarray, persistence: float, out: np.ndarray) -> np.ndarray:
    """:func:`photoreceptor_layer` over the ``T`` frames of one stream at once.

    Parameters
    ----------
    lum
        Luminance ``(T + 1, ...)``: ``lum[0]`` is the frame before the chunk; uint8 gray
        levels or ``out``'s float dtype.
    persistence
        As in :func:`photoreceptor_layer`.
    out
        ``(T + 1, ...)`` float: ``out[0]`` holds the P layer of the frame before the chunk;
        ``out[1:]`` gets the chunk's, the same values as frame by frame. ``lum`` and
        ``out`` must be whole images of C-ordered arrays (they are stepped as 2-D views).
    """
    # All T differences in one pass (integer differences are exact in float32).
    cv2.subtract(_rows(lum[1:]), _rows(lum[:-1]), dst=_rows(out[1:]), dtype=_DEPTH[out.dtype])
    if persistence:
        # The one recurrence in time: each P layer needs the one before.
        for t in range(1, len(out)):
            out[t] += persistence * out[t - 1]
    return out


def excitation_layer(p: np.ndarray) -> np.ndarray:
    """E layer: the excitation is the P layer itself, ``E_f = P_f``."""
    return p


def inhibition_layer(prev_p: np.ndarray, kernel: np.ndarray,
                     out: np.ndarray | None = None) -> np.ndarray:
    """I layer: the delayed P layer spread to the 8 neighbours, ``I_f = P_(f-1) * w_I``.

    With the default kernel ``[[1/8, 1/4, 1/8], [1/4, 0, 1/4], [1/8, 1/4, 1/8]]``
    (weights sum to 1.5; the centre does not inhibit itself). Given ``W_I * w_I``
    it yields ``W_I * I_f``, the term :func:`summation_layer` subtracts.
    """
    return conv3x3(prev_p, kernel, out)


def summation_layer(e: np.ndarray, weighted_i: np.ndarray,
                    out: np.ndarray | None = None) -> np.ndarray:
    """S layer: ``S_f = E_f - W_I * I_f`` (signed, so both edge polarities count).

    Takes ``W_I * I_f``: the model folds ``W_I`` into the I layer's kernel, which
    saves a pass over the image.
    """
    return np.subtract(e, weighted_i, out=out)


def grouping_layer(
    s: np.ndarray, c_w: float, delta_c: float, c_de: float, t_de: float,
    out: np.ndarray | None = None, ce: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """G layer: enhance clustered excitation, drop isolated cells.

    ``Ce`` is the 3x3 mean of ``S``; ``omega = delta_c + max|Ce| / C_w`` (one
    value per image); ``G = S * Ce / omega``; cells with ``G * C_de < T_de`` are
    set to 0, the others keep ``G``. As ``T_de >= 0``, a kept cell is never
    negative.

    Parameters
    ----------
    s
        The S layer, ``(B, H, W)`` float.
    out, ce
        Optional arrays of ``s``'s shape and dtype for G and ``Ce``; they may be the
        same array (G then overwrites ``Ce``), not ``s``.

    Returns
    -------
    g
        The thresholded G layer, ``(B, H, W)``.
    omega
        ``(B,)``.
    """
    s = _float(s)
    out, ce = _like(s, out), _like(s, ce)
    omega = np.empty(len(s))
    # G * C_de >= T_de as G > T_de / C_de: equal but at a tie to the last bit.
    keep_above = t_de / c_de
    for b, (image, c, g) in enumerate(zip(s, ce, out, strict=True)):
        cv2.blur(image, (3, 3), dst=c, borderType=cv2.BORDER_REPLICATE)
        w = omega[b] = delta_c + cv2.norm(c, cv2.NORM_INF) / c_w
        if w > _SCALE_FLOOR:
            cv2.multiply(image, c, dst=g, scale=1.0 / w)
        else:
            np.multiply(image, c, out=g)
            np.divide(g, np.float64(w), out=g)
        cv2.threshold(g, keep_above, 0.0, cv2.THRESH_TOZERO, dst=g)
    return out, omega


def lgmd_potential(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """LGMD cell: ``K = sum |G|`` and ``kappa = 1 / (1 + exp(-K / n_cell))``.

    ``n_cell`` is the number of pixels per image. Returns ``(K, kappa)``, each ``(B,)``;
    ``kappa`` lies in ``[0.5, 1)``. ``K`` is summed in float64 whatever ``g``'s precision.
    """
    n_cell = g.shape[1] * g.shape[2]
    k = _sum_abs(_float(g))
    kappa = 1.0 / (1.0 + np.exp(-k / n_cell))
    return k, np.minimum(kappa, _KAPPA_MAX)


def ffi_value(prev_p: np.ndarray) -> np.ndarray:
    """Feed-forward inhibition: ``F_f = sum |P_(f-1)| / n_cell`` per image, ``(B,)``."""
    return _sum_abs(_float(prev_p)) / (prev_p.shape[1] * prev_p.shape[2])


def kept_cells(g: np.ndarray) -> np.ndarray:
    """Cells of each image of the G layer that passed the ``T_de`` test, ``(B,)`` int64."""
    return np.array([cv2.countNonZero(image) for image in g], dtype=np.int64)


def _sum_abs(x: np.ndarray) -> np.ndarray:
    return np.array([cv2.norm(image, cv2.NORM_L1) for image in x])


class LgmdModel:
    """Yue & Rind (2006) LGMD: kappa, spikes, FFI and n_sp-of-n_ts collision alarms.

    Columns: ``membrane_potential`` is kappa, ``threshold`` is T_s, ``spike`` is
    ``kappa >= T_s`` while FFI is off, ``ffi`` is 1 when FFI suppresses spikes,
    ``alarm`` is 1 when at least ``n_sp`` of the last ``n_ts`` frames spiked.

    The layers run in ``params.precision`` in buffers made at the first frame;
    each step swaps the current and delayed luminance and P layer instead of copying.
    :meth:`step_chunk` steps a chunk of one stream's frames at once, to the same records.
    """

    name = "lgmd"
    table = LgmdParams
    style = PlotStyle(alarm_color="#cc79a7", potential_label="LGMD potential κ",
                      threshold_label="spike threshold T_s")
    columns = ("membrane_potential", "threshold", "spike", "ffi", "alarm")
    debug_columns = ("K", "ffi_value", "omega", "kept_cells", "raw_spike")

    def __init__(self, params: LgmdParams | None = None, batch: int = 1):
        if params is not None and not isinstance(params, LgmdParams):
            raise TypeError(f"lgmd needs LgmdParams, got {type(params).__name__}")
        self.params = params or LgmdParams()
        self.batch = batch
        self._dtype = np.dtype(self.params.precision)
        self._weighted_kernel = (self.params.W_I * np.asarray(
            self.params.inhibition_kernel, dtype=np.float64)).astype(self._dtype)
        self.reset()

    @property
    def frame_size(self) -> tuple[int, int]:
        return self.params.width, self.params.height

    def reset(self) -> None:
        self._buf: dict[str, np.ndarray] | None = None
        # step_chunk's scratch stacks: no state lives there between calls.
        self._stacks: dict[str, np.ndarray] | None = None
        self.window = SpikeWindow(self.params.n_ts - 1, self.params.n_sp, self.batch)

    def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        """One frame per stream, ``(B, H, W)`` gray 0-255, to the record of each stream."""
        # Any size works: kappa is normalised by the cell count, a new size starts afresh.
        check_frames(frames, None, self.batch, self.name)
        P = self.params
        b, first, levels = self._state(frames)
        prev_p = b["prev_p"]
        if levels:
            p = photoreceptor_layer(frames, b["last"], prev_p, P.persistence, out=b["p"])
            np.copyto(b["last"], frames)
        else:
            lum = b["lum"]
            np.copyto(lum, frames, casting="unsafe")
            if P.luminance_scale == "unit":
                np.divide(lum, 255.0, out=lum)
            if first:
                # No previous frame: delayed = current, so every difference starts at 0.
                b["prev_lum"][...] = lum
            p = photoreceptor_layer(lum, b["prev_lum"], prev_p, P.persistence, out=b["p"])
            b["lum"], b["prev_lum"] = b["prev_lum"], lum
        e = excitation_layer(p)
        wi = inhibition_layer(prev_p, self._weighted_kernel, out=b["s"])
        s = summation_layer(e, wi, out=b["s"])
        g, omega = grouping_layer(s, P.C_w, P.delta_c, P.C_de, P.T_de, out=b["g"], ce=b["g"])
        k, kappa = lgmd_potential(g)
        record = self._record(k, kappa, ffi_value(prev_p), omega, kept_cells(g),
                              self.window.step)
        b["p"], b["prev_p"] = prev_p, p
        return record

    def step_chunk(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        """``T`` frames of one stream, ``(T, H, W)`` gray 0-255, to their records at once.

        Equals ``T`` calls of :meth:`step` on ``frames[t][None]`` to the last bit, and
        leaves the model in the same state (the two may be mixed), at about 0.8x their
        cost: each layer is one OpenCV or NumPy call on the chunk's stack, or a loop
        over its images of the calls :meth:`step` makes (docs/performance.md, round 8).

        Returns
        -------
        dict
            The keys of :meth:`step`, each an array of shape ``(T,)``.

        Raises
        ------
        ValueError
            The model steps several streams (``batch > 1``), or ``frames`` is not a
            non-empty ``(T, H, W)`` array of gray levels.
        """
        if self.batch != 1:
            raise ValueError(f"{self.name}.step_chunk steps one stream; this model steps "
                             f"{self.batch}: use step")
        if not isinstance(frames, np.ndarray) or frames.ndim != 3 or not len(frames):
            raise ValueError(f"{self.name}.step_chunk needs a NumPy array of shape (frames, "
                             "height, width) of one stream's gray levels, at least one frame")
        check_frames(frames[:1], None, 1, self.name)
        h, w = frames.shape[1:]
        item = self._dtype.itemsize
        lum_item = 1 if self._from_levels(frames) else item
        most = max(1, _BLOCK_BYTES // ((h + 2) * w * (lum_item + 2 * item)))
        # Blocks whose lengths differ by one at most: 16 frames as 5 + 5 + 6, not 7 + 7 + 2.
        blocks = -(-len(frames) // most)
        edges = [len(frames) * i // blocks for i in range(blocks + 1)]
        records = [self._step_block(frames[a:b]) for a, b in itertools.pairwise(edges)]
        if len(records) == 1:
            return records[0]
        return {key: np.concatenate([r[key] for r in records]) for key in records[0]}

    def _step_block(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`step_chunk` of at most a block of frames: the layers as padded stacks.

        The P layer and its delayed copy are one ``(T + 1, H + 2, W)`` stack, so that the
        I layer of all ``T`` frames is one filter over it (:func:`conv3x3_padded`); the
        grouping layer loops over the images with :func:`grouping_layer` (a box blur
        over the whole stack would round differently in float64).
        """
        P = self.params
        n = len(frames)
        b, first, levels = self._state(frames[:1])
        lum, p, wi = self._scratch(frames.shape, levels)
        lum, p, wi = lum[:n + 1], p[:n + 1], wi[:n]
        chunk_lum = inner(lum[1:])
        np.copyto(chunk_lum, frames, casting="unsafe")
        if not levels and P.luminance_scale == "unit":
            np.divide(chunk_lum, 255.0, out=chunk_lum)
        # The frame before the chunk; none before the first: delayed = current.
        inner(lum)[0] = chunk_lum[0] if first else b["last" if levels else "prev_lum"][0]
        inner(p)[0] = b["prev_p"][0]
        pad_rows(p[:1])  # the chunk's P layers get their margins from the luminance's
        p = photoreceptor_chunk(pad_rows(lum), P.persistence, out=p)
        delayed = inner(p[:-1])
        f = ffi_value(delayed)
        wi = conv3x3_padded(p[:-1], self._weighted_kernel, out=wi)
        s = summation_layer(excitation_layer(inner(p[1:])), inner(wi), out=inner(wi))
        # G and Ce go into the delayed P layers, dead once S and F are made: one stack
        # fewer to keep in the cache beside AFVNN's arrays.
        g, omega = grouping_layer(s, P.C_w, P.delta_c, P.C_de, P.T_de, out=delayed, ce=delayed)
        k, kappa = lgmd_potential(g)
        record = self._record(k, kappa, f, omega, kept_cells(g), self._alarms)
        b["prev_p"][0] = inner(p)[-1]
        b["last" if levels else "prev_lum"][0] = inner(lum)[-1]
        return record

    def _state(self, frames: np.ndarray) -> tuple[dict[str, np.ndarray], bool, bool]:
        """The buffers of :meth:`step` for ``frames`` ``(B, H, W)``, made afresh at the first
        frame or a new size; also whether they are new and whether P is taken from
        uint8 gray levels."""
        b = self._buf
        levels = self._from_levels(frames)
        first = b is None or b["p"].shape != frames.shape or ("last" in b) != levels
        if first:
            names = ("p", "prev_p", "s", "g") if levels else ("lum", "prev_lum", "p", "prev_p",
                                                               "s", "g")
            # Four to six images: S overwrites W_I * I and G overwrites Ce (each is dead by
            # then), so that the model stays in cache beside another one (--model afvnn,lgmd).
            b = self._buf = {k: np.zeros(frames.shape, self._dtype) for k in names}
            if levels:
                b["last"] = frames.copy()
        assert b is not None  # made above at the first frame of a size
        return b, first, levels

    def _from_levels(self, frames: np.ndarray) -> bool:
        """Whether P is taken straight from uint8 gray levels: 8-bit frames at the 8-bit scale.

        L_f - L_(f-1) of whole numbers is exact in float32, and the last frame is kept as
        uint8: one float pass and two float images fewer than a float luminance, the same
        P to the last bit.
        """
        return self.params.luminance_scale == "8bit" and frames.dtype == np.uint8

    def _scratch(self, shape: tuple[int, ...], levels: bool) -> tuple[np.ndarray, ...]:
        """step_chunk's stacks for ``shape`` ``(T, H, W)``: luminance and P ``(T + 1, H + 2,
        W)``, W_I * I then S ``(T, H + 2, W)``; kept while the frame size stays."""
        n, h, w = shape
        lum_dtype = np.dtype(np.uint8) if levels else self._dtype
        st = self._stacks
        if (st is None or st["p"].shape[1:] != (h + 2, w) or len(st["wi"]) < n
                or st["lum"].dtype != lum_dtype):
            st = self._stacks = {"lum": np.zeros((n + 1, h + 2, w), lum_dtype),
                                 "p": np.zeros((n + 1, h + 2, w), self._dtype),
                                 "wi": np.zeros((n, h + 2, w), self._dtype)}
        return st["lum"], st["p"], st["wi"]

    def _alarms(self, spike: np.ndarray) -> np.ndarray:
        """The n_sp-of-n_ts window over one stream's successive spikes ``(T,)``."""
        return np.array([self.window.step(one)[0] for one in spike[:, None]])

    def _record(self, k: np.ndarray, kappa: np.ndarray, f: np.ndarray, omega: np.ndarray,
                kept: np.ndarray, alarms: Callable[[np.ndarray], np.ndarray]
                ) -> dict[str, np.ndarray]:
        """The columns from the LGMD cell and FFI; ``alarms`` steps the spike window."""
        P = self.params
        ffi = f >= P.T_FFI
        raw_spike = kappa >= P.T_s
        spike = raw_spike & ~ffi
        alarm = alarms(spike)
        return {
            "membrane_potential": kappa,
            "threshold": np.full(kappa.shape, P.T_s),
            "spike": spike.astype(np.int64),
            "ffi": ffi.astype(np.int64),
            "alarm": alarm.astype(np.int64),
            "K": k,
            "ffi_value": f,
            "omega": omega,
            "kept_cells": kept,
            "raw_spike": raw_spike.astype(np.int64),
        }
