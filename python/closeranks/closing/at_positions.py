"""Closing ranks at the actual positions: the float twin of the exact motion-vector oracle.

:func:`greedy_repair_at_positions` works on arrays (positions and links as in
:mod:`closeranks.rigidity.matrix`); :func:`choose_at_positions` runs it for a loss from
a :class:`~closeranks.Formation` (``f.lose(v, at_positions=True)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._deps import lazy
from ..errors import FormationError
from ..rigidity.margin import MarginResult, rigidity_margin
from ..rigidity.matrix import (
    EPS,
    as_pairs,
    as_positions,
    is_integral,
    orthonormal,
    rigidity_matrix,
    trivial_basis,
    trivial_motions,
)

if TYPE_CHECKING:
    import numpy.typing as npt
    import scipy.linalg as linalg
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from ..model import Formation
else:
    linalg = lazy("scipy.linalg")
    sp = lazy("scipy.sparse")
    spla = lazy("scipy.sparse.linalg")

__all__ = ["RepairAtPositions", "greedy_repair_at_positions", "choose_at_positions"]

# Default relative independence tolerance of the repair (see its docstring).
_REPAIR_RTOL = math.sqrt(EPS)


@dataclass(frozen=True)
class RepairAtPositions:
    """Result of :func:`greedy_repair_at_positions`.

    Attributes
    ----------
    selected : tuple of int
        Indices into ``candidates`` of the accepted links, in acceptance order.
    deficiency : int
        Number of links needed: rank deficiency, at the positions, of the kept
        links on the surviving vehicles (``k' - d`` for ``n - 1 >= d + 1``, with
        ``k'`` the lost links in a row basis whose lost part is minimal; ``k - d``
        when the formation was isostatic).
    margin_before : float
        Rigidity margin of the formation before the loss (with the lost vehicle).
    margin_after : float
        Rigidity margin of the surviving vehicles with the kept and selected links
        (``0.0`` when fewer than ``deficiency`` links could be accepted).
    rigid_after : bool
        Whether the repaired formation is infinitesimally rigid at its positions.
    refused : tuple of int
        Indices of the candidates examined and found dependent (implicit at these
        positions) before the repair was complete.
    distances : tuple of float
        For each selected link, the distance of its unit row from the row space of
        the kept and previously selected links: how far from implicit it was.
    tolerance : float
        The relative independence tolerance that was used.
    alternative : tuple of int
        With ``stiffest``: the links of the other choice (the given order's or the
        pivoted one) that the same test (``tolerance``) accepts after ``selected``,
        up to ``deficiency`` links in all, which a caller may add; else empty. Empty
        too when ``selected`` is complete: the union of two independent sets need
        not be independent at the positions.
    """

    selected: tuple[int, ...]
    deficiency: int
    margin_before: float
    margin_after: float
    rigid_after: bool
    refused: tuple[int, ...]
    distances: tuple[float, ...]
    tolerance: float
    alternative: tuple[int, ...] = ()


def _vehicle_array(vehicles: npt.ArrayLike, n: int) -> np.ndarray:
    vs = np.asarray(vehicles)
    if vs.ndim != 1:
        raise FormationError(f"vehicles must be a 1-d array of indices, got shape {vs.shape}")
    if vs.size and not is_integral(vs):
        raise FormationError("vehicles must hold integer vehicle indices")
    vs = vs.astype(np.int64)
    bad = np.flatnonzero((vs < 0) | (vs >= n))
    if bad.size:
        i = int(bad[0])
        raise FormationError(f"vehicles[{i}] = {int(vs[i])} is outside 0..{n - 1}")
    if np.unique(vs).size != vs.size:
        raise FormationError("vehicles holds a vehicle more than once")
    return vs


def greedy_repair_at_positions(
    positions: npt.ArrayLike,
    vehicles: npt.ArrayLike,
    kept: npt.ArrayLike,
    lost: npt.ArrayLike,
    candidates: npt.ArrayLike,
    *,
    tol: float | None = None,
    stiffest: bool = False,
) -> RepairAtPositions:
    """Close ranks at the actual positions: the float twin of the motion-vector oracle.

    A vehicle ``v`` is lost from a formation that is infinitesimally rigid at its
    positions. Every link not incident to ``v`` is kept; this picks, greedily in
    the given order, the candidate links that are independent *at the positions*
    (not only generically) until the rank deficiency of the kept links is made up
    (the motion-vector oracle of the exact core, in floating point). A candidate that is generically fine but degenerate here, e.g.
    closing a straight chain of three collinear vehicles in 2D, or the missing
    diagonal of four coplanar vehicles in 3D, is refused.

    Parameters
    ----------
    positions : (N, d) array_like of float
        Positions of all vehicles (rows not in ``vehicles`` are ignored).
    vehicles : (n,) array_like of int
        The live vehicles before the loss, including ``v``.
    kept : (m, 2) array_like of int
        The links not incident to ``v``.
    lost : (k, 2) array_like of int
        ``v``'s links; ``v`` is the vehicle common to all of them (for a single
        lost link, the endpoint no kept link touches, else its first endpoint).
    candidates : (c, 2) array_like of int
        Candidate new links (pairs of surviving vehicles, normally pairs of
        ``v``'s former neighbours), already sorted by cost: the greedy keeps their
        order, so it returns a cheapest independent set (matroid greedy).
    tol : float, optional
        Relative independence tolerance in ``[0, 1)``: a candidate is accepted when
        the distance of its unit rigidity row from the span of the rows of the
        kept and already accepted links exceeds ``tol`` (the distance is a sine,
        scale free). Default ``max(sqrt(eps), 100 eps / relative_margin_before)``:
        ``sqrt(eps)`` (about 1.5e-8) for a well-conditioned formation, larger for
        one so close to degenerate that the solves cannot resolve smaller
        distances (their error grows like ``eps`` times the condition number,
        about ``1 / relative_margin``); never above 0.5.
    stiffest : bool
        Also try, instead of the given order, taking at each step the candidate whose
        rigidity row (at the normalised positions, not the unit row) is farthest from
        the span of the accepted ones on the freed motions (pivoted Gram-Schmidt; the
        earliest among ties): still ``deficiency`` links, a set that holds the freed
        motions firmly; of the two sets, the one whose recomputed margin is larger
        is returned (strategy ``"stiffest"``: never below the given order's margin).

    Returns
    -------
    RepairAtPositions
        ``selected`` (indices into ``candidates``), ``deficiency``,
        ``margin_before``, ``margin_after``, ``rigid_after``, ``refused``,
        ``distances``, ``tolerance``. If fewer than ``deficiency`` candidates are
        independent, all the independent ones are returned and ``rigid_after`` is
        False: the caller decides whether that is an error (e.g. raise
        ``RepairError``).

    Raises
    ------
    FormationError
        Malformed input (bad shapes or indices, ``lost`` links without a common
        vehicle, a kept link or candidate touching ``v``, an endpoint not in
        ``vehicles``), or a formation before the loss that is not infinitesimally
        rigid at its positions.

    Notes
    -----
    With ``R`` the rigidity matrix of the formation before the loss (kept rows,
    then lost rows) and ``T`` an orthonormal basis of the trivial motions: if the
    formation is isostatic, the pinned square system ``[R; E] u_f = e_f`` (``E``
    pins ``d(d+1)/2`` coordinates chosen by pivoted QR of ``T^T``) is solved by
    one sparse LU for each lost link ``f``. The ``u_f`` span the motions of the
    kept links modulo trivial ones, and ``w_e = (r_e . u_f)_f`` is independent of
    earlier ``w``'s exactly when the candidate is independent. With redundant
    links (e.g. a Delaunay formation) the same space, the kernel of the kept rows
    on the complement of ``T``, is found from the augmented system
    ``[[-I, R], [R^T, E^T E]]`` (no squared matrix), which is equivalent to a row
    basis whose lost part ``F'`` is minimal without choosing the basis row by
    row. The ``w_e`` are taken in an orthonormal basis of that space and for the
    unit row of ``e``, so the test measures a distance (a sine), stated by
    ``distances``.

    Examples
    --------
    Four vehicles: three on a line (0, 1, 2) with links 0-1 and 1-2, and vehicle 3
    above them, linked to all three. Losing 3 needs one new link; the only
    candidate, 0-2, would be fine generically but closes a straight chain:

    >>> p = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 1.0]]
    >>> r = greedy_repair_at_positions(p, [0, 1, 2, 3], [[0, 1], [1, 2]],
    ...                                [[3, 0], [3, 1], [3, 2]], [[0, 2]])
    >>> r.deficiency, r.selected, r.refused, r.rigid_after
    (1, (), (0,), False)

    Lift vehicle 1 off the line and the same link closes ranks:

    >>> p[1] = [1.0, 0.3]
    >>> r = greedy_repair_at_positions(p, [0, 1, 2, 3], [[0, 1], [1, 2]],
    ...                                [[3, 0], [3, 1], [3, 2]], [[0, 2]])
    >>> r.selected, r.rigid_after, r.margin_after > 0
    ((0,), True, True)
    """
    loss = _read_loss(positions, vehicles, kept, lost, candidates, tol)
    before = rigidity_margin(loss.pl, loss.links)
    if not before.rigid:
        raise FormationError(
            "the formation before the loss is not infinitesimally rigid at its positions "
            f"(numerical rank {before.rank} < {before.expected_rank} at tolerance "
            f"{before.tolerance:.3g}); closing ranks at positions needs a rigid start"
        )
    rtol = (
        float(tol)
        if tol is not None
        else max(_REPAIR_RTOL, 100 * EPS / before.relative_margin if before.relative_margin > 0 else 1.0)
    )
    rtol = min(rtol, 0.5)
    pn = _normalised(loss.pl)
    basis, rank_kept = _motion_basis(loss, pn, before.expected_rank)
    n, d = loss.pl.shape
    deficiency = max(0, d * (n - 1) - trivial_motions(n - 1, d) - rank_kept)
    W, lengths = _candidate_rows(pn, basis, loss.cand)
    choices = [_greedy_rows(W, lengths, deficiency, rtol)]
    if stiffest:
        choices.append(_stiffest_rows(W, lengths, deficiency, rtol))
    # The pivoted choice is a heuristic: keep it only where the margin it leaves (recomputed)
    # beats the one of the given order.
    results = sorted(
        ((_margin_after(loss, c[0]), c) for c in choices),
        key=lambda r: (r[0].rigid, len(r[1][0]), r[0].relative_margin),
        reverse=True,
    )
    after, (selected, refused, distances) = results[0]
    # The other choice only as far as the same rank test accepts it next to this one: the
    # two sets are each independent at the positions, their union need not be (the exact
    # core, offered both, would complete a short set generically, not here).
    alternative = _extend(W, lengths, selected, results[1][1][0], deficiency, rtol) if len(results) > 1 else []
    return RepairAtPositions(
        selected=tuple(selected),
        deficiency=int(deficiency),
        margin_before=before.margin,
        margin_after=after.margin if after.rigid else 0.0,
        rigid_after=after.rigid,
        refused=tuple(refused),
        distances=tuple(distances),
        tolerance=rtol,
        alternative=tuple(alternative),
    )


@dataclass
class _Loss:
    """A validated loss in local indices: rows of ``pl`` are the live vehicles."""

    pl: np.ndarray  # (n, d) positions of the live vehicles
    v: int  # the lost vehicle
    kept: np.ndarray  # (m_k, 2)
    lost: np.ndarray  # (k, 2)
    cand: np.ndarray  # (c, 2)

    @property
    def links(self) -> np.ndarray:
        """Kept links, then lost ones: the formation before the loss."""
        return np.vstack([self.kept, self.lost])

    @property
    def survivors(self) -> np.ndarray:
        return np.delete(np.arange(self.pl.shape[0]), self.v)


def _read_loss(
    positions: npt.ArrayLike,
    vehicles: npt.ArrayLike,
    kept: npt.ArrayLike,
    lost: npt.ArrayLike,
    candidates: npt.ArrayLike,
    tol: float | None,
) -> _Loss:
    """Validate the arguments of :func:`greedy_repair_at_positions`, naming the entry."""
    p = as_positions(positions)
    n_all = p.shape[0]
    live = _vehicle_array(vehicles, n_all)
    kept_g = as_pairs(kept, n_all, "kept")
    lost_g = as_pairs(lost, n_all, "lost")
    cand_g = as_pairs(candidates, n_all, "candidates")
    if tol is not None and not (isinstance(tol, (int, float)) and 0 <= tol < 1):
        raise FormationError(f"tol must be a number in [0, 1), got {tol!r}")
    if lost_g.shape[0] == 0:
        raise FormationError("lost is empty: the lost vehicle's links are needed")
    v = _lost_vehicle(lost_g, kept_g)
    loc = np.full(n_all, -1, dtype=np.int64)
    loc[live] = np.arange(live.size)
    if loc[v] < 0:
        raise FormationError(f"the lost vehicle {v} is not in vehicles")
    for name, arr in (("kept", kept_g), ("lost", lost_g), ("candidates", cand_g)):
        outside = np.flatnonzero((loc[arr] < 0).any(axis=1))
        if outside.size:
            i = int(outside[0])
            raise FormationError(f"{name}[{i}] = {arr[i].tolist()} has an endpoint not in vehicles")
    for name, arr in (("kept", kept_g), ("candidates", cand_g)):
        touching = np.flatnonzero((arr == v).any(axis=1))
        if touching.size:
            i = int(touching[0])
            raise FormationError(f"{name}[{i}] = {arr[i].tolist()} touches the lost vehicle {v}")
    return _Loss(p[live], int(loc[v]), loc[kept_g], loc[lost_g], loc[cand_g])


def _lost_vehicle(lost: np.ndarray, kept: np.ndarray) -> int:
    """The vehicle common to every lost link (for a single lost link, the endpoint that
    no kept link touches, else its first endpoint)."""
    common = set(lost[0].tolist())
    for row in lost[1:]:
        common &= set(row.tolist())
    if not common:
        raise FormationError(
            f"the lost links have no vehicle in common: {lost.tolist()} are not the links of one vehicle"
        )
    if len(common) == 1:
        return int(common.pop())
    free_ends = [u for u in lost[0].tolist() if not np.any(kept == u)]
    return int(free_ends[0] if free_ends else lost[0, 0])


def _normalised(pl: np.ndarray) -> np.ndarray:
    """Centred positions scaled to unit RMS radius: the kernel and the distances below
    do not depend on the scale, the conditioning does."""
    pc = pl - pl.mean(axis=0)
    scale = math.sqrt(float(np.mean(np.sum(pc**2, axis=1)))) if pl.shape[0] else 0.0
    return pc / scale if scale > 0 else pc


def _motion_basis(loss: _Loss, pn: np.ndarray, expected_rank: int) -> tuple[np.ndarray, int]:
    """Orthonormal basis of the motions of the kept links modulo the trivial ones (the
    space the lost links fixed), and the rank of the kept links."""
    n, d = pn.shape
    N = d * n
    links = loss.links
    m_k, k = loss.kept.shape[0], loss.lost.shape[0]
    R = rigidity_matrix(pn, links).tocsr()
    T = trivial_basis(pn)
    t_eff = T.shape[1]
    piv = linalg.qr(T.T, pivoting=True, mode="r", check_finite=False)[1][:t_eff]
    pins = sp.csr_array((np.ones(t_eff), (np.arange(t_eff), piv)), shape=(t_eff, N))
    isostatic = links.shape[0] == expected_rank and links.shape[0] + t_eff == N
    if isostatic:
        # Rows independent: solve [R; E] u_f = e_f for each lost link f.
        lu = _factor(sp.vstack([R, pins], format="csc"))
        rhs = np.zeros((N, k))
        rhs[m_k + np.arange(k), np.arange(k)] = 1.0
        U = lu.solve(rhs)
        rank_kept = m_k
    else:
        rank_kept = rigidity_margin(loss.pl[loss.survivors], _relabel(loss.kept, loss.v)).rank
        m = links.shape[0]
        # [[-I, R], [R^T, E^T E]] [z; x] = [0; R_L^T y] gives x = (R^T R + E^T E)^-1 R_L^T y,
        # whose span holds the kernel of the kept rows on the pinned coordinates.
        aug = sp.bmat([[-sp.identity(m, format="csr"), R], [R.T, (pins.T @ pins)]], format="csc")
        lu = _factor(aug)
        rhs = np.vstack([np.zeros((m, k)), R[m_k:].T.toarray()])
        U = lu.solve(rhs)[m:]
    k_prime = expected_rank - rank_kept
    basis = orthonormal(U - T @ (T.T @ U))
    if not isostatic and k_prime < basis.shape[1]:
        # Keep the k' directions on which the kept rows vanish.
        r = linalg.qr(R[:m_k] @ basis, mode="r", check_finite=False)[0]
        r = np.vstack([r, np.zeros((max(0, basis.shape[1] - r.shape[0]), basis.shape[1]))])
        Vt = np.linalg.svd(r[: basis.shape[1]])[2]
        basis = basis @ Vt[::-1][: max(k_prime, 0)].T
    return basis, rank_kept


def _candidate_rows(pn: np.ndarray, basis: np.ndarray, cand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit rows of the candidates in coordinates of the orthonormal motion basis, and
    the candidates' lengths (normalised positions)."""
    n, d = pn.shape
    a, b = cand[:, 0], cand[:, 1]
    diff = pn[a] - pn[b]
    lengths = np.linalg.norm(diff, axis=1)
    unit = np.divide(diff, lengths[:, None], out=np.zeros_like(diff), where=lengths[:, None] > 0)
    Xr = basis.reshape(n, d, basis.shape[1])
    W = np.einsum("cd,cdk->ck", unit, Xr[a] - Xr[b]) / math.sqrt(2.0)
    return W, lengths


