"""Merging formations: the fewest and cheapest links between them that make the union
rigid.

The vehicles of the formations joined keep their positions and links (their ids must
not clash); the candidates are the pairs of vehicles of *different* formations, within
``max_range`` (k-d tree) or, without it, in rounds of a growing radius (the same greedy
as over every pair). The union needs the rank deficiency of its links: 3 new links in
the plane and 6 in space between two rigid formations (of at least d vehicles each),
3(m - 1) and 6(m - 1) for m of them. When every formation is rigid, a link between two
of them acts only on their relative rigid motions, through the Plücker coordinates of
its line, so the greedy costs nothing that grows with their size
(:func:`closeranks.closing.engine.body_basis`); otherwise the engine works on the whole
union. Nothing changes before the links are known: a refusal leaves every formation as
it was.

>>> import numpy as np, closeranks as cr
>>> f = cr.henneberg(10, dim=2, seed=1)
>>> g0 = cr.henneberg(8, dim=2, seed=2)
>>> g = cr.Formation({f"g{v}": np.asarray(p) + (1.5, 0) for v, p in g0.positions.items()},
...                  [(f"g{a}", f"g{b}") for a, b in g0.links])
>>> r = f.merge(g)
>>> len(r.added), f.n_vehicles, f.is_isostatic()
(3, 18, True)
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import FormationError, RepairError
from ..model import Formation, registry, require_formation
from .augment import ALL_PAIRS_UP_TO, first_radius
from .change import Change, MergeResult
from .directed import with_maintainers
from .engine import Candidates, body_basis, cheapest_basis, ordered, random_coords, take_all
from .options import LossOptions, loss_options

__all__ = ["merge", "merge_into"]


@dataclass
class _Union:
    """The formations side by side, on the slots the merged formation will have: f's
    own, then each other's vehicles in order."""

    positions: np.ndarray  # by slot
    part: np.ndarray  # by slot, -1 for f's dead slots
    live: np.ndarray  # live slots
    kept: np.ndarray  # every link, on slots
    others: list[tuple[list[Hashable], np.ndarray, np.ndarray]]  # ids, positions, links (slots)
    n_slots: int


def _formations(items: Any, what: str) -> list[Formation]:
    """``items`` as a list of formations, or a FormationError naming the first other."""
    if isinstance(items, (str, bytes)) or not isinstance(items, Iterable):
        raise FormationError(f"{what} must be a sequence of formations, got {items!r}")
    return [require_formation(g, what) for g in items]


def _union(f: Formation, others: Sequence[Formation]) -> _Union:
    dim = f.dim
    seen: dict[Hashable, int] = {v: 0 for v in f.vehicles}
    for k, g in enumerate(others, start=1):
        if g.dim != dim:
            raise FormationError(f"cannot merge a {g.dim}D formation into a {dim}D one")
        for v in g.vehicles:
            if v in seen:
                where = "the formation merged into" if seen[v] == 0 else f"formation {seen[v]} merged"
                raise FormationError(f"vehicle id {v!r} of formation {k} merged is also in {where}: ids must not clash")
            seen[v] = k
    fw = f.framework
    pos = [np.asarray(f.slot_positions)]
    part = np.full(f.n_slots, -1, dtype=np.int64)
    live = [fw.vertices().astype(np.int64)]
    part[live[0]] = 0
    kept = [fw.edges().astype(np.int64).reshape(-1, 2)]
    parts_out = []
    offset = f.n_slots
    for k, g in enumerate(others, start=1):
        ids, gpos, glinks = g.to_arrays()
        slots = offset + np.arange(len(ids))
        pos.append(gpos.reshape(-1, dim))
        part = np.concatenate([part, np.full(len(ids), k)])
        live.append(slots)
        kept.append(offset + glinks.reshape(-1, 2))
        parts_out.append((ids, gpos.reshape(-1, dim), offset + glinks.reshape(-1, 2)))
        offset += len(ids)
    return _Union(
        np.vstack(pos) if pos else np.zeros((0, dim)), part, np.concatenate(live), np.vstack(kept), parts_out, offset
    )


def _cross(u: _Union, local: np.ndarray, sub: np.ndarray) -> np.ndarray:
    pairs = sub[local]
    return pairs[u.part[pairs[:, 0]] != u.part[pairs[:, 1]]]


