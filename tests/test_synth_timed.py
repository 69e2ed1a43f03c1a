"""Approaches timed in seconds, forward ego-motion, their negatives and ``--suite``."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from afvnn_cli.cli.main import cli
from afvnn_cli.labels import read_labels
from afvnn_cli.synth import SCENARIOS, render
from afvnn_cli.synth import suite as suite_module
from afvnn_cli.synth.mipmap import Mipmap, band
from afvnn_cli.synth.spec import Clip
from afvnn_cli.synth.suite import ROBOT, SUITES, Entry, suite
from afvnn_cli.synth.timed import focal

FLAT = {"noise": 0.0, "background": "uniform", "bg_level": 200.0, "object_level": 0.0}
AREA = {"disc": math.pi, "square": 4.0}


def frames_of(name: str, **kwargs: object) -> list[np.ndarray]:
    stream, _ = render(name, **kwargs)
    return list(stream)


def radius(frame: np.ndarray, shape: str = "disc") -> float:
    """Image half-size from the object's coverage in a flat scene (object 0, ground 200)."""
    return math.sqrt(((200.0 - frame.astype(float)) / 200.0).sum() / AREA[shape])


@pytest.mark.parametrize("shape", ["disc", "square"])
def test_image_size_is_k_over_time_to_contact_to_a_pixel(shape: str) -> None:
    fps, t_c, k = 30.0, 1.0, 0.02
    frames = frames_of("ttc-looming", size=(160, 120), frames=31, fps=fps, contact_s=t_c,
                       size_1s=k, shape=shape, **FLAT)
    checked = 0
    for n, frame in enumerate(frames[:30]):
        expected = k * 120 / (t_c - n / fps)
        if expected < 55:  # inside the frame: its area measures it
            assert radius(frame, shape) == pytest.approx(expected, abs=0.5), n
            checked += 1
    assert checked >= 25
    # From the contact time on, the object fills the view.
    assert frames[30].max() == 0


def test_sixty_fps_is_the_same_approach_with_twice_the_frames() -> None:
    kwargs = {"size": (96, 72), "contact_s": 0.5, "size_1s": 0.02, **FLAT}
    slow = frames_of("ttc-looming", frames=15, fps=30.0, **kwargs)
    fast = frames_of("ttc-looming", frames=30, fps=60.0, **kwargs)
    for n, frame in enumerate(slow):
        assert np.abs(frame.astype(int) - fast[2 * n]).max() <= 1, n


@pytest.mark.parametrize("name", ["approach", "robot"])
def test_suite_pairs_have_contact_and_start_frames_two_to_one(name: str) -> None:
    by_stem = {e.stem: e for e in SUITES[name]}
    pairs = 0
    for stem, e30 in by_stem.items():
        if not stem.endswith("_30fps"):
            continue
        e60 = by_stem[stem.replace("_30fps", "_60fps")]
        assert (e60.fps, e60.frames, e60.scenario) == (60.0, 2 * e30.frames, e30.scenario)
        assert e60.params == e30.params
        r30 = render(e30.scenario, size=e30.size, frames=e30.frames, fps=e30.fps,
                     **e30.params)[1]
        r60 = render(e60.scenario, size=e60.size, frames=e60.frames, fps=e60.fps,
                     **e60.params)[1]
        assert SCENARIOS[e30.scenario].positive == bool(r30) == bool(r60)
        for (a30, b30), (a60, b60) in zip(r30, r60, strict=True):
            assert abs(b60 - 2 * b30) <= 1 and abs(a60 - 2 * a30) <= 1
            assert 5 <= b30 - a30 + 1 <= 30  # small until the last few frames
        pairs += 1
    assert pairs == len(by_stem) // 2 >= 5


@pytest.mark.parametrize("fps", [30.0, 60.0])
def test_label_starts_where_the_edge_speed_reaches_label_speed_and_ends_at_contact(
        fps: float) -> None:
    k, speed, t_c, frames = 0.01, 0.1, 1.5, round(1.8 * fps)
    stream, [(start, end)] = render("ttc-looming", size=(64, 48), frames=frames, fps=fps,
                                    contact_s=t_c, size_1s=k, label_speed=speed, **FLAT)
    images = list(stream)

    def edge_speed(n: int) -> float:  # dr/dt = k / tau^2, fraction of side per second
        return k / (t_c - n / fps) ** 2

    assert edge_speed(start) >= speed > edge_speed(start - 1)
    assert end == math.ceil(t_c * fps) - 1  # the last frame before the contact time
    assert images[end].min() == 0 and images[end].max() == 200  # not yet filling
    assert images[end + 1].max() == 0  # contact: the object fills the view


