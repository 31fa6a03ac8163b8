"""Infinitesimal rigidity at the actual positions, with a margin: floating point, with the
tolerance stated.

The generic answers of closeranks (pebble game, exact rank over a prime field) say
whether a formation's *graph* is rigid. This module answers the question for the
*real* positions: is the bar-and-joint framework infinitesimally rigid, and how far
is it from degenerate? Positions and links follow the conventions of
:mod:`closeranks.rigidity.matrix`.

The **rigidity margin** is the smallest non-trivial singular value of ``R(p)``; it
has the unit of length (it scales with the formation) and its square is the
rigidity eigenvalue of ``R^T R``. ``relative_margin`` divides it by the largest
singular value and is scale free.

Numerical rank
--------------
A singular value counts as non-zero when it exceeds the tolerance, by default
``max(m, d n) * eps * sigma_max`` (the rule of :func:`numpy.linalg.matrix_rank`),
``eps`` the double precision machine epsilon. Small problems (``d n <= 1000``) use a
dense SVD. Large ones never form a dense matrix. The trivial motions (translations
and rotations of the centred positions) are an explicit orthonormal basis ``T``,
projected out everywhere (an infinite penalty), so the trivial kernel cannot hide
a flex: what is left of the kernel of ``R`` is exactly the non-trivial flexes. The
smallest singular values on ``T``'s complement come from block subspace iteration
with the inverse of the shifted normal matrix ``R^T R + c I`` (one sparse LU by
:func:`scipy.sparse.linalg.splu`, ``c = 1e-14 sigma_max^2``, the shift-invert
transform with a slightly negative shift ``-c``), then inverse iteration in
residual form (``X - B^-1 R^T (R X)``, free of the rounding of the squared matrix)
with Rayleigh-Ritz on ``R`` itself (an SVD of ``R X``, not of ``X^T R^T R X``). So
the reported values are accurate to about ``eps * sigma_max``, like the SVD, and
they are upper bounds of the true ones. The block grows until its largest value is
above ``3 sqrt(c)``, where the shifted matrix orders singular values reliably, so
that no smaller one is missed.

Block iteration rather than Lanczos (:func:`scipy.sparse.linalg.eigsh`): with many
singular values below ``sqrt(c)`` (large, nearly degenerate formations) ARPACK
spends minutes converging inside a cluster it cannot resolve, where a block only
needs to contain it.

Isostatic frameworks (``m = d n - d(d+1)/2`` links, every formation a Henneberg or
minimal Delaunay construction builds) take a faster and more accurate path first:
the *square* pinned matrix ``M = [R; E]`` (``E`` pins ``d(d+1)/2`` coordinates chosen
by pivoted QR of the trivial basis) is invertible exactly when the framework is
infinitesimally rigid, and for ``y`` orthogonal to the trivial motions
``P M^-1 [(M^-T P y)_{1..m}; 0] = (R^T R)^+ y`` (``P`` projects the trivial motions
out). One sparse LU of ``M`` (not of the squared matrix: its condition number is
about ``1 / relative_margin``, not the square of it), then block inverse iteration
with that operator and Rayleigh-Ritz on ``R``, resolves singular values down to
about ``1e-13 sigma_max`` without any shift (so nothing has to be separated from a
shift), in a few iterations (:mod:`closeranks.rigidity.pinned`, which also orders the
LU). Measured on the default formations (``cr.henneberg``) at ``n = 10^4``: 0.5 s in 2D
and 2.2-3.0 s in 3D (CPU time, shared machine; vertex additions only 2.7-4.3 s). If ``M`` is singular, or the iteration does not settle clearly
above the tolerance, the shifted path decides; except that a Ritz value at or below the
tolerance is a flex for certain, which ends the search of
:func:`is_infinitesimally_rigid`, and above 50,000 columns also that of
:func:`rigidity_margin` (the shifted path would take minutes to count every flex; the
rank is then an upper bound, ``rank_exact`` False).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, cast

import numpy as np

from .._deps import lazy
from ..errors import FormationError
from ..model import registry
from .matrix import EPS, as_pairs, as_positions, rigidity_matrix, trivial_basis, trivial_motions
from .pinned import inverse_iteration, pinned_operator
from .spectrum import COMPLETE, STOPPED, largest_singular, smallest_singular

if TYPE_CHECKING:
    import numpy.typing as npt
    import scipy.linalg as linalg
    import scipy.sparse as sp

    from ..model import Formation
else:
    linalg = lazy("scipy.linalg")
    sp = lazy("scipy.sparse")

__all__ = [
    "MarginResult",
    "NEARLY_FLEXIBLE",
    "rigidity_margin",
    "is_infinitesimally_rigid",
    "formation_margin",
    "margin_verdict",
    "DENSE_COLUMNS",
    "DENSE_RESCUE_COLUMNS",
]

#: Dense SVD up to this many columns (``d n``): under a second on two cores; above it
#: the sparse path is faster and as accurate.
DENSE_COLUMNS = 1000
#: With ``method="auto"``, a rank the sparse path cannot count (more than 64 flexes and
#: more than 64 self-stresses) is counted by a dense SVD up to this many columns (a few
#: seconds: about 3.4 times the cost at :data:`DENSE_COLUMNS`, the SVD being cubic).
DENSE_RESCUE_COLUMNS = 1500
# Most flexes (or self-stresses) counted one by one in the sparse path.
_MAX_NULL = 64


@dataclass(frozen=True)
class MarginResult:
    """Infinitesimal rigidity of a framework at its positions.

    Attributes
    ----------
    margin : float
        Smallest non-trivial singular value of ``R(p)`` (a length); ``0.0`` when the
        framework is not infinitesimally rigid; ``inf`` when there is no
        non-trivial motion at all (fewer than two vehicles).
    rank : int
        Numerical rank of ``R(p)`` at ``tolerance``.
    expected_rank : int
        ``d n - trivial_motions(n, d)``, the rank of a rigid framework.
    rigid : bool
        ``rank == expected_rank``: infinitesimally rigid at these positions.
    tolerance : float
        Singular values at or below it count as zero (same unit as ``margin``).
    relative_margin : float
        ``margin / sigma_max`` (scale free; ``inf`` when ``margin`` is).
    sigma_max : float
        Largest singular value of ``R(p)``.
    method : str
        ``"dense"`` or ``"sparse"``: which computation produced the numbers.
    rank_exact : bool
        True unless the sparse path met a framework with more than 64 singular
        values below about ``3e-7 sigma_max`` (so close to degenerate in so many
        places that they cannot all be resolved cheaply), or an isostatic one of more
        than 50,000 columns with a flex (the fast path counts the flexes it found, not
        all), or (``Formation.rigidity_margin`` only) one with more than 64 flexes
        *and* more than 64 self-stresses above :data:`DENSE_RESCUE_COLUMNS` columns.
        Then ``rank`` is an upper bound (every null direction found is certain, some
        may be missed) and ``margin``, if not 0, an upper bound of the true margin.
    """

    margin: float
    rank: int
    expected_rank: int
    rigid: bool
    tolerance: float
    relative_margin: float
    sigma_max: float
    method: str
    rank_exact: bool = True

    @property
    def nearly_flexible(self) -> bool:
        """Infinitesimally rigid, but with ``relative_margin`` below
        :data:`NEARLY_FLEXIBLE` (see :func:`margin_verdict`)."""
        return self.rigid and self.relative_margin < NEARLY_FLEXIBLE

    @property
    def verdict(self) -> str:
        """:func:`margin_verdict` of this result, in words."""
        return margin_verdict(self.rigid, self.relative_margin)


#: Relative margin below which a rigid framework is called "nearly flexible where it
#: stands". Distance-based formation control corrects the slowest shape error at a
#: rate ~ gain * margin^2 and a unit disturbance deforms the shape by ~ 1 / margin^2
#: (both relative to the stiffest direction, whose scale is sigma_max): below 1e-6
#: the slowest mode is corrected more than 10^12 times more slowly than the fastest,
#: and a disturbance that moves the stiffest direction by 1e-12 of the formation's
#: size can deform it by its whole size. Numerically, R^T R then holds that mode at
#: 1e-12 of its largest eigenvalue, within a few thousand rounding errors of a flex.
NEARLY_FLEXIBLE = 1e-6


def margin_verdict(rigid: bool, relative_margin: float) -> str:
    """A plain verdict on a framework at its positions, with the expected effect on control.

    Examples
    --------
    >>> margin_verdict(True, 0.02)
    'well conditioned where it stands (relative margin 2.0e-02)'
    >>> margin_verdict(True, 1e-9).startswith("rigid on paper but nearly flexible where it stands")
    True
    """
    if not rigid:
        return "not infinitesimally rigid where it stands: some motion is not resisted at all"
    if math.isinf(relative_margin):
        return "no shape to hold (fewer than two vehicles)"
    r2 = relative_margin**2
    if relative_margin < NEARLY_FLEXIBLE:
        return (
            f"rigid on paper but nearly flexible where it stands (relative margin {relative_margin:.1e} "
            f"< {NEARLY_FLEXIBLE:.0e}): distance control corrects its softest shape error about "
            f"{1 / r2:.0e} times more slowly than its stiffest, and a disturbance deforms it "
            f"~{1 / r2:.0e} times more along that mode; add links (Formation.stiffen) or move vehicles"
        )
    return f"well conditioned where it stands (relative margin {relative_margin:.1e})"


# ----------------------------------------------------------------------- margin


def _dense_singular_values(R: sp.csr_array) -> np.ndarray:
    m, N = R.shape
    if m == 0 or N == 0:
        return np.zeros(0)
    if m <= 2 * N:
        return linalg.svd(R.toarray(), compute_uv=False, check_finite=False)
    # Tall: reduce by blocks of rows to an N x N triangle (QR is backward stable,
    # so the singular values are those of R), never holding all m rows densely.
    tri = np.zeros((0, N))
    for start in range(0, m, 2 * N):
        block = np.vstack([tri, R[start : start + 2 * N].toarray()])
        tri = linalg.qr(block, mode="r", check_finite=False)[0][: min(N, block.shape[0])]
    return linalg.svd(tri, compute_uv=False, check_finite=False)


@dataclass
class _Numbers:
    """What one margin computation found (dense or sparse)."""

    margin: float
    rank: int
    smax: float
    tol: float
    exact: bool = True


def _tolerance(tol: float | None, m: int, N: int, smax: float) -> float:
    return float(tol) if tol is not None else max(m, N) * EPS * smax


def _dense_numbers(R: sp.csr_array, expected: int, tol: float | None) -> _Numbers:
    m, N = R.shape
    s = _dense_singular_values(R)
    smax = float(s[0]) if s.size else 0.0
    tl = _tolerance(tol, m, N, smax)
    rank = int(np.count_nonzero(s > tl))
    rigid = rank >= expected
    margin = math.inf if expected == 0 else (float(s[expected - 1]) if rigid else 0.0)
    return _Numbers(margin, rank, smax, tl)


class _Uncounted(FormationError):
    """The sparse path's refusal to count a rank; ``numbers`` holds an upper bound of
    it (every null direction found is certain), margin 0 and ``exact`` False."""

    def __init__(self, message: str, numbers: _Numbers) -> None:
        super().__init__(message)
        self.numbers = numbers


def _count_stresses(R: sp.csr_array, smax: float, tl: float, flexes: int) -> tuple[int, bool]:
    """Rank as ``m - self-stresses`` (null vectors of R^T), for frameworks with more
    flexes than are worth counting (``flexes`` of them found); and whether the count is
    exact. Raises :class:`_Uncounted` when the self-stresses are too many as well."""
    m, N = R.shape
    sig_l, status_l = smallest_singular(R.T.tocsr(), np.zeros((m, 0)), smax, tl, _MAX_NULL)
    nulls_l = int(np.count_nonzero(sig_l <= tl))
    if status_l != COMPLETE and nulls_l == sig_l.size:
        raise _Uncounted(
            f"the framework has more than {_MAX_NULL} independent flexes and more "
            f"than {_MAX_NULL} self-stresses at these positions: it is not "
            "infinitesimally rigid, and its numerical rank is not computed at this "
            f"size (d n = {N})",
            _Numbers(0.0, min(N - flexes, m - nulls_l), smax, tl, False),
        )
    return m - nulls_l, status_l == COMPLETE


# Block of the pinned inverse iteration: the smallest value and oversampling (the margin
# needs only the smallest; measured, a block of 4 settles it in 3-6 steps, like 6 did).
_PINNED_WANT, _PINNED_EXTRA = 1, 3
_PINNED_STEPS = 60
# Settled when a step changes the smallest value by less than this, relative: the changes
# shrink about 10x a step (measured, n = 10^4), so what is left is ~1e-9, well inside the
# 1e-6 of dense SVD (1e-10 cost two more steps, 0.1 s at 10^4 in 3D).
_PINNED_RTOL = 1e-8
# Above this many columns a flex found by the pinned path is not counted by the shifted
# path (minutes at 2 10^5 columns): the rank is then an upper bound (rank_exact False).
_COUNT_FLEXES_UP_TO = 50_000


def _pinned_smallest(
    R: sp.csr_array, T: np.ndarray, pc: np.ndarray, e: np.ndarray, floor: float
) -> tuple[np.ndarray, bool] | None:
    """Smallest singular values of a square-pinnable (isostatic) ``R`` on the complement
    of ``span(T)``, by inverse iteration with ``(R^T R)^+`` applied through one LU of the
    square pinned matrix (:mod:`closeranks.rigidity.pinned`), stopping early at a value
    ``<= floor`` (a flex). Returns (ascending Ritz values, converged), or None when the
    pinned matrix is exactly singular (above :data:`_COUNT_FLEXES_UP_TO` columns: and no
    flex was found through the perturbed one)."""
    apply = pinned_operator(R, T, pc, e)
    perturbed = apply is None and R.shape[1] > _COUNT_FLEXES_UP_TO
    if perturbed:
        # An exactly singular pivot (exactly degenerate positions: a flex, most likely).
        # Counting the flexes exactly takes minutes at this size, so look for one with
        # the entries of the pinned matrix moved by about the floor; only a value found
        # at or below it counts (a Ritz value is an upper bound), anything else goes to
        # the exact path.
        apply = pinned_operator(R, T, pc, e, jitter=floor)
    if apply is None:
        return None
    block = _PINNED_WANT + _PINNED_EXTRA
    sig, X, converged = inverse_iteration(
        R, T, apply, _PINNED_WANT, block, _PINNED_RTOL, _PINNED_STEPS, floor, stop_stalled=True
    )
    if perturbed:
        return (sig, converged) if np.isfinite(sig[0]) and sig[0] <= floor else None
    if not converged and np.all(np.isfinite(sig)):
        # Stalled: the LU is not accurate enough (measured: 3D, 3 10^4 vehicles, relative
        # margin 6e-10); refined solves settle it. A slow but steady start is not refined
        # (3D vertex additions, 10^4 vehicles: 12 plain steps, each a third of a refined one).
        apply.refine(2)
        sig, X, converged = inverse_iteration(
            R, T, apply, _PINNED_WANT, block, _PINNED_RTOL, _PINNED_STEPS, floor, start=X
        )
    if not np.all(np.isfinite(sig)):
        return None
    return sig, converged


def _sparse_numbers(
    R: sp.csr_array, pc: np.ndarray, e: np.ndarray, expected: int, t: int, tol: float | None, need_rank: bool
) -> _Numbers | None:
    """The sparse path; None when ``need_rank`` is False and a flex was found."""
    m, N = R.shape
    smax = largest_singular(R)
    tl = _tolerance(tol, m, N, smax)
    T = trivial_basis(pc)
    gap = t - T.shape[1]  # > 0 only for degenerate positions (rotations act trivially)
    free = N - T.shape[1]
    if smax > 0.0 and gap == 0 and m == free and free > 0:
        found = _pinned_smallest((R / smax).tocsr(), T, pc, e, tl / smax)
        if found is not None:
            sig, converged = found
            margin = float(sig[0]) * smax
            # A Ritz value is an upper bound: "rigid" needs it well clear of the
            # tolerance unless the iteration settled.
            if margin > (tl if converged else 1e3 * tl):
                return _Numbers(margin, expected, smax, tl, True)
            if margin <= tl and not need_rank:
                return None  # a flex, certain
            if margin <= tl and N > _COUNT_FLEXES_UP_TO:
                # Every value <= tl found is a flex: the rank is at most free - flexes.
                return _Numbers(0.0, free - int(np.count_nonzero(sig * smax <= tl)), smax, tl, False)
    sig = np.zeros(0)
    rank, exact = -1, True
    if smax == 0.0:
        rank = 0
    elif not need_rank or expected - m <= _MAX_NULL:
        sig, status = smallest_singular(R, T, smax, tl, _MAX_NULL, stop_at_first_null=not need_rank)
        nulls = int(np.count_nonzero(sig <= tl))
        if status == STOPPED:
            return None
        if nulls < sig.size or status == COMPLETE:
            rank = free - nulls
            exact = status == COMPLETE
    if rank < 0:
        # T's columns are flexes too (trivial ones), as certain as the ones found.
        rank, exact = _count_stresses(R, smax, tl, T.shape[1] + int(np.count_nonzero(sig <= tl)))
        sig = np.zeros(0)
    rigid = rank >= expected
    if expected == 0:
        margin = math.inf
    elif rigid and sig.size > gap:
        margin = float(sig[gap])
    else:
        margin = 0.0
    return _Numbers(margin, rank, smax, tl, exact)


def _margin_impl(
    positions: npt.ArrayLike,
    links: npt.ArrayLike,
    tol: float | None,
    method: str,
    need_rank: bool,
    uncounted: Literal["raise", "bound"] = "raise",
) -> MarginResult | None:
    """The margin computation; with need_rank False it may return None for "not rigid".

    ``uncounted`` says what to do with a rank the sparse path cannot count (too many
    flexes and self-stresses): raise its FormationError, or return the upper bound
    with ``rank_exact`` False (the framework is certainly not rigid).
    """
    p = as_positions(positions)
    n, d = p.shape
    e = as_pairs(links, n, "links")
    m = e.shape[0]
    if tol is not None and not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol >= 0):
        raise FormationError(f"tol must be a finite number >= 0, got {tol!r}")
    if method not in ("auto", "dense", "sparse"):
        raise FormationError(f"method must be 'auto', 'dense' or 'sparse', got {method!r}")
    N = d * n
    t = trivial_motions(n, d)
    expected = N - t
    if not need_rank and m < expected:
        return None  # too few links to be rigid at any positions
    # R depends only on differences; centring keeps the rotation generators (the
    # trivial basis of the sparse path) well conditioned far from the origin.
    pc = p - p.mean(axis=0) if n else p
    R = rigidity_matrix(pc, e)
    dense = method == "dense" or (method == "auto" and N <= DENSE_COLUMNS)
    try:
        found = _dense_numbers(R, expected, tol) if dense else _sparse_numbers(R, pc, e, expected, t, tol, need_rank)
    except _Uncounted as refusal:
        # Too many flexes and self-stresses to count one by one. With "auto", a dense
        # SVD still counts them at a few seconds' cost; larger, a caller that accepts
        # a bound gets the certain answer "not rigid" with the rank bounded.
        if method == "auto" and N <= DENSE_RESCUE_COLUMNS:
            dense, found = True, _dense_numbers(R, expected, tol)
        elif uncounted == "bound":
            found = refusal.numbers
        else:
            raise
    if found is None:
        return None
    margin, smax = found.margin, found.smax
    rel = math.inf if math.isinf(margin) else (margin / smax if smax > 0 else 0.0)
    return MarginResult(
        margin=margin,
        rank=found.rank,
        expected_rank=expected,
        rigid=bool(found.rank >= expected),
        tolerance=found.tol,
        relative_margin=rel,
        sigma_max=smax,
        method="dense" if dense else "sparse",
        rank_exact=found.exact,
    )


def rigidity_margin(
    positions: npt.ArrayLike,
    links: npt.ArrayLike,
    *,
    tol: float | None = None,
    method: Literal["auto", "dense", "sparse"] = "auto",
) -> MarginResult:
    """Infinitesimal rigidity and rigidity margin of a framework at its positions.

    Parameters
    ----------
    positions : (n, d) array_like of float
        Vehicle positions.
    links : (m, 2) array_like of int
        Links as pairs of row indices into ``positions``.
    tol : float, optional
        Singular values ``<= tol`` count as zero (absolute, in the unit of the
        positions). Default ``max(m, d n) * eps * sigma_max``, the rule of
        :func:`numpy.linalg.matrix_rank`.
    method : {"auto", "dense", "sparse"}
        ``"auto"`` takes the dense SVD for ``d n <= 1000`` and the sparse
        shift-invert block path (see the module notes) above.

    Returns
    -------
    MarginResult
        ``margin`` (smallest non-trivial singular value of ``R(p)``, ``0.0`` when
        rank deficient), ``rank``, ``expected_rank``, ``rigid``, ``tolerance``,
        ``relative_margin``, ``sigma_max``, ``method``, ``rank_exact``.

    Raises
    ------
    FormationError
        Malformed input; or, in the sparse path only, a framework with more than
        64 independent flexes *and* more than 64 self-stresses, whose rank is
        not counted (it is certainly not rigid: use
        :func:`is_infinitesimally_rigid`). With ``method="auto"`` a dense SVD
        counts it instead up to :data:`DENSE_RESCUE_COLUMNS` columns;
        ``Formation.rigidity_margin`` returns the rank's upper bound instead
        (``rank_exact`` False).

    Notes
    -----
    The non-trivial singular values are the ``expected_rank`` largest ones; the
    margin is the last of them. It is a length (doubling every position doubles
    it); ``relative_margin`` is scale free. It goes to zero continuously as the
    framework approaches a degenerate configuration (e.g. a triangle flattening).

    Examples
    --------
    >>> import numpy as np
    >>> tri = rigidity_margin([[0, 0], [1, 0], [0.5, 0.8]], [[0, 1], [1, 2], [0, 2]])
    >>> tri.rigid, tri.rank, tri.expected_rank, round(tri.margin, 3)
    (True, 3, 3, 1.172)
    >>> flat = rigidity_margin([[0, 0], [1, 0], [2, 0]], [[0, 1], [1, 2], [0, 2]])
    >>> flat.rigid, flat.rank, flat.margin
    (False, 2, 0.0)
    """
    # With need_rank=True the implementation always returns a result.
    return cast(MarginResult, _margin_impl(positions, links, tol, method, need_rank=True))


def is_infinitesimally_rigid(
    positions: npt.ArrayLike,
    links: npt.ArrayLike,
    *,
    tol: float | None = None,
    method: Literal["auto", "dense", "sparse"] = "auto",
) -> bool:
    """Whether a framework is infinitesimally rigid at its positions.

    Same test and tolerance as :func:`rigidity_margin` (``rank R(p) = d n -
    trivial_motions(n, d)``), but it stops at the first flex found and so never
    counts flexes it does not need.

    Parameters
    ----------
    positions : (n, d) array_like of float
        Vehicle positions.
    links : (m, 2) array_like of int
        Links as pairs of row indices into ``positions``.
    tol : float, optional
        Absolute singular-value tolerance; default as in :func:`rigidity_margin`.
    method : {"auto", "dense", "sparse"}
        As in :func:`rigidity_margin`.

    Returns
    -------
    bool

    Examples
    --------
    >>> square = [[0, 0], [1, 0], [1, 1], [0, 1]]
    >>> is_infinitesimally_rigid(square, [[0, 1], [1, 2], [2, 3], [3, 0]])
    False
    >>> is_infinitesimally_rigid(square, [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]])
    True
    """
    res = _margin_impl(positions, links, tol, method, need_rank=False)
    return res is not None and res.rigid


def formation_margin(f: Formation, *, tol: float | None = None) -> MarginResult:
    """:func:`rigidity_margin` of a formation at its positions (``Formation.rigidity_margin``,
    behind ``is_rigid(at_positions=True)``, ``is_isostatic`` and ``check``).

    A valid formation always gets an answer: where :func:`rigidity_margin` refuses to
    count the rank (more than 64 flexes and more than 64 self-stresses, above
    :data:`DENSE_RESCUE_COLUMNS` columns), the result says "not rigid", which is
    certain, with ``margin`` 0, ``rank`` an upper bound and ``rank_exact`` False.
    """
    _, pos, links = f.to_arrays()
    # need_rank=True always returns a result.
    return cast(MarginResult, _margin_impl(pos, links, tol, "auto", need_rank=True, uncounted="bound"))


registry.register_operation("rigidity_margin", formation_margin)
