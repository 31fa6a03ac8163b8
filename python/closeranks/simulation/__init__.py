"""Distance-based formation control with vehicle losses, with and without closing ranks.

:func:`simulate` (:mod:`.run`) integrates the gradient law and returns a
:class:`SimulationResult` (:mod:`.result`); pictures of runs are in :mod:`closeranks.viz`
(re-exported here with :func:`~closeranks.constructions.lattice_formation`, the
well-conditioned formations the experiments use).
"""

from ..constructions.lattice import lattice_formation
from ..viz.animation import ffmpeg_available, save_animation
from ..viz.shape_error import plot_shape_error, save_shape_error
from .result import SimulationResult, shape_error
from .run import MAX_FRAMES, MAX_STEPS, simulate
from .step import stable_dt

__all__ = [
    "simulate",
    "SimulationResult",
    "shape_error",
    "stable_dt",
    "MAX_FRAMES",
    "MAX_STEPS",
    "lattice_formation",
    "plot_shape_error",
    "save_shape_error",
    "save_animation",
    "ffmpeg_available",
]