def _costs(f: Formation, u: _Union, pairs: np.ndarray, options: LossOptions) -> np.ndarray | None:
    """Costs of cross pairs when ``f``'s own strategy code cannot see the other slots."""
    if options.cost is None and options.strategy == "shortest":
        return None if not len(pairs) else np.linalg.norm(u.positions[pairs[:, 0]] - u.positions[pairs[:, 1]], axis=1)
    if options.cost is None and options.strategy == "low-degree":
        deg = np.bincount(u.kept.reshape(-1), minlength=u.n_slots).astype(np.float64)
        return deg[pairs].sum(axis=1) if len(pairs) else np.zeros(0)
    # a custom cost (or strategy) sees the merged formation: build it once
    ids = f.ids_at(range(f.n_slots)) + [v for ids_, _, _ in u.others for v in ids_]
    keep = [s for s in range(u.n_slots) if ids[s] is not None]
    index = {s: i for i, s in enumerate(keep)}
    tmp = Formation(
        u.positions[keep],
        np.array([[index[a], index[b]] for a, b in u.kept.tolist()], dtype=np.int64).reshape(-1, 2),
        ids=[ids[s] for s in keep],
    )
    if options.cost is not None:
        return np.array([float(options.cost(tmp, ids[a], ids[b])) for a, b in pairs.tolist()], dtype=np.float64)
    raise FormationError(f"strategy {options.strategy!r} cannot cost links between formations; use cost=")


def _candidates(f: Formation, u: _Union, options: LossOptions, r: float, lo: float) -> Candidates:
    from scipy.spatial import cKDTree

    pos = u.positions[u.live]
    local = cKDTree(pos).query_pairs(r, output_type="ndarray").astype(np.int64).reshape(-1, 2)
    if lo >= 0 and len(local):
        d = np.linalg.norm(pos[local[:, 0]] - pos[local[:, 1]], axis=1)
        local = local[d > lo]
    pairs = _cross(u, local, u.live)
    return ordered(f, pairs, options, costs=_costs(f, u, pairs, options), positions=u.positions)


def _all_cross(f: Formation, u: _Union, options: LossOptions) -> Candidates:
    n = len(u.live)
    if n > ALL_PAIRS_UP_TO:
        raise FormationError(
            f"merging {n} vehicles with strategy {options.label!r} over every pair: give max_range "
            "(the length-ordered 'shortest' strategy needs none)"
        )
    i, j = np.triu_indices(n, 1)
    pairs = _cross(u, np.column_stack([i, j]), u.live)
    return ordered(f, pairs, options, costs=_costs(f, u, pairs, options), positions=u.positions)


def _bodies(f: Formation, others: Sequence[Formation]) -> bool:
    """Every formation rigid with at least d vehicles: the Plücker engine applies."""
    return all(g.is_rigid() and g.n_vehicles >= g.dim for g in (f, *others))


