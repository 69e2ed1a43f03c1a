"""afvnn: collision detection with the fly-inspired AFVNN/AVCDM network (Zhang, Yue & Zhang 2015).

From a checkout (the sample videos are not installed)::

    import afvnn_cli
    df = afvnn_cli.detect("sample_videos/looming_disc.mp4")
    afvnn_cli.collision_regions(df)          # [(start, end), ...]
"""

import os

# FFmpeg inside OpenCV prints decoder chatter ("moov atom not found") straight to stderr;
# afvnn reports a bad video in one line of its own instead. Set before cv2 is imported.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")

from afvnn_cli.csv_reader import read_csv
from afvnn_cli.mcap_reader import read_mcap, read_mcap_metadata
from afvnn_cli.params import Params, load_params
from afvnn_cli.pipeline import RunResult, detect, run
from afvnn_cli.regions import collision_regions
from afvnn_cli.version import __version__

__all__ = [
    "Params",
    "RunResult",
    "__version__",
    "collision_regions",
    "detect",
    "load_params",
    "read_csv",
    "read_mcap",
    "read_mcap_metadata",
    "run",
]
