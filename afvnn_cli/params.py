"""The one table of AFVNN/AVCDM parameters, and the machinery every model's table shares.

Every parameter is a field of :class:`Params` whose metadata carries its bounds,
its help text and whether the value is the paper's (Table 1) or ours (the paper
is silent or ambiguous). The YAML loader, the validator, ``afvnn params show``
and the ``--set`` help of the CLI all read this one table. Another model's table
(e.g. :class:`~afvnn_cli.models.lgmd_params.LgmdParams`) is a frozen dataclass
deriving from :class:`ParamTable` with ``_p`` fields; pass its class as ``cls``.
The field machinery itself is :mod:`afvnn_cli.table`, shared with the stimulus
scenarios' tables.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, TypeVar

import yaml

from afvnn_cli.avcdm.alarm import AlarmRule
from afvnn_cli.errors import ParamError
from afvnn_cli.limits import count_values, read_bounded, show
from afvnn_cli.stabilise import CHOICES
from afvnn_cli.table import bound_violation, bounds_text, entry, fields_by_key, key_of

#: A field of a table (:func:`afvnn_cli.table.entry`), under the name the tables use.
_p = entry


T = TypeVar("T", bound="ParamTable")

#: ``gaze_stabilisation`` of every model's table: the frames are made once for all models.
STABILISATION_CHOICES = CHOICES
STABILISATION_HELP = (
    "Before the resize to the model's frames, undo a shaking camera's image shifts: "
    "'translation' warps each decoded frame back by the whole image's shift (OpenCV's ECC) "
    "where that shift explains the frame's change and the shifts go back and forth; 'none' "
    "reads frames as decoded (docs/model.md, Gaze stabilisation). Applied where frames are "
    "made (detect, batch, tune, pipeline.run), not by a model stepped by hand; every model "
    "of a run must agree")
#: ``black_bars`` of every model's table, made where the frames are, as above.
BARS_CHOICES = ("keep", "crop")
BARS_HELP = (
    "Before the resize (and the stabilisation), 'crop' removes black bars around the "
    "picture, as 4:3 footage in a 16:9 file has: pairs of wholly dark rows or columns at "
    "opposite edges, found on the stream's first lit frame and kept; 'keep' reads the "
    "frame whole (docs/model.md, Black bars). Applied where frames are made, as "
    "gaze_stabilisation; every model of a run must agree")
#: The keys of a model's table that say how its frames are made, with their defaults: the
#: frames are made once for all the models of a run (:func:`afvnn_cli.pipeline.view_of`),
#: and once for all the trials of a study.
VIEW_KEYS = {"gaze_stabilisation": "none", "black_bars": "keep"}

#: Most bytes read from a parameter file: a table is a few hundred bytes, and a
#: device or a runaway file (``/dev/zero``) must not fill the memory.
MAX_FILE_BYTES = 1 << 20
#: Most values a file may hold once YAML aliases are expanded (a table has ~40):
#: an alias bomb is a few lines that expand to billions.
MAX_VALUES = 10_000


def _number(value: Any) -> Any:
    """A string Python's ``float()`` reads as a number (``1e-6``: YAML 1.1 says string), as float.

    Anything else is returned as it was, for the type check to judge.
    """
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


class ParamTable:
    """Base of a parameter table: a frozen dataclass of ``_p`` fields, validated when built."""

    def __post_init__(self) -> None:
        validate(self)

    def check(self) -> None:
        """Cross-field rules, run after the per-field bounds; none unless a table adds them."""

    def to_dict(self) -> dict[str, Any]:
        """The table as a YAML-ready mapping, keyed by YAML names."""
        return {yaml_key(f): getattr(self, f.name) for f in fields(self)}  # type: ignore[arg-type]

    def replace(self: T, **changes: Any) -> T:
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]


#: Gates that are a factor of change in one step, a rise or a fall: 0 (off) or more than 1.
FACTOR_GATES = ("ttc_onset_gate", "ttc_local_onset_gate", "ttc_collapse_gate")


@dataclass(frozen=True)
class Params(ParamTable):
    """AFVNN and AVCDM parameters; see ``afvnn_cli/configs/table1.yaml`` and ``docs/model.md``."""

    # --- Table 1 of the paper -------------------------------------------------
    A_l: float = _p(5.0, "Eq. (4), (13), (14): lamina decay coefficient", source="paper",
                    lo=0, lo_open=True)
    B_l: float = _p(10.0, "Eq. (4), (13), (14): lamina maximal activity", source="paper",
                    lo=0, lo_open=True)
    A_P: float = _p(2.0, "Eq. (7): lobula decay coefficient", source="paper", lo=0, lo_open=True)
    B_P: float = _p(2.0, "Eq. (7): lobula amplitude", source="paper", lo=0, lo_open=True)
    l: int = _p(5, "Eq. (6'): history span of the adaptive threshold, frames", source="paper",
                lo=1, hi=1000)
    tau: float = _p(0.25, "Eq. (9): threshold offset tau, 0 < tau <= 0.5", source="paper",
                    lo=0, hi=0.5, lo_open=True)
    S_p: int = _p(8, "Eq. (16): spike window span, frames", source="paper", lo=1, hi=10000)
    N_p: int = _p(5, "Eq. (16): spikes needed in the window, N_p <= S_p", source="paper",
                  lo=1, hi=10000)
    # --- values the paper leaves open ------------------------------------------
    lam: float = _p(0.1, "Eq. (6'): decay of the history weights; needs lambda*l < 1",
                    lo=0, key="lambda")
    w_uv: list[list[float]] = _p(  # noqa: RUF009 - _p returns a field(default_factory=...)
        [[1 / 9] * 3] * 3, "Eq. (2): 3x3 photoreceptor weights (uniform mean)"
    )
    dt: float = _p(1.0, "Eq. (4), (7), (13), (14): ODE time step per frame", lo=0, hi=100,
                   lo_open=True)
    luminance_scale: str = _p("unit", "Eq. (1): gray levels as L = g/255 ('unit') or g ('8bit')",
                              choices=("unit", "8bit"))
    border: str = _p("replicate", "Eq. (3): neighbours outside the lamina grid",
                     choices=("replicate", "zero", "mean-existing"))
    shunting: str = _p(
        "bounded",
        "Eq. (4), (7), (13), (14): 'bounded' -(A+|u|)x + B u, or the paper's 'literal' "
        "-A x + (B-x)u clipped to [-B, B]",
        choices=("bounded", "literal"),
    )
    medulla_sigmoid: str = _p("exp(-m)", "Eq. (6): the sigmoid's exponent as printed is garbled",
                              choices=("exp(-m)", "exp(1-m)"))
    medulla_response: str = _p(
        "signed", "Eq. (5), (6): 'signed' correlator output as printed, or 'rectified' |m_pq| "
        "(motion energy of either direction)", choices=("signed", "rectified"))
    correlator_sign: int = _p(-1, "Eq. (5): +1 as printed (centre(t)*f(neighbour) first), -1 "
                                  "reversed", choices=(1, -1))
    lobula_input: str = _p(
        "level", "Eq. (7): drive the lobula by the change of sum M ('difference', as "
        "printed) or by sum M itself ('level')", choices=("difference", "level"))
    direction_sign: int = _p(-1, "Eq. (12): -1 flips the printed sum so the vector points the "
                                 "way the object moves (v up); +1 as printed", choices=(1, -1))
    direction_input: str = _p(
        "level",
        "Eq. (13), (14): drive the block potential by the change of the block sum "
        "('difference', as printed) or by the sum itself ('level')",
        choices=("difference", "level"),
    )
    alarm_rule: str = _p(
        "direction-and-spikes", "Eq. (17): C = I_D and I_P as printed; 'spikes': C = I_P "
        "alone; 'direction-or-expansion': C = (I_D or I_E) and I_P, I_E = the block "
        "directions point outward (an image expanding anywhere in the view); "
        "'time-to-contact': C = the growth of sum M gives a time to contact <= ttc_threshold "
        "while the view expands (docs/model.md)",
        choices=tuple(rule.value for rule in AlarmRule))
    expansion_threshold: float = _p(
        0.5, "I_E = 1 when the expansion index (mean outward cosine of the block directions, "
        "[-1, 1]) exceeds this; used by alarm_rule 'direction-or-expansion'", lo=0, hi=1,
        hi_open=True)
    ttc_threshold: float = _p(
        0.8, "alarm_rule 'time-to-contact': alarm while the estimated time to contact "
        "n / g is at most this, seconds", lo=0, hi=60, lo_open=True)
    ttc_exponent: float = _p(
        3.5, "n of sum M ~ (time to contact)^-n, measured on constant-speed approaches "
        "(docs/model.md); time to contact = n / g", lo=0, hi=20, lo_open=True)
    growth_window: float = _p(
        0.3, "Span of the least-squares slope g = d ln(sum M+ + growth_floor) / dt, seconds "
        "(at least 2 frames)", lo=0, hi=10, lo_open=True)
    growth_floor: float = _p(
        0.001, "Added to sum M+ before the log, so that a near-zero sum (codec noise) gives "
        "no growth",
        lo=0, hi=1000, lo_open=True)
    ttc_min_level: float = _p(
        0.01, "alarm_rule 'time-to-contact': sum M must be at least this (more than "
        "noise)", lo=0, hi=1000)
    ttc_expansion_gate: float = _p(
        0.0, "alarm_rule 'time-to-contact': the expansion index must exceed this; -1 "
        "switches the gate off", lo=-1, hi=1, hi_open=True)
    ttc_expansion_window: float = _p(
        0.0, "alarm_rule 'time-to-contact': the expansion gate reads the expansion index "
        "averaged over this many seconds (0: the frame's own)", lo=0, hi=10)
    ttc_border_gate: float = _p(
        0.0, "alarm_rule 'time-to-contact': the centre of the block directions' activity "
        "must be at least this far from the medulla's edges, a fraction of its side (an "
        "object entering the view is at its edge; so is an approach off to the side); 0 "
        "switches the gate off", lo=0, hi=0.5, hi_open=True)
    ttc_leaving_gate: float = _p(
        0.0, "alarm_rule 'time-to-contact': no alarm while the centre of the medulla's "
        "activity lies within this fraction of the side from an edge of the medulla's view "
        "and moves toward that edge fast enough to leave before the time to contact read "
        "(an object passing by leaves the view before it would arrive; one on a collision "
        "course keeps its bearing); 0 switches the gate off", lo=0, hi=0.5, hi_open=True)
    ttc_entering_gate: float = _p(
        0.0, "alarm_rule 'time-to-contact': no alarm while the growth window holds a frame "
        "on which the centre of the medulla's activity lay within this fraction of the side "
        "from an edge of the medulla's view (an object coming into the view across its edge "
        "grows as more of it comes in, not as it nears); 0 switches the gate off", lo=0,
        hi=0.5, hi_open=True)
    ttc_falling_gate: bool = _p(
        False, "alarm_rule 'time-to-contact': no alarm of the whole view's cue while sum M "
        "has fallen over the last half of growth_window and risen on none of its frames (a "
        "loom's sum rises to contact; a least-squares slope still reads a rise for half its "
        "span after the sum turned down, as on each stride of a walker)")
    ttc_collapse_gate: float = _p(
        0.0, "alarm_rule 'time-to-contact': no alarm of the whole view's cue while the "
        "network's latest step lowered sum M + growth_floor by more than this factor (a "
        "loom's sum rises to contact: a sum that falls threefold in one step is motion that "
        "stopped or was hidden, which the slope still reads as growth; ttc_falling_gate "
        "waits for a fall to last); 0 switches the gate off, else more than 1", lo=0,
        hi=1e9)
    ttc_flicker_gate: float = _p(
        0.0, "alarm_rule 'time-to-contact': no alarm while the growth window holds a frame "
        "that brightened or darkened every region of the view (a 4x4 grid) by more than this "
        "fraction (a flicker, a light switched, an exposure step: a step, not a growth); 0 "
        "switches the gate off", lo=0, hi=1, hi_open=True)
    ttc_onset_gate: float = _p(
        0.0, "alarm_rule 'time-to-contact': no alarm while the growth window holds a network "
        "step in which sum M + growth_floor grew by more than this factor (an approach's sum "
        "grows 20x in one step only in its last frame: faster is an onset, as of an object "
        "entering the view, not a growth); 0 switches the gate off, else more than 1", lo=0,
        hi=1e9)
    ttc_cut_gate: float = _p(
        0.0, "alarm_rule 'time-to-contact': the cue may not begin while the growth window "
        "holds a frame whose coarse layout (a 16x16 grid of region means, less their mean) "
        "changed by more than this from the last frame's, a fraction of their combined "
        "contrast (a cut to another shot: about 1; motion within a shot: under 0.1); a cue "
        "begun before goes on; 0 switches the gate off",
        lo=0, hi=2, hi_open=True)
    ttc_local_threshold: float = _p(
        0.0, "alarm_rule 'time-to-contact': also alarm while one direction block's own sum M "
        "gives a time to contact of at most this, seconds, and the medulla's directions "
        "around the block point outward (ttc_local_expansion_gate); 0 switches this block "
        "cue off", lo=0, hi=60)
    ttc_local_expansion_gate: float = _p(
        0.65, "the block cue's gate: the medulla's directions within ttc_local_radius cells "
        "of the block's centre of activity must point away from it by more than this "
        "(mean outward cosine, [-1, 1], averaged over ttc_expansion_window)", lo=-1, hi=1,
        hi_open=True)
    ttc_local_radius: float = _p(
        6.0, "the block cue's neighbourhood: medulla cells either way of the block's centre "
        "of activity", lo=0.5, hi=1000)
    ttc_local_onset_gate: float = _p(
        0.0, "the block cue counts a block only while its growth window holds no network "
        "step in which the block's own sum M grew by more than this factor (as "
        "ttc_onset_gate for the whole view: a vehicle driving into a block at the view's "
        "edge while others stay in view, which the whole view's gates do not see); 0 "
        "switches the gate off, else more than 1", lo=0, hi=1e9)
    ttc_coarse_blocks: bool = _p(
        False, "the block cue (ttc_local_threshold) also over blocks of 16x16 medulla cells "
        "every 8 (9 on 32x32 cells), with twice ttc_local_radius: an object straight ahead "
        "images where four 8x8 blocks meet and outgrows the central one at a quarter of "
        "the view's side, a coarse block holds it whole to half; only where the medulla "
        "is at least 32 cells a side (a pooled 64x64 retina's 8x8 blocks are half its side)")
    ttc_surface_threshold: float = _p(
        0.0, "alarm_rule 'time-to-contact': also alarm while the whole view, fitted as a "
        "surface approached head-on (its frame change as an expansion about a point, in "
        "least squares: Horn, Fang & Masaki 2007), gives a time to contact of at most this, "
        "seconds, in every quadrant, about a point well inside the view (a camera flying at a "
        "wall: its texture adds no edges as it nears, so sum M barely grows); 0 switches "
        "this surface cue off", lo=0, hi=60)
    ttc_surface_fit: float = _p(
        0.5, "the surface cue counts only where its fit explains at least this share of the "
        "frame change's energy (a view that translates, rotates, flickers or cuts, or objects "
        "moving about, are not one expansion)", lo=0, hi=1, lo_open=True)
    ttc_patch_threshold: float = _p(
        0.0, "alarm_rule 'time-to-contact': also alarm while one of 3x3 patches of half the "
        "view's side, fitted as the surface cue fits the view, gives a time to contact of at "
        "most this, seconds, in every quadrant of the patch, about a point within half the "
        "patches' spacing of its centre (an object filling part of the view, a car ahead, "
        "on a collision course: it expands about a point inside itself), each patch's rate "
        "the median of its last 5 steps; the fit must explain ttc_patch_fit of the "
        "patch's change; 0 switches this patch cue off", lo=0, hi=60)
    ttc_patch_fit: float = _p(
        0.7, "the patch cue counts a patch only where its fit explains at least this share "
        "of the patch's change (a surface met head-on, a car ahead, is explained nearly "
        "whole; a floor or road passing below, which flows out of the horizon faster the "
        "lower it lies, only partly)", lo=0, hi=1, lo_open=True)
    ttc_persist: float = _p(
        0.1, "alarm_rule 'time-to-contact': the cue must hold this long, seconds (at "
        "least 1 frame)", lo=0, hi=10)
    ttc_persist_steps: int = _p(
        0, "alarm_rule 'time-to-contact': ... and over this many network steps, at most the "
        "frames of ttc_persist (a frame repeat_threshold skips repeats the last measurement "
        "instead of confirming it); 0: frames alone", lo=0, hi=1000)
    ttc_persist_share: float = _p(
        0.0, "alarm_rule 'time-to-contact': the cue need hold no longer than this share of "
        "the time to contact it reads (a wait of 0.1 s is a third of the warning at 0.3 s "
        "to contact), nor for fewer frames than ttc_persist_steps; 0: ttc_persist alone",
        lo=0, hi=1)
    windows: str = _p(
        "frames", "Units of l, S_p, N_p: 'frames' as the paper, or 'seconds': counted at "
        "reference_fps and rescaled to the video's frame rate", choices=("frames", "seconds"))
    reference_fps: float = _p(
        30.0, "Frame rate at which l, S_p, N_p count with windows 'seconds', and the rate "
        "assumed for a source that reports none", lo=0.1, hi=10000)
    network_rate: str = _p(
        "frame", "When Eq. (1)-(14) step: every 'frame' (the paper), or at 'reference' = "
        "reference_fps (every round(fps / reference_fps)-th frame), outputs held between",
        choices=("frame", "reference"))
    retina_pool_below_fps: float = _p(
        0.0, "Below this frame rate, each photoreceptor of Eq. (1) pools 2 x 2 pixels, so "
        "that an image crosses as few medulla cells per frame as at twice the rate "
        "(docs/model.md); 0: never", lo=0, hi=1000)
    retina_pool_rate: str = _p(
        "fps", "The rate retina_pool_below_fps is compared with: the source's 'fps', or the "
        "rate the network 'steps' at while the scene moves (frames skipped by repeat_threshold "
        "do not count: 15 fps content in a 30 fps file steps at 15), judged on its first "
        "steps", choices=("fps", "steps"))
    repeat_threshold: float = _p(
        0.0, "Skip a frame whose mean |difference| from the last frame the network saw is "
        "below this, gray levels 0-255 (a repeated frame); 0: never", lo=0, hi=255)
    spike_at_zero: bool = _p(False, "Eq. (10): whether Y_lob = 0 = threshold counts as a spike")
    precision: str = _p(
        "float32", "Array precision of the retina, lamina and medulla (the lobula and AVCDM "
        "stay float64): 'float32' is ~1.3x faster and changed no decision on 82 clips; "
        "'float64' matches the naive reference to 1e-9, see docs/performance.md",
        choices=("float64", "float32"))
    eps: float = _p(1e-6, "Eq. (8): guard of the denominator Y_lob + Ybar", lo=0, lo_open=True,
                    hi=1)
    width: int = _p(128, "Retina width M in pixels (multiple of 32)", lo=32, hi=4096)
    height: int = _p(128, "Retina height N in pixels (multiple of 32)", lo=32, hi=4096)
    gaze_stabilisation: str = _p("none", STABILISATION_HELP, choices=STABILISATION_CHOICES)
    black_bars: str = _p("keep", BARS_HELP, choices=BARS_CHOICES)

    def check(self) -> None:
        """Cross-field rules of Eq. (6'), (16), the retina size and Eq. (2)."""
        p = self
        if p.lam * p.l >= 1:
            raise ParamError(
                f"parameter 'lambda': lambda*l must be < 1 (got {p.lam}*{p.l} = {p.lam * p.l:g})"
            )
        if p.N_p > p.S_p:
            raise ParamError(f"parameter 'N_p': must be <= S_p ({p.S_p}), got {p.N_p}")
        for key in ("width", "height"):
            if getattr(p, key) % 32:
                raise ParamError(
                    f"parameter '{key}': must be a multiple of 32, got {getattr(p, key)}"
                )
        if p.retina_pool_below_fps > 0 and (p.width % 64 or p.height % 64):
            raise ParamError(
                "parameter 'retina_pool_below_fps': the pooled retina must be a multiple of "
                f"32, so width and height must be multiples of 64 (got {p.width}x{p.height}; "
                "retina_pool_below_fps: 0 keeps the full retina at every frame rate)"
            )
        _check_direction_blocks(p)
        if abs(sum(sum(r) for r in p.w_uv)) < 1e-12:
            raise ParamError("parameter 'w_uv': the weights must not sum to zero")
        for key in FACTOR_GATES:
            if 0 < getattr(p, key) <= 1:
                # A change by a factor of 1 or less is none: the gate would refuse every alarm.
                raise ParamError(
                    f"parameter '{key}': must be 0 (off) or more than 1, a factor, got "
                    f"{getattr(p, key):g}"
                )


yaml_key = key_of


def _check_direction_blocks(p: Params) -> None:
    """A rule that needs the expansion index needs more than one direction block.

    A 32 x 32 retina has 8 x 8 medulla cells, one block of Eq. (13)-(14)'s 8 x 8 sums,
    and the index about the centre of activity of one block is 0 by construction. Then
    'direction-or-expansion' is 'direction-and-spikes' (I_E never 1), and 'time-to-contact'
    with its gate at 0 or above never alarms unless its block cue (ttc_local_threshold)
    is on, which reads each block's own directions instead. retina_pool_below_fps halves
    the retina on slow video, so a 64 x 64 table meets this at run time.
    """
    rule = AlarmRule(p.alarm_rule)
    never = (rule is AlarmRule.TIME_TO_CONTACT and p.ttc_expansion_gate >= 0
             and p.ttc_local_threshold <= 0)
    if not never and rule is not AlarmRule.DIRECTION_OR_EXPANSION:
        return
    pooled = p.retina_pool_below_fps > 0 and (p.width, p.height) == (64, 64)
    if (p.width, p.height) != (32, 32) and not pooled:
        return
    if pooled:
        retina, when = "a 64x64 retina pooled to 32x32 (retina_pool_below_fps)", (
            f"on video slower than {p.retina_pool_below_fps:g} fps ")
        larger = "128x64 or more, retina_pool_below_fps: 0"
    else:
        retina, when, larger = "a 32x32 retina", "", "64x32 or more"
    what = (f"could never alarm; use a retina of {larger}, ttc_expansion_gate: -1 or "
            "ttc_local_threshold > 0" if never
            else f"would be 'direction-and-spikes'; use a retina of {larger}, or that rule")
    raise ParamError(
        f"parameter 'alarm_rule': {retina} has one direction block, whose expansion index "
        f"is 0 by construction, so {when}'{p.alarm_rule}' {what}")


def _check_type(key: str, f: dataclasses.Field[Any], value: Any) -> Any:
    kind = f.type
    if kind == "bool":
        if not isinstance(value, bool):
            raise ParamError(f"parameter '{key}': expected true or false, got {show(value)}")
        return value
    if isinstance(value, bool) and kind == "str":
        # YAML 1.1 reads an unquoted yes, no, on or off as true or false.
        raise ParamError(f"parameter '{key}': expected a string, got {show(value)} (YAML "
                         "reads yes, no, on and off as true or false: quote the word)")
    if isinstance(value, bool):
        raise ParamError(f"parameter '{key}': expected a number, got {show(value)}")
    if kind in ("int", "float"):
        value = _number(value)
    if kind == "int":
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if not isinstance(value, int):
            raise ParamError(f"parameter '{key}': expected an integer, got {show(value)}")
        return value
    if kind == "float":
        if not isinstance(value, (int, float)):
            raise ParamError(f"parameter '{key}': expected a number, got {show(value)}")
        if not math.isfinite(value):
            raise ParamError(f"parameter '{key}': must be finite, got {show(value)}")
        return float(value)
    if kind == "str":
        if not isinstance(value, str):
            raise ParamError(f"parameter '{key}': expected a string, got {show(value)}")
        return value
    # the 3x3 weight table
    if isinstance(value, list):
        value = [[_number(v) for v in r] if isinstance(r, list) else r for r in value]
    ok = (
        isinstance(value, list)
        and len(value) == 3
        and all(isinstance(r, list) and len(r) == 3 for r in value)
        and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for r in value
            for v in r
        )
    )
    if not ok:
        raise ParamError(f"parameter '{key}': expected a 3x3 list of numbers, got {show(value)}")
    return [[float(v) for v in r] for r in value]