def test_receding_lateral_and_near_miss_move_as_stated() -> None:
    size, fps = (160, 120), 30.0
    rec = [radius(f) for f in frames_of("ttc-receding", size=size, frames=20, fps=fps,
                                        size_1s=0.05, size_start=0.25, **FLAT)]
    expected = [0.05 * 120 / (0.2 + n / fps) for n in range(20)]
    np.testing.assert_allclose(rec, expected, atol=0.5)
    f = focal(60.0, Clip(*size, 10, fps))
    lateral = frames_of("ttc-lateral", size=size, frames=10, fps=fps, distance=10.0,
                        offset=-2.0, lateral=3.0, **FLAT)
    xs = [centroid_x(im) for im in lateral]
    np.testing.assert_allclose(np.diff(xs), f * 3.0 / 10.0 / fps, atol=0.05)
    assert max(map(radius, lateral)) - min(map(radius, lateral)) < 0.05
    miss = frames_of("ttc-near-miss", size=size, frames=90, fps=fps, **FLAT)
    visible = [im for im in miss if im.min() < 100]
    xs = [centroid_x(im) for im in visible]
    assert all(b > a for a, b in itertools.pairwise(xs))  # drifts right, away from centre
    assert 10 < len(visible) < 90 and miss[-1].min() == 200  # and leaves the view


def test_object_shake_moves_the_object_and_leaves_the_background_still() -> None:
    kwargs = {"size": (160, 120), "frames": 12, "fps": 30.0, "seed": 4, "noise": 0.0,
              "size_1s": 0.1, "contact_s": 1.0}
    still = frames_of("ttc-looming", **kwargs)
    wobbly = frames_of("ttc-looming", object_shake=0.02, **kwargs)
    shaken = frames_of("ttc-looming", shake=0.02, **kwargs)
    for a, b in zip(still, wobbly, strict=True):
        # A disc of radius <= 20 px shifted by up to ~3 std (7 px): changes stay near
        # the image's centre.
        changed = np.abs(a.astype(int) - b) > 0
        ys, xs = np.nonzero(changed)
        assert xs.size == 0 or (xs.min() > 40 and xs.max() < 120 and ys.min() > 20)
    moved = [np.abs(a.astype(int) - b).sum() > 0 for a, b in zip(still, wobbly, strict=True)]
    assert sum(moved) >= 10
    corners = [np.abs(a[:20, :20].astype(int) - c[:20, :20]).sum() for a, c in
               zip(still, shaken, strict=True)]
    assert sum(c > 0 for c in corners) >= 10  # camera shake moves the background too
    assert frames_of("ttc-looming", object_shake=0.0, **kwargs)[5].tobytes() == \
        still[5].tobytes()


def centroid_x(frame: np.ndarray) -> float:
    cov = (200.0 - frame.astype(float)) / 200.0
    return float((cov.sum(axis=0) * np.arange(frame.shape[1])).sum() / cov.sum())


STILL = {"noise": 0.0, "shake": 0.0}


def test_ego_cruise_is_the_approach_without_its_obstacle() -> None:
    kwargs = {"size": (96, 72), "frames": 30, "fps": 30.0, "seed": 2, **STILL}
    cruise = frames_of("ego-cruise", **kwargs)
    approach = frames_of("ego-approach", contact_s=0.8, **kwargs)
    differs = [np.abs(a.astype(int) - c) > 0 for a, c in zip(approach, cruise, strict=True)]
    assert not differs[0][:, :30].any() and not differs[0][:, -30:].any()
    areas = [d.sum() for d in differs[:22]]  # until it reaches the image's bottom
    assert all(b >= a for a, b in itertools.pairwise(areas))  # the obstacle grows ...
    assert areas[-1] > 20 * areas[0]
    xs = np.nonzero(differs[20].any(axis=0))[0]
    assert xs.min() < 47.5 < xs.max()  # ... on the camera's path
    assert differs[24].all()  # from contact on it is all the camera sees