def _residual(acc: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, float]:
    """``w`` less its projection on the orthonormal columns of ``acc``, and its norm."""
    for _ in range(2):  # Gram-Schmidt twice: orthogonal to working precision
        w = w - acc @ (acc.T @ w)
    return w, float(np.linalg.norm(w))


def _greedy_rows(
    W: np.ndarray,
    lengths: np.ndarray,
    deficiency: int,
    rtol: float,
    rows: list[int] | None = None,
    basis: np.ndarray | None = None,
) -> tuple[list[int], list[int], list[float]]:
    """Matroid greedy in the given order (``rows``, default all of ``W``'s): accept a row
    farther than ``rtol`` from the span of ``basis`` (orthonormal columns, default
    none) and the accepted ones, until ``deficiency`` are accepted."""
    selected: list[int] = []
    refused: list[int] = []
    distances: list[float] = []
    acc = np.zeros((W.shape[1], 0)) if basis is None else basis
    for i in range(W.shape[0]) if rows is None else rows:
        if len(selected) >= deficiency:
            break
        w, dist = _residual(acc, W[i])
        if lengths[i] > 0 and dist > rtol:
            acc = np.hstack([acc, (w / dist)[:, None]])
            selected.append(i)
            distances.append(dist)
        else:
            refused.append(i)
    return selected, refused, distances


