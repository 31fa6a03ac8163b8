"""Stiffen a formation where it stands: the fewest extra links that raise its relative
rigidity margin to a target (``Formation.stiffen``, ``closeranks stiffen``).

A minimally rigid formation softens as it grows (see :mod:`closeranks.rigidity.margin`);
closing ranks keeps it minimal. Stiffening adds redundancy on purpose: each round takes
the softest motions ``u_1 .. u_k`` of the current formation (right singular vectors of
``R(p)`` for its ``k`` smallest non-trivial singular values ``s_i``) and the candidate
links (pairs of vehicles not linked, at most ``max_range`` apart). A link ``e = (a, b)``
adds the row ``r_e`` (``p_a - p_b`` at ``a``, ``p_b - p_a`` at ``b``) to ``R``; its
first-order gain on mode ``i`` is ``(r_e . u_i)^2``, and on the span of the ``k``
modes it turns ``diag(s_i^2)`` into ``diag(s_i^2) + g g^T`` (``g_i = r_e . u_i``), whose
smallest eigenvalue (never above ``s_2^2``: one link lifts one mode) predicts the new
margin. The round picks, greedily, the link with the largest predicted margin (the
shortest among near ties: fewest first, then cheapest), adds its term, and goes on
while the prediction stays below both the target and the ``k``-th mode (beyond which
the modes are unknown). Then the softest modes of the new formation (which the next
round needs) estimate its margin and, while below the target and within ``max_links``,
another round follows; the margin is recomputed
(:func:`~closeranks.rigidity.margin.rigidity_margin`) when the estimate reaches the
target, and at the end. The modes come from :class:`~closeranks.rigidity.modes.SoftModes`:
for a large isostatic formation, one sparse LU for every round. Exact scores are
computed only for the candidates whose closed-form bounds can reach the best. The
result states the relative margin before and after, recomputed, and how much
redundancy was added.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .._deps import lazy
from ..errors import FormationError
from ..model import registry
from ..rigidity.margin import NEARLY_FLEXIBLE, rigidity_margin
from ..rigidity.matrix import trivial_motions
from ..rigidity.modes import SoftModes
from ..validation import check_int, check_number

if TYPE_CHECKING:
    from collections.abc import Hashable

    import scipy.spatial as spatial

    from ..model import Formation
else:
    spatial = lazy("scipy.spatial")

__all__ = ["DEFAULT_TARGET", "Stiffening", "stiffen"]

#: Relative margin that :func:`stiffen` aims at when no target is given: a hundred
#: times the "nearly flexible" threshold (:data:`~closeranks.rigidity.margin.NEARLY_FLEXIBLE`).
DEFAULT_TARGET = 100 * NEARLY_FLEXIBLE
# Softest modes followed per round.
_MODES = 8
# Candidates within this fraction of the best predicted value count as ties.
_TIE = 0.01
# Exact scores are computed for candidates in chunks of this many, best bound first.
_CHUNK = 2048
# Bisection steps of the secular equation (2^-50 of the bracket).
_BISECTIONS = 50
# Links per round (then the margin is recomputed): one for small formations, where a
# recomputation is cheap and the model's optimism in a batch costs links (measured:
# a 300-vehicle Henneberg formation to 1e-3 takes 27 links one by one, 47 in batches
# of up to 8); a few above, where recomputations dominate the time (10^4 vehicles to
# 1e-4: 76 links in 29 s by fours, 98 links in 28 s by eights).
_PER_ROUND_SMALL, _PER_ROUND_LARGE, _SMALL_COLUMNS = 1, 4, 4000


@dataclass
class Stiffening:
    """What :func:`stiffen` added.

    Attributes
    ----------
    added : list of tuple
        The new links, in the order they were chosen.
    length : float
        Their total length.
    relative_margin_before, relative_margin_after : float
        Relative rigidity margin (``margin / sigma_max``) before and after, recomputed.
    target : float
        The relative margin aimed at.
    reached : bool
        ``relative_margin_after >= target``.
    redundant_links : int
        Links beyond a minimally rigid formation's ``d n - d(d+1)/2`` after stiffening:
        the redundancy the formation now has (it is no longer minimal, by choice).
    candidates : int
        How many candidate links there were (pairs within ``max_range``).
    rounds : int
        Margin recomputations after the first.
    notes : list of str
        Why it stopped short, if it did.
    """

    added: list[tuple[Hashable, Hashable]]
    length: float
    relative_margin_before: float
    relative_margin_after: float
    target: float
    reached: bool
    redundant_links: int
    candidates: int
    rounds: int
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "added": [list(e) for e in self.added],
            "length": self.length,
            "relative_margin_before": self.relative_margin_before,
            "relative_margin_after": self.relative_margin_after,
            "target": self.target,
            "reached": self.reached,
            "redundant_links": self.redundant_links,
            "candidates": self.candidates,
            "rounds": self.rounds,
            "notes": list(self.notes),
        }


def _candidates(pos: np.ndarray, links: np.ndarray, max_range: float) -> np.ndarray:
    """Unlinked pairs (i < j) at most ``max_range`` apart, sorted by length."""
    pairs = spatial.cKDTree(pos).query_pairs(max_range, output_type="ndarray").astype(np.int64)
    if pairs.size == 0:
        return np.zeros((0, 2), np.int64)
    pairs = np.sort(pairs, axis=1)
    n = pos.shape[0]
    have = np.sort(links, axis=1) if links.size else np.zeros((0, 2), np.int64)
    keep = ~np.isin(pairs[:, 0] * n + pairs[:, 1], have[:, 0] * n + have[:, 1])
    pairs = pairs[keep]
    lengths = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0], lengths))]


def _smallest_after(
    lam: np.ndarray, W: np.ndarray, lo: np.ndarray | None = None, hi: np.ndarray | None = None
) -> np.ndarray:
    """Smallest eigenvalue of ``diag(lam) + w w^T`` for each row ``w`` of ``W`` (``lam``
    ascending): the root in ``[lam_1, lam_1 + |w|^2]`` (and below ``lam_2``) of the
    secular equation ``1 + sum_i w_i^2 / (lam_i - x) = 0``, by bisection (in the bracket
    ``[lo, hi]`` if given, e.g. from :func:`_bounds`)."""
    w2 = W**2
    if lo is None or hi is None:
        lo = np.full(W.shape[0], lam[0])
        hi = lam[0] + w2.sum(axis=1)
        if lam.size > 1:
            hi = np.minimum(hi, lam[1])
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            f = 1.0 + np.sum(w2 / (lam[None, :] - mid[:, None]), axis=1)
        # Between lam_1 and lam_2, f rises from -inf to +inf: f < 0 left of the root.
        below = f < 0
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return lo


def _bounds(lam: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of :func:`_smallest_after` for each row ``w`` of ``W``, in
    closed form: the smallest eigenvalues of two 2 x 2 matrices. Upper: the matrix
    compressed to its first two coordinates (Cauchy interlacing). Lower: every mode past
    the first moved down to ``lam_2`` with their weight (``diag(lam_1, lam_2) + u u^T``,
    ``u = (w_1, |w_2..k|)``), whose secular function is above the true one."""
    a = lam[0] + W[:, 0] ** 2
    if lam.size == 1:
        return a, a

    def smallest(c: np.ndarray, b: np.ndarray) -> np.ndarray:
        return 0.5 * (a + c) - np.sqrt((0.5 * (a - c)) ** 2 + b**2)

    tail = np.sum(W[:, 1:] ** 2, axis=1)
    lower = smallest(lam[1] + tail, W[:, 0] * np.sqrt(tail))
    upper = smallest(lam[1] + W[:, 1] ** 2, W[:, 0] * W[:, 1])
    return lower, upper


