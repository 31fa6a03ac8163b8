"""The softest motions of a framework at its positions: the right singular vectors of
``R(p)`` for its smallest non-trivial singular values, once (:func:`softest_modes`) or
as links are added (:class:`SoftModes`, for stiffening: one factorisation for all)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .._deps import lazy
from .margin import DENSE_COLUMNS
from .matrix import as_pairs, as_positions, rigidity_matrix, trivial_basis
from .pinned import Operator, inverse_iteration, pinned_operator
from .spectrum import largest_singular

if TYPE_CHECKING:
    import numpy.typing as npt
    import scipy.linalg as linalg
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from .pinned import PinnedInverse
else:
    linalg = lazy("scipy.linalg")
    sp = lazy("scipy.sparse")
    spla = lazy("scipy.sparse.linalg")

__all__ = ["SoftModes", "softest_modes"]


def softest_modes(positions: npt.ArrayLike, links: npt.ArrayLike, k: int = 6) -> tuple[np.ndarray, np.ndarray, float]:
    """The ``k`` smallest non-trivial singular values of ``R(p)`` with their right
    singular vectors (the softest motions), and ``sigma_max``.

    Vectors are ``(d n, k)``, vehicle ``i`` owning rows ``d i .. d i + d - 1``, orthogonal
    to the trivial motions. Dense SVD for ``d n <= 1000``; above, inverse iteration with
    the pinned LU (isostatic) or the shifted normal matrix (redundant links), Ritz on
    ``R``, to a relative accuracy of about 1e-6 (enough to rank candidate links; the
    margin itself comes from :func:`~closeranks.rigidity.margin.rigidity_margin`).

    Examples
    --------
    >>> sig, V, smax = softest_modes([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1], [1, 2], [2, 3], [3, 0]], k=1)
    >>> float(sig[0]) < 1e-12, V.shape
    (True, (8, 1))
    """
    p = as_positions(positions)
    n, _d = p.shape
    e = as_pairs(links, n, "links")
    pc = p - p.mean(axis=0) if n else p
    R = rigidity_matrix(pc, e).tocsr()
    m, N = R.shape
    T = trivial_basis(pc)
    free = N - T.shape[1]
    k = max(1, min(int(k), free))
    if N <= DENSE_COLUMNS:
        # SVD of R on an orthonormal basis Q of the complement of the trivial motions.
        Q = linalg.null_space(T.T) if T.shape[1] else np.eye(N)
        _, s, Vt = np.linalg.svd(R.toarray() @ Q)
        full = np.zeros(Q.shape[1])
        full[: s.size] = s
        order = np.argsort(full, kind="stable")[:k]
        smax = float(linalg.norm(R.toarray(), 2)) if m else 0.0
        return full[order], Q @ Vt[order].T, smax
    smax = largest_singular(R)
    Rn = (R / smax).tocsr() if smax > 0 else R
    inverse = pinned_operator(Rn, T, pc, e) if m == free else None
    apply = inverse if inverse is not None else _shifted_inverse(Rn, T)
    sig, X, _ = inverse_iteration(Rn, T, apply, k, k + 4, 1e-6, 40)
    return sig[:k] * smax, X[:, :k], smax


def _shifted_inverse(Rn: sp.csr_array, T: np.ndarray) -> Operator:
    """``Y -> (R^T R + c I)^-1 Y`` off the trivial motions, ``c = 1e-12`` (``Rn`` scaled
    to ``sigma_max = 1``): for frameworks with redundant links, where no square pinned
    matrix exists; accurate enough to rank modes."""
    lu = spla.splu(
        (Rn.T @ Rn + 1e-12 * sp.identity(Rn.shape[1], format="csr")).tocsc(),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=1e-3,
        options={"SymmetricMode": True},
    )

    def apply(Y: np.ndarray) -> np.ndarray:
        Z = lu.solve(np.ascontiguousarray(Y - T @ (T.T @ Y)))
        return Z - T @ (T.T @ Z)

    return apply


class SoftModes:
    """The softest modes of a rigid framework while links are added to it.

    An isostatic framework of more than ``DENSE_COLUMNS`` columns keeps the LU of its
    square pinned matrix, and added links enter it as a low-rank term
    (:class:`~closeranks.rigidity.pinned.PinnedInverse`); each call then costs a few
    solves, started from the previous call's vectors. Otherwise each call is
    :func:`softest_modes` of the links so far.

    Parameters
    ----------
    positions : (n, d) array_like of float
    links : (m, 2) array_like of int

    Examples
    --------
    >>> import closeranks as cr
    >>> _, pos, links = cr.henneberg(600, seed=2).to_arrays()
    >>> modes = SoftModes(pos, links)
    >>> modes.add([[0, 5], [7, 9]])
    >>> sig, V, smax = modes(3)
    >>> full = np.vstack([links, [[0, 5], [7, 9]]])
    >>> bool(np.allclose(sig, softest_modes(pos, full, 3)[0], rtol=1e-6)), V.shape
    (True, (1200, 3))
    """

    def __init__(self, positions: npt.ArrayLike, links: npt.ArrayLike) -> None:
        p = as_positions(positions)
        n = p.shape[0]
        self.links = as_pairs(links, n, "links")
        self.pos = p
        self.pc = p - p.mean(axis=0) if n else p
        self.R = rigidity_matrix(self.pc, self.links).tocsr()
        self.T = trivial_basis(self.pc)
        m, N = self.R.shape
        self.scale = largest_singular(self.R) if N > DENSE_COLUMNS and m == N - self.T.shape[1] else 0.0
        self.inverse: PinnedInverse | None = None
        if self.scale > 0:
            self.inverse = pinned_operator((self.R / self.scale).tocsr(), self.T, self.pc, self.links)
        self.X: np.ndarray | None = None

    def add(self, pairs: npt.ArrayLike) -> None:
        """Add links (pairs of vehicle indices)."""
        e = as_pairs(pairs, self.pos.shape[0], "links")
        self.links = np.vstack([self.links, e])
        rows = rigidity_matrix(self.pc, e).tocsr()
        self.R = sp.vstack([self.R, rows], format="csr")
        if self.inverse is not None:
            self.inverse.add_rows((rows / self.scale).tocsr())

    def __call__(self, k: int) -> tuple[np.ndarray, np.ndarray, float]:
        """The ``k`` softest modes now: as :func:`softest_modes`."""
        if self.inverse is None:
            return softest_modes(self.pos, self.links, k)
        Rn = (self.R / self.scale).tocsr()
        sig, X, _ = inverse_iteration(Rn, self.T, self.inverse, k, k + 4, 1e-6, 40, start=self.X)
        self.X = X
        return sig[:k] * self.scale, X[:, :k], largest_singular(self.R)