def test_ego_near_miss_never_covers_the_camera_path_and_leaves_the_view() -> None:
    kwargs = {"size": (96, 72), "frames": 60, "fps": 30.0, "seed": 2, **STILL}
    cruise = frames_of("ego-cruise", **kwargs)
    miss = frames_of("ego-near-miss", contact_s=1.6, **kwargs)
    seen = [np.nonzero((np.abs(m.astype(int) - c) > 0).any(axis=0))[0]
            for m, c in zip(miss, cruise, strict=True)]
    visible = [xs for xs in seen if xs.size]
    assert len(visible) >= 20
    assert all(xs.max() < 47.5 for xs in visible)  # always left of the path
    assert not seen[-1].size  # gone by the end of the clip


def test_ego_cruise_ground_flows_outward_from_the_focus_of_expansion() -> None:
    w, h, fps, speed, cam, horizon = 160, 120, 30.0, 12.0, 1.3, 0.45
    a, b = frames_of("ego-cruise", size=(w, h), frames=2, fps=fps, speed=speed,
                     cam_height=cam, horizon=horizon, **STILL)
    f, y_h, c = focal(60.0, Clip(w, h, 2, fps)), horizon * h, (w - 1) / 2
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    depth = f * cam / np.maximum(yy - y_h, 1e-3)
    scale = depth / (depth + speed / fps)  # where frame a showed what frame b shows
    mx = (c + (xx - c) * scale).astype(np.float32)
    my = (y_h + (yy - y_h) * scale).astype(np.float32)
    predicted = cv2.remap(a.astype(np.float32), mx, my, cv2.INTER_LINEAR)
    road = (slice(int(y_h) + 20, h - 2), slice(50, 110))  # on the road, off the facades
    moved = np.abs(b[road].astype(float) - predicted[road]).mean()
    still = np.abs(b[road].astype(float) - a[road]).mean()
    assert moved < 0.35 * still and still > 2


def test_every_suite_entry_builds_and_stems_are_unique() -> None:
    for name, entries in SUITES.items():
        stems = [e.stem for e in entries]
        assert len(set(stems)) == len(stems), name
        for e in entries:
            render(e.scenario, size=e.size, frames=e.frames, fps=e.fps, **e.params)
    assert suite("all") == SUITES["classic"] + SUITES["approach"] + SUITES["robot"]


def test_cli_suite_writes_each_clip_at_its_own_fps_and_size(tmp_path: Path,
                                                            monkeypatch) -> None:
    tiny = (Entry("a_30fps", "ttc-looming", (32, 24), 30.0, 6, {"contact_s": 0.1}),
            Entry("b_60fps", "ego-cruise", (48, 32), 60.0, 4))
    monkeypatch.setitem(SUITES, "tiny", tiny)
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["synth", str(out), "--suite", "tiny", "--set",
                                      "noise=0", "-q"], prog_name="afvnn")
    assert result.exit_code == 0, result.output
    assert read_labels(out / "labels.csv") == {"a_30fps.mp4": [(0, 2)], "b_60fps.mp4": []}
    for stem, fps, (w, hgt), n in (("a_30fps", 30.0, (32, 24), 6),
                                   ("b_60fps", 60.0, (48, 32), 4)):
        cap = cv2.VideoCapture(str(out / f"{stem}.mp4"))
        assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(fps)
        assert (cap.get(cv2.CAP_PROP_FRAME_WIDTH), cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == (w, hgt)
        assert cap.get(cv2.CAP_PROP_FRAME_COUNT) == n
        cap.release()


def test_a_timed_suite_at_another_rate_is_the_same_motion_over_the_same_seconds() -> None:
    at25 = suite("robot", fps=25.0)
    assert [e.stem for e in at25] == [e.stem.replace("_30fps", "_25fps")
                                      for e in ROBOT if e.fps == 30.0]
    for e, ref in zip(at25, (e for e in ROBOT if e.fps == 30.0), strict=True):
        assert (e.fps, e.frames, e.scenario, e.size, e.params) == (
            25.0, 75, ref.scenario, ref.size, ref.params)
    # The contact, 2.7 s in, is the last frame before it at each rate.
    _, regions = render("ttc-looming", size=(64, 48), frames=75, fps=25.0)
    assert regions[-1][1] == math.ceil(2.7 * 25.0) - 1


def test_cli_suite_at_a_rate_writes_each_clip_once_at_it(tmp_path: Path,
                                                         monkeypatch) -> None:
    monkeypatch.setattr(suite_module, "_TIMED", {"approach": (
        ("a", "ttc-looming", {"contact_s": 0.1}),)})
    monkeypatch.setattr(suite_module, "APPROACH_SECONDS", 0.2)
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["synth", str(out), "--suite", "approach", "--fps", "20",
                                      "--size", "256x256", "-q"], prog_name="afvnn")
    assert result.exit_code == 2  # a suite still fixes each clip's size
    result = CliRunner().invoke(cli, ["synth", str(out), "--suite", "approach", "--fps", "20",
                                      "-q"], prog_name="afvnn")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["a_20fps.mp4", "labels.csv"]
    cap = cv2.VideoCapture(str(out / "a_20fps.mp4"))
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(20.0)
    assert cap.get(cv2.CAP_PROP_FRAME_COUNT) == 4
    cap.release()


