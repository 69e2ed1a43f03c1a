"""Camera images from a ROS 2 bag (rosbag2 MCAP), with the optional ``mcap-ros2-support``.

Reads ``sensor_msgs/msg/Image`` (``mono8``, ``rgb8``, ``bgr8``) and
``sensor_msgs/msg/CompressedImage`` (JPEG, PNG) of one topic, in log order, as
gray images, or in colour (BGR, OpenCV's order: an ``rgb8`` image is
reordered) when asked; ``time_s`` is the message header's stamp (seconds since
the epoch, as ROS keeps time), not the frame index over a frame rate. Like
:mod:`afvnn_cli.video`, this module knows nothing of the model;
:class:`BagSource` is to a bag what :class:`~afvnn_cli.video.VideoSource` is to
a video.

Topic rule: with ``topic`` given it must be an image topic of the bag; without
it, the bag's only image topic is read, and a bag with none or several is
refused with the list of its image topics.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, TYPE_CHECKING, TypeGuard

import cv2
import numpy as np

from afvnn_cli.errors import VideoError
from afvnn_cli.video import AS_DECODED, Frame, View, describe_source, gray, make_frame

if TYPE_CHECKING:
    from mcap.reader import McapReader

IMAGE = "sensor_msgs/msg/Image"
#: Messages whose header stamps estimate a bag's frame rate (:func:`bag_fps`).
FPS_SAMPLE = 10
COMPRESSED = "sensor_msgs/msg/CompressedImage"


def is_bag(source: object) -> TypeGuard[str | os.PathLike[str]]:
    """True for a path to an ``.mcap`` file (a bag, or an error when it is not one)."""
    return isinstance(source, (str, os.PathLike)) and Path(source).suffix.lower() == ".mcap"


def _reader(f: IO[bytes]) -> McapReader:
    try:
        from mcap_ros2.decoder import DecoderFactory
    except ImportError:
        raise VideoError("reading a ROS 2 bag needs the optional package mcap-ros2-support: "
                         "pip install 'afvnn[ros]'") from None
    from mcap.reader import make_reader

    return make_reader(f, decoder_factories=[DecoderFactory()])


def image_topics(path: str | os.PathLike[str]) -> dict[str, str]:
    """Image topic -> its message type, of the bag at ``path``.

    Raises
    ------
    VideoError
        Not a readable MCAP, or mcap-ros2-support is not installed.
    """
    try:
        with open(path, "rb") as f:
            summary = _reader(f).get_summary()
    except FileNotFoundError:
        raise VideoError(f"bag not found: {path}") from None
    except VideoError:
        raise
    except Exception as exc:  # the mcap reader raises several kinds on a damaged file
        raise VideoError(f"cannot read bag {path}: {exc}") from None
    if summary is None:
        raise VideoError(f"cannot read bag {path}: no summary (a truncated recording?)")
    return {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()
            if c.schema_id in summary.schemas
            and summary.schemas[c.schema_id].name in (IMAGE, COMPRESSED)}


def holds_images(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is an MCAP with a ROS 2 image topic: what ``afvnn batch`` reads.

    Read from the summary alone, without mcap-ros2-support, so that afvnn's own MCAP
    outputs in a folder (no image topic) are not taken for bags, while a bag still is
    when the optional reader is missing (its run then says how to install it).
    """
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception:  # the mcap reader raises several kinds on a damaged file
        return False
    return summary is not None and any(
        s.name in (IMAGE, COMPRESSED) and s.encoding == "ros2msg"
        for s in summary.schemas.values())


def choose_topic(path: str | os.PathLike[str], topic: str | None) -> str:
    """The image topic to read, by the module's topic rule.

    Raises
    ------
    VideoError
        The topic is not an image topic of the bag, or none was given and the
        bag has no image topic or several.
    """
    topics = image_topics(path)
    listed = ", ".join(sorted(topics)) or "none"
    name = Path(path).name
    if topic is not None:
        if topic not in topics:
            raise VideoError(f"{name}: {topic} is not an image topic of the bag (image topics: "
                             f"{listed})")
        return topic
    if len(topics) != 1:
        why = "no image topic" if not topics else "several image topics"
        raise VideoError(f"{name}: {why} (image topics: {listed}); choose one with --topic")
    return next(iter(topics))


