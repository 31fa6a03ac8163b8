"""The data model: :class:`Formation` (vehicles, positions, links and the incremental
rigidity state), formation kinds, and the registry through which Formation reaches the
layers above it. Nothing here imports those layers."""

from . import kinds, registry
from .formation import Formation, require_formation
from .state import GENERIC_SEED, FormationState, PositionsView, VehicleId

__all__ = [
    "Formation",
    "FormationState",
    "PositionsView",
    "VehicleId",
    "GENERIC_SEED",
    "kinds",
    "registry",
    "require_formation",
]
