"""The stimulus suite: synthetic scenarios rendered frame by frame, with true labels.

``render(name, size=, frames=, fps=, seed=, **params)`` returns a frame iterator and
the collision regions; :data:`SCENARIOS` maps each name to its spec (parameter
dataclass, generator, label rule). See ``docs/stimuli.md``.
"""

from afvnn_cli.synth.registry import SCENARIOS, clip_settings, render, scenario
from afvnn_cli.synth.spec import ScenarioSpec, SynthError

__all__ = ["SCENARIOS", "ScenarioSpec", "SynthError", "clip_settings", "render", "scenario"]
