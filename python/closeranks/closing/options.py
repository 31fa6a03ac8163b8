"""The options of a loss, validated once, before anything changes.

>>> loss_options(max_range=2).max_range
2.0
>>> loss_options(strategy="fastest")
Traceback (most recent call last):
...
closeranks.errors.FormationError: unknown strategy 'fastest'; use one of shortest, low-degree, stiffest or cost=
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ..errors import FormationError
from ..validation import check_number
from .strategies import STIFFEST, strategy

if TYPE_CHECKING:
    from ..model import Formation

__all__ = ["ORACLES", "LossOptions", "loss_options"]

#: Independence oracles of closing ranks (see :meth:`Formation.lose`).
ORACLES = ("auto", "motions")


class LossOptions(NamedTuple):
    """How to close ranks (see :meth:`Formation.lose` for each option); immutable."""

    strategy: str = "shortest"
    max_range: float | None = None
    cost: Callable[[Formation, Any, Any], float] | None = None
    at_positions: bool = False
    oracle: str = "auto"

    @property
    def label(self) -> str:
        """The strategy's name, or ``"custom"`` for a cost function."""
        return self.strategy if self.cost is None else "custom"


def loss_options(
    strategy: str = "shortest",
    max_range: float | None = None,
    cost: Callable[[Formation, Any, Any], float] | None = None,
    at_positions: bool = False,
    oracle: str = "auto",
) -> LossOptions:
    """Validated :class:`LossOptions`.

    Raises
    ------
    FormationError
        An unknown oracle or strategy (without ``cost``), a ``max_range`` that is not a
        positive number, a ``cost`` that is not callable, an ``at_positions`` that is
        not a bool.
    """
    if strategy == "shortest" and max_range is None and cost is None and at_positions is False and oracle == "auto":
        return _DEFAULT  # the common call, checked once here
    if not isinstance(oracle, str) or oracle not in ORACLES:
        raise FormationError(f"unknown oracle {oracle!r}; use 'auto' or 'motions'")
    if cost is None:
        _check_strategy(strategy)
    elif not callable(cost):
        raise FormationError(f"cost must be a function cost(formation, a, b) -> float, got {cost!r}")
    if max_range is not None:
        max_range = check_number(max_range, "max_range", 0.0, strict=True)
    if not isinstance(at_positions, (bool, np.bool_)):
        raise FormationError(f"at_positions must be True or False, got {at_positions!r}")
    if strategy == STIFFEST and cost is None and not at_positions:
        raise FormationError(
            "strategy 'stiffest' chooses links at the actual positions: it closes ranks after a "
            "vehicle loss with at_positions=True (use 'shortest' elsewhere)"
        )
    return LossOptions(strategy, max_range, cost, bool(at_positions), oracle)


_DEFAULT = LossOptions()


def _check_strategy(name: str) -> None:
    strategy(name)  # raises FormationError naming the registered strategies