def check_value(f: dataclasses.Field[Any], value: Any) -> Any:
    """``value`` checked against field ``f``'s type, choices and bounds (not cross-field rules).

    Returns the value as the field's type (an integral float as int, an int as float).
    """
    key, meta = yaml_key(f), f.metadata
    checked = _check_type(key, f, value)
    if meta["choices"] is not None and value not in meta["choices"]:
        allowed = ", ".join(repr(c) for c in meta["choices"])
        raise ParamError(f"parameter '{key}': {show(value)} is not one of {allowed}")
    why = bound_violation(value, meta)
    if why is not None:
        raise ParamError(f"parameter '{key}': {why}, got {show(value)}")
    return checked


def validate(p: ParamTable) -> None:
    """Check every bound and cross-field rule; raise :class:`ParamError` naming the key."""
    for f in fields(p):  # type: ignore[arg-type]
        check_value(f, getattr(p, f.name))
    p.check()


def from_mapping(data: Mapping[str, Any], base: Any = None, cls: type[Any] = Params) -> Any:
    """Build a table from a mapping of YAML keys over ``base``.

    ``base`` defaults to ``cls()`` (for :class:`Params`, the paper's values); when
    given, its own class is used and ``cls`` is ignored.
    """
    if base is not None:
        cls = type(base)
    by_key = fields_by_key(cls)
    changes: dict[str, Any] = {}
    for key, value in data.items():
        if key not in by_key:
            raise ParamError(f"unknown parameter {show(key)} (see 'afvnn params show')")
        f = by_key[key]
        changes[f.name] = _check_type(key, f, value)
    return dataclasses.replace(base if base is not None else cls(), **changes)


