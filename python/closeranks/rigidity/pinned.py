"""The pseudo-inverse of the normal matrix of an isostatic framework through one sparse LU
of its square pinned matrix, and block inverse iteration with it: the fast path of
:mod:`closeranks.rigidity.margin`.

An isostatic framework (``m = d n - d(d+1)/2`` links) has a square pinned matrix
``M = [R; E]`` (``E`` pins ``d(d+1)/2`` coordinates, chosen by pivoted QR of the trivial
basis ``T``), invertible exactly when the framework is infinitesimally rigid; for ``y``
orthogonal to the trivial motions ``P M^-1 [(M^-T P y)_{1..m}; 0] = (R^T R)^+ y`` (``P``
projects the trivial motions out). Its condition number is about ``1 / relative_margin``,
not the square of it, so inverse iteration with it resolves singular values down to about
``1e-13 sigma_max``. Links added to an isostatic base (stiffening) enter as a low-rank
term (:class:`PinnedInverse`), so one LU serves a whole stiffening.

Ordering
--------
What the LU costs is its fill. In 2D, SuperLU's COLAMD column ordering with partial
pivoting is the best measured (default formation, ``n = 10^4``: 2.8e5 non-zeros in
``L + U``, 0.15 s; geometric nested dissection 3.1e5, and its ordering costs more than
the factorisation saves). In 3D COLAMD fills badly (9.0e6 non-zeros, 15 s on a loaded
machine), and the positions give a better order: the rows are matched to the columns (a
maximum bipartite matching, so that the diagonal is structurally non-zero), the vehicles
are ordered by nested dissection along coordinate medians with minimum vertex covers as
separators (:func:`nested_dissection`), and SuperLU keeps that order, preferring the
diagonal pivot unless it is 100 times smaller than the column's largest
(``diag_pivot_thresh=0.01``): 5.0e6 non-zeros, 2 s (with the smaller boundary as the
separator instead of a cover: 5.9e6, 5 s; with threshold 0.1: 6.9e6; with 0.001 the
iteration no longer settles). The inverse iteration checks its own result (Rayleigh-Ritz
on ``R``): a pivoting too lax costs iterations, and if it does not settle, the shifted
path of :mod:`closeranks.rigidity.margin` decides.

Where the time goes
-------------------
3D, ``n = 10^4``, vertex additions only (the default generator, relative margin 5.7e-5),
on a shared machine: SuperLU's factorisation 1.0-1.4 s (4.3e6 non-zeros; without
equilibration, which changed neither the pivots nor the fill, 15% less), the
iteration 0.3-0.6 s, the largest singular value 0.07 s, the nested dissection 0.01 s
(in the core; 0.2-0.4 s in Python, SciPy's overhead on small matrices). The solves run
in the core on SuperLU's factors (:class:`closeranks._core.LUFactors`): four vectors
per pass over the factors, 14 ms for a block of 4 where SuperLU's own solve, one
vector at a time, took 64 ms. The four smallest values are close (5.65, 6.27, 7.84,
9.41 e-5), so the iteration needs 10 steps, each shrinking the change of the smallest
by about 10. It refines its solves only when that change stops shrinking
(:func:`inverse_iteration`, ``stop_stalled``): refining after a fixed 8 steps tripled
the cost of the last steps. A larger block settles in fewer steps but costs more (block
of 6: 9 steps instead of 12 at a settling of 1e-10, each twice as dear).

Tried and dropped: the supernodal sparse Cholesky of the Rust crate faer (0.24) of the
pinned normal matrix ``M^T M`` in the same nested-dissection order factors in 1.0 s
(1.2e7 stored values; its own AMD order 1.4e7, 1.5 s), no faster than SuperLU's LU of
``M``, and squares the condition number (at relative margin 1e-7, the default 3D
formation's, the smallest Ritz value would be off by an estimated 1e-4). faer's sparse LU
takes only its own COLAMD order, and its symbolic step sizes the factors by the Cholesky
factor of ``M^T M``, so it cannot do less work than that Cholesky. Neither is worth the
~4 CPU minutes faer adds to the build.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .. import _core
from .._deps import lazy
from .matrix import orthonormal
from .spectrum import RANDOM_SEED, ritz

if TYPE_CHECKING:
    import scipy.linalg as linalg
    import scipy.sparse as sp
    import scipy.sparse.csgraph as csgraph
    import scipy.sparse.linalg as spla
else:
    linalg = lazy("scipy.linalg")
    sp = lazy("scipy.sparse")
    csgraph = lazy("scipy.sparse.csgraph")
    spla = lazy("scipy.sparse.linalg")

__all__ = ["Operator", "PinnedInverse", "inverse_iteration", "nested_dissection", "pinned_operator"]

#: ``Y -> (R^T R)^+ Y`` for a block ``Y`` of column vectors.
Operator = Callable[[np.ndarray], np.ndarray]

# Parts of at most this many vehicles are not split further.
_LEAF = 32
# Diagonal pivots kept down to this fraction of the column's largest (3D ordering).
_DIAG_PIVOT = 0.01


def nested_dissection(positions: np.ndarray, links: np.ndarray) -> np.ndarray:
    """An elimination order of the vehicles by geometric nested dissection.

    Each part is split at the median of its widest coordinate; a smallest set of
    vehicles meeting every link between the two halves (a minimum vertex cover of those
    links, thinner than either half's boundary when links reach past their nearest
    neighbours) is the separator, ordered after both halves, which are ordered the same
    way down to parts of 32 vehicles (in the core: the Python version of the same spent
    0.2-0.4 s of a 3D margin at 10^4 vehicles in SciPy's overhead on small matrices).

    Examples
    --------
    >>> pos = np.array([[x, 0.0] for x in range(80)])
    >>> order = nested_dissection(pos, np.array([[i, i + 1] for i in range(79)]))
    >>> sorted(order.tolist()) == list(range(80)), int(order[-1]) in (39, 40)
    (True, True)
    """
    pairs = np.ascontiguousarray(np.asarray(links).reshape(-1, 2), dtype=np.uint32)
    points = np.ascontiguousarray(positions, dtype=np.float64)
    return _core.nested_dissection(points, pairs, _LEAF).astype(np.int64)


class _PinnedLU:
    """LU of ``M[rows][:, cols]``; solves with ``M`` or ``M^T``, with ``refine`` steps of
    iterative refinement (residual from ``M`` itself) each.

    SuperLU factors (``Pr A Pc = L U``); the triangular solves run in the core
    (:class:`closeranks._core.LUFactors`), which passes over the factors once for a
    whole block of vectors where SuperLU's own solve takes them one at a time.
    """

    def __init__(self, M: sp.csr_array, rows: np.ndarray, cols: np.ndarray, **options: object) -> None:
        lu = spla.splu(M[rows][:, cols].tocsc(), **options)
        self.factors = _core_factors(lu.L, lu.U)
        self.M = M
        N = M.shape[0]
        # Composite permutations: A = M[rows][:, cols] = Pr^T L U Pc^T.
        self.into, self.out = np.empty(N, np.int64), np.empty(N, np.int64)
        self.into[lu.perm_r], self.out[cols] = rows, lu.perm_c
        self.into_t, self.out_t = np.empty(N, np.int64), np.empty(N, np.int64)
        self.into_t[lu.perm_c], self.out_t[rows] = cols, lu.perm_r
        self.refine = 0

    @cached_property
    def Mt(self) -> sp.csr_array:
        """``M^T``, for the refinement of transposed solves only."""
        return self.M.T.tocsr()

    def _once(self, b: np.ndarray) -> np.ndarray:
        return self.factors.solve(np.ascontiguousarray(b[self.into]))[self.out]

    def _once_transposed(self, c: np.ndarray) -> np.ndarray:
        return self.factors.solve_transposed(np.ascontiguousarray(c[self.into_t]))[self.out_t]

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = self._once(b)
        for _ in range(self.refine):
            x += self._once(b - self.M @ x)
        return x

    def solve_transposed(self, c: np.ndarray) -> np.ndarray:
        y = self._once_transposed(c)
        for _ in range(self.refine):
            y += self._once_transposed(c - self.Mt @ y)
        return y


def _core_factors(L: sp.csc_matrix, U: sp.csc_matrix) -> _core.LUFactors:
    """SuperLU's ``L`` (unit diagonal) and ``U`` as the core's factors."""
    return _core.LUFactors(*_csc_arrays(L), *_csc_arrays(U))


def _csc_arrays(m: sp.csc_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The arrays of ``m`` in the core's types, without copying the big ones (SciPy's
    int32 row indices are viewed as uint32: a negative one would be out of range, and
    the core refuses it)."""
    indices = m.indices.view(np.uint32) if m.indices.dtype == np.int32 else m.indices.astype(np.uint32)
    return m.indptr.astype(np.int64), indices, np.asarray(m.data, dtype=np.float64)


def _factor(M: sp.csr_array, positions: np.ndarray, links: np.ndarray) -> _PinnedLU:
    """The LU of the square pinned matrix in the order of the module notes (may raise
    RuntimeError on an exactly singular pivot)."""
    N, d = M.shape[0], positions.shape[1]
    identity = np.arange(N)
    if d < 3:
        return _PinnedLU(M, identity, identity, permc_spec="COLAMD")
    matched = csgraph.maximum_bipartite_matching(M, perm_type="row")
    if np.any(matched < 0):
        raise RuntimeError("structurally singular")
    cols = (d * nested_dissection(positions, links)[:, None] + np.arange(d)).ravel()
    return _PinnedLU(
        M,
        matched[cols],
        cols,
        permc_spec="NATURAL",
        diag_pivot_thresh=_DIAG_PIVOT,
        # No equilibration: the same pivots and fill here, 15% less time (rows and
        # columns are already of one scale, R normalised to sigma_max = 1).
        options={"SymmetricMode": True, "Equil": False},
    )


class PinnedInverse:
    """``Y -> (R^T R)^+ Y`` on the complement of the trivial motions, for ``R = [R0; A]``:
    an isostatic ``R0`` through one LU of its square pinned matrix, and rows ``A`` added
    later (links added to the isostatic base) as a low-rank term (module notes).

    With ``K = P M^-1 [I; 0]`` (so ``(R0^T R0)^+ = K K^T``) and ``A K = U S V^T``,
    ``(R0^T R0 + A^T A)^+ = K (I - V diag(s^2 / (1 + s^2)) V^T) K^T``: every factor in
    it is bounded, and one LU serves every round of stiffening.
    """

    def __init__(self, lu: _PinnedLU, T: np.ndarray, m: int) -> None:
        self.lu, self.T, self.m = lu, T, m
        self.N = T.shape[0]
        self.KtA = np.zeros((m, 0))  # K^T A^T of the rows added so far
        self.V, self.damp = np.zeros((m, 0)), np.zeros(0)

    def refine(self, steps: int) -> None:
        """Solve with ``steps`` steps of iterative refinement from now on: for an LU whose
        lax pivoting (3D order) lost the accuracy the iteration needs."""
        self.lu.refine = steps

    def _kt(self, Y: np.ndarray) -> np.ndarray:
        return self.lu.solve_transposed(Y - self.T @ (self.T.T @ Y))[: self.m]

    def add_rows(self, A: sp.csr_array) -> None:
        """Take rows ``A`` (in the scale of ``R0``) into the operator."""
        self.KtA = np.hstack([self.KtA, self._kt(A.T.toarray())])
        V, s, _ = linalg.svd(self.KtA, full_matrices=False, check_finite=False)
        self.V, self.damp = V, s**2 / (1.0 + s**2)

    def __call__(self, Y: np.ndarray) -> np.ndarray:
        W = self._kt(Y)
        W = W - self.V @ (self.damp[:, None] * (self.V.T @ W))
        Z = self.lu.solve(np.vstack([W, np.zeros((self.N - self.m, Y.shape[1]))]))
        return Z - self.T @ (self.T.T @ Z)


def pinned_operator(
    R: sp.csr_array, T: np.ndarray, positions: np.ndarray, links: np.ndarray, jitter: float = 0.0
) -> PinnedInverse | None:
    """``Y -> (R^T R)^+ Y`` on the complement of ``span(T)`` through one LU of the square
    pinned matrix of an isostatic ``R`` (module notes); None if it is singular.
    ``jitter``: the LU of the pinned matrix with each stored entry moved by a random
    amount of that standard deviation (reproducibly; the same pattern, so the same fill)
    instead, an approximate operator for a pinned matrix that is exactly singular (Ritz
    values taken on ``R`` stay upper bounds of its singular values whatever the
    operator).

    ``R`` is the rigidity matrix of ``links`` at the centred ``positions`` (any scale),
    ``T`` the orthonormal trivial basis. Rows added later
    (:meth:`PinnedInverse.add_rows`) keep the same LU.

    Examples
    --------
    >>> from closeranks.rigidity.matrix import rigidity_matrix, trivial_basis
    >>> pos = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) - 0.5
    >>> links = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]])
    >>> R, T = rigidity_matrix(pos, links), trivial_basis(pos)
    >>> y = np.linalg.qr(np.hstack([T, np.ones((8, 2))]))[0][:, 3:]  # off the trivial motions
    >>> inv = pinned_operator(R, T, pos, links)
    >>> bool(np.allclose(inv(y), np.linalg.pinv((R.T @ R).toarray()) @ y))
    True
    >>> inv.add_rows(rigidity_matrix(pos, [[1, 3]]))  # the other diagonal
    >>> R2 = rigidity_matrix(pos, [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]])
    >>> bool(np.allclose(inv(y), np.linalg.pinv((R2.T @ R2).toarray()) @ y))
    True
    """
    m, N = R.shape
    t = T.shape[1]
    piv = linalg.qr(T.T, pivoting=True, mode="r", check_finite=False)[1][:t]
    pins = sp.csr_array((np.ones(t), (np.arange(t), piv)), shape=(t, N))
    M = sp.vstack([R, pins], format="csr")
    if jitter:
        M.data += jitter * np.random.default_rng(RANDOM_SEED).standard_normal(M.nnz)
    try:
        lu = _factor(M, positions, links)
    except RuntimeError:  # an exactly singular pivot
        return None
    return PinnedInverse(lu, T, m)


def inverse_iteration(
    R: sp.csr_array,
    T: np.ndarray,
    apply: Operator,
    want: int,
    block: int,
    rtol: float,
    steps: int,
    floor: float = -1.0,
    start: np.ndarray | None = None,
    stop_stalled: bool = False,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Block inverse iteration with ``apply ~ (R^T R)^+``, Rayleigh-Ritz on ``R``:
    (ascending Ritz values, their vectors, converged). It stops when the ``want``
    smallest values settle to ``rtol``, or as soon as the smallest is at or below
    ``floor`` (a Ritz value is an upper bound: that is a flex found). ``start``: vectors
    to begin with (the rest of the block random). With ``stop_stalled`` it also gives up
    (not converged) as soon as a step's change of those values is more than half the
    previous step's: exact inverse iteration shrinks it geometrically, by the ratio of
    squared singular values, while an operator too inaccurate for the values sought
    leaves changes of the size of its error (module notes).

    Examples
    --------
    >>> from closeranks.rigidity.matrix import rigidity_matrix, trivial_basis
    >>> pos = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8]]) - [0.5, 0.8 / 3]
    >>> links = np.array([[0, 1], [1, 2], [0, 2]])
    >>> R, T = rigidity_matrix(pos, links), trivial_basis(pos)
    >>> sig, _, ok = inverse_iteration(R, T, pinned_operator(R, T, pos, links), 1, 3, 1e-12, 10)
    >>> ok, round(float(sig[0]), 3)
    (True, 1.172)
    """
    N = R.shape[1]
    rng = np.random.default_rng(RANDOM_SEED)
    X = rng.standard_normal((N, min(block, N - T.shape[1])))
    if start is not None:
        X[:, : start.shape[1]] = start[:, : X.shape[1]]
    X = orthonormal(X - T @ (T.T @ X))
    prev = None
    last_change = math.inf
    sig = np.zeros(0)
    for _ in range(steps):
        X = apply(X)
        X = orthonormal(X - T @ (T.T @ X))
        sig, X = ritz(R, X)
        if not np.all(np.isfinite(sig)):
            return sig, X, False
        if sig[0] <= floor:
            return sig, X, True
        k = min(want, sig.size)
        if prev is not None:
            change = float(np.max(np.abs(sig[:k] - prev) / sig[:k]))
            if change <= rtol:
                return sig, X, True
            if stop_stalled and change > 0.5 * last_change:
                return sig, X, False
            last_change = change
        prev = sig[:k]
    return sig, X, False