def _best_candidate(lam: np.ndarray, W: np.ndarray, used: np.ndarray) -> tuple[int, float]:
    """The candidate (row of ``W``) with the largest predicted smallest eigenvalue, the
    first in cost order among near ties, and that value; ``(-1, -inf)`` if none is left.
    Exact scores in chunks, largest upper bound (:func:`_bounds`) first, only while the
    bound can still reach the best (or tie with it): measured at 10^4 vehicles, ~2 10^4
    of ~2 10^5 candidates."""
    lower, upper = _bounds(lam, W)
    upper[used] = -np.inf
    scores = np.full(W.shape[0], -np.inf)
    best = float(np.max(lower, where=~used, initial=-np.inf))
    threshold = best - _TIE * (best - lam[0]) if np.isfinite(best) else -np.inf
    # Only candidates whose bound reaches the best lower bound can matter: sort those.
    maybe = np.flatnonzero(upper >= threshold)
    order = maybe[np.argsort(-upper[maybe], kind="stable")]
    start = 0
    while start < order.size and np.isfinite(upper[order[start]]) and upper[order[start]] >= threshold:
        idx = order[start : start + _CHUNK]
        scores[idx] = _smallest_after(lam, W[idx], np.maximum(lower[idx], lam[0]), upper[idx])
        start += _CHUNK
        best = float(scores.max())
        threshold = best - _TIE * (best - lam[0])
    if not np.isfinite(best):
        return -1, best
    # Near ties: the first in cost order (candidates are sorted by length).
    return int(np.flatnonzero(scores >= threshold)[0]), best


