"""A lost link: the link (a, b) fails while both vehicles fly on.

Every other link is kept; if (a, b) was redundant nothing is needed, otherwise one link
is (in general the rank deficiency of the kept links). The candidates are, by default,
the unlinked pairs of the vehicles within ``hops`` links of a or b (``hops=1``: a, b and
their neighbours), (a, b) itself excluded, within ``max_range``; or a given list. The
greedy of :mod:`.engine` picks the cheapest; a refusal says how many links are missing
and changes nothing.

>>> import closeranks as cr
>>> f = cr.henneberg(20, dim=2, seed=2)
>>> a, b = f.links[5]
>>> r = f.lose_link(a, b)
>>> len(r.added), f.has_link(a, b), f.is_isostatic()
(1, False, True)
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..constructions.qhull import pair_keys
from ..errors import FormationError, InvalidLinkError, RepairError
from ..model import registry
from .change import Change
from .directed import with_maintainers
from .engine import cheapest_basis, ordered
from .options import loss_options

if TYPE_CHECKING:
    from ..model import Formation

__all__ = ["lose_link", "slot_pairs"]


def slot_pairs(f: Formation, pairs: Iterable[tuple[Hashable, Hashable]], what: str = "candidates") -> np.ndarray:
    """Slot pairs of id pairs (unknown ids: UnknownVehicleError; self pairs:
    InvalidLinkError)."""
    if isinstance(pairs, (str, bytes)) or not isinstance(pairs, Iterable):
        raise FormationError(f"{what} must be a list of vehicle id pairs, got {pairs!r}")
    out = []
    for i, pair in enumerate(pairs):
        try:
            a, b = pair
        except (TypeError, ValueError):
            raise FormationError(f"{what}[{i}] must be a pair of vehicle ids, got {pair!r}") from None
        sa, sb = f.slot(a), f.slot(b)
        if sa == sb:
            raise InvalidLinkError(f"{what}[{i}] joins vehicle {a!r} to itself")
        out.append((sa, sb))
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def unlinked(f: Formation, pairs: np.ndarray, also: np.ndarray | None = None) -> np.ndarray:
    """The pairs that are not links (nor in ``also``)."""
    if not len(pairs):
        return pairs.reshape(-1, 2)
    base = f.n_slots
    keys = pair_keys(pairs, base)
    taken = pair_keys(f.framework.edges(), base)
    if also is not None:
        taken = np.concatenate([taken, pair_keys(also, base)])
    return pairs[~np.isin(keys, taken)]


def _near(f: Formation, a: int, b: int, hops: int) -> np.ndarray:
    fw = f.framework
    ring = {a, b}
    frontier = {a, b}
    for _ in range(hops):
        nxt = {int(u) for x in frontier for u in fw.neighbors(x)} - ring
        ring |= nxt
        frontier = nxt
    return np.array(sorted(ring), dtype=np.int64)


def lose_link(
    f: Formation,
    a: Hashable,
    b: Hashable,
    max_range: float | None = None,
    *,
    candidates: Iterable[tuple[Hashable, Hashable]] | None = None,
    hops: int = 1,
    strategy: str = "shortest",
    cost: Callable[[Formation, Any, Any], float] | None = None,
) -> Change:
    """Lose the link (a, b) of ``f`` and restore rigidity; see :meth:`Formation.lose_link`."""
    options = loss_options(strategy, max_range, cost)
    sa, sb = f.slot(a), f.slot(b)
    fw = f.framework
    if sa == sb or not fw.has_edge(sa, sb):
        raise InvalidLinkError(f"there is no link ({a!r}, {b!r})")
    if isinstance(hops, bool) or not isinstance(hops, (int, np.integer)) or hops < 1:
        raise FormationError(f"hops must be a positive integer, got {hops!r}")
    f.require_rigid(f"closing ranks after losing the link ({a!r}, {b!r})")
    lost = np.array([[min(sa, sb), max(sa, sb)]], dtype=np.int64)
    if candidates is None:
        ring = _near(f, sa, sb, int(hops))
        i, j = np.triu_indices(len(ring), 1)
        pairs = unlinked(f, np.column_stack([ring[i], ring[j]]))
        where = f"the {len(ring)} vehicles within {hops} link(s) of {a!r} or {b!r}"
    else:
        pairs = unlinked(f, slot_pairs(f, candidates), also=lost)
        where = f"the {len(pairs)} candidate pair(s) given"
    c = ordered(f, pairs, options)
    edges = fw.edges().astype(np.int64).reshape(-1, 2)
    kept = edges[pair_keys(edges, f.n_slots) != pair_keys(lost, f.n_slots)[0]]
    coords = fw.coords() if f.dim != 2 else None
    basis = cheapest_basis(f.dim, f.n_slots, fw.n_vertices, kept, c.pairs, coords)
    if basis.missing:
        why = f" within max_range={options.max_range:g}" if options.max_range is not None else ""
        hint = " (try hops=2, or candidates=)" if candidates is None else ""
        raise RepairError(
            f"closing ranks after losing the link ({a!r}, {b!r}) needs {basis.deficiency} new link(s), but only "
            f"{basis.deficiency - basis.missing} independent one(s) can be made among {where}{why}: "
            f"{basis.missing} missing{hint}. The formation is unchanged.",
            missing=basis.missing,
        )
    chosen, total_cost, length = c.take(basis.accepted)
    fw.remove_edge(sa, sb)
    if len(chosen):
        fw.add_edges(np.ascontiguousarray(chosen, dtype=np.uint32), f.slot_positions if f.dim == 2 else None)
    added = f.links_at(chosen.tolist())
    notes = [] if basis.deficiency else [f"the link ({a!r}, {b!r}) was redundant: nothing to add"]
    change = Change.after(
        f,
        "lose-link",
        added,
        (total_cost, length),
        basis.deficiency,
        options.label,
        dropped=[(a, b)],
        neighbours=f.ids_at(np.unique(pairs).tolist()) if len(pairs) else [],
        notes=notes,
    )
    f.record({"step": "lose-link", "link": [a, b], "added": [list(e) for e in added]})
    return with_maintainers(f, change)


registry.register_operation("lose_link", lose_link)