def _extend(
    W: np.ndarray, lengths: np.ndarray, selected: list[int], others: list[int], deficiency: int, rtol: float
) -> list[int]:
    """Those of ``others`` (in their order) that the test of :func:`_greedy_rows` accepts
    after every row of ``selected``, until ``deficiency`` rows are taken in all."""
    basis = np.zeros((W.shape[1], 0))
    for i in selected:
        w, dist = _residual(basis, W[i])
        if dist > 0:
            basis = np.hstack([basis, (w / dist)[:, None]])
    chosen = set(selected)
    rest = [j for j in others if j not in chosen]
    return _greedy_rows(W, lengths, deficiency - len(selected), rtol, rest, basis)[0]


def _margin_after(loss: _Loss, selected: list[int]) -> MarginResult:
    """The margin of the survivors with the kept links and the ``selected`` candidates."""
    new_links = np.vstack([loss.kept, loss.cand[selected]]) if selected else loss.kept
    return rigidity_margin(loss.pl[loss.survivors], _relabel(new_links, loss.v))


def _stiffest_rows(
    W: np.ndarray, lengths: np.ndarray, deficiency: int, rtol: float
) -> tuple[list[int], list[int], list[float]]:
    """Pivoted greedy: accept, among the rows farther than ``rtol`` (unit rows) from the
    span of the accepted ones, the one with the largest residual of ``length * row``
    (the actual rigidity row), until ``deficiency`` are accepted."""
    R = W.copy()
    size = lengths.copy()
    selected: list[int] = []
    distances: list[float] = []
    open_ = lengths > 0
    while len(selected) < deficiency and open_.any():
        dist = np.linalg.norm(R, axis=1)
        open_ &= dist > rtol
        if not open_.any():
            break
        score = np.where(open_, dist * size, -np.inf)
        # Ties (within 1e-9) go to the earliest: the cheapest in the given order.
        i = int(np.flatnonzero(score >= score.max() * (1 - 1e-9))[0])
        q = R[i] / dist[i]
        for _ in range(2):  # Gram-Schmidt twice: orthogonal to working precision
            R = R - np.outer(R @ q, q)
        selected.append(i)
        distances.append(float(dist[i]))
        open_[i] = False
    # Refused: those dependent on the accepted ones (within rtol), as in the given order.
    taken, left = set(selected), np.linalg.norm(R, axis=1)
    refused = [i for i in range(W.shape[0]) if i not in taken and (lengths[i] <= 0 or left[i] <= rtol)]
    return selected, refused, distances