def _pick(
    pos: np.ndarray, cand: np.ndarray, sig: np.ndarray, V: np.ndarray, goal2: float, budget: int | None
) -> list[int]:
    """One round of greedy picks (indices into ``cand``) on the model of the ``k``
    softest modes: ``diag(s_i^2)`` plus the rank-one term ``g g^T`` of each link, with
    ``g_i = r_e . u_i`` (first order in the new rows, exact within the subspace)."""
    n, d = pos.shape
    k = sig.size
    a, b = cand[:, 0], cand[:, 1]
    Vr = V.reshape(n, d, k)
    G = np.einsum("cd,cdk->ck", pos[a] - pos[b], Vr[a] - Vr[b])  # (c, k)
    M = np.diag(sig.astype(float) ** 2)
    # Modes beyond the k followed are unknown: stop once the model passes the k-th.
    ceiling = min(goal2, float(sig[-1]) ** 2) if k > 1 else goal2
    used = np.zeros(cand.shape[0], bool)
    chosen: list[int] = []
    while budget is None or len(chosen) < budget:
        lam, Q = np.linalg.eigh(M)
        if lam[0] >= ceiling:
            break
        j, best = _best_candidate(lam, G @ Q, used)
        if j < 0 or not best > lam[0] * (1 + 1e-9):
            break
        chosen.append(j)
        used[j] = True
        M = M + np.outer(G[j], G[j])
    return chosen


def _arguments(target: Any, max_links: Any, max_range: Any) -> tuple[float, int | None, float | None]:
    """Checked ``(target, max_links, max_range)``; a bad one raises FormationError."""
    goal = DEFAULT_TARGET if target is None else check_number(target, "target", strict=True)
    if not goal < 1:
        raise FormationError(f"target must be a relative margin in (0, 1), got {target!r}")
    budget = None if max_links is None else check_int(max_links, "max_links", minimum=0)
    reach = None if max_range is None else check_number(max_range, "max_range", strict=True)
    return goal, budget, reach


@dataclass
class _Growth:
    """The links of the formation as stiffening goes (slot pairs), and how it went."""

    links: np.ndarray
    relative_margin: float
    rounds: int = 0
    notes: list[str] = field(default_factory=list)