def _greedy(
    f: Formation, u: _Union, c: Candidates, bodies: bool, m: int, have: np.ndarray
) -> tuple[np.ndarray, int, int]:
    """(accepted mask, deficiency, missing) over ``c`` given the links ``have``."""
    dim = f.dim
    coords = random_coords(u.n_slots, dim, salt=u.n_slots)
    if bodies:
        # the links added so far between the parts are rows too: offer them first
        extra = have[len(u.kept) :]
        offered = np.vstack([extra, c.pairs]) if len(extra) else c.pairs
        body = np.where(u.part >= 0, u.part, np.iinfo(np.uint32).max).astype(np.uint32)
        accepted = body_basis(dim, coords, body, m, offered)[len(extra) :]
        deficiency = (dim * (dim + 1) // 2) * (m - 1)
        return accepted, deficiency, deficiency - len(extra) - int(accepted.sum())
    if dim != 2:
        coords[: f.n_slots * dim] = f.framework.coords()  # f's own generic coordinates, the rest fresh
    basis = cheapest_basis(dim, u.n_slots, len(u.live), have, c.pairs, coords if dim != 2 else None)
    return basis.accepted, basis.deficiency + (len(have) - len(u.kept)), basis.missing


def merge_into(
    f: Formation,
    others: Sequence[Formation],
    max_range: float | None = None,
    strategy: str = "shortest",
    *,
    cost: Callable[[Formation, Any, Any], float] | None = None,
) -> Change:
    """Join ``others`` into ``f`` with the fewest and cheapest links between them; the
    others are unchanged. See :meth:`Formation.merge`."""
    options = loss_options(strategy, max_range, cost)
    others = _formations(others, "the formations to merge")
    if not others:
        raise FormationError("merge needs at least one formation to join")
    u = _union(f, others)
    m = len(others) + 1
    bodies = _bodies(f, others)
    have = u.kept
    rounds: list[tuple[Candidates, np.ndarray]] = []
    deficiency = None
    if max_range is not None or options.strategy != "shortest" or options.cost is not None:
        c = _candidates(f, u, options, max_range, -1.0) if max_range is not None else _all_cross(f, u, options)
        accepted, deficiency, missing = _greedy(f, u, c, bodies, m, have)
        rounds.append((c, accepted))
    else:
        pos = u.positions[u.live]
        diameter = float(np.linalg.norm(np.ptp(pos, axis=0))) if len(pos) else 0.0
        r, lo = first_radius(pos) if len(pos) > 1 else 1.0, -1.0
        while True:
            c = _candidates(f, u, options, r, lo)
            accepted, d, missing = _greedy(f, u, c, bodies, m, have)
            deficiency = d if deficiency is None else deficiency
            rounds.append((c, accepted))
            have = np.vstack([have, c.pairs[accepted]])
            if not missing or r > diameter:
                break
            lo, r = r, 2 * r
    if missing:
        why = f" within max_range={options.max_range:g}" if options.max_range is not None else ""
        raise RepairError(
            f"merging {m} formations needs {deficiency} new link(s) between them, but only {deficiency - missing} "
            f"independent one(s) can be made{why}: {missing} missing; the formations stay apart. "
            "Every formation is unchanged.",
            missing=int(missing),
        )
    return _apply(f, u, rounds, int(deficiency), options)


def _apply(
    f: Formation, u: _Union, rounds: list[tuple[Candidates, np.ndarray]], deficiency: int, options: LossOptions
) -> Change:
    joined: list[Hashable] = []
    links: list[np.ndarray] = []
    for ids, pos, glinks in u.others:
        f.add_vehicles(ids, pos)
        joined.extend(ids)
        links.append(glinks)
    chosen, total_cost, length = take_all(rounds)
    new = np.vstack([*links, chosen])
    if len(new):
        f.framework.add_edges(np.ascontiguousarray(new, dtype=np.uint32), f.slot_positions if f.dim == 2 else None)
    if f.directed and links:  # the joined links keep their maintainers (first end if undirected)
        f.set_maintainers(np.vstack(links))
    added = f.links_at(chosen.tolist())
    if f.dim == 2 and f.framework.dof():
        raise FormationError("internal error: the merged formation is not rigid after the links were added")
    change = Change.after(f, "merge", added, (total_cost, length), deficiency, options.label, joined=joined)
    f.record(
        {
            "step": "merge",
            "vehicles": joined,
            "links": [list(e) for e in f.links_at(np.vstack(links).tolist())] if links else [],
            "added": [list(e) for e in added],
        }
    )
    return with_maintainers(f, change)


def merge(
    formations: Sequence[Formation],
    max_range: float | None = None,
    strategy: str = "shortest",
    *,
    cost: Callable[[Formation, Any, Any], float] | None = None,
    name: str | None = None,
) -> MergeResult:
    """Merge formations into a new one (they are unchanged) with the fewest and cheapest
    links between them.

    Parameters
    ----------
    formations : sequence of Formation
        Two or more, of one dimension, with distinct vehicle ids.
    max_range, strategy, cost
        As for :meth:`Formation.merge`.
    name : str, optional
        Name of the new formation (default: the first one's).

    Returns
    -------
    MergeResult
        ``.formation`` (the merged formation) and the record's fields (``added``,
        ``cost``, ``length``, ``deficiency``, ``rigid``, ``isostatic``, ``joined``).

    Examples
    --------
    >>> import numpy as np, closeranks as cr
    >>> parts = [cr.Formation({f"{k}-{v}": np.asarray(p) + (2.0 * k, 0) for v, p in
    ...          cr.henneberg(6, dim=2, seed=k).positions.items()},
    ...          [(f"{k}-{a}", f"{k}-{b}") for a, b in cr.henneberg(6, dim=2, seed=k).links]) for k in range(3)]
    >>> res = cr.merge(parts)
    >>> len(res.added), res.formation.n_vehicles, res.formation.is_isostatic()
    (6, 18, True)
    """
    formations = _formations(formations, "merge's formations")
    if len(formations) < 2:
        raise FormationError(f"merge needs two or more formations, got {len(formations)}")
    base = formations[0].copy()
    if name is not None:
        base.name = name
    change = merge_into(base, formations[1:], max_range, strategy, cost=cost)
    return MergeResult(base, change)


def _formation_merge(
    f: Formation,
    other: Formation | Sequence[Formation],
    max_range: float | None = None,
    strategy: str = "shortest",
    *,
    cost: Callable[[Formation, Any, Any], float] | None = None,
) -> Change:
    others: Any = other if isinstance(other, (list, tuple)) else [other]  # checked by merge_into
    return merge_into(f, others, max_range, strategy, cost=cost)


registry.register_operation("merge", _formation_merge)
