"""AFVNN: the four-layer network (retina, lamina, medulla, lobula) in NumPy and OpenCV, no I/O."""

from afvnn_cli.core.network import AFVNN, NetworkOutput

__all__ = ["AFVNN", "NetworkOutput"]
