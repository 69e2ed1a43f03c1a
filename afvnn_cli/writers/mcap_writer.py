"""MCAP output for robotics tools (Foxglove, ``mcap`` CLI), written atomically.

Channels, all JSON messages (message encoding ``json``) with a JSON Schema
(schema encoding ``jsonschema``), logged at the video timestamp in integer
nanoseconds (``log_time = publish_time = round(time_s * 1e9)``):

``/afvnn/signals``
    One message per frame: the CSV columns (``frame, time_s`` and the model's
    columns) followed by the model's debug columns.
``/afvnn/alarm``
    Alarm state changes only. An "on" message at the first alarmed frame of a
    region (without ``end_frame``/``end_time_s``: the end is not known yet), an
    "off" message at the first frame after it with the region's
    ``start_frame``/``end_frame``. A region still open when the
    run closes gets its "off" message at the last frame, with ``at_end`` true.
``/afvnn/frame`` (``frames=True``)
    The model-size gray input frame as ``foxglove.RawImage`` (``mono8``).

A metadata record named ``afvnn`` holds the run: source name, fps, size, frame
counts, model, version, columns, each effective parameter as a JSON string under
``param.<key>``, ``partial`` (``"true"`` when the run stopped early) and
``dropped_frames`` (frames of a live source dropped because the models fell
behind; ``"0"`` for a file).

Schemas follow Foxglove's JSON Schema dialect: every field has ONE type name
(``number``, ``integer``, ``boolean``, ``string``, or a nested ``object``).
Foxglove (and Lichtblick) reject a union such as ``["number", "null"]`` and
drop the whole topic, so a union is never written (``tests/foxglove_rule.py``
checks every schema; ``tests/foxglove_check.js`` reads the file in Node).

Non-finite floats: the model promises finite values, but one bad frame must not
make the whole file unreadable to strict JSON parsers, so NaN and +-inf are
written as ``null``. The float fields are therefore not ``required``: a
``null`` stands for a value that is absent, and Foxglove plots it as a gap.
(The CSV writes them as ``nan``/``inf``; :func:`afvnn_cli.mcap_reader.read_mcap`
reads ``null`` back as NaN.)

The file lives under a temporary name beside the target until :meth:`close`
finishes the summary and index; a killed run therefore leaves no file at the
target path, and :meth:`abort` deletes the temporary file.
"""

from __future__ import annotations

import base64
import json
import math
import operator
import os
from collections.abc import Callable
from typing import Any

import numpy as np
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from afvnn_cli.atomic import AtomicFile, check_writable
from afvnn_cli.writers.base import RunInfo

SIGNALS_TOPIC = "/afvnn/signals"
ALARM_TOPIC = "/afvnn/alarm"
FRAME_TOPIC = "/afvnn/frame"
#: ``--mcap-layers``: ``/afvnn/layer/{retina,lamina,medulla,direction}``, foxglove.RawImage.
LAYER_TOPIC = "/afvnn/layer"
METADATA_NAME = "afvnn"
FRAME_ID = "afvnn_input"

_FLOAT = {"type": "number", "description": "null when not finite"}
_INT = {"type": "integer"}

ALARM_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "afvnn.Alarm",
    "description": "A change of the collision alarm (Eq. 17) and the region it opens or closes.",
    "type": "object",
    "properties": {
        "frame": _INT,
        "time_s": _FLOAT,
        "alarm": {"type": "boolean", "description": "the new state"},
        "start_frame": _INT,
        "start_time_s": _FLOAT,
        "end_frame": {**_INT, "description": "last alarmed frame; absent while on"},
        "end_time_s": {"type": "number", "description": "absent while on"},
        "at_end": {"type": "boolean", "description": "region cut by the end of the run"},
    },
    "required": ["frame", "time_s", "alarm", "start_frame", "start_time_s", "at_end"],
    "additionalProperties": False,
}

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}

#: Field for field the canonical schema of ``@foxglove/schemas`` (tests/test_foxglove.py).
RAW_IMAGE_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "foxglove.RawImage",
    "description": "A raw image",
    "type": "object",
    "properties": {
        "timestamp": {**_TIME, "description": "Timestamp of image"},
        "frame_id": {"type": "string", "description": "Frame of reference for the image"},
        "width": {"type": "integer", "minimum": 0, "description": "Image width"},
        "height": {"type": "integer", "minimum": 0, "description": "Image height"},
        "encoding": {"type": "string", "description": "Encoding of the raw image data"},
        "step": {"type": "integer", "minimum": 0, "description": "Byte length of a single row"},
        "data": {"type": "string", "contentEncoding": "base64", "description": "Raw image data"},
    },
    "required": ["timestamp", "frame_id", "width", "height", "encoding", "step", "data"],
}


