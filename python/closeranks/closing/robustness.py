"""Robustness maps: before the losses, what each single loss would need.

:func:`robustness` answers, for every vehicle, what losing it would take to repair
(the links the plain closing-ranks policy would add, their cost and length, or how many
links are missing within ``max_range``) and, for every link, whether its failure leaves
the formation rigid (it is redundant) or needs one new link (among the pairs of the two
ends' neighbours, as ``lose_link`` looks for them). The formation is not changed: the
Rust core loses, records and undoes on one working copy of the incremental state, skips
the vehicles whose loss needs nothing (a certain verdict from the self-stresses), and in
the plane sweeps the others along a Hilbert curve so the pebble game's searches stay
local (n = 10^5 isostatic vehicles: about 15 s for the map). Over-braced formations and
3D use the motion oracle per vehicle that needs a repair (one sparse elimination each).

For the plain kind the map is exactly what ``f.copy().lose(v, ...)`` does, vehicle by
vehicle (tests check it); for Delaunay kinds it is the plain closing-ranks repair (their
Delaunay preference is not applied).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _core
from ..errors import FormationError
from ..model import require_formation
from .options import loss_options
from .strategies import candidate_costs

if TYPE_CHECKING:
    from ..model import Formation

__all__ = ["VehicleLoss", "LinkLoss", "RobustnessMap", "robustness"]


@dataclass(frozen=True)
class VehicleLoss:
    """What losing one vehicle would need."""

    vehicle: Any
    added: list[tuple[Any, Any]]
    deficiency: int
    missing: int
    cost: float
    length: float

    @property
    def feasible(self) -> bool:
        """Can the loss be repaired (within ``max_range``)?"""
        return self.missing == 0


@dataclass(frozen=True)
class LinkLoss:
    """What the failure of one link would need (0 or 1 new link)."""

    link: tuple[Any, Any]
    added: list[tuple[Any, Any]]
    deficiency: int
    missing: int
    length: float

    @property
    def feasible(self) -> bool:
        return self.missing == 0


@dataclass
class RobustnessMap:
    """Per vehicle and per link, what its loss would need; ``worst`` first."""

    vehicles: dict[Any, VehicleLoss]
    links: dict[tuple[Any, Any], LinkLoss]
    max_range: float | None
    strategy: str
    notes: list[str] = field(default_factory=list)

    def worst_vehicles(self, count: int = 10) -> list[VehicleLoss]:
        """Irreparable ones first (most missing), then by repair cost, then links."""
        return sorted(self.vehicles.values(), key=lambda r: (-r.missing, -r.cost, -len(r.added)))[: _count(count)]

    def worst_links(self, count: int = 10) -> list[LinkLoss]:
        """Irreparable ones first (most missing), then by deficiency, then length."""
        return sorted(self.links.values(), key=lambda r: (-r.missing, -r.deficiency, -r.length))[: _count(count)]

    def summary(self) -> dict[str, Any]:
        """Summary statistics (JSON-ready)."""
        v = list(self.vehicles.values())
        costs = np.array([r.cost for r in v if r.feasible]) if v else np.zeros(0)
        links = list(self.links.values())
        return {
            "vehicles": len(v),
            "vehicles_safe": sum(r.deficiency == 0 for r in v),
            "vehicles_irreparable": sum(not r.feasible for r in v),
            "links_needed_max": max((len(r.added) + r.missing for r in v), default=0),
            "cost_mean": float(costs.mean()) if costs.size else 0.0,
            "cost_max": float(costs.max()) if costs.size else 0.0,
            "links": len(links),
            "links_safe": sum(r.deficiency == 0 for r in links),
            "links_irreparable": sum(not r.feasible for r in links),
            "max_range": self.max_range,
            "strategy": self.strategy,
        }

    def to_dict(self) -> dict[str, Any]:
        return {
            "summary": self.summary(),
            "vehicles": [
                {
                    "vehicle": r.vehicle,
                    "added": [list(e) for e in r.added],
                    "deficiency": r.deficiency,
                    "missing": r.missing,
                    "cost": r.cost,
                    "length": r.length,
                }
                for r in self.vehicles.values()
            ],
            "links": [
                {
                    "link": list(r.link),
                    "added": [list(e) for e in r.added],
                    "deficiency": r.deficiency,
                    "missing": r.missing,
                }
                for r in self.links.values()
            ],
            "notes": list(self.notes),
        }


def _vehicle_candidates(f: Formation, slot: int, options: Any) -> tuple[np.ndarray, dict[tuple[int, int], float]]:
    """The plain policy's candidates of ``slot`` in try order, and their costs."""
    cand = f.framework.candidate_pairs(slot).astype(np.int64)
    costs, lengths = candidate_costs(f, cand, options.strategy, options.cost)
    if options.max_range is not None:
        keep = lengths <= options.max_range
        cand, costs, lengths = cand[keep], costs[keep], lengths[keep]
    if cand.size:
        order = np.lexsort((cand[:, 1], cand[:, 0], lengths, costs, np.zeros(len(cand), dtype=bool)))
        cand, costs = cand[order], costs[order]
    return cand.reshape(-1, 2), {(int(a), int(b)): float(c) for (a, b), c in zip(cand.tolist(), costs)}


