"""Closing ranks by edge contraction (Fidan, Hendrickx & Anderson): a former neighbour
takes over the lost vehicle's links.

When vehicle v is lost, a former neighbour u takes over v's links: the graph becomes
G/uv (u and v identified), i.e. G − v plus the links (u, x) for every former neighbour x
of v that u is not linked to. The vehicles keep their positions; the new links hold
their current lengths. This is closing ranks with the candidates restricted to the
*star* T_u = {(u, x) : x ∈ N(v) \\ N[u]}: the contraction is rigid iff T_u spans the rank
deficiency, and the greedy over T_u in cost order keeps exactly the deficiency's count
of links — the takeover links that became redundant are dropped, so from an isostatic
formation the result is isostatic again.

Counting says which neighbour may take over: from an isostatic formation in d
dimensions, ``|T_u| = k − 1 − t`` (k the degree of v, t the number of common neighbours
of u and v) must reach k − d, so t ≤ d − 1 (in the plane: uv lies in at most one
triangle). Each neighbour u knows N(u) and v's neighbour list (it was linked to v), so it
computes t, its star and the star's cost from its own neighbourhood; the library then
confirms rigidity exactly (the core's oracle) and takes the cheapest neighbour that can
take over, or the one named by ``takeover=``.

>>> import closeranks as cr
>>> f = cr.henneberg(30, dim=2, seed=4)
>>> v = max(f.vehicles, key=f.degree)
>>> r = f.lose(v, strategy="contraction")
>>> all(r.takeover in link for link in r.added), f.is_isostatic()
(True, True)
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import FormationError, RepairError
from .engine import Candidates, ordered
from .options import LossOptions
from .repair import Repair

if TYPE_CHECKING:
    from .. import _core
    from ..model import Formation

__all__ = ["CONTRACTION", "ContractionRepair", "lose_contraction", "takeover_star"]

#: The strategy name of closing ranks by edge contraction.
CONTRACTION = "contraction"


@dataclass
class ContractionRepair(Repair):
    """A :class:`~closeranks.Repair` by edge contraction.

    Attributes
    ----------
    takeover : id
        The former neighbour that took over the lost vehicle's links.
    offered : int
        How many links it could take over (v's links to vehicles it was not linked to);
        ``offered - len(added)`` of them became redundant and were dropped.
    """

    takeover: Hashable | None = None
    offered: int = 0

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        out["takeover"] = self.takeover
        out["offered"] = self.offered
        return out


def takeover_star(fw: _core.Framework, slot: int, u: int, nbrs: np.ndarray) -> np.ndarray:
    """The links (u, x) neighbour ``u`` would take over from the lost ``slot``."""
    others = [int(x) for x in nbrs if x != u and not fw.has_edge(u, int(x))]
    return np.array([[u, x] for x in others], dtype=np.int64).reshape(-1, 2)


@dataclass
class _Trial:
    u: int
    cand: Candidates
    chosen: np.ndarray  # indices into cand.pairs
    deficiency: int
    missing: int
    state: Any  # the framework after the takeover (when feasible)

    def key(self) -> tuple[float, float, int]:
        return float(self.cand.costs[self.chosen].sum()), float(self.cand.lengths[self.chosen].sum()), self.u


def _try(f: Formation, slot: int, u: int, nbrs: np.ndarray, options: LossOptions) -> _Trial:
    fw = f.framework
    c = ordered(f, takeover_star(fw, slot, u, nbrs), options)
    cp = f.checkpoint()
    added, deficiency, missing, _ = cp.lose(slot, np.ascontiguousarray(c.pairs, dtype=np.uint32), options.oracle)
    row = {(int(a), int(b)): i for i, (a, b) in enumerate(c.pairs.tolist())}
    chosen = np.array([row[(int(a), int(b))] for a, b in np.asarray(added).reshape(-1, 2).tolist()], dtype=np.int64)
    return _Trial(u, c, chosen, int(deficiency), int(missing), cp if not missing else None)


def lose_contraction(
    f: Formation, vid: Hashable, options: LossOptions, takeover: Hashable | None = None
) -> ContractionRepair:
    """Lose ``vid`` and close ranks by edge contraction (see the module notes): the
    cheapest former neighbour that can take over (or ``takeover``).

    Raises
    ------
    FormationError
        ``takeover`` is not a former neighbour of ``vid``, ``vid`` has no links, or
        ``at_positions`` was asked.
    NotRigidError
        The formation is not rigid.
    RepairError
        No former neighbour (or not ``takeover``) can take over within ``max_range``;
        ``missing`` is the fewest links any of them lacks. The formation is unchanged.
    """
    slot = f.slot(vid)
    if options.at_positions:
        raise FormationError("closing ranks by contraction works on the graph; at_positions is not available with it")
    f.require_rigid(f"closing ranks after losing {vid!r}")
    fw = f.framework
    nbrs = fw.neighbors(slot).astype(np.int64)
    if not len(nbrs):
        raise FormationError(f"vehicle {vid!r} has no links: no neighbour can take over; the default strategy loses it")
    if takeover is not None:
        u = f.slot(takeover)
        if u not in set(nbrs.tolist()):
            raise FormationError(f"vehicle {takeover!r} is not a former neighbour of {vid!r}: it cannot take over")
        candidates = [u]
    else:
        candidates = nbrs.tolist()
    best: _Trial | None = None
    fewest_missing: tuple[int, int] | None = None
    for u in candidates:
        t = _try(f, slot, int(u), nbrs, options)
        if t.missing:
            if fewest_missing is None or t.missing < fewest_missing[0]:
                fewest_missing = (t.missing, t.u)
            continue
        if best is None or t.key() < best.key():
            best = t
    if best is None:
        assert fewest_missing is not None
        missing, u = fewest_missing
        who = f"{takeover!r} cannot" if takeover is not None else f"none of the {len(nbrs)} former neighbours can"
        why = f" within max_range={options.max_range:g}" if options.max_range is not None else ""
        raise RepairError(
            f"closing ranks by contraction after losing {vid!r}: {who} take over its links{why} (best: "
            f"{f.id_at(u)!r}, {missing} missing). The formation is unchanged; the default strategy can always repair it.",
            missing=missing,
        )
    return _apply(f, vid, slot, nbrs, best, options)


def _apply(
    f: Formation, vid: Hashable, slot: int, nbrs: np.ndarray, t: _Trial, options: LossOptions
) -> ContractionRepair:
    neighbours = f.ids_at(nbrs.tolist())
    f.rollback(t.state)
    f.forget_vehicle(vid)
    links = f.links_at(t.cand.pairs[t.chosen].tolist())
    u = f.id_at(t.u)
    dropped = len(t.cand.pairs) - len(t.chosen)
    notes = [
        f"{u!r} took over {len(t.chosen)} of the lost vehicle's links"
        + (f"; {dropped} more became redundant and were dropped" if dropped else "")
    ]
    repair = ContractionRepair(
        vehicle=vid,
        neighbours=neighbours,
        dropped=[(vid, x) for x in neighbours],
        added=links,
        cost=float(t.cand.costs[t.chosen].sum()),
        length=float(t.cand.lengths[t.chosen].sum()),
        deficiency=t.deficiency,
        rigid=f.is_rigid(),
        isostatic=f.is_isostatic(),
        strategy=CONTRACTION if options.cost is None else "contraction/custom",
        notes=notes,
        takeover=u,
        offered=len(t.cand.pairs),
    )
    f.record(
        {"step": "lose", "vehicle": vid, "added": [list(e) for e in links], "strategy": CONTRACTION, "takeover": u}
    )
    return repair