def to_nanoseconds(time_s: float) -> int:
    """Video seconds to the integer nanoseconds MCAP timestamps are in."""
    return round(time_s * 1e9)


def finite(value: Any) -> Any:
    """``value`` unchanged, except non-finite floats, which become ``None`` (JSON null)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _field_schema(value: Any) -> dict[str, Any]:
    # bool before int: bool is an int subclass.
    if isinstance(value, bool):
        return {"type": "boolean"}
    if isinstance(value, int):
        return _INT
    if isinstance(value, str):
        return {"type": "string"}
    return _FLOAT


def signals_schema(record: dict[str, Any], model: str) -> dict[str, Any]:
    """The JSON Schema of a per-frame message, typed after one record's values."""
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": f"afvnn.Signals.{model}",
        "description": "Per-frame AFVNN/AVCDM signals (CSV columns, then debug columns).",
        "type": "object",
        "properties": {k: _field_schema(v) for k, v in record.items()},
        # A float may be null (not finite), which its single type name does not allow.
        "required": [k for k, v in record.items() if _field_schema(v) is not _FLOAT],
        "additionalProperties": False,
    }


def _dumps(obj: dict[str, Any]) -> bytes:
    # allow_nan=False: a non-finite value that slipped past finite() fails loudly here.
    return json.dumps(obj, allow_nan=False, separators=(",", ":")).encode()


_NUMBERS = frozenset((int, float))


def signals_encoder(keys: tuple[str, ...]) -> Callable[[dict[str, Any]], bytes]:
    """The JSON of a per-frame message, byte for byte ``_dumps({k: finite(record[k])})``.

    A record of finite ``int`` and ``float`` values (every record a model makes) is
    formatted through one ``%r`` template, as ``json.dumps`` writes numbers with their
    ``repr``: ~3 us a message instead of ~25. Anything else (a bool, a string, a
    non-finite float) takes ``json.dumps``.
    """
    template = "{" + ",".join(f"{json.dumps(k)}:%r" for k in keys) + "}"
    values_of = operator.itemgetter(*keys)

    def encode(record: dict[str, Any]) -> bytes:
        values = values_of(record)
        if _NUMBERS.issuperset(map(type, values)) and math.isfinite(sum(values)):
            return (template % values).encode()
        return _dumps({k: finite(record[k]) for k in keys})

    return encode


def run_metadata(info: RunInfo, frames: int, partial: bool) -> dict[str, str]:
    """The ``afvnn`` metadata record: MCAP metadata maps strings to strings."""
    meta = {
        "source": info.source,
        "fps": "" if info.fps is None else repr(float(info.fps)),
        "width": str(info.width),
        "height": str(info.height),
        "source_frame_count": "" if info.frame_count is None else str(info.frame_count),
        "frames": str(frames),
        "model": info.model,
        "version": info.version,
        "columns": json.dumps(list(info.columns)),
        "debug_columns": json.dumps(list(info.debug_columns)),
        "partial": "true" if partial else "false",
        "dropped_frames": str(info.extra.get("dropped_frames", 0)),
    }
    for key, value in info.params.items():
        meta[f"param.{key}"] = json.dumps(value)
    return meta


