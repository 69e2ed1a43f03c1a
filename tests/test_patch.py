"""The patch cue (ttc_patch_threshold): the surface fit on patches of the view."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from helpers import looming_frames

from afvnn_cli.avcdm.looming import NO_CONTACT
from afvnn_cli.avcdm.surface import PATCH_STEPS, PatchApproach, SurfaceApproach
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import Params, load_params
from afvnn_cli.synth.registry import render
from afvnn_cli.synth.suite import suite

SIZE = 256
SCALE = 1.05  # per step: contact in 1 / ln 1.05 = 20.5 steps, 0.68 s at 30 fps


def _texture(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(rng.uniform(0, 255, (SIZE, SIZE)), (0, 0), 6)
    return 128 + 60 * (tex - tex.mean()) / tex.std()


def _object_frames(centre: tuple[float, float], focus: tuple[float, float], radius: float,
                   steps: int, background: float = 128.0) -> list[np.ndarray]:
    """A textured disc growing by ``SCALE`` a step about ``focus``, on a uniform view.

    ``focus`` is the point its image expands about: its own centre on a collision course,
    a point beside it on a near miss (its centre then drifts outward as it grows).
    """
    tex = _texture(3)
    y, x = np.mgrid[0:SIZE, 0:SIZE].astype(np.float64)
    frames = []
    for t in range(steps):
        k = SCALE ** t
        cx, cy = (focus[0] + (centre[0] - focus[0]) * k, focus[1] + (centre[1] - focus[1]) * k)
        # The texture rides on the disc: scaled by k about the focus, as its image is.
        M = cv2.getRotationMatrix2D(focus, 0, k)
        grown = cv2.warpAffine(tex, M, (SIZE, SIZE), flags=cv2.INTER_CUBIC,
                               borderMode=cv2.BORDER_REFLECT)
        inside = (x - cx) ** 2 + (y - cy) ** 2 <= (radius * k) ** 2
        frames.append(np.where(inside, grown, background))
    return frames


def _readings(cue: PatchApproach | SurfaceApproach, frames: list[np.ndarray]) -> np.ndarray:
    return np.array([cue.step(f[None], True)[0] for f in frames])


def test_an_object_filling_a_patch_gives_its_time_to_contact() -> None:
    # Off centre, so that the whole view's quadrants do not all hold it: the surface cue
    # reads no contact, a patch reads the object's own.
    frames = _object_frames(centre=(80.0, 176.0), focus=(80.0, 176.0), radius=40.0, steps=9)
    patch = _readings(PatchApproach(fps=30.0, min_fit=0.5), frames)
    # No reading until PATCH_STEPS fits have been made (one frame more).
    assert np.all(patch[:PATCH_STEPS] == NO_CONTACT)
    assert patch[PATCH_STEPS:] == pytest.approx(1 / 30 / np.log(SCALE), rel=0.25)
    assert np.all(_readings(SurfaceApproach(fps=30.0, min_fit=0.5), frames) == NO_CONTACT)


def test_an_object_expanding_about_a_point_beside_it_counts_nowhere() -> None:
    # The same growth, but about a point 3 radii beside the object, as a near miss's image
    # expands about the point the camera heads for: no patch expands about a point inside.
    frames = _object_frames(centre=(104.0, 128.0), focus=(32.0, 128.0), radius=24.0, steps=9)
    assert np.all(_readings(PatchApproach(fps=30.0, min_fit=0.5), frames) == NO_CONTACT)
    # On course for the lens, the same object counts.
    course = _object_frames(centre=(104.0, 128.0), focus=(104.0, 128.0), radius=24.0, steps=9)
    assert _readings(PatchApproach(fps=30.0, min_fit=0.5), course)[-1] < 1.0


def test_a_still_a_shifted_and_a_receding_view_are_no_contact() -> None:
    tex = _texture(4)
    still = [tex] * 8
    shifted = [np.roll(tex, 2 * t, axis=1) for t in range(8)]
    receding = _object_frames(centre=(128.0, 128.0), focus=(128.0, 128.0), radius=60.0,
                              steps=8)[::-1]
    for frames in (still, shifted, receding):
        assert np.all(_readings(PatchApproach(fps=30.0, min_fit=0.5), frames) == NO_CONTACT)


def test_readings_hold_between_steps_and_time_the_gap() -> None:
    # Stepped every other frame at 60 fps: the same growth per step is half the rate.
    frames = _object_frames(centre=(80.0, 176.0), focus=(80.0, 176.0), radius=40.0, steps=9)
    patch = PatchApproach(fps=60.0, min_fit=0.5)
    readings = []
    for f in frames:
        readings.append(patch.step(f[None], True)[0])
        readings.append(patch.step(f[None], False)[0])  # held, not measured
    assert readings[-1] == readings[-2]
    assert readings[-1] == pytest.approx(2 / 60 / np.log(SCALE), rel=0.25)


def test_a_floor_passing_below_a_low_camera_is_not_a_surface_met_head_on() -> None:
    # The robot suite's cruise (seed 6, 60 fps; the network steps every other frame): the
    # corridor floor, 0.5-1 s before a 0.2 m camera, flows out of the horizon faster the
    # lower it lies, a translation, an expansion and a shear at once. The expansion fits
    # of some patches explain 0.5-0.68 of their change and read 0.56-0.74 s; a car met
    # head-on is explained 0.72-0.84 (docs/model.md).
    (entry,) = [e for e in suite("robot", fps=60.0) if e.stem.startswith("robot_cruise")]
    stream, _ = render(entry.scenario, size=entry.size, frames=30, fps=entry.fps, seed=6,
                       **entry.params)
    frames = [cv2.resize(f, (128, 128), interpolation=cv2.INTER_AREA) for f in stream]

    def nearest(min_fit: float) -> float:
        patch = PatchApproach(fps=60.0, min_fit=min_fit)
        return min(patch.step(f[None], i % 2 == 0)[0] for i, f in enumerate(frames))

    assert nearest(0.5) < 0.8  # would alarm at the cue's 0.8 s
    assert nearest(load_params("forward-camera").ttc_patch_fit) == NO_CONTACT


def _run(P: Params, frames: list[np.ndarray], fps: float = 30.0) -> dict[str, np.ndarray]:
    model = AFVNNModel(P)
    model.set_frame_rate(fps)
    rows = [model.step(f[None]) for f in frames]
    return {k: np.concatenate([r[k] for r in rows]) for k in rows[0]}


def test_the_patch_cue_changes_nothing_while_off_and_only_adds_alarms_on() -> None:
    frames = looming_frames(n=40, contact=36)
    shipped = load_params("forward-camera")
    # On in forward-camera since round 27; the paper's table has no such cue.
    assert shipped.ttc_patch_threshold == 0.8 and load_params("table1").ttc_patch_threshold == 0
    base = _run(replace(shipped, ttc_patch_threshold=0.0), frames)
    assert "patch_time_to_contact" not in base
    on = _run(shipped, frames)
    assert np.all(on["alarm"] >= base["alarm"])
    for key in base:
        if key != "alarm":
            assert np.array_equal(base[key], on[key]), key
    assert np.all(np.isfinite(on["patch_time_to_contact"]))
    assert on["patch_time_to_contact"].min() < 1.0  # the disc fills a patch near contact
    # ttc_patch_fit is the patches' own: asking a fit no noisy change meets reads nothing.
    strict = _run(replace(shipped, ttc_patch_fit=0.999), frames)
    assert np.all(strict["patch_time_to_contact"] == NO_CONTACT)
