"""Frames that are already in memory: a NumPy array or any iterable of images.

The notebook's source: ``detect(np_array)``, ``detect(list_of_images)`` or a
generator. Each image is made what a decoded video frame is made
(:func:`afvnn_cli.video.make_frame`: gray, then the model's size), so an array
of a video's frames gives the same result as the video file. Colour images are
read in OpenCV's channel order (BGR), as decoded video is.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np

from afvnn_cli.video import AS_DECODED, Frame, View, frame_time, make_frame

#: The name runs from in-memory frames carry (RunInfo.source, plot titles).
ARRAY_SOURCE = "frames"


def is_in_memory(source: Any) -> bool:
    """True for an array or an iterable of images; False for a path, camera index or URL."""
    if isinstance(source, (str, bytes, int, os.PathLike)):
        return False
    return isinstance(source, Iterable)  # an ndarray is one too


def _check_image(image: Any, index: int) -> np.ndarray:
    if not isinstance(image, np.ndarray):
        image = np.asarray(image)
    if image.dtype.kind not in "uifb":
        raise ValueError(f"frame {index}: expected gray levels (integers or floats), got dtype "
                         f"{image.dtype}")
    if image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (1, 3, 4)):
        if image.shape[0] < 1 or image.shape[1] < 1:
            raise ValueError(f"frame {index}: empty image of shape {image.shape}")
        return image.astype(np.uint8) if image.dtype == bool else image
    raise ValueError(f"frame {index}: expected an image of shape (H, W) or (H, W, 3), got "
                     f"{image.shape}")


def frame_stack(source: Any) -> Iterable[Any]:
    """``source`` as an iterable of images; an array must be ``(T, H, W)`` or ``(T, H, W, C)``."""
    if isinstance(source, np.ndarray):
        if source.ndim not in (3, 4):
            raise ValueError(f"an array of frames must be (T, H, W) or (T, H, W, 3), got shape "
                             f"{source.shape}")
        if len(source) == 0:
            raise ValueError("no frames: the array is empty")
    return source


def first_image(images: Iterator[Any]) -> np.ndarray:
    """The first image of ``images``, checked, so that the run's size is known before it starts."""
    try:
        return _check_image(next(images), 0)
    except StopIteration:
        raise ValueError("no frames: the iterable is empty") from None


def frames(first: np.ndarray, rest: Iterator[Any], size: tuple[int, int],
           fps: float | None, colour: bool = False, view: View = AS_DECODED
           ) -> Iterator[Frame]:
    """Number, time and convert ``first`` then ``rest`` as the video reader does its images.

    Every image must have the first one's size, as a video's frames do. With
    ``colour`` each frame keeps its image as BGR (a gray one as gray BGR); ``view`` says
    how each is prepared before the resize (:class:`~afvnn_cli.video.View`).
    """
    shape = first.shape[:2]
    prepare = view.preparer(size, fps)
    for index, image in enumerate(_chain(first, rest)):
        image = _check_image(image, index)
        if image.shape[:2] != shape:
            raise ValueError(f"frame {index}: {image.shape[1]}x{image.shape[0]}, but the first "
                             f"frame is {shape[1]}x{shape[0]}")
        yield make_frame(index, frame_time(index, fps), image, size, colour, prepare)


def _chain(first: np.ndarray, rest: Iterator[Any]) -> Iterator[Any]:
    yield first
    yield from rest
