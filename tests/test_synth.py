"""The stimulus suite: determinism, geometry laws, label rule, video files and ``afvnn synth``."""

from __future__ import annotations

import itertools
import math
import re
import shlex
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner, Result
from helpers import REAL_CLIPS, read_video

from afvnn_cli.cli.main import cli
from afvnn_cli.labels import read_labels
from afvnn_cli.synth import SCENARIOS, SynthError, render
from afvnn_cli.synth.writer import update_labels, write_video

SAMPLES = Path(__file__).resolve().parents[1] / "sample_videos"
SMALL = {"size": (64, 48), "frames": 6}
# A flat scene: object coverage can be read back exactly from the gray levels.
FLAT = {"noise": 0.0, "background": "uniform", "bg_level": 200.0, "object_level": 0.0}


def invoke(args: list[str]) -> Result:
    return CliRunner().invoke(cli, args, prog_name="afvnn")


def frames_of(name: str, **kwargs: object) -> list[np.ndarray]:
    stream, _ = render(name, **kwargs)
    return list(stream)


def decode(path: Path) -> tuple[list[np.ndarray], float]:
    """Every frame of ``path`` in gray, and the container's fps."""
    frames, fps = read_video(path)
    return [cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) for image in frames], fps


def coverage(frame: np.ndarray, bg: float = 200.0, obj: float = 0.0) -> np.ndarray:
    """Per-pixel object coverage in a flat scene (0 background, 1 object)."""
    return (bg - frame.astype(float)) / (bg - obj)


def centroid(cov: np.ndarray) -> tuple[float, float]:
    yy, xx = np.mgrid[0 : cov.shape[0], 0 : cov.shape[1]]
    return float((xx * cov).sum() / cov.sum()), float((yy * cov).sum() / cov.sum())


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_same_seed_same_bytes_other_seed_differs(name: str) -> None:
    a = frames_of(name, seed=3, **SMALL)
    b = frames_of(name, seed=3, **SMALL)
    c = frames_of(name, seed=4, **SMALL)
    assert len(a) == SMALL["frames"]
    assert all(f.shape == (48, 64) and f.dtype == np.uint8 for f in a)
    assert b"".join(f.tobytes() for f in a) == b"".join(f.tobytes() for f in b)
    assert b"".join(f.tobytes() for f in a) != b"".join(f.tobytes() for f in c)


@pytest.mark.parametrize("shape,area", [("disc", math.pi), ("square", 4.0)])
def test_looming_size_follows_inverse_time_to_contact(shape: str, area: float) -> None:
    contact, r0 = 30, 0.04
    frames = frames_of("looming", size=(128, 128), frames=contact, contact=contact, r0=r0,
                       shape=shape, **FLAT)
    checked = 0
    for t, frame in enumerate(frames):
        expected = r0 * 128 * contact / (contact - t)
        if expected > 60:  # the object leaves the frame: area no longer measures it
            continue
        measured = math.sqrt(coverage(frame).sum() / area)
        assert measured == pytest.approx(expected, rel=0.01, abs=0.1), t
        checked += 1
    assert checked >= 20


def test_receding_is_looming_played_backwards() -> None:
    kwargs = {"size": (64, 64), "frames": 20, "contact": 24, "noise": 0.0, "seed": 5}
    looming = frames_of("looming", **kwargs)
    receding = frames_of("receding", **kwargs)
    assert all(np.array_equal(r, lo) for r, lo in zip(receding, looming[::-1], strict=True))


def test_ground_approach_grows_and_moves_down_on_the_stated_law() -> None:
    contact, r0, horizon, cam = 30, 0.03, 0.35, 2.5
    frames = frames_of("ground-approach", size=(128, 128), frames=contact, contact=contact,
                       r0=r0, horizon=horizon, cam_height=cam, shading=0.0, ground_level=200.0,
                       ground_contrast=0.0, **FLAT)
    ys = []
    for t, frame in enumerate(frames):
        r = r0 * 128 * contact / (contact - t)
        cy = horizon * 128 + r * (cam - 1)
        if cy + r > 126:  # the ball's bottom leaves the frame
            break
        cov = coverage(frame)
        x, y = centroid(cov)
        assert math.sqrt(cov.sum() / math.pi) == pytest.approx(r, rel=0.02, abs=0.15)
        assert (x, y) == pytest.approx((63.5, cy), abs=0.1)
        ys.append(y)
    assert len(ys) >= 15
    assert all(b > a for a, b in itertools.pairwise(ys))


