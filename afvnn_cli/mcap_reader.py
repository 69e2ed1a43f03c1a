"""Read an afvnn MCAP back: the per-frame table and the run's metadata.

Example (an MCAP written by ``afvnn detect clip.mp4 --mcap out/clip.mcap``)::

    df = read_mcap("out/clip.mcap")                # the CSV's columns
    read_mcap_metadata("out/clip.mcap")["fps"]     # 25.0
"""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mcap.decoder import DecoderFactory
from mcap.exceptions import McapError
from mcap.reader import McapReader, make_reader
from mcap.records import Schema
from mcap.well_known import MessageEncoding

from afvnn_cli.errors import AfvnnError
from afvnn_cli.writers.mcap_writer import METADATA_NAME, SIGNALS_TOPIC

if TYPE_CHECKING:
    import pandas as pd


class McapReadError(AfvnnError):
    """An MCAP file is missing, unreadable, or not one afvnn wrote."""


class JsonDecoderFactory(DecoderFactory):
    """Decodes channels whose message encoding is ``json``."""

    def decoder_for(
        self, message_encoding: str, schema: Schema | None
    ) -> Callable[[bytes], Any] | None:
        return json.loads if message_encoding == MessageEncoding.JSON else None


@contextmanager
def _reader(path: str | os.PathLike[str]) -> Iterator[McapReader]:
    path = Path(path)
    try:
        with path.open("rb") as f:
            yield make_reader(f, decoder_factories=[JsonDecoderFactory()])
    except FileNotFoundError:
        raise McapReadError(f"MCAP file not found: {path}") from None
    except (OSError, McapError, ValueError, struct.error) as exc:
        why = str(exc) or type(exc).__name__
        raise McapReadError(f"cannot read MCAP {path} (not an MCAP, or truncated): {why}") from None


def _metadata(reader: McapReader, path: str | os.PathLike[str]) -> dict[str, str]:
    for record in reader.iter_metadata():
        if record.name == METADATA_NAME:
            return dict(record.metadata)
    raise McapReadError(f"{path}: no '{METADATA_NAME}' metadata (not written by afvnn?)")


def _decode_metadata(raw: dict[str, str]) -> dict[str, Any]:
    def optional(text: str, kind: Callable[[str], Any]) -> Any:
        return kind(text) if text else None

    meta: dict[str, Any] = {k: v for k, v in raw.items() if not k.startswith("param.")}
    meta["fps"] = optional(raw.get("fps", ""), float)
    meta["source_frame_count"] = optional(raw.get("source_frame_count", ""), int)
    for key in ("width", "height", "frames"):
        meta[key] = int(raw[key])
    meta["dropped_frames"] = int(raw.get("dropped_frames") or 0)  # absent before issue 18
    meta["columns"] = json.loads(raw["columns"])
    meta["debug_columns"] = json.loads(raw["debug_columns"])
    meta["partial"] = raw["partial"] == "true"
    meta["params"] = {k[len("param."):]: json.loads(v) for k, v in raw.items()
                      if k.startswith("param.")}
    return meta


def read_mcap_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The run's ``afvnn`` metadata, decoded.

    Returns
    -------
    dict
        ``source`` (str), ``fps`` (float or None), ``width``, ``height`` (source
        size), ``frames`` (messages written), ``source_frame_count`` (int or None),
        ``model``, ``version``, ``columns``, ``debug_columns`` (lists), ``partial``
        (bool), ``dropped_frames`` (int: frames of a live source the models had to
        drop) and ``params`` (``{key: value}``).

    Raises
    ------
    McapReadError
        The file is missing, not an MCAP, or has no afvnn metadata.
    """
    try:
        with _reader(path) as reader:
            return _decode_metadata(_metadata(reader, path))
    except (KeyError, json.JSONDecodeError) as exc:
        raise McapReadError(f"{path}: malformed '{METADATA_NAME}' metadata ({exc})") from None


def read_mcap(path: str | os.PathLike[str], debug: bool = False) -> pd.DataFrame:
    """The per-frame table of an afvnn MCAP, with the CSV's columns in the CSV's order.

    Parameters
    ----------
    path
        An MCAP written by :class:`afvnn_cli.writers.mcap_writer.MCAPWriter`.
    debug
        Also return the debug columns (after the CSV columns).

    JSON ``null`` (a non-finite value at write time) reads back as NaN.

    Raises
    ------
    McapReadError
        The file is missing, not an MCAP, or has no afvnn metadata.
    """
    with _reader(path) as reader:
        raw = _metadata(reader, path)
        columns = json.loads(raw["columns"])
        if debug:
            columns += json.loads(raw["debug_columns"])
        rows = [m.decoded_message for m in reader.iter_decoded_messages(topics=[SIGNALS_TOPIC])]
    import pandas as pd  # here, not at start-up: see RunResult.table

    table = pd.DataFrame.from_records(rows, columns=columns)
    # A column of nulls only would stay ``object``; nulls are missing floats.
    for c in table.columns:
        if table[c].dtype == object:
            table[c] = table[c].astype(float)
    return table
