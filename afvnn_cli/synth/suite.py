"""Named suites: fixed lists of clips (scenario, size, fps, length, parameters) made in one go.

``approach`` holds the constant-speed approaches of issue 14 and their negatives at
320x240, each at 30 and 60 fps over the same 3 s (the same physical motion, so the
60 fps clip has twice the frames); ``classic`` is every original scenario at the
``afvnn synth`` defaults; ``all`` is both. See ``docs/stimuli.md``.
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

_CLASSIC = ("looming", "looming-bright", "ground-approach", "car-approach", "receding",
            "translation-far", "translation-near", "crossing-walker", "static-noise",
            "flicker", "pan")

APPROACH = tuple(
    Entry(f"{stem}_{fps:g}fps", name, APPROACH_SIZE, fps, round(APPROACH_SECONDS * fps),
          params)
    for stem, name, params in _APPROACH for fps in APPROACH_FPS)
CLASSIC = tuple(Entry(name, name, (256, 256), 25.0, 80) for name in _CLASSIC)

SUITES: dict[str, tuple[Entry, ...]] = {
    "approach": APPROACH,
    "classic": CLASSIC,
    "all": CLASSIC + APPROACH,
}


def suite(name: str) -> tuple[Entry, ...]:
    """The entries of suite ``name``.

    Raises
    ------
    SynthError
        Unknown suite (the message lists the known ones).
    """
    try:
        return SUITES[name]
    except KeyError:
        raise SynthError(f"unknown suite {name!r} (known: {', '.join(SUITES)})") from None
