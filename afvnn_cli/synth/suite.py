"""Named suites: fixed lists of clips (scenario, size, fps, length, parameters) made in one go.

``approach`` holds the constant-speed approaches of issue 14 and their negatives at
320x240, each at 30 and 60 fps over the same 3 s (the same physical motion, so the
60 fps clip has twice the frames); ``robot`` the same for a ground robot's low
camera in a corridor; ``wall`` a camera flying into a textured wall that fills the
view, with its negatives; ``classic`` is every original scenario at the ``afvnn synth``
defaults; ``all`` is approach, robot and classic, the 55 clips the evaluation figures
were measured on (``wall`` came later, round 25, and is left out so that they stay
reproducible). See ``docs/stimuli.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from afvnn_cli.synth.spec import SynthError


@dataclass(frozen=True)
class Entry:
    """One clip of a suite: ``render(scenario, size=, frames=, fps=, **params)`` to ``stem``."""

    stem: str
    scenario: str
    size: tuple[int, int]
    fps: float
    frames: int
    params: Mapping[str, Any] = field(default_factory=dict)


APPROACH_SIZE = (320, 240)
APPROACH_SECONDS = 3.0
"""Every approach-suite clip lasts 3 s; contact is at 2.7 s (``contact_s`` auto)."""
APPROACH_FPS = (30.0, 60.0)

_DARK: dict[str, Any] = {}
_BRIGHT = {"object_level": 230.0, "bg_level": 45.0, "bg_contrast": 12.0}
_SQUARE = {"shape": "square"}

# (stem, scenario, parameters): each made at every fps of APPROACH_FPS.
_APPROACH: tuple[tuple[str, str, Mapping[str, Any]], ...] = (
    ("ttc_disc_dark", "ttc-looming", _DARK),
    ("ttc_square_dark", "ttc-looming", _SQUARE),
    ("ttc_disc_bright", "ttc-looming", _BRIGHT),
    ("ttc_square_bright", "ttc-looming", {**_SQUARE, **_BRIGHT}),
    ("ttc_disc_offcentre", "ttc-looming", {"cx": 0.25, "cy": 0.35}),
    ("ttc_square_bright_offcentre", "ttc-looming", {**_SQUARE, **_BRIGHT, "cx": 0.7,
                                                    "cy": 0.65}),
    ("ttc_disc_jitter", "ttc-looming", {"shake": 0.008}),
    ("ttc_ground_ball", "ttc-ground", {}),
    ("ego_obstacle", "ego-approach", {}),
    ("ego_stopped_car", "ego-approach", {"speed": 10.0, "object_speed": 0.0,
                                         "object_size": 0.9, "object_height": 1.5}),
    ("ttc_receding", "ttc-receding", {}),
    ("ttc_lateral", "ttc-lateral", {}),
    ("ttc_near_miss", "ttc-near-miss", {}),
    ("ego_cruise", "ego-cruise", {}),
    ("ego_cruise_turning", "ego-cruise", {"yaw_rate": 10.0}),
    ("ego_near_miss", "ego-near-miss", {}),
    ("ego_pan", "ego-cruise", {"speed": 0.0, "yaw_rate": 15.0}),
)

# A ground robot's low camera (0.2 m) in a corridor, the street scaled down: floor
# tape for lane lines, a skirting strip, walls with door frames.
_ROOM = {"speed": 1.2, "cam_height": 0.2, "wall": 1.0, "wall_height": 2.4,
         "lane_half": 0.45, "road_half": 0.85, "post_spacing": 1.5, "texture_tile": 0.8,
         "haze": 15.0, "ground_level": 120.0, "ground_contrast": 25.0,
         "pavement_level": 70.0, "marking_level": 200.0, "facade_level": 170.0,
         "facade_contrast": 20.0, "post_level": 110.0, "sky_level": 230.0, "shake": 0.003}
_POST = {"object_size": 0.08, "object_height": 0.3, "object_speed": 0.0,
         "object_level": 40.0, "window_level": 190.0}

_ROBOT: tuple[tuple[str, str, Mapping[str, Any]], ...] = (
    ("robot_obstacle", "ego-approach", {**_ROOM, **_POST}),
    ("robot_oncoming", "ego-approach", {**_ROOM, **_POST, "speed": 0.6,
                                        "object_speed": 1.0}),
    ("robot_cruise", "ego-cruise", _ROOM),
    ("robot_pass", "ego-near-miss", {**_ROOM, **_POST, "x_offset": 0.3}),
    ("robot_spin", "ego-cruise", {**_ROOM, "speed": 0.0, "yaw_rate": 30.0}),
)

# A drone flying into a wall: nothing but texture, growing everywhere at once.
_WALL: tuple[tuple[str, str, Mapping[str, Any]], ...] = (
    ("wall", "wall-approach", {}),
    ("wall_oblique", "wall-approach", {"focus_x": 0.3, "focus_y": 0.4}),
    ("wall_recede", "wall-recede", {}),
    ("wall_pan", "wall-pan", {}),
)

_CLASSIC = ("looming", "looming-bright", "ground-approach", "car-approach", "receding",
            "translation-far", "translation-near", "crossing-walker", "static-noise",
            "flicker", "pan")



def _timed(settings: tuple[tuple[str, str, Mapping[str, Any]], ...],
           rates: tuple[float, ...] = APPROACH_FPS) -> tuple[Entry, ...]:
    return tuple(Entry(f"{stem}_{fps:g}fps", name, APPROACH_SIZE, fps,
                       round(APPROACH_SECONDS * fps), params)
                 for stem, name, params in settings for fps in rates)


APPROACH = _timed(_APPROACH)
ROBOT = _timed(_ROBOT)
WALL = _timed(_WALL)
#: The suites whose clips last APPROACH_SECONDS at any frame rate (``suite(name, fps=)``).
_TIMED = {"approach": _APPROACH, "robot": _ROBOT, "wall": _WALL}
CLASSIC = tuple(Entry(name, name, (256, 256), 25.0, 80) for name in _CLASSIC)

SUITES: dict[str, tuple[Entry, ...]] = {
    "approach": APPROACH,
    "robot": ROBOT,
    "wall": WALL,
    "classic": CLASSIC,
    "all": CLASSIC + APPROACH + ROBOT,
}


def suite(name: str, fps: float | None = None) -> tuple[Entry, ...]:
    """The entries of suite ``name``; with ``fps``, a timed suite at that rate instead.

    The approach, robot and wall suites are the same motion over the same 3 s at any rate, so
    they can be rendered at a camera's own frame rate (a 25 fps dash cam's): each clip
    once, at ``fps``, named ``STEM_{fps}fps``.

    Raises
    ------
    SynthError
        Unknown suite (the message lists the known ones), ``fps`` for a suite whose
        clips count frames (classic, all), or a rate that is not positive.
    """
    try:
        entries = SUITES[name]
    except KeyError:
        raise SynthError(f"unknown suite {name!r} (known: {', '.join(SUITES)})") from None
    if fps is None:
        return entries
    if name not in _TIMED:
        *rest, last = _TIMED
        raise SynthError(f"--fps applies to the {', '.join(rest)} and {last} suites, whose "
                         f"clips last {APPROACH_SECONDS:g} s at any rate")
    if not fps > 0:
        raise SynthError(f"--fps must be positive, got {fps:g}")
    return _timed(_TIMED[name], (fps,))