#: The parameter tables shipped inside the package, usable by name (``--params literal``).
CONFIG_DIR = Path(__file__).parent / "configs"


def packaged_configs() -> dict[str, Path]:
    """Name -> path of every shipped parameter table (``table1``, ``literal``, ``lgmd``)."""
    return {p.stem: p for p in sorted(CONFIG_DIR.glob("*.yaml"))}


def config_path(path: str | Path) -> Path:
    """A ``--params`` value as a file: an existing path, else a shipped table's name.

    A path that exists always wins, so a file of one's own is never shadowed; a
    bare word (``literal``, or ``literal.yaml``) that is not a file names a
    shipped table.
    """
    path = Path(path)
    if path.exists() or len(path.parts) != 1:
        return path
    return packaged_configs().get(path.name.removesuffix(".yaml"), path)


def load_params(path: str | Path | None, cls: type[Any] = Params) -> Any:
    """Read a parameter YAML, or a shipped table by name, into a ``cls`` table.

    Keys not given keep the table's defaults. ``path`` is a file, or the name of
    a table shipped in the package (:func:`packaged_configs`, e.g. ``"literal"``).

    Raises
    ------
    ParamError
        The file is missing, not YAML, not a mapping, or holds a bad key or value.
    """
    if path is None:
        return cls()
    path = config_path(path)
    if not path.exists() and not path.is_symlink():
        names = ", ".join(packaged_configs())
        raise ParamError(f"parameter file not found: {path} (shipped tables, usable by "
                         f"name: {names})")
    data = read_yaml(path, "parameter file")
    if data is None:
        raise ParamError(f"{path}: the file is empty; give at least one parameter")
    if not isinstance(data, dict):
        raise ParamError(f"{path}: expected a mapping of parameter names to values")
    if count_values(data, MAX_VALUES) > MAX_VALUES:
        raise ParamError(f"{path}: more than {MAX_VALUES} values (YAML aliases expanded); "
                         "not a parameter table")
    try:
        return from_mapping(data, cls=cls)
    except ParamError as exc:
        raise ParamError(f"{path}: {exc}") from None


