"""The layers as images: the fixed 8-bit mappings, a static scene at mid-gray, `afvnn layers`."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from click.testing import CliRunner
from helpers import ground_approach_frames, write_video

from afvnn_cli.cli.main import cli
from afvnn_cli.layers import LAMINA_GAIN, layer_images, to_8bit
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import load_params


def test_fixed_mapping_by_hand() -> None:
    got = to_8bit(np.array([-1.0, 0.0, 0.5, 2.0, -0.004]), 127.0)
    assert got.tolist() == [1, 128, 192, 255, 127]  # 128 + 63.5 rounds to even: 192
    assert got.dtype == np.uint8


def test_layers_after_a_step_and_a_static_scene_is_mid_gray() -> None:
    model = AFVNNModel()
    frames = ground_approach_frames(50)
    for _ in range(3):
        model.step(frames[0][None])  # the same image: nothing moves
    still = layer_images(model, frames[0])
    assert (still["lamina"] == 128).all() and (still["medulla"] == 128).all()
    for f in frames[:45]:
        model.step(f[None])
    moving = layer_images(model, frames[44])
    assert np.array_equal(moving["retina"], frames[44])
    assert moving["lamina"].shape == (96, 96) and moving["medulla"].shape == (32, 32)
    x = model.network._buf.front.x[0]
    assert np.array_equal(moving["lamina"], to_8bit(x, LAMINA_GAIN))
    assert moving["lamina"].std() > 1 and moving["direction"].shape == (256, 256, 3)
    assert moving["direction"].any()


def test_layers_show_the_pooled_retina_of_slow_video() -> None:
    # forward-camera below retina_pool_below_fps: the network runs on 2 x 2 pooled pixels.
    model = AFVNNModel(load_params("forward-camera"))
    model.set_frame_rate(12.5)
    frames = ground_approach_frames(50)
    for f in frames[:45]:
        model.step(f[None])
    moving = layer_images(model, frames[44])
    assert np.array_equal(moving["retina"], frames[44])  # the model's input, 128 x 128
    assert moving["lamina"].shape == (48, 48) and moving["medulla"].shape == (16, 16)
    assert moving["direction"].shape == (128, 128, 3)


def test_layers_command(tmp_path: Path) -> None:
    video = write_video(tmp_path / "ball.avi", ground_approach_frames(50))
    png = tmp_path / "layers.png"
    res = CliRunner().invoke(cli, ["layers", str(video), "--frame", "45", "--png", str(png)])
    assert res.exit_code == 0, res.output
    assert cv2.imread(str(png)).shape == (340, 1200, 3)
    res = CliRunner().invoke(cli, ["layers", str(video), "--frame", "99", "--png",
                                   str(tmp_path / "x.png")], prog_name="afvnn")
    assert res.exit_code == 2 and res.stderr == "afvnn: error: ball.avi has no frame 99\n"
    assert not (tmp_path / "x.png").exists()


def test_mcap_layers_topics(tmp_path: Path) -> None:
    import base64
    import json

    from mcap.reader import make_reader

    video = write_video(tmp_path / "ball.avi", ground_approach_frames(20))
    path = tmp_path / "run.mcap"
    res = CliRunner().invoke(cli, ["detect", str(video), "--mcap", str(path), "--mcap-frames",
                                   "--mcap-layers", "-q"])
    assert res.exit_code == 0, res.output
    with path.open("rb") as f:
        got: dict[str, list] = {}
        for schema, channel, message in make_reader(f).iter_messages():
            assert schema.name != "foxglove.RawImage" or json.loads(schema.data)["title"]
            got.setdefault(channel.topic, []).append(json.loads(message.data))
    sizes = {"retina": (128, 128, "mono8"), "lamina": (96, 96, "mono8"),
             "medulla": (32, 32, "mono8"), "direction": (256, 256, "bgr8")}
    for name, (w, h, enc) in sizes.items():
        msgs = got[f"/afvnn/layer/{name}"]
        assert len(msgs) == 20
        assert all((m["width"], m["height"], m["encoding"]) == (w, h, enc) for m in msgs)
    # The retina panel is the model's input, as /afvnn/frame logs it.
    assert [m["data"] for m in got["/afvnn/layer/retina"]] == [m["data"] for m in
                                                               got["/afvnn/frame"]]
    first = np.frombuffer(base64.b64decode(got["/afvnn/layer/lamina"][0]["data"]), np.uint8)
    assert (first == 128).all()  # the first frame: no change yet, mid-gray
    plain = tmp_path / "plain.mcap"
    res = CliRunner().invoke(cli, ["detect", str(video), "--mcap", str(plain), "-q"])
    assert res.exit_code == 0
    with plain.open("rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    assert not any(t.startswith("/afvnn/layer") for t in topics)
