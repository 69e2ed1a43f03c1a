"""AFVNN + AVCDM as one :class:`~afvnn_cli.models.base.Model`."""

from __future__ import annotations

import numpy as np

from afvnn_cli.avcdm.alarm import SpikeWindow, collision_alarm, direction_indicator
from afvnn_cli.avcdm.direction import DirectionBlocks, block_centres, expansion_index
from afvnn_cli.avcdm.spiking import AdaptiveThreshold
from afvnn_cli.core.network import AFVNN
from afvnn_cli.params import Params


class AFVNNModel:
    """The paper's system: AFVNN's membrane potential, then AVCDM's spikes and alarms."""

    name = "afvnn"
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
    debug_columns = (
        "lobula_input",
        "lobula_input_norm",
        "medulla_sum",
        "relative_change",
        "history_mean",
        "direction_block",
    )

    def __init__(self, params: Params | None = None, batch: int = 1):
        self.params = params or Params()
        self.batch = batch
        self.reset()

    def reset(self) -> None:
        P = self.params
        self.network = AFVNN(P, self.batch)
        self.threshold = AdaptiveThreshold(P.l, P.lam, P.tau, P.eps, P.spike_at_zero, self.batch)
        self.direction = DirectionBlocks(P.A_l, P.B_l, P.dt, P.shunting, P.direction_input)
        self.window = SpikeWindow(P.S_p, P.N_p, self.batch)

    def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        """One frame per stream, ``(B, H, W)``, to the record of each stream."""
        out = self.network.step(frames)
        y = out.membrane_potential
        sigma, spike, y_hat, y_bar = self.threshold.step(y)  # Eq. (8)-(10)
        x_h, x_v, block = self.direction.step(out.m2)  # Eq. (13), (14)
        i_d = direction_indicator(x_h, x_v)  # Eq. (15)
        i_p = self.window.step(spike)  # Eq. (16)
        i_e = None
        if self.params.alarm_rule == "direction-or-expansion":
            centres = block_centres(*out.m2.shape[-2:])
            i_e = expansion_index(self.direction.potentials, centres) > (
                self.params.expansion_threshold)
        drive = out.lobula_drive
        return {
            "membrane_potential": y.copy(),
            "threshold": sigma,
            "spike": spike.astype(np.int64),
            "direction_h": x_h,
            "direction_v": x_v,
            "direction_ok": i_d.astype(np.int64),
            "spike_ok": i_p.astype(np.int64),
            "alarm": collision_alarm(i_d, i_p, self.params.alarm_rule, i_e).astype(np.int64),
            "lobula_input": drive,
            "lobula_input_norm": drive / (self.params.A_P + np.abs(drive)),
            "medulla_sum": out.medulla_sum.copy(),
            "relative_change": y_hat,
            "history_mean": y_bar,
            "direction_block": block.astype(np.int64),
        }