class _RepeatedKey(yaml.YAMLError):
    def __init__(self, key: Any, line: int):
        super().__init__(f"key {key!r} given twice")
        self.key, self.line = key, line


class _UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a mapping giving one key twice.

    PyYAML keeps the last value without a word; in a parameter table the first one is
    then silently ignored, which is never what was meant.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":  # '<<: *base': later keys override
                continue
            key = self.construct_object(key_node, deep=deep)
            try:
                repeated = key in seen
                seen.add(key)
            except TypeError:  # an unhashable key: PyYAML's own error follows
                continue
            if repeated:
                raise _RepeatedKey(key, key_node.start_mark.line + 1)
        return super().construct_mapping(node, deep=deep)


def read_yaml(path: Path, what: str) -> Any:
    """The YAML document in ``path`` (None when empty); ``what`` names the file in errors.

    Raises
    ------
    ParamError
        Missing, unreadable, too large, not UTF-8, not YAML (the message gives the
        line) or nested too deeply.
    """
    raw = read_bounded(path, MAX_FILE_BYTES, what, ParamError)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ParamError(f"cannot read {what} {path}: not UTF-8 text") from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader: no arbitrary objects
    except _RepeatedKey as exc:
        raise ParamError(f"{path}: {show(exc.key)} given twice (again at line {exc.line})"
                         ) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ParamError(f"{path}: not valid YAML{where}") from None
    except RecursionError:  # PyYAML composes nested lists recursively
        raise ParamError(f"{path}: nested too deeply; not a parameter table") from None