def decode_image(msg: object, kind: str, colour: bool = False) -> np.ndarray:
    """One Image or CompressedImage message as a uint8 gray image.

    With ``colour``, as OpenCV holds images instead: a colour one in BGR order
    (``rgb8`` reordered), a ``mono8`` one gray; :func:`~afvnn_cli.video.gray` of
    it equals the image this returns without ``colour``.

    Raises
    ------
    VideoError
        An encoding or format this reader does not take.
    """
    if kind == COMPRESSED:
        data = np.frombuffer(bytes(msg.data), np.uint8)  # type: ignore[attr-defined]
        image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
        if image is None:
            raise VideoError(f"cannot decode a CompressedImage of format "
                             f"{msg.format!r} (JPEG and PNG are read)")  # type: ignore[attr-defined]
        return image if colour else gray(image)
    enc = msg.encoding  # type: ignore[attr-defined]
    channels = {"mono8": 1, "rgb8": 3, "bgr8": 3}.get(enc)
    if channels is None:
        raise VideoError(f"Image encoding {enc!r} is not read (mono8, rgb8, bgr8 are)")
    h, w, step = msg.height, msg.width, msg.step  # type: ignore[attr-defined]
    rows = np.frombuffer(bytes(msg.data), np.uint8).reshape(h, step)  # type: ignore[attr-defined]
    image = rows[:, : w * channels].reshape(h, w, channels) if channels == 3 else rows[:, :w]
    if enc == "rgb8":
        return cv2.cvtColor(image, cv2.COLOR_RGB2BGR if colour else cv2.COLOR_RGB2GRAY)
    if enc == "bgr8":
        return np.ascontiguousarray(image) if colour else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    return np.ascontiguousarray(image)


def bag_images(path: str | os.PathLike[str], topic: str,
               colour: bool = False) -> Iterator[tuple[float, np.ndarray]]:
    """``(header time in seconds, image)`` of every message on ``topic``, in log order.

    The image is gray, or as :func:`decode_image` gives it with ``colour``.
    """
    kind = image_topics(path)[topic]
    with open(path, "rb") as f:
        reader = _reader(f)
        for _, _, _, msg in reader.iter_decoded_messages(topics=[topic]):  # type: ignore[attr-defined]
            stamp = msg.header.stamp
            yield stamp.sec + stamp.nanosec * 1e-9, decode_image(msg, kind, colour)


class BagSource:
    """The images of one topic of a bag as :class:`~afvnn_cli.video.Frame` objects.

    The first :data:`FPS_SAMPLE` messages are read on opening: the input size and
    the frame rate (:func:`bag_fps`) are known before the first frame is used,
    and a topic without messages fails before any output is opened.

    Parameters
    ----------
    path
        The bag.
    topic
        Its image topic; None: by the module's topic rule (:func:`choose_topic`).
    size
        Output (width, height) of every frame.
    colour
        Keep each frame as decoded (BGR, own size) in ``Frame.source``.
    view
        How each image is prepared before the resize (:class:`~afvnn_cli.video.View`).

    Raises
    ------
    VideoError
        As :func:`choose_topic`; no messages on the topic; an unreadable image.
    """

    frame_count: int | None = None

    def __init__(self, path: str | os.PathLike[str], topic: str | None = None,
                 size: tuple[int, int] = (128, 128), colour: bool = False,
                 view: View = AS_DECODED):
        self.name = describe_source(path)
        self.topic = choose_topic(path, topic)
        self.size, self.colour, self.view = size, colour, view
        self._stream = bag_images(path, self.topic, colour)
        self._head = list(itertools.islice(self._stream, FPS_SAMPLE))
        if not self._head:
            raise VideoError(f"{self.name}: no messages on {self.topic}")
        self.input_height, self.input_width = self._head[0][1].shape[:2]
        self.fps = bag_fps([t for t, _ in self._head])

    def __iter__(self) -> Iterator[Frame]:
        images = itertools.chain(self._head, self._stream)
        prepare = self.view.preparer(self.size, self.fps)
        for index, (t, image) in enumerate(images):
            yield make_frame(index, t, image, self.size, self.colour, prepare)


def bag_fps(times: list[float]) -> float | None:
    """The frame rate from the median interval of header times; None when unknown."""
    if len(times) < 2:
        return None
    step = float(np.median(np.diff(times)))
    return 1.0 / step if step > 0 else None
