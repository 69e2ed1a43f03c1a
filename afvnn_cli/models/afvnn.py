"""AFVNN + AVCDM as one :class:`~afvnn_cli.models.base.Model`."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from afvnn_cli.avcdm.alarm import AlarmRule, SpikeWindow, collision_alarm, direction_indicator
from afvnn_cli.avcdm.direction import (
    COARSE_SIDE,
    DirectionBlocks,
    block_centres,
    border_margin,
    coarse_block_count,
    expansion_index,
    medulla_centre,
)
from afvnn_cli.avcdm.looming import (
    NO_CONTACT,
    BlockLooming,
    EnteringView,
    GrowthRate,
    LeavingView,
    Persistence,
    RecentValues,
    ViewChange,
    slope_span,
    time_to_contact,
    window_frames,
)
from afvnn_cli.avcdm.spiking import AdaptiveThreshold
from afvnn_cli.avcdm.surface import PatchApproach, SurfaceApproach
from afvnn_cli.core.network import AFVNN, PRIMING_STEPS, NetworkOutput
from afvnn_cli.core.retina import (
    LAYOUT_GRID,
    layout_change,
    pool_photoreceptors,
    shared_change,
)
from afvnn_cli.models.base import PlotStyle, check_frames
from afvnn_cli.models.clock import NetworkClock
from afvnn_cli.params import Params


class AFVNNModel:
    """The paper's system: AFVNN's membrane potential, then AVCDM's spikes and alarms."""

    name = "afvnn"
    table = Params
    style = PlotStyle(potential_label="membrane potential Y_lob")
    columns = (
        "membrane_potential",
        "threshold",
        "spike",
        "direction_h",
        "direction_v",
        "direction_ok",
        "spike_ok",
        "alarm",
    )
    debug_columns: tuple[str, ...] = (
        "lobula_input",
        "lobula_input_norm",
        "medulla_sum",
        "relative_change",
        "history_mean",
        "direction_block",
    )

    #: Per-frame values of alarm_rule 'time-to-contact', for MCAP; only when it is on.
    looming_columns = ("growth_rate", "time_to_contact", "expansion_index")
    #: ... and of its block cue (ttc_local_threshold > 0).
    block_columns = ("block_time_to_contact",)
    #: ... and of its leaving gate (ttc_leaving_gate > 0), seconds (1000: not leaving).
    leaving_columns = ("time_to_leave",)
    #: ... and of its surface cue (ttc_surface_threshold > 0), seconds.
    surface_columns = ("surface_time_to_contact",)
    #: ... and of its patch cue (ttc_patch_threshold > 0), seconds.
    patch_columns = ("patch_time_to_contact",)
    #: Pixels per photoreceptor side (1 or 2), when the retina may pool (retina_pool_below_fps).
    pool_columns = ("retina_pool",)

    def __init__(self, params: Params | None = None, batch: int = 1, *,
                 pool: int | None = None):
        """``pool``: pixels per photoreceptor side; None: as ``retina_pool_below_fps`` says."""
        self.params = params or Params()
        self.batch = batch
        self._pool_override = pool
        self._fps: float | None = None
        self.rule = AlarmRule(self.params.alarm_rule)
        if self.rule is AlarmRule.TIME_TO_CONTACT:
            self.debug_columns = (*type(self).debug_columns, *self.looming_columns)
            if self.params.ttc_local_threshold > 0:
                self.debug_columns = (*self.debug_columns, *self.block_columns)
            if self.params.ttc_leaving_gate > 0:
                self.debug_columns = (*self.debug_columns, *self.leaving_columns)
            if self.params.ttc_surface_threshold > 0:
                self.debug_columns = (*self.debug_columns, *self.surface_columns)
            if self.params.ttc_patch_threshold > 0:
                self.debug_columns = (*self.debug_columns, *self.patch_columns)
        if self.params.retina_pool_below_fps > 0:
            self.debug_columns = (*self.debug_columns, *self.pool_columns)
        self.reset()

    def set_frame_rate(self, fps: float | None) -> None:
        """The source's frame rate, for windows in seconds; None: ``reference_fps``.

        Called before the first frame; it resets the model.
        """
        self._fps = fps
        self.reset()

    @property
    def frame_size(self) -> tuple[int, int]:
        return self.params.width, self.params.height

    def reset(self) -> None:
        P = self.params
        fps = self._fps or P.reference_fps
        l, lam, S_p, N_p = P.l, P.lam, P.S_p, P.N_p
        if P.windows == "seconds":
            # Same spans in seconds as at reference_fps; lambda shrinks as l grows, so
            # the history weights keep their shape (and lambda*l < 1 still holds).
            l, S_p, N_p = (window_frames(n / P.reference_fps, fps) for n in (l, S_p, N_p))
            lam = P.lam * P.l / l
        # Slow video: a coarser retina keeps an image's cells per frame (retina_pool_below_fps).
        self.pool = self._pool_override or (2 if fps < P.retina_pool_below_fps else 1)
        # Frames that repeat step the network slower than the fps says; which retina fits
        # is known once it has stepped a few times, so a pooled twin runs until then.
        self._twin: AFVNNModel | None = None
        if (P.retina_pool_rate == "steps" and self.pool == 1 and P.retina_pool_below_fps > 0
                and self._pool_override is None):
            self._twin = AFVNNModel(P, self.batch, pool=2)
            self._twin.set_frame_rate(self._fps)
        retina = replace(P, width=P.width // self.pool, height=P.height // self.pool,
                         retina_pool_below_fps=0.0)
        self.network = AFVNN(retina, self.batch)
        every = max(1, round(fps / P.reference_fps)) if P.network_rate == "reference" else 1
        self.clock = NetworkClock(every, P.repeat_threshold, fps)
        self._out: NetworkOutput | None = None
        self.threshold = AdaptiveThreshold(l, lam, P.tau, P.eps, P.spike_at_zero, self.batch)
        self.direction = DirectionBlocks(P.A_l, P.B_l, P.dt, P.shunting, P.direction_input)
        self.window = SpikeWindow(S_p, N_p, self.batch)
        span = slope_span(P.growth_window, fps)
        # growth_floor is a sum over the full retina's medulla cells, below their codec
        # noise; a pooled retina's sum of M runs over 1/pool^2 of them, and the unscaled
        # floor would sit above its noise and flatten its rises (an onset's leap among
        # them). ttc_min_level stays a sum: the guard against noise is no looser pooled.
        self._floor = P.growth_floor / self.pool ** 2
        self.growth = GrowthRate(span, fps, self._floor, self.batch)
        # A least-squares slope crosses zero half its span after a symmetric peak, so a
        # turn is read as growth until then (ttc_falling_gate).
        self._falling_frames = max(1, (span - 1) // 2)
        # The brightness steps of the frames the growth slope spans (ttc_flicker_gate), and
        # the changes of their coarse layout (ttc_cut_gate).
        self.flicker = ViewChange(shared_change, 4, span, self.batch)
        self.cuts = ViewChange(layout_change, LAYOUT_GRID, span, self.batch)
        self.leaving = (LeavingView(span, fps, P.ttc_leaving_gate, self.batch)
                        if P.ttc_leaving_gate > 0 else None)
        self.entering = (EnteringView(span, P.ttc_entering_gate, self.batch)
                         if P.ttc_entering_gate > 0 else None)
        self.recent_expansion = RecentValues(window_frames(P.ttc_expansion_window, fps),
                                             self.batch)
        # The whole view's cue and the surface cue each hold their own run of frames.
        def persistence() -> Persistence:
            return Persistence(window_frames(P.ttc_persist, fps), self.batch,
                               P.ttc_persist_steps, P.ttc_persist_share, fps)
        self.persistence = persistence()
        self.blocks = (self._block_cue(span, fps, retina) if self.rule is AlarmRule.TIME_TO_CONTACT
                       and P.ttc_local_threshold > 0 else None)
        self.surface: SurfaceApproach | None = None
        if self.rule is AlarmRule.TIME_TO_CONTACT and P.ttc_surface_threshold > 0:
            self.surface = SurfaceApproach(fps, P.ttc_surface_fit, self.batch)
            self.surface_persistence = persistence()
        self.patch: PatchApproach | None = None
        if self.rule is AlarmRule.TIME_TO_CONTACT and P.ttc_patch_threshold > 0:
            self.patch = PatchApproach(fps, P.ttc_patch_fit, self.batch)
            self.patch_persistence = persistence()

    def _block_cue(self, span: int, fps: float, retina: Params) -> BlockLooming:
        P = self.params
        # Medulla cells of the network's retina (Eq. 5: 3x3 LMCs of 6/8 the retina).
        R, S = retina.height // 4, retina.width // 4
        # The floor and level are the whole view's; an 8x8-cell block holds 64 of its cells.
        share = 64 / (R * S)
        # Coarse blocks where an 8x8 block is under half the view's side: on a pooled
        # 64x64 retina's 16x16 cells the 8x8 blocks already are that size.
        coarse = P.ttc_coarse_blocks and min(R, S) >= 2 * COARSE_SIDE
        return BlockLooming(
            span=span, fps=fps, floor=self._floor * share, level=P.ttc_min_level * share,
            threshold=P.ttc_local_threshold, exponent=P.ttc_exponent,
            gate=P.ttc_local_expansion_gate, radius=P.ttc_local_radius,
            expansion_frames=window_frames(P.ttc_expansion_window, fps),
            persist_frames=window_frames(P.ttc_persist, fps),
            persist_steps=P.ttc_persist_steps, persist_share=P.ttc_persist_share,
            batch=self.batch,
            blocks=len(block_centres(R, S)) + (coarse_block_count(R, S) if coarse else 0),
            coarse=coarse, onset=P.ttc_local_onset_gate)

    def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        """One frame per stream, ``(B, H, W)``, to the record of each stream."""
        check_frames(frames, self.frame_size, self.batch, self.name)
        twin = self._twin.step(frames) if self._twin is not None else None
        record = self._step(frames)
        if twin is not None:
            rate = self.clock.step_rate()
            if rate is not None and rate < self.params.retina_pool_below_fps:
                self._become_twin()
                return twin
            if rate is not None:
                self._twin = None
        return record

    def _become_twin(self) -> None:
        """Go on as the pooled twin, whose state has followed the stream from its start."""
        assert self._twin is not None
        own = self._pool_override
        self.__dict__.update(vars(self._twin))
        self._pool_override = own  # reset() chooses anew

    def _step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        stepped = self.clock.ticks(frames) or self._out is None
        out = self._out
        if stepped or out is None:
            out = self._out = self.network.step(
                frames if self.pool == 1 else pool_photoreceptors(frames, self.pool))
        y = out.membrane_potential
        sigma, spike, y_hat, y_bar = self.threshold.step(y)  # Eq. (8)-(10)
        x_h, x_v, block = self.direction.step(out.m2)  # Eq. (13), (14)
        i_d = direction_indicator(x_h, x_v)  # Eq. (15)
        i_p = self.window.step(spike)  # Eq. (16)
        P = self.params
        i_e = expansion = None
        if self.rule.uses_expansion:
            centres = block_centres(*out.m2.shape[-2:])
            expansion = expansion_index(self.direction.potentials, centres)
            i_e = expansion > P.expansion_threshold
        if self.rule is AlarmRule.TIME_TO_CONTACT:
            assert expansion is not None  # the rule uses the expansion index
            alarm, looming = self._looming_alarm(frames, out, expansion, centres, stepped)
        else:
            alarm = collision_alarm(i_d, i_p, self.rule, i_e)
        drive = out.lobula_drive
        record = {
            "membrane_potential": y.copy(),
            "threshold": sigma,
            "spike": spike.astype(np.int64),
            "direction_h": x_h,
            "direction_v": x_v,
            "direction_ok": i_d.astype(np.int64),
            "spike_ok": i_p.astype(np.int64),
            "alarm": alarm.astype(np.int64),
            "lobula_input": drive,
            "lobula_input_norm": drive / (P.A_P + np.abs(drive)),
            "medulla_sum": out.medulla_sum.copy(),
            "relative_change": y_hat,
            "history_mean": y_bar,
            "direction_block": block.astype(np.int64),
        }
        if self.rule is AlarmRule.TIME_TO_CONTACT:
            record.update(looming)
        if P.retina_pool_below_fps > 0:
            record.update(retina_pool=np.full(self.batch, self.pool, np.int64))
        return record

    def _looming_alarm(self, frames: np.ndarray, out: NetworkOutput, expansion: np.ndarray,
                       centres: np.ndarray, stepped: bool
                       ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The time-to-contact cue's alarm (ours), and its per-frame records in column order.

        The whole view's cue and the block cue, each through the gates that refuse a
        brightness step, an onset, an entry into the view and, at its beginning, a cut
        (docs/model.md).
        """
        P = self.params
        # The network's priming zeros are no measurement: a log slope across them
        # would read the stream's start as an approach.
        primed = self.network.steps > PRIMING_STEPS
        g = self.growth.step(out.medulla_sum) if primed else np.zeros(self.batch)
        ttc = time_to_contact(g, P.ttc_exponent)
        i_t = ((ttc <= P.ttc_threshold) & (out.medulla_sum >= P.ttc_min_level)
               & (self._expansion(expansion) > P.ttc_expansion_gate))
        # Both edge gates read the one centre of activity.
        edges = (medulla_centre(out.medulla)
                 if self.leaving is not None or self.entering is not None else None)
        # An image must arrive before it leaves the view (ttc_leaving_gate).
        leave = (self.leaving.step(*edges)
                 if self.leaving is not None and edges is not None else None)
        if leave is not None:
            i_t &= ttc <= leave
        # A sum that has turned down is not nearing, whatever the slope still reads.
        if P.ttc_falling_gate:
            i_t &= ~self.growth.falling(self._falling_frames)
        # Nor while the latest step collapsed it, before a fall can last (ttc_collapse_gate).
        if P.ttc_collapse_gate > 0:
            i_t &= self.growth.latest_change() >= -np.log(P.ttc_collapse_gate)
        if P.ttc_border_gate > 0:
            i_t &= border_margin(self.direction.potentials, centres,
                                 out.m2.shape[-2:]) >= P.ttc_border_gate
        steady = (self.flicker.step(frames) <= P.ttc_flicker_gate
                  if P.ttc_flicker_gate > 0 else np.ones(self.batch, dtype=bool))
        if P.ttc_onset_gate > 0:
            steady &= self.growth.largest_step() <= np.log(P.ttc_onset_gate)
        # Nor across an image's entry into the view (ttc_entering_gate).
        if self.entering is not None and edges is not None:
            steady &= self.entering.step(*edges)
        # A cut cannot begin an approach; one seen before it goes on (ttc_cut_gate).
        unbroken = (self.cuts.step(frames) <= P.ttc_cut_gate
                    if P.ttc_cut_gate > 0 else None)
        alarm = self.persistence.step(i_t & steady, stepped, unbroken, ttc)
        records = {"growth_rate": g, "time_to_contact": ttc, "expansion_index": expansion}
        if self.blocks is not None:
            block_alarm, records["block_time_to_contact"] = self.blocks.step(
                out.medulla, out.m2, primed, steady, stepped, unbroken, leave)
            alarm = alarm | block_alarm
        if leave is not None:
            records["time_to_leave"] = np.minimum(leave, NO_CONTACT)
        if self.surface is not None:
            # The retina's frames, not the medulla: the cue is the flow, not its energy.
            surface = self.surface.step(frames, stepped)
            alarm = alarm | self.surface_persistence.step(
                (surface <= P.ttc_surface_threshold) & steady, stepped, unbroken, surface)
            records["surface_time_to_contact"] = surface
        if self.patch is not None:
            patch = self.patch.step(frames, stepped)
            alarm = alarm | self.patch_persistence.step(
                (patch <= P.ttc_patch_threshold) & steady, stepped, unbroken, patch)
            records["patch_time_to_contact"] = patch
        return alarm, records

    def _expansion(self, expansion: np.ndarray) -> np.ndarray:
        """The expansion index the gate reads: its mean over ``ttc_expansion_window``.

        One frame's index flickers as an image crosses the direction blocks' tiling; the
        growth it gates is a slope over ``growth_window``.
        """
        if self.params.ttc_expansion_window <= 0:
            return expansion
        return self.recent_expansion.step(expansion).mean(axis=0)