def parse_assignment(text: str) -> tuple[str, Any]:
    """Parse a ``--set KEY=VALUE`` string; VALUE is read as YAML (numbers, lists, words)."""
    if "=" not in text:
        raise ParamError(f"--set expects KEY=VALUE, got {show(text)}")
    key, raw = text.split("=", 1)
    try:
        value = yaml.safe_load(raw)
    except (yaml.YAMLError, RecursionError):
        raise ParamError(f"--set {show(key)}: cannot read value {show(raw)}") from None
    if count_values(value, MAX_VALUES) > MAX_VALUES:
        raise ParamError(f"--set {show(key)}: more than {MAX_VALUES} values (YAML aliases "
                         "expanded)")
    return key.strip(), value


def describe(cls: type[Any] = Params) -> list[tuple[str, str, str, str, str]]:
    """Rows of (key, default, bounds, source, help) of table ``cls``, for ``params show``."""
    rows = []
    defaults = cls()
    for f in fields(cls):
        meta = f.metadata
        rows.append((yaml_key(f), format_value(getattr(defaults, f.name)), bounds_text(meta),
                     meta["source"], meta["help"]))
    return rows


def format_value(value: Any) -> str:
    if isinstance(value, list):
        return "[" + ", ".join("[" + ", ".join(f"{v:.6g}" for v in r) + "]" for r in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)
