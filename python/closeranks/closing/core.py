"""The greedy core of closing ranks, shared by every loss policy.

The candidate links (pairs of the lost vehicle's former neighbours that are not linked)
form, after contraction by the surviving links, a matroid whose bases all have the
rank deficiency as size (``k - d`` for a vehicle of degree ``k`` in an isostatic
formation). Greedy over the candidates sorted by cost therefore returns the fewest links
and, for any additive cost, the cheapest such set (Eren, Belhumeur & Morse 2002, made
optimal). The independence oracle is the incremental pebble game in 2D and the exact
motion-vector oracle over a prime field in 3D, both in the Rust core.

:func:`close_ranks` runs the greedy for one loss and :func:`make_repair` turns what it
did into a :class:`~closeranks.Repair`; a loss policy (``closeranks.closing.lose`` for
plain formations, ``closeranks.closing.delaunay`` for Delaunay ones) combines the two.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import FormationError, RepairError
from ..rigidity.margin import formation_margin
from .at_positions import choose_at_positions
from .options import LossOptions
from .repair import Repair
from .strategies import STIFFEST, by_length_alone, candidate_costs

if TYPE_CHECKING:
    from ..model import Formation

__all__ = ["Closing", "close_ranks", "make_repair"]


@dataclass
class Closing:
    """What the greedy did for one loss (slots, not ids): the candidates it was given,
    in the order it tried them, and the ones it added."""

    slot: int
    neighbours: list[int]
    candidates: np.ndarray  # (c, 2) after max_range, in try order
    costs: np.ndarray  # per candidate
    lengths: np.ndarray  # per candidate
    preferred: np.ndarray  # bool per candidate
    n_preferred_all: int  # preferred candidates before max_range
    added: np.ndarray  # (s, 2) in the order chosen
    added_costs: np.ndarray
    added_lengths: np.ndarray
    added_preferred: np.ndarray
    deficiency: int
    margin_before: float | None
    notes: list[str]


@dataclass
class _Candidates:
    """Candidate slot pairs with their costs, in the order the greedy tries them."""

    pairs: np.ndarray
    costs: np.ndarray
    lengths: np.ndarray
    preferred: np.ndarray
    n_all: int  # before max_range
    n_preferred_all: int  # preferred ones before max_range


def _candidates(
    f: Formation, slot: int, options: LossOptions, prefer: Callable[[np.ndarray], np.ndarray] | None
) -> _Candidates:
    if options.cost is None and prefer is None and by_length_alone(options.strategy):
        return _shortest_candidates(f, slot, options.max_range)
    cand = f.framework.candidate_pairs(slot).astype(np.int64)  # by slots: see _try_order
    n_all = len(cand)
    costs, lengths = candidate_costs(f, cand, options.strategy, options.cost)
    # Without `prefer` no candidate is preferred: the all-False key would not change the
    # (stable) order, so the common loss skips it and its count.
    preferred = prefer(cand) if prefer is not None else None
    n_preferred_all = int(preferred.sum()) if preferred is not None else 0
    if options.max_range is not None:
        keep = lengths <= options.max_range
        cand, preferred = cand[keep], None if preferred is None else preferred[keep]
        costs, lengths = _rows(keep, costs, lengths)
    order = _try_order(costs, lengths, preferred)
    costs, lengths = _rows(order, costs, lengths)
    preferred = np.zeros(len(order), dtype=bool) if preferred is None else preferred[order]
    return _Candidates(cand[order], costs, lengths, preferred, n_all, n_preferred_all)


def _shortest_candidates(f: Formation, slot: int, max_range: float | None) -> _Candidates:
    """:func:`_candidates` of the default strategy, ordered by the core in one call: the
    same lengths, bit for bit, in the same stable order."""
    pairs, lengths = f.framework.candidates_by_length(slot, f.slot_positions)
    n_all = len(lengths)
    if max_range is not None:
        keep = lengths <= max_range
        pairs, lengths = pairs[keep], lengths[keep]
    return _Candidates(pairs.astype(np.int64), lengths, lengths, np.zeros(len(lengths), dtype=bool), n_all, 0)


def _try_order(costs: np.ndarray, lengths: np.ndarray, preferred: np.ndarray | None) -> np.ndarray:
    """The order the greedy tries candidates listed by slots (as the core's
    ``candidate_pairs`` lists them: ``a < b``, ascending): the ``preferred`` ones first,
    each group by cost, then length; the sort is stable, so ties stay in slot order."""
    keys = [lengths] if costs is lengths else [lengths, costs]  # "shortest": one key
    if preferred is not None:
        keys.append(~preferred)
    return np.lexsort(keys)


def _rows(rows: np.ndarray, costs: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``costs[rows], lengths[rows]`` (``rows`` a mask or indices); costs that are the
    lengths (``"shortest"``) stay the same array."""
    kept = lengths[rows]
    return kept if costs is lengths else costs[rows], kept