def _grow(pos: np.ndarray, g: _Growth, cand: np.ndarray, goal: float, max_links: int | None, reach: float) -> None:
    """Rounds of picks on the softest modes until ``goal``, the budget, or the candidates
    run out (``g`` updated in place). The softest modes after a round (which the next
    round needs anyway) estimate the margin; the margin is recomputed
    (:func:`~closeranks.rigidity.margin.rigidity_margin`) before it is trusted: when the
    estimate reaches the goal, and at the end."""
    n, d = pos.shape
    first = g.links.shape[0]
    per_round = _PER_ROUND_SMALL if n * d <= _SMALL_COLUMNS else _PER_ROUND_LARGE
    modes = SoftModes(pos, g.links)
    found = None
    exact = True
    while g.relative_margin < goal:
        budget = per_round if max_links is None else min(per_round, max_links - (g.links.shape[0] - first))
        if budget <= 0:
            g.notes.append(f"stopped at max_links={max_links}")
            break
        if cand.shape[0] == 0:
            g.notes.append(f"no candidate link left within max_range={reach:.4g}")
            break
        sig, V, smax = found if found is not None else modes(_MODES)
        picks = _pick(pos, cand, sig, V, (goal * smax) ** 2, budget)
        if not picks:
            g.notes.append("no candidate link raises the softest modes")
            break
        g.links = np.vstack([g.links, cand[picks]])
        modes.add(cand[picks])
        cand = np.delete(cand, picks, axis=0)
        g.rounds += 1
        found = modes(_MODES)
        g.relative_margin, exact = float(found[0][0] / found[2]), False
        if g.relative_margin >= goal:
            g.relative_margin, exact = rigidity_margin(pos, g.links).relative_margin, True
    if not exact:
        g.relative_margin = rigidity_margin(pos, g.links).relative_margin


def stiffen(
    f: Formation,
    target: float | None = None,
    max_links: int | None = None,
    max_range: float | None = None,
) -> Stiffening:
    """Add the fewest (and cheapest) links that raise the relative margin to ``target``.

    Parameters
    ----------
    f : Formation
        A formation that is infinitesimally rigid at its positions; changed in place
        (nothing changes when the call is refused).
    target : float, optional
        Relative margin to reach (``margin / sigma_max``, in ``(0, 1)``); default
        :data:`DEFAULT_TARGET` (1e-4).
    max_links : int, optional
        Add at most this many links (then the margin is raised as far as they can).
    max_range : float, optional
        New links join vehicles at most this far apart; default the longest link the
        formation has (vehicles link only to those they can sense).

    Returns
    -------
    Stiffening
        ``added``, ``relative_margin_before``/``_after`` (recomputed), ``reached``,
        ``redundant_links`` and notes.

    Raises
    ------
    FormationError
        Bad arguments, or a formation that is not infinitesimally rigid at its
        positions (stiffening starts from a rigid formation: close ranks or augment first).

    Examples
    --------
    >>> import closeranks as cr
    >>> f = cr.henneberg(60, seed=3, conditioned=False)
    >>> s = f.stiffen(target=1e-2)
    >>> s.reached, s.relative_margin_after >= 1e-2, s.redundant_links == len(s.added)
    (True, True, True)
    """
    goal, budget, reach_arg = _arguments(target, max_links, max_range)
    ids, pos, links = f.to_arrays()
    n, d = pos.shape
    start = rigidity_margin(pos, links)
    if not start.rigid:
        raise FormationError(
            "stiffen needs a formation that is infinitesimally rigid at its positions "
            f"(numerical rank {start.rank} < {start.expected_rank}); close ranks or augment first"
        )
    lengths = np.linalg.norm(pos[links[:, 0]] - pos[links[:, 1]], axis=1) if links.size else np.zeros(0)
    reach = reach_arg if reach_arg is not None else (float(lengths.max()) if lengths.size else 0.0)
    cand = _candidates(pos, links, reach) if reach > 0 else np.zeros((0, 2), np.int64)
    g = _Growth(links, float(start.relative_margin))
    _grow(pos, g, cand, goal, budget, reach)
    new_pairs = g.links[links.shape[0] :]
    new_links = [(ids[a], ids[b]) for a, b in new_pairs.tolist()]
    if new_links:
        f.add_links(new_links)
        f.record({"step": "stiffen", "added": [list(e) for e in new_links]})
    return Stiffening(
        added=new_links,
        length=float(np.linalg.norm(pos[new_pairs[:, 0]] - pos[new_pairs[:, 1]], axis=1).sum()),
        relative_margin_before=float(start.relative_margin),
        relative_margin_after=g.relative_margin,
        target=goal,
        reached=g.relative_margin >= goal,
        redundant_links=int(g.links.shape[0] - (d * n - trivial_motions(n, d))),
        candidates=int(cand.shape[0]),
        rounds=g.rounds,
        notes=g.notes,
    )


registry.register_operation("stiffen", stiffen)
