"""Read an afvnn per-frame CSV back into a DataFrame, exactly as it was written.

The writer prints floats with ``repr``, the shortest text that parses back to the
same double. pandas' default C parser does not always honour that (pandas 2.x,
e.g. on Python 3.10, reads ``-0.0023366780295931574`` as ``-0.0023366780295931``);
``float_precision="round_trip"`` parses every float exactly. pandas 3 parses exactly by
default and deprecates the option, so it is passed to pandas 2 only.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd


def read_csv(path: str | os.PathLike[str], **kwargs: Any) -> pd.DataFrame:
    """The table of a CSV written by afvnn (or any CSV), floats bit-exact.

    ``kwargs`` go to :func:`pandas.read_csv`.
    """
    import pandas as pd  # here, not at start-up: see RunResult.table

    if int(pd.__version__.split(".", 1)[0]) < 3:
        kwargs = {"float_precision": "round_trip", **kwargs}
    return pd.read_csv(path, **kwargs)
