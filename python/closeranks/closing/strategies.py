"""Strategies: the cost of a candidate link, by name.

A strategy is a function ``cost(formation, candidates, lengths) -> costs``:
``candidates`` an ``(c, 2)`` array of slot pairs (see the internal API of
:class:`~closeranks.Formation`), ``lengths`` their lengths at the positions; it returns
``c`` finite costs. Closing ranks tries the candidates by cost, then length, then slots,
and the matroid greedy makes the total cost of the new links the minimum. Names come
from here (:func:`strategy_names`); the command line offers exactly these.

``"stiffest"`` is not a cost: it works at the actual positions only (closing ranks after
a vehicle loss with ``at_positions=True``), where it takes, among the minimum-size link
sets, the one a pivoted greedy finds to hold the freed motions most firmly
(:func:`~closeranks.closing.at_positions.greedy_repair_at_positions`), shortest first
among ties; elsewhere it is refused.

>>> strategy_names()
('shortest', 'low-degree', 'stiffest')
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import FormationError

if TYPE_CHECKING:
    from ..model import Formation

__all__ = [
    "STIFFEST",
    "STRATEGIES",
    "StrategyCost",
    "register_strategy",
    "strategy",
    "strategy_names",
    "candidate_costs",
]

#: ``cost(formation, candidates (c, 2) slot pairs, lengths (c,)) -> costs (c,)``.
StrategyCost = Callable[["Formation", np.ndarray, np.ndarray], np.ndarray]

_strategies: dict[str, StrategyCost] = {}


def register_strategy(name: str, cost: StrategyCost) -> StrategyCost:
    """Make ``cost`` available as ``strategy=name`` (replaces an earlier one)."""
    if not isinstance(name, str) or not name:
        raise FormationError(f"a strategy name is a non-empty string, got {name!r}")
    _strategies[name] = cost
    return cost


def strategy(name: str) -> StrategyCost:
    """The cost function of strategy ``name``."""
    try:
        return _strategies[name]
    except (KeyError, TypeError):
        raise FormationError(f"unknown strategy {name!r}; use one of {', '.join(_strategies)} or cost=") from None


def strategy_names() -> tuple[str, ...]:
    """The registered strategy names, in registration order."""
    return tuple(_strategies)


def _shortest(f: Formation, cand: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    return lengths


def _low_degree(f: Formation, cand: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    if not cand.size:
        return np.zeros(0)
    # degrees of the candidates' ends only: a loss must not cost O(n)
    ends = np.unique(cand)
    fw = f.framework
    deg = np.array([fw.degree(int(s)) for s in ends], dtype=np.float64)
    costs: np.ndarray = deg[np.searchsorted(ends, cand)].sum(axis=1)
    return costs


#: The strategy that keeps the margin (at the positions only; see the module notes).
STIFFEST = "stiffest"

register_strategy("shortest", _shortest)
register_strategy("low-degree", _low_degree)
register_strategy(STIFFEST, _shortest)  # the order among ties; the choice is at the positions

#: The built-in strategies (more may be registered: :func:`strategy_names`).
STRATEGIES: tuple[str, ...] = strategy_names()
_BUILT_IN = (_shortest, _low_degree)


def _number(value: Any, a: Any, b: Any) -> float:
    """A cost function's value as a float, or a FormationError naming the pair."""
    try:
        return float(value)
    except (TypeError, ValueError):
        raise FormationError(f"the cost function returned {value!r} for ({a!r}, {b!r}), not a number") from None


def by_length_alone(name: str) -> bool:
    """Does strategy ``name`` (as registered now) order candidates by length alone?"""
    return _strategies.get(name) is _shortest


def candidate_costs(
    f: Formation, cand: np.ndarray, strategy_name: str, cost: Callable[[Formation, Any, Any], float] | None
) -> tuple[np.ndarray, np.ndarray]:
    """Costs and lengths of candidate slot pairs: by a ``cost(formation, a, b)``
    function of ids when given, else by the strategy."""
    if cand.size:
        d = np.subtract.reduce(f.slot_positions[cand], axis=1)  # a - b, both ends in one gather
        # what np.linalg.norm(d, axis=1) computes (the same bits), without its checks
        lengths = np.sqrt(np.add.reduce(d * d, axis=1))
    else:
        lengths = np.zeros(0)
    if cost is None:
        fn = strategy(strategy_name)
        if fn in _BUILT_IN:  # float64 and finite by construction (finite positions, degrees)
            return fn(f, cand, lengths), lengths
        costs = np.asarray(fn(f, cand, lengths), dtype=np.float64)
    else:
        costs = np.array([_number(cost(f, a, b), a, b) for a, b in f.links_at(cand.tolist())], dtype=np.float64)
    if costs.shape != lengths.shape:
        raise FormationError(f"the cost of {len(lengths)} candidate links has shape {costs.shape}")
    if costs.size and not np.isfinite(costs).all():
        raise FormationError("the cost function returned a non-finite value")
    return costs, lengths