def close_ranks(
    f: Formation,
    vid: Hashable,
    options: LossOptions,
    prefer: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Closing:
    """Lose ``vid`` and run the matroid greedy over its neighbour pairs: candidates that
    ``prefer`` marks first, each group by cost, then length, then slots. Raises
    :class:`RepairError` when the deficiency cannot be made up; the formation is then
    exactly as it was (same vehicles in the same order, same rigidity state)."""
    slot = f.slot(vid)
    f.require_rigid(f"closing ranks after losing {vid!r}")
    fw = f.framework
    nbr_slots = fw.neighbors(slot).tolist()
    c = _candidates(f, slot, options, prefer)
    notes: list[str] = []
    margin_before = None
    offered = c.pairs  # in try order; at the positions, the ones usable there
    if options.at_positions:
        stiffest = options.strategy == STIFFEST and options.cost is None
        tried, margin_before, refused = choose_at_positions(f, slot, c.pairs, stiffest)
        offered = c.pairs[tried]
        if refused:
            notes.append(f"{refused} candidate link(s) refused as degenerate or redundant at the actual positions")
    # Every candidate together always makes up the deficiency of a rigid formation
    # (G - v plus all pairs of v's neighbours is rigid), so a refusal is possible only
    # when some were held back; only then is the rigidity state saved for a rollback.
    checkpoint = f.checkpoint() if len(offered) < c.n_all else None
    added, deficiency, missing, restored = fw.lose(slot, offered.astype(np.uint32), options.oracle)
    if missing:
        _refuse(f, vid, slot, checkpoint, restored, deficiency, missing, len(nbr_slots), options)
    f.forget_vehicle(vid)
    # The core returns the candidates it added as they were given: rows of c.pairs.
    row = c.pairs.tolist().index
    chosen = np.array([row(pair) for pair in added.tolist()], dtype=np.intp)
    added_costs, added_lengths = _rows(chosen, c.costs, c.lengths)
    return Closing(
        slot,
        nbr_slots,
        c.pairs,
        c.costs,
        c.lengths,
        c.preferred,
        c.n_preferred_all,
        added.astype(np.int64),
        added_costs,
        added_lengths,
        c.preferred[chosen],
        int(deficiency),
        margin_before,
        notes,
    )


def _refuse(
    f: Formation,
    vid: Hashable,
    slot: int,
    checkpoint: Any,
    restored: int | None,
    deficiency: int,
    missing: int,
    degree: int,
    options: LossOptions,
) -> None:
    """Put the formation back as it was and raise the RepairError of a refused loss."""
    if checkpoint is not None:
        f.rollback(checkpoint)
    elif restored is not None and restored != slot:  # impossible: every candidate was offered
        raise FormationError(f"internal error: closing ranks after losing {vid!r} failed with every candidate")
    if options.max_range is not None:
        why = f" within max_range={options.max_range:g}"
    else:
        why = " at these positions" if options.at_positions else ""
    raise RepairError(
        f"closing ranks after losing {vid!r} needs {deficiency} new link(s) between its "
        f"{degree} former neighbours, but only {deficiency - missing} independent one(s) "
        f"can be made{why}: {missing} missing. The formation is unchanged.",
        missing=int(missing),
    )


def make_repair(
    f: Formation,
    vid: Hashable,
    c: Closing,
    options: LossOptions,
    added: np.ndarray | None = None,
    total_cost: float | None = None,
    total_length: float | None = None,
    **extra: Any,
) -> Repair:
    """The Repair of a closing (``added`` and the totals override the greedy's own when a
    kind adds more links, e.g. a retriangulated hole); records the loss in the history."""
    pairs = c.added if added is None else added
    links = f.links_at(pairs.tolist())
    neighbours = f.ids_at(c.neighbours)
    after = formation_margin(f) if options.at_positions else None
    notes = list(c.notes)
    if after is not None and after.nearly_flexible:
        notes.append(f"the repaired formation is {after.verdict}")
    length = float(np.add.reduce(c.added_lengths)) if total_length is None else total_length
    cost = float(np.add.reduce(c.added_costs)) if total_cost is None else total_cost
    fw = f.framework
    dof = fw.dof()  # the verdicts of f.is_rigid() and f.is_isostatic(), read once
    repair = Repair(
        vehicle=vid,
        neighbours=neighbours,
        dropped=[(vid, u) for u in neighbours],
        added=links,
        cost=cost,
        length=length,
        deficiency=c.deficiency,
        rigid=dof == 0,
        isostatic=dof == 0 and fw.rank() == fw.n_edges,
        strategy=options.label,
        margin_before=c.margin_before,
        margin_after=after.margin if after is not None else None,
        relative_margin_after=(
            float(after.relative_margin) if after is not None and math.isfinite(after.relative_margin) else None
        ),
        notes=notes,
        **extra,
    )
    f.record({"step": "lose", "vehicle": vid, "added": [list(e) for e in links]})
    return repair
