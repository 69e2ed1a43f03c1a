"""The scenario table and :func:`render`, the one entry point used by the CLI and calibration."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from afvnn_cli.synth import approach, ego, ground, motion, still, timed, wall
from afvnn_cli.synth.spec import Clip, ScenarioSpec, SynthError, build, no_regions

_A = approach.approach_regions

SCENARIOS: dict[str, ScenarioSpec] = {
    spec.name: spec
    for spec in (
        ScenarioSpec("looming", approach.Looming, approach.looming_frames, _A,
                     "dark disc or square approaching head-on over a texture"),
        ScenarioSpec("looming-bright", approach.LoomingBright, approach.looming_frames, _A,
                     "light object approaching over a dark background"),
        ScenarioSpec("ground-approach", ground.GroundApproach, ground.ground_frames, _A,
                     "ball rolling toward a low camera over a floor: grows, moves down"),
        ScenarioSpec("car-approach", ground.CarApproach, ground.car_frames, _A,
                     "car ahead closing in over a road, camera shaking"),
        ScenarioSpec("receding", approach.Receding, approach.receding_frames, no_regions,
                     "time reverse of looming: the object shrinks away"),
        ScenarioSpec("translation-far", motion.TranslationFar, motion.translation_frames,
                     no_regions, "small object crossing slowly at constant size"),
        ScenarioSpec("translation-near", motion.TranslationNear, motion.translation_frames,
                     no_regions, "large object sweeping across fast at constant size"),
        ScenarioSpec("crossing-walker", motion.Walker, motion.walker_frames, no_regions,
                     "tall figure walking slowly across the view"),
        ScenarioSpec("static-noise", still.StaticNoise, still.static_frames, no_regions,
                     "nothing moves; sensor noise only"),
        ScenarioSpec("flicker", still.Flicker, still.flicker_frames, no_regions,
                     "global brightness steps on a still scene"),
        ScenarioSpec("pan", motion.Pan, motion.pan_frames, no_regions,
                     "whole-field motion from a rotating camera"),
        ScenarioSpec("ttc-looming", timed.TimedLooming, timed.looming_frames,
                     timed.approach_regions,
                     "constant-speed approach timed in seconds: tiny until the last frames"),
        ScenarioSpec("ttc-ground", timed.TimedBall, timed.ball_approach_frames,
                     timed.approach_regions,
                     "ball rolling at constant speed toward a low camera, timed in seconds"),
        ScenarioSpec("ego-approach", ego.Obstacle, ego.obstacle_frames, ego.obstacle_regions,
                     "driving down a street toward an obstacle on the camera's path"),
        ScenarioSpec("ttc-receding", timed.TimedReceding, timed.receding_frames, no_regions,
                     "object moving away at constant speed: shrinks as 1/(t0 + t)"),
        ScenarioSpec("ttc-lateral", timed.Passing, timed.passing_frames, no_regions,
                     "object passing sideways at a constant distance"),
        ScenarioSpec("ttc-near-miss", timed.NearMiss, timed.passing_frames, no_regions,
                     "object approaching on a course beside the camera, leaving the view"),
        ScenarioSpec("ego-cruise", ego.Street, ego.cruise_frames, no_regions,
                     "driving down an empty street: the whole scene flows outward"),
        ScenarioSpec("ego-near-miss", ego.PassingObstacle, ego.obstacle_frames, no_regions,
                     "driving down a street as a car in the next lane passes by"),
        ScenarioSpec("wall-approach", wall.WallApproach, wall.approach_frames,
                     wall.wall_regions,
                     "camera flying at constant speed into a textured wall that fills the view"),
        ScenarioSpec("wall-recede", wall.WallRecede, wall.recede_frames, no_regions,
                     "camera backing away from a textured wall: the view shrinks"),
        ScenarioSpec("wall-pan", wall.WallPan, wall.pan_frames, no_regions,
                     "camera turning in front of a textured wall: the view slides"),
    )
}


def clip_settings(size: tuple[int, int], frames: int, fps: float) -> Clip:
    """Check the render settings.

    Raises
    ------
    SynthError
        Width or height odd or outside [16, 4096] (MPEG-4 needs even sizes),
        frames outside [1, 10^6], fps not in (0, 1000].
    """
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError):
        raise SynthError(f"size must be (width, height), got {size!r}") from None
    for what, v in (("width", width), ("height", height)):
        if not 16 <= v <= 4096 or v % 2:
            raise SynthError(f"{what} must be even and in [16, 4096], got {v}")
    if isinstance(frames, bool) or int(frames) != frames or not 1 <= frames <= 10**6:
        raise SynthError(f"frames must be a whole number in [1, 1000000], got {frames!r}")
    if not 0 < float(fps) <= 1000:
        raise SynthError(f"fps must be in (0, 1000], got {fps!r}")
    return Clip(width, height, int(frames), float(fps))


def scenario(name: str) -> ScenarioSpec:
    """Look a scenario up by name.

    Raises
    ------
    SynthError
        The name is unknown (the message lists the known ones).
    """
    try:
        return SCENARIOS[name]
    except KeyError:
        raise SynthError(f"unknown scenario {name!r} (known: {', '.join(SCENARIOS)})") from None


def render(name: str, *, size: tuple[int, int] = (256, 256), frames: int = 80,
           fps: float = 25.0, seed: int = 0,
           **params: Any) -> tuple[Iterator[np.ndarray], list[tuple[int, int]]]:
    """Render scenario ``name``: a lazy stream of frames and its true collision regions.

    Parameters
    ----------
    name
        A key of :data:`SCENARIOS`.
    size
        (width, height) in pixels, both even.
    frames, fps
        Clip length and frame rate (the rate sets the label rule's time scale).
    seed
        Seeds a private ``numpy.random.Generator``: the same arguments give
        byte-identical frames.
    **params
        Fields of the scenario's parameter dataclass (numbers or text).

    Returns
    -------
    frames, regions
        An iterator of ``(height, width)`` uint8 gray frames (one in memory at a
        time) and the collision regions as 0-based inclusive ``(start, end)``;
        ``[]`` for a negative.

    Raises
    ------
    SynthError
        Unknown scenario or parameter, a value out of bounds, or a negative seed.
    """
    spec = scenario(name)
    clip = clip_settings(size, frames, fps)
    p = build(spec.params, params, name)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SynthError(f"seed must be a whole number >= 0, got {seed!r}")
    rng = np.random.default_rng(seed)
    return spec.frames(p, clip, rng), spec.regions(p, clip)
