"""The surface cue (ttc_surface_threshold): a whole view fitted as one expansion."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from helpers import looming_frames

from afvnn_cli.avcdm.looming import NO_CONTACT
from afvnn_cli.avcdm.surface import SurfaceApproach, expansion_fit
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import Params, load_params
from afvnn_cli.synth import render


def _scene(seed: int = 0, size: int = 256) -> np.ndarray:
    rng = np.random.default_rng(seed)
    scene = cv2.GaussianBlur(rng.uniform(0, 255, (size, size)), (0, 0), 24)
    return 128 + 40 * (scene - scene.mean()) / scene.std()


def _warp(scene: np.ndarray, M: np.ndarray) -> np.ndarray:
    h, w = scene.shape
    return cv2.warpAffine(scene, np.float32(M), (w, h), flags=cv2.INTER_CUBIC,
                          borderMode=cv2.BORDER_REFLECT)


def _wall(scenario: str, **params: float) -> list[np.ndarray]:
    """45 frames at 30 fps, 128 x 128, of ``afvnn synth``'s wall (``docs/stimuli.md``)."""
    frames, _ = render(scenario, size=(128, 128), frames=45, fps=30.0, **params)
    return list(frames)


def _run(P: Params, frames: list[np.ndarray], fps: float = 30.0) -> dict[str, np.ndarray]:
    model = AFVNNModel(P)
    model.set_frame_rate(fps)
    rows = [model.step(f[None]) for f in frames]
    return {k: np.concatenate([r[k] for r in rows]) for k in rows[0]}


@pytest.mark.parametrize("focus", [(127.5, 127.5), (80.0, 100.0)])
@pytest.mark.parametrize("scale", [1.02, 1.05])
def test_a_scaled_view_gives_its_inverse_time_to_contact(focus: tuple[float, float],
                                                         scale: float) -> None:
    # Scaled by k per step about any point: contact in 1 / ln k steps (the slowest
    # quadrant's, a little longer).
    scene = _scene()
    grown = _warp(scene, cv2.getRotationMatrix2D(focus, 0, scale))
    inverse, explained, _ = expansion_fit(scene[None], grown[None])
    assert 1 / inverse[0] == pytest.approx(1 / np.log(scale), rel=0.1)
    assert explained[0] > 0.8
    # Played backwards, it recedes.
    inverse, _, _ = expansion_fit(grown[None], scene[None])
    assert inverse[0] == pytest.approx(-np.log(scale), rel=0.15)


def test_an_expansion_in_part_of_the_view_is_no_surface() -> None:
    # The lower half scaled, the upper half still (an object before a far background,
    # a facade passed by): the still quadrants expand at no rate.
    scene = _scene(5)
    grown = _warp(scene, cv2.getRotationMatrix2D((127.5, 127.5), 0, 1.05))
    half = np.vstack([scene[:128], grown[128:]])
    inverse, _, _ = expansion_fit(scene[None], half[None])
    assert abs(inverse[0]) < 0.2 * np.log(1.05)


def test_a_shift_a_still_view_and_a_brightness_step_are_no_expansion() -> None:
    scene = _scene(1)
    inverse, explained, _ = expansion_fit(scene[None], _warp(scene, [[1, 0, 3], [0, 1, -2]])[None])
    assert abs(inverse[0]) < 0.003 and explained[0] > 0.9  # the focus terms take it
    inverse, explained, _ = expansion_fit(scene[None], scene[None])
    assert inverse[0] == 0.0 and explained[0] == 1.0
    _, explained, _ = expansion_fit(scene[None], scene[None] + 20.0)
    assert explained[0] < 0.3  # under the shipped ttc_surface_fit, 0.5
    noisy = scene + np.random.default_rng(2).normal(0, 4, scene.shape)
    _, explained, _ = expansion_fit(scene[None], noisy[None])
    assert explained[0] < 0.2


def test_streams_are_fitted_apart() -> None:
    scene = _scene(3)
    grown = _warp(scene, cv2.getRotationMatrix2D((127.5, 127.5), 0, 1.05))
    inverse, _, _ = expansion_fit(np.stack([scene, grown]), np.stack([grown, scene]))
    assert inverse[0] > 0 > inverse[1]