@pytest.mark.parametrize("direction", [0.0, 90.0, 225.0])
def test_translation_moves_at_constant_speed_in_the_given_direction(direction: float) -> None:
    speed, n = 0.02, 9
    frames = frames_of("translation-far", size=(128, 128), frames=n, speed=speed,
                       direction=direction, radius=0.05, **FLAT)
    pts = np.array([centroid(coverage(f)) for f in frames])
    areas = [coverage(f).sum() for f in frames]
    a = math.radians(direction)
    step = speed * 128 * np.array([math.cos(a), -math.sin(a)])
    np.testing.assert_allclose(np.diff(pts, axis=0), np.tile(step, (n - 1, 1)), atol=0.05)
    np.testing.assert_allclose(pts[n // 2], (63.5, 63.5), atol=0.05)
    assert max(areas) - min(areas) < 0.01 * min(areas)


def test_pan_shifts_the_whole_field() -> None:
    frames = frames_of("pan", size=(64, 64), frames=3, speed=3 / 64, direction=180.0, noise=0.0)
    # Moving left by 3 px: the new pixel x shows what was at x + 3.
    diff = np.abs(frames[1][:, :-3].astype(int) - frames[0][:, 3:])
    assert diff.max() <= 1
    assert np.abs(frames[1].astype(int) - frames[0]).mean() > 5


def test_static_noise_has_only_sensor_noise_and_flicker_steps_brightness() -> None:
    still = np.array(frames_of("static-noise", size=(64, 64), frames=40, noise=4.0), float)
    assert still.std(axis=0).mean() == pytest.approx(4.0, rel=0.1)
    flicker = frames_of("flicker", size=(64, 64), frames=8, step=0.5, period=2, noise=0.0,
                        bg_contrast=10.0)
    means = [f.mean() for f in flicker]
    assert [m / means[0] for m in means] == pytest.approx([1, 1, 1.5, 1.5] * 2, rel=0.01)


@pytest.mark.parametrize(
    "contact,fps,rate,frames,expected",
    [(50, 25.0, 1.0, 80, [(25, 50)]), (50, 25.0, 2.0, 80, [(38, 50)]),
     (50, 25.0, 1.0, 40, [(25, 39)]), (10, 25.0, 1.0, 80, [(0, 10)]),
     (90, 25.0, 1.0, 60, [])],
)
def test_label_rule_relative_expansion_rate(contact: int, fps: float, rate: float, frames: int,
                                            expected: list[tuple[int, int]]) -> None:
    _, regions = render("looming", frames=frames, fps=fps, contact=contact, label_rate=rate)
    assert regions == expected
    if regions:
        start = regions[0][0]
        assert fps / (contact - start) >= rate
        assert start == 0 or fps / (contact - start + 1) < rate


@pytest.mark.parametrize("name", [n for n, s in SCENARIOS.items() if not s.positive])
def test_negatives_have_no_region(name: str) -> None:
    assert render(name, **SMALL)[1] == []


@pytest.mark.parametrize("ext,fps", [("mp4", 12.5), ("avi", 30.0)])
def test_written_video_decodes_to_the_frames_asked_for(tmp_path: Path, ext: str,
                                                       fps: float) -> None:
    stream, _ = render("looming", size=(64, 48), frames=7, fps=fps)
    count = write_video(tmp_path / f"clip.{ext}", stream, fps, (64, 48))
    frames, got_fps = decode(tmp_path / f"clip.{ext}")
    assert count == len(frames) == 7
    assert frames[0].shape == (48, 64)
    assert got_fps == pytest.approx(fps, rel=1e-3)
    assert [p.name for p in tmp_path.iterdir()] == [f"clip.{ext}"]


def test_failed_write_leaves_no_file(tmp_path: Path) -> None:
    def broken():
        yield np.zeros((48, 64), np.uint8)
        raise RuntimeError("renderer failed")

    with pytest.raises(RuntimeError):
        write_video(tmp_path / "clip.mp4", broken(), 25.0, (64, 48))
    assert list(tmp_path.iterdir()) == []


def test_labels_round_trip_and_merge(tmp_path: Path) -> None:
    path = tmp_path / "labels.csv"
    update_labels(path, {"a.mp4": [(3, 9)], "b.mp4": []})
    update_labels(path, {"c.mp4": [(1, 2)], "a.mp4": [(4, 8)]})
    assert read_labels(path) == {"a.mp4": [(4, 8)], "b.mp4": [], "c.mp4": [(1, 2)]}


def test_cli_writes_videos_and_labels(tmp_path: Path) -> None:
    out = tmp_path / "out"
    args = ["synth", str(out), "-s", "looming", "-s", "pan", "--size", "64x48", "--frames",
            "12", "--fps", "10", "--set", "contact=10", "--format", "avi", "-q"]
    result = invoke(args)
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == ["labels.csv", "looming.avi", "pan.avi"]
    assert read_labels(out / "labels.csv") == {"looming.avi": [(0, 10)], "pan.avi": []}
    frames, fps = decode(out / "looming.avi")
    assert len(frames) == 12 and fps == pytest.approx(10.0)


@pytest.mark.parametrize(
    "args,message",
    [(["-s", "nope"], "unknown scenario 'nope'"),
     (["--size", "63x48"], "width must be even"),
     (["--size", "big"], "--size must look like"),
     (["-s", "looming", "--set", "r0=abc"], "looming.r0 must be a number"),
     (["-s", "looming", "--set", "shape=cone"], "looming.shape must be one of"),
     (["-s", "pan", "--set", "shape=disc"], "--set shape: no such parameter"),
     (["--name", "x"], "--name needs exactly one --scenario"),
     (["-s", "pan", "--seed", "-1"], "seed must be a whole number >= 0")],
)
def test_cli_bad_input_exits_2_with_one_line(tmp_path: Path, args: list[str],
                                             message: str) -> None:
    result = invoke(["synth", str(tmp_path / "o"), *args])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("afvnn: error: ") and message in lines[0]
    assert not (tmp_path / "o").exists()


def test_cli_unwritable_outdir_exits_2(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    result = invoke(["synth", str(blocker / "sub"), "-s", "pan", "--size",
                                      "32x32", "--frames", "2"])
    assert result.exit_code == 2
    assert len(result.stderr.strip().splitlines()) == 1
    assert "cannot create output directory" in result.stderr


def test_render_rejects_unknown_parameter() -> None:
    with pytest.raises(SynthError, match="unknown parameter"):
        render("looming", radius=3)


def test_committed_sample_regenerates_from_its_readme_command(tmp_path: Path) -> None:
    readme = (SAMPLES / "README.md").read_text(encoding="utf-8")
    command = next(line.strip().strip("`") for line in readme.splitlines()
                   if re.search(r"afvnn synth .*--name looming_disc\b", line))
    argv = shlex.split(command)
    assert argv[:3] == ["afvnn", "synth", "sample_videos"]
    result = invoke(["synth", str(tmp_path), *argv[3:]])
    assert result.exit_code == 0, result.output
    fresh, fresh_fps = decode(tmp_path / "looming_disc.mp4")
    committed, committed_fps = decode(SAMPLES / "looming_disc.mp4")
    assert len(fresh) == len(committed) > 0 and fresh_fps == committed_fps
    pairs = zip(fresh, committed, strict=True)
    diff = np.mean([np.abs(a.astype(int) - b).mean() for a, b in pairs])
    assert diff < 1.0
    assert read_labels(tmp_path / "labels.csv")["looming_disc.mp4"] == \
        read_labels(SAMPLES / "labels.csv")["looming_disc.mp4"]


_ARGS = ["-s", "looming", "--size", "64x48", "--frames", "12", "--fps", "10", "--set",
         "contact=10", "--format", "avi", "-q"]


def test_merge_keeps_every_column_and_row_it_does_not_own(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    theirs = ('real/a.mp4,10,20,"dashcam, rain",CC-BY 4.0,"said ""stop"""\r\n'
              "real/b.mp4,,,phone,CC0,\r\n")
    (out / "labels.csv").write_bytes(
        ("\ufeffvideo,start_frame,end_frame,source,license,notes\r\n" + theirs
         + "looming.avi,1,2,synthetic,CC0,old regions\r\n").encode())
    assert invoke(["synth", str(out), *_ARGS]).exit_code == 0
    text = (out / "labels.csv").read_bytes().decode()
    regions = read_labels(out / "labels.csv")["looming.avi"]
    assert regions and regions != [(1, 2)]
    a, b = regions[0]
    assert text == ("\ufeffvideo,start_frame,end_frame,source,license,notes\r\n" + theirs
                    + f"looming.avi,{a},{b},synthetic,CC0,old regions\r\n")


@pytest.mark.parametrize("bad", ["video,start_frame,end_frame\nx.avi,9,3\n", None])
def test_a_failed_merge_writes_no_video(tmp_path: Path, bad: str | None) -> None:
    out = tmp_path / "out"
    out.mkdir()
    if bad is None:
        (out / "labels.csv").mkdir()  # cannot be read, nor replaced
    else:
        (out / "labels.csv").write_text(bad)
    res = invoke(["synth", str(out), *_ARGS])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert sorted(p.name for p in out.iterdir()) == ["labels.csv"]


@pytest.mark.skipif(not (REAL_CLIPS / "labels.csv").exists(), reason="real clips not present")
def test_merge_into_the_real_clip_labels_keeps_the_file(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    original = (REAL_CLIPS / "labels.csv").read_bytes()
    (out / "labels.csv").write_bytes(original)  # a copy in a temporary folder, deleted after
    assert invoke(["synth", str(out), *_ARGS]).exit_code == 0
    merged = (out / "labels.csv").read_bytes()
    assert merged.startswith(original.rstrip(b"\r\n")) and merged.count(b"\n") == \
        original.count(b"\n") + 1