class MCAPWriter:
    """Writes one run to an MCAP file; see the module docstring for its layout.

    Parameters
    ----------
    path
        Target file; checked for writability at construction.
    frames
        Also log each model-size input frame on ``/afvnn/frame``.
    """

    def __init__(self, path: str | os.PathLike[str], frames: bool = False,
                 layers: Callable[[np.ndarray], dict[str, np.ndarray]] | None = None):
        self.path = check_writable(path)
        self.frames = frames
        # Called per frame only when given: the layers as 8-bit images (afvnn_cli.layers).
        self.layers = layers
        self._file: AtomicFile | None = None

    @property
    def reads_model(self) -> bool:
        """The layers are the model's state at the frame written (see :class:`Sink`)."""
        return self.layers is not None

    def open(self, info: RunInfo) -> None:
        self.info = info
        self._keys = (*info.columns, *info.debug_columns)
        self._encode = signals_encoder(self._keys)
        self._file = AtomicFile(self.path, "wb")
        self._mcap = Writer(self._file.file, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library=f"afvnn {info.version}")
        self._signals: int | None = None  # registered at the first record, typed after it
        self._alarm = (
            self._channel(ALARM_TOPIC, ALARM_SCHEMA) if "alarm" in info.columns else None
        )
        self._frame = self._channel(FRAME_TOPIC, RAW_IMAGE_SCHEMA) if self.frames else None
        self._layer_channels: dict[str, int] = {}
        self._count = 0
        self._last: dict[str, Any] | None = None
        self._region_start: dict[str, Any] | None = None

    def _channel(self, topic: str, schema: dict[str, Any]) -> int:
        schema_id = self._mcap.register_schema(
            name=schema["title"], encoding=SchemaEncoding.JSONSchema, data=_dumps(schema)
        )
        return self._mcap.register_channel(
            topic=topic, message_encoding=MessageEncoding.JSON, schema_id=schema_id
        )

    def _add(self, channel: int, time_s: float, message: dict[str, Any] | bytes,
             sequence: int) -> None:
        ns = to_nanoseconds(time_s)
        data = message if isinstance(message, bytes) else _dumps(message)
        self._mcap.add_message(channel, log_time=ns, publish_time=ns, data=data,
                               sequence=sequence)

    def write(self, record: dict[str, Any], frame: Any = None) -> None:
        if self._signals is None:
            message = {k: finite(record[k]) for k in self._keys}
            self._signals = self._channel(SIGNALS_TOPIC, signals_schema(message, self.info.model))
        time_s, index = record["time_s"], record["frame"]
        self._add(self._signals, time_s, self._encode(record), index)
        if self._alarm is not None:
            self._alarm_change(record)
        if self._frame is not None and frame is not None:
            self._add(self._frame, time_s, self._raw_image(frame, time_s), index)
        if self.layers is not None and frame is not None:
            for name, image in self.layers(frame).items():
                if name not in self._layer_channels:
                    self._layer_channels[name] = self._channel(f"{LAYER_TOPIC}/{name}",
                                                               RAW_IMAGE_SCHEMA)
                self._add(self._layer_channels[name], time_s, self._raw_image(image, time_s),
                          index)
        self._count += 1
        self._last = record

    def _alarm_change(self, record: dict[str, Any]) -> None:
        on = bool(record["alarm"])
        if on and self._region_start is None:
            self._region_start = record
            self._alarm_message(record, record, None, at_end=False)
        elif not on and self._region_start is not None:
            self._alarm_message(record, self._region_start, self._last, at_end=False)
            self._region_start = None

    def _alarm_message(self, at: dict[str, Any], start: dict[str, Any],
                       end: dict[str, Any] | None, at_end: bool) -> None:
        assert self._alarm is not None  # a table with an alarm column has the channel
        message = {
            "frame": at["frame"],
            "time_s": finite(at["time_s"]),
            "alarm": end is None,
            "start_frame": start["frame"],
            "start_time_s": finite(start["time_s"]),
            "at_end": at_end,
        }
        if end is not None:
            message["end_frame"] = end["frame"]
            message["end_time_s"] = finite(end["time_s"])
        self._add(self._alarm, at["time_s"], message, at["frame"])

    def _raw_image(self, frame: np.ndarray, time_s: float) -> dict[str, Any]:
        img = np.ascontiguousarray(frame, dtype=np.uint8)
        sec, nsec = divmod(to_nanoseconds(time_s), 1_000_000_000)
        colour = img.ndim == 3
        return {
            "timestamp": {"sec": sec, "nsec": nsec},
            "frame_id": FRAME_ID,
            "width": int(img.shape[1]),
            "height": int(img.shape[0]),
            "encoding": "bgr8" if colour else "mono8",
            "step": int(img.shape[1]) * (3 if colour else 1),
            "data": base64.b64encode(img.tobytes()).decode("ascii"),
        }

    def close(self, partial: bool = False) -> None:
        if self._file is None or self._file.done:
            return
        if self._region_start is not None and self._last is not None:
            self._alarm_message(self._last, self._region_start, self._last, at_end=True)
            self._region_start = None
        self._mcap.add_metadata(METADATA_NAME, run_metadata(self.info, self._count, partial))
        # finish() writes the summary (schemas, channels, statistics, chunk and
        # metadata indexes) that lets readers seek; only then is the file complete.
        self._mcap.finish()
        self._file.commit()

    def abort(self) -> None:
        if self._file is not None:
            self._file.abort()