def _link_candidates(f: Formation, a: int, b: int, max_range: float | None) -> np.ndarray:
    """Unlinked pairs among a, b and their neighbours, other than (a, b), by length."""
    fw = f.framework
    near = sorted({a, b, *fw.neighbors(a).tolist(), *fw.neighbors(b).tolist()})
    pos = f.slot_positions
    pairs = [(x, y) for i, x in enumerate(near) for y in near[i + 1 :] if not fw.has_edge(x, y) and {x, y} != {a, b}]
    if not pairs:
        return np.zeros((0, 2), dtype=np.int64)
    arr = np.array(pairs, dtype=np.int64)
    lengths = np.linalg.norm(pos[arr[:, 0]] - pos[arr[:, 1]], axis=1)
    if max_range is not None:
        arr, lengths = arr[lengths <= max_range], lengths[lengths <= max_range]
    return arr[np.lexsort((arr[:, 1], arr[:, 0], lengths))] if len(arr) else arr


def _flat(lists: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    off = np.zeros(len(lists) + 1, dtype=np.uint64)
    off[1:] = np.cumsum([len(c) for c in lists])
    flat = np.concatenate(lists).astype(np.uint32).reshape(-1, 2) if lists else np.zeros((0, 2), dtype=np.uint32)
    return np.ascontiguousarray(flat), off


def _count(count: object) -> int:
    """How many entries to list: a non-negative integer, or a FormationError."""
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
        raise FormationError(f"count must be a non-negative integer, got {count!r}")
    return int(count)


def robustness(
    f: Formation,
    max_range: float | None = None,
    strategy: str = "shortest",
    *,
    cost: Callable[[Formation, Any, Any], float] | None = None,
    oracle: str = "auto",
    links: bool = True,
) -> RobustnessMap:
    """The robustness map of a rigid formation (see the module notes); ``f`` is unchanged.

    >>> import closeranks as cr
    >>> f = cr.henneberg(30, dim=2, seed=1)
    >>> m = cr.robustness(f)
    >>> m.summary()["vehicles"] == 30 and all(r.feasible for r in m.vehicles.values())
    True
    """
    options = loss_options(strategy, max_range, cost, False, oracle)
    require_formation(f, "the formation of a robustness map").require_rigid("a robustness map")
    fw = f.framework
    slots = fw.vertices().astype(np.int64)
    cands, costs = [], []
    for s in slots.tolist():
        c, k = _vehicle_candidates(f, s, options)
        cands.append(c)
        costs.append(k)
    flat, off = _flat(cands)
    pos = np.ascontiguousarray(f.slot_positions, dtype=np.float64) if f.dim == 2 else None
    added, added_off, deficiency, missing = _core.vehicle_loss_map(
        fw, slots.astype(np.uint32), flat, off, options.oracle, pos
    )
    P = f.slot_positions
    vehicles: dict[Any, VehicleLoss] = {}
    ids = f.ids_at(slots.tolist())
    for i, vid in enumerate(ids):
        a = added[int(added_off[i]) : int(added_off[i + 1])].astype(np.int64)
        total = sum((costs[i][(int(x), int(y))] for x, y in a.tolist()), 0.0)
        ln = float(np.linalg.norm(P[a[:, 0]] - P[a[:, 1]], axis=1).sum()) if len(a) else 0.0
        vehicles[vid] = VehicleLoss(vid, f.links_at(a.tolist()), int(deficiency[i]), int(missing[i]), float(total), ln)
    link_map: dict[tuple[Any, Any], LinkLoss] = {}
    if links:
        E = fw.edges().astype(np.int64)
        lists = [_link_candidates(f, int(a), int(b), options.max_range) for a, b in E.tolist()]
        flat, off = _flat(lists)
        added, added_off, deficiency, missing = _core.link_loss_map(
            fw, np.ascontiguousarray(E, dtype=np.uint32), flat, off
        )
        for i, (a, b) in enumerate(E.tolist()):
            ad = added[int(added_off[i]) : int(added_off[i + 1])].astype(np.int64)
            ln = float(np.linalg.norm(P[ad[:, 0]] - P[ad[:, 1]], axis=1).sum()) if len(ad) else 0.0
            key = tuple(f.ids_at([a, b]))
            link_map[key] = LinkLoss(key, f.links_at(ad.tolist()), int(deficiency[i]), int(missing[i]), ln)
    notes = []
    if f.kind != "plain":
        notes.append(f"kind {f.kind!r}: vehicle losses mapped with the plain closing-ranks repair")
    if max_range is not None and any(not r.feasible for r in vehicles.values()):
        notes.append(f"some losses cannot be repaired within max_range={max_range:g}")
    return RobustnessMap(vehicles, link_map, options.max_range, options.label, notes)