def _factor(M: sp.spmatrix) -> spla.SuperLU:
    try:
        return spla.splu(M)
    except RuntimeError:  # an exactly singular pivot; rigidity was checked first
        raise FormationError(
            "the pinned rigidity system is numerically singular at these "
            "positions; the formation is too close to degenerate"
        ) from None


def _relabel(pairs: np.ndarray, removed: int) -> np.ndarray:
    """Local indices after deleting local vertex ``removed`` (no pair touches it)."""
    return pairs - (pairs > removed)


def choose_at_positions(
    f: Formation, slot: int, cand: np.ndarray, stiffest: bool = False
) -> tuple[np.ndarray, float, int]:
    """For losing the vehicle in ``slot``: indices of the candidate slot pairs ``cand``
    (in try order) that the float oracle at the real positions accepts (``stiffest``:
    the pivoted choice of :func:`greedy_repair_at_positions`), the margin before, and
    how many candidates it judged and turned down. The exact core then applies them
    (each is generically independent too)."""
    fw = f.framework
    live = fw.vertices().astype(np.int64)
    edges = fw.edges().astype(np.int64)
    lost_mask = (edges[:, 0] == slot) | (edges[:, 1] == slot)
    result = greedy_repair_at_positions(
        f.slot_positions, live, edges[~lost_mask], edges[lost_mask], cand, stiffest=stiffest
    )
    sel = np.asarray(result.selected, dtype=np.int64)
    if stiffest:
        # The chosen set first, then what the other one adds to it at the positions (the
        # same rank test: the exact core only checks generic independence).
        other = list(result.alternative)
        short = result.deficiency - len(sel) - len(other)
        return (
            np.concatenate([np.sort(sel), other]).astype(np.int64),
            result.margin_before,
            len(cand) - len(sel) - len(other) if short else 0,
        )
    refused = int(sel.max()) + 1 - len(sel) if sel.size else len(cand)
    return sel, result.margin_before, refused
