"""Losing vehicles: the entry point of closing ranks, and the policy of plain formations.

:func:`lose` (what :meth:`Formation.lose` calls) validates the options once and reads
one vehicle or several. One vehicle is lost with the loss policy registered for the
formation's :attr:`~closeranks.Formation.kind` (see :mod:`closeranks.model.registry`);
several are lost together, with one repair (:mod:`.together`), or with
``one_by_one=True`` one after another; ``strategy="contraction"`` closes ranks by edge
contraction (:mod:`.contraction`). :func:`lose_plain` is the policy of ``"plain"``
formations: the greedy core alone.

>>> import numpy as np, closeranks as cr
>>> f = cr.henneberg(30, dim=2, seed=1)
>>> sorted(cr.closing.lose(f, np.array([3, 8])).removed)
[3, 8]
>>> [r.vehicle for r in cr.closing.lose(f, [5, 9], one_by_one=True)]
[5, 9]
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import FormationError, UnknownVehicleError
from ..model import registry, require_formation
from ..model.kinds import PLAIN
from .change import Change
from .contraction import CONTRACTION, lose_contraction
from .core import close_ranks, make_repair
from .directed import with_maintainers
from .options import LossOptions, loss_options
from .repair import Repair
from .together import lose_together

if TYPE_CHECKING:
    from ..model import Formation

__all__ = ["lose", "lose_plain", "vehicle_list", "check_vehicles"]


def vehicle_list(vehicles: Any) -> tuple[list[Hashable], bool]:
    """``(ids, several)``: a string or a scalar is one vehicle; any other iterable (list,
    tuple, set, range, NumPy array...) several. NumPy scalars become Python ints / strs.

    >>> vehicle_list(3), vehicle_list("a"), vehicle_list(range(2))
    (([3], False), (['a'], False), ([0, 1], True))
    """
    if type(vehicles) is int or type(vehicles) is str:  # the common call, at once
        return [vehicles], False
    if isinstance(vehicles, np.ndarray):
        if vehicles.ndim == 0:
            return [vehicles.item()], False
        return list(vehicles.tolist()), True
    if isinstance(vehicles, (str, bytes)) or not isinstance(vehicles, Iterable):
        return [vehicles.item() if isinstance(vehicles, np.generic) else vehicles], False
    return [v.item() if isinstance(v, np.generic) else v for v in vehicles], True


def lose(
    f: Formation,
    vehicles: Any,
    strategy: str = "shortest",
    max_range: float | None = None,
    *,
    cost: Callable[[Formation, Any, Any], float] | None = None,
    at_positions: bool = False,
    oracle: str = "auto",
    one_by_one: bool = False,
    takeover: Hashable | None = None,
) -> Repair | Change | list[Repair]:
    """Lose ``vehicles`` from ``f`` and close ranks; see :meth:`Formation.lose` (this is
    its functional form).

    Examples
    --------
    >>> import closeranks as cr
    >>> f = cr.henneberg(20, dim=3, seed=2)
    >>> k = f.degree(4)
    >>> len(cr.lose(f, 4).added) == k - 3
    True
    """
    require_formation(f, "the formation to lose from")
    contraction = strategy == CONTRACTION
    options = loss_options("shortest" if contraction else strategy, max_range, cost, at_positions, oracle)
    if not isinstance(one_by_one, (bool, np.bool_)):
        raise FormationError(f"one_by_one must be True or False, got {one_by_one!r}")
    ids, several = vehicle_list(vehicles)
    check_vehicles(f, ids)
    if takeover is not None and not contraction:
        raise FormationError("takeover= names the neighbour of strategy='contraction'")
    if contraction and takeover is not None and several:
        raise FormationError("takeover= goes with one lost vehicle")
    policy = registry.loss_policy(f.kind)

    def one(vid: Hashable, taker: Hashable | None) -> Any:
        return lose_contraction(f, vid, options, taker) if contraction else policy(f, vid, options)

    before = f.snapshot() if several else None  # all or none (one loss: the policy refuses cleanly)
    try:
        if several and not one_by_one and not contraction:
            return with_maintainers(f, lose_together(f, ids, options))
        if not several:
            return with_maintainers(f, one(ids[0], takeover))
        return [with_maintainers(f, one(vid, None)) for vid in ids]
    except BaseException:
        if before is not None:
            f.restore(before)
        raise


def check_vehicles(f: Formation, ids: list[Hashable]) -> None:
    """Refuse, before anything changes, a vehicle that is not in ``f`` or is named twice.

    Raises
    ------
    UnknownVehicleError, FormationError
    """
    for vid in ids:
        if vid not in f:
            raise UnknownVehicleError(f"vehicle {vid!r} is not in the formation")
    if len(ids) > 1 and len(set(ids)) != len(ids):
        twice = next(v for i, v in enumerate(ids) if v in ids[:i])
        raise FormationError(f"vehicle {twice!r} is named twice in one loss")


def lose_plain(f: Formation, vid: Hashable, options: LossOptions) -> Repair:
    """The loss policy of plain formations: the greedy core, nothing else."""
    return make_repair(f, vid, close_ranks(f, vid, options), options)


registry.register_loss_policy(PLAIN, lose_plain)
registry.register_operation("lose", lose)