def test_surface_approach_holds_between_steps_and_times_the_gap() -> None:
    # Two frames 2 apart at 30 fps, scaled by 1.05: contact in (2 / 30) / ln 1.05 s.
    scene = _scene(4)
    grown = _warp(scene, cv2.getRotationMatrix2D((127.5, 127.5), 0, 1.05))
    surface = SurfaceApproach(fps=30.0, min_fit=0.5)
    assert surface.step(scene[None], True)[0] == NO_CONTACT
    assert surface.step(scene[None], False)[0] == NO_CONTACT  # held, not measured
    ttc = surface.step(grown[None], True)[0]
    assert ttc == pytest.approx(2 / 30 / np.log(1.05), rel=0.08)
    assert surface.step(grown[None], False)[0] == ttc
    # A fit that explains too little is no contact.
    strict = SurfaceApproach(fps=30.0, min_fit=0.99)
    strict.step(scene[None], True)
    assert strict.step(grown[None], True)[0] == NO_CONTACT


def test_the_surface_cue_warns_a_camera_flying_at_a_wall() -> None:
    # The wall's texture adds no edges as it nears, so sum M's growth reads seconds to
    # contact; the fitted expansion reads it within a fifth, and the cue warns ~25 of
    # the 45 frames before contact at 30 fps.
    frames = _wall("wall-approach", contact_s=1.5)
    P = replace(load_params("forward-camera"), ttc_surface_threshold=0.8)
    out = _run(P, frames)
    first = np.flatnonzero(out["alarm"])
    assert len(first) and first[0] <= 45 - 10, out["alarm"]
    truth = (45 - np.arange(45)) / 30
    measured = out["surface_time_to_contact"][5:40]
    assert np.all(np.abs(measured / truth[5:40] - 1) < 0.3)
    assert np.all(out["time_to_contact"][5:40] > 1.5)  # the growth cue's reading


@pytest.mark.parametrize("scenario,params", [
    ("wall-recede", {"start_s": 1 / 30}),  # the approach above played backwards
    ("wall-pan", {"pan_speed": 2 * 30 / 128}),  # 2 px a frame
])
def test_the_surface_cue_is_quiet_on_a_receding_or_panned_wall(
        scenario: str, params: dict[str, float]) -> None:
    P = replace(load_params("forward-camera"), ttc_surface_threshold=0.8)
    out = _run(P, _wall(scenario, **params))
    assert not out["alarm"].any()
    assert np.all(out["surface_time_to_contact"] >= 5.0)


def test_the_surface_cue_changes_nothing_while_off() -> None:
    frames = looming_frames(n=40, contact=36)
    off = replace(load_params("forward-camera"), ttc_surface_threshold=0.0)
    base = _run(off, frames)
    other = _run(replace(off, ttc_surface_fit=0.9), frames)
    assert "surface_time_to_contact" not in base
    assert base.keys() == other.keys()
    for key in base:
        assert np.array_equal(base[key], other[key]), key
    # On, as forward-camera ships it, it only adds alarms.
    shipped = load_params("forward-camera")
    assert shipped.ttc_surface_threshold == 0.8
    on = _run(shipped, frames)
    assert np.all(on["alarm"] >= base["alarm"])
    for key in base:
        if key != "alarm":
            assert np.array_equal(base[key], on[key]), key
    assert load_params("table1").ttc_surface_threshold == 0


@pytest.mark.parametrize(("focus", "counts"), [((100.0, 110.0), True), ((12.0, 128.0), False),
                                               ((128.0, 244.0), False)])
def test_only_a_view_expanding_about_a_point_well_inside_counts(
        focus: tuple[float, float], counts: bool) -> None:
    # A facade passed obliquely expands about a point at the view's edge or beyond it.
    scene = _scene(6)
    grown = _warp(scene, cv2.getRotationMatrix2D(focus, 0, 1.05))
    _, _, where = expansion_fit(scene[None], grown[None])
    offset = max(abs(focus[0] - 127.5), abs(focus[1] - 127.5)) / 128
    assert where[0] == pytest.approx(offset, abs=0.12)
    surface = SurfaceApproach(fps=30.0, min_fit=0.5)
    surface.step(scene[None], True)
    assert (surface.step(grown[None], True)[0] < NO_CONTACT) == counts