@pytest.mark.parametrize("args,message", [
    (["--suite", "nope"], "unknown suite 'nope'"),
    (["--suite", "classic", "--fps", "30"], "--fps applies to the approach, robot and wall suites"),
    (["--suite", "all", "--fps", "30"], "--fps applies to the approach, robot and wall suites"),
    (["--suite", "robot", "--fps", "0"], "--fps must be positive, got 0"),
    (["--suite", "approach", "--frames", "30"], "--suite sets each clip's own --frames"),
    (["--suite", "approach", "-s", "pan"], "--suite sets each clip's own --scenario"),
])
def test_cli_suite_bad_input_exits_2_with_one_line(tmp_path: Path, args: list[str],
                                                   message: str) -> None:
    result = CliRunner().invoke(cli, ["synth", str(tmp_path / "o"), *args],
                                prog_name="afvnn")
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
    assert not (tmp_path / "o").exists()


def test_mipmap_samples_the_tile_unblurred_at_zero_and_its_mean_far_off() -> None:
    tile = np.random.default_rng(0).standard_normal((16, 16)).astype(np.float32)
    mip = Mipmap(tile)
    v, u = (a.astype(np.float32).ravel() for a in np.mgrid[0:16, 0:16])
    sharp = mip.sample(u + 32, v - 16, mip.levels(np.zeros_like(u)))  # wraps around
    np.testing.assert_allclose(sharp, tile.ravel(), atol=1e-5)
    half = mip.sample(u + 0.5, v, mip.levels(np.zeros_like(u)))
    np.testing.assert_allclose(half, (tile + np.roll(tile, -1, axis=1)).ravel() / 2, atol=1e-5)
    flat = mip.sample(u, v, mip.levels(np.full_like(u, 1e6)))
    assert np.abs(flat - tile.mean()).max() < 0.05 * tile.std()


@pytest.mark.parametrize("z,width_z,expected", [
    (1.0, 2.0, 1.0),     # inside a band
    (3.0, 2.0, 0.5),     # across its end
    (6.0, 2.0, 0.0),     # in the gap
    (9.5, 3.0, 2 / 3),   # across the next band's start
    (4.0, 900.0, 1 / 3),  # a footprint of many periods: the duty cycle
])
def test_band_is_the_share_of_the_footprint_inside_the_bands(z: float, width_z: float,
                                                             expected: float) -> None:
    got = band(np.float32([z]), np.float32([width_z]), 9.0, 3.0)
    assert got[0] == pytest.approx(expected, abs=1e-4)


@pytest.mark.parametrize("speed,fps", [(15.0, 30.0), (10.0, 60.0), (0.8, 30.0)])
def test_ego_obstacle_is_in_view_on_its_contact_frame(speed: float, fps: float) -> None:
    # However close the last frame before contact brings it (0.17 m at 10 m/s and
    # 60 fps, 2.7 cm at 0.8 m/s), the obstacle is still drawn there.
    kwargs = {"size": (64, 48), "frames": 6, "fps": fps, "seed": 1, "speed": speed, **STILL}
    cruise = frames_of("ego-cruise", **kwargs)
    stream, [(_, end)] = render("ego-approach", contact_s=5.5 / fps, object_speed=0.0,
                                **kwargs)
    approach = list(stream)
    assert end == 5
    assert approach[end][24, 32] != cruise[end][24, 32]
