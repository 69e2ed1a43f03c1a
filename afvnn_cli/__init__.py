"""afvnn: collision detection with the fly-inspired AFVNN/AVCDM network (Zhang, Yue & Zhang 2015).

>>> import afvnn_cli
>>> df = afvnn_cli.detect("sample_videos/looming_disc.mp4")   # doctest: +SKIP
>>> afvnn_cli.collision_regions(df)                            # doctest: +SKIP
"""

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
    "run",
]
