"""The smallest singular values of a sparse rigidity matrix on the complement of the
trivial motions: block subspace iteration with the shift-invert transform of the normal
matrix, refined by inverse iteration in residual form with Rayleigh-Ritz on ``R``
itself (see the notes of :mod:`closeranks.rigidity.margin`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .._deps import lazy
from ..errors import FormationError
from .matrix import orthonormal

if TYPE_CHECKING:
    import scipy.linalg as linalg
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
else:
    linalg = lazy("scipy.linalg")
    sp = lazy("scipy.sparse")
    spla = lazy("scipy.sparse.linalg")

__all__ = ["COMPLETE", "CAPPED", "STOPPED", "largest_singular", "smallest_singular"]

# Shift of the normal matrix, relative to sigma_max^2: well above its rounding
# level (a few eps) so that R^T R + c I stays numerically positive definite; as
# small as that allows, because singular values below ~sqrt(c) can only be told
# apart by the Rayleigh-Ritz step, so the block must hold all of them.
_SHIFT = 1e-14
# Most subspace-iteration steps (it stops once settled).
_ITER_STEPS = 12
#: Seed of the random start vectors (and perturbations) of the iterations here and in
#: :mod:`closeranks.rigidity.pinned`: fixed, so the answers are reproducible.
RANDOM_SEED = 20021210


def _orth_first(X: np.ndarray, Y: np.ndarray, rcond: float = 1e-13) -> np.ndarray:
    """Orthonormal basis of span(X, Y) that spans X's columns exactly first.

    Unpivoted QR keeps X's directions as they are and adds only what Y brings
    beyond them: no averaging of a clean vector in X with a noisier copy in Y
    (the SVD basis of :func:`~closeranks.rigidity.matrix.orthonormal` would mix nearly parallel columns).
    """
    Qx = orthonormal(X)
    norms = np.linalg.norm(Y, axis=0)
    Y = Y[:, norms > 0] / norms[norms > 0]
    Y = Y - Qx @ (Qx.T @ Y)
    Y = Y - Qx @ (Qx.T @ Y)  # twice: orthogonal to working precision
    if Y.shape[1] == 0:
        return Qx
    Qy, r = linalg.qr(Y, mode="economic", check_finite=False)
    keep = np.abs(np.diag(r)) > rcond
    return np.hstack([Qx, Qy[:, keep]])


COMPLETE, CAPPED, STOPPED = "complete", "capped", "stopped"


class _ShiftInvert:
    """Block subspace iteration for the smallest singular values of ``R`` on the
    complement of ``span(T)``, with ``B = R^T R + c I`` factorised once."""

    def __init__(self, R: sp.csr_array, T: np.ndarray, smax: float) -> None:
        self.R, self.T = R, T
        self.Rt = R.T.tocsr()
        N = R.shape[1]
        A = self.Rt @ R
        identity = sp.identity(N, format="csr")
        c = _SHIFT * smax**2
        for _ in range(3):
            try:
                self.lu = spla.splu(
                    (A + c * identity).tocsc(),
                    permc_spec="MMD_AT_PLUS_A",
                    diag_pivot_thresh=1e-3,
                    options={"SymmetricMode": True},
                )
                break
            except RuntimeError:  # an exactly zero pivot: rounding beat the shift
                c *= 100.0
        else:
            raise FormationError("the shifted normal matrix could not be factorised")
        # Below sqrt(c) the shifted matrix cannot order singular values.
        self.separated = 3.0 * math.sqrt(c)

    def proj(self, x: np.ndarray) -> np.ndarray:
        T = self.T
        return x - T @ (T.T @ x) if T.shape[1] else x

    def ritz(self, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return ritz(self.R, S)

    def start(self, X: np.ndarray, b: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A block of ``b`` vectors (keeping ``X``), three subspace steps, Ritz values."""
        N = self.R.shape[1]
        X = orthonormal(self.proj(np.hstack([X, rng.standard_normal((N, b - X.shape[1]))])))
        # Subspace iteration with B^-1 = (R^T R + c I)^-1, which maps the smallest
        # sigma on the complement of T to its largest values 1 / (sigma^2 + c).
        for _ in range(3):
            X = orthonormal(self.proj(self.lu.solve(X)))
        return self.ritz(X)

    def refine(self, X: np.ndarray, b: int) -> tuple[np.ndarray, np.ndarray]:
        # Inverse iteration in residual form: X - B^-1 R^T (R X) equals c B^-1 X
        # exactly, but computed from R it is free of the rounding of the squared
        # matrix, so it cleans null and small-sigma vectors down to ~eps * smax.
        # The plain step B^-1 X adds what the residual form loses to cancellation
        # (vectors with large sigma); then Rayleigh-Ritz on R itself.
        Y2 = X - self.lu.solve(self.Rt @ (self.R @ X))
        Y1 = self.lu.solve(X)
        sig, V = self.ritz(_orth_first(self.proj(Y2), self.proj(Y1)))
        return sig, V[:, :b]

    def settle(self, X: np.ndarray, b: int, k: int, tol: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """Refine until the ``k`` smallest values stop moving (at most ``steps`` times)."""
        prev = None
        for _ in range(steps):
            sig, X = self.refine(X, b)
            if prev is not None and np.all(np.abs(sig[:k] - prev) <= 1e-7 * sig[:k] + 1e-2 * tol):
                break
            prev = sig[:k]
        return sig, X


def ritz(R: sp.csr_array, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rayleigh-Ritz in singular form: the SVD of (the triangle of) R S, never of
    S^T R^T R S, so values down to ~eps * smax are resolved. Ascending."""
    r = linalg.qr(R @ S, mode="r", check_finite=False)[0]
    r = np.vstack([r[: S.shape[1]], np.zeros((max(0, S.shape[1] - r.shape[0]), S.shape[1]))])
    _, sv, Vt = np.linalg.svd(r)
    full = np.zeros(S.shape[1])
    full[: sv.size] = sv
    order = np.argsort(full, kind="stable")
    return full[order], S @ Vt.T[:, order]


def smallest_singular(
    R: sp.csr_array,
    T: np.ndarray,
    smax: float,
    tol: float,
    k_cap: int,
    stop_at_first_null: bool = False,
) -> tuple[np.ndarray, str]:
    """Smallest singular values of ``R`` restricted to the complement of ``span(T)``.

    ``T`` has orthonormal columns spanning part of the kernel of ``R``. Returns
    Ritz values (ascending) of the ``k`` smallest, upper bounds that match them to
    about ``eps * smax`` once converged, and a status:

    - ``"complete"``: the ``k`` values are the ``k`` smallest and some exceed
      ``tol``, so every null direction was found;
    - ``"capped"``: ``k_cap`` values were not enough, either because all are
      ``<= tol`` or because all lie below ``3 sqrt(c)``, where the shifted normal
      matrix cannot order them; the number of values ``<= tol`` is then a lower
      bound of the nullity;
    - ``"stopped"``: ``stop_at_first_null`` and a null direction was found.
    """
    N = R.shape[1]
    free = N - T.shape[1]
    if free <= 0:
        return np.zeros(0), COMPLETE
    if free <= 60:
        # Small complement: Rayleigh-Ritz on all of it is exact and cheap.
        eye = np.eye(N)
        sig = ritz(R, orthonormal(eye - T @ (T.T @ eye) if T.shape[1] else eye))[0]
        return sig, STOPPED if stop_at_first_null and sig[0] <= tol else COMPLETE
    si = _ShiftInvert(R, T, smax)
    rng = np.random.default_rng(RANDOM_SEED)
    k = 8
    X = np.zeros((N, 0))
    while True:
        k = min(k, k_cap)
        # A block of k + oversampling vectors; a larger block keeps the previous one.
        b = min(k + max(8, k // 2), free)
        sig, X = si.start(X, b, rng)
        if stop_at_first_null:
            # Clean the candidates first (see below): a null vector found at any
            # block size settles "not rigid" without growing the block.
            for _ in range(2):
                sig, X = si.refine(X, b)
            if sig[0] <= tol:
                return sig[:k], STOPPED
        # The k found are the k smallest only if the largest of them is clearly above
        # sqrt(c).
        if sig[k - 1] < si.separated and k < k_cap and b < free:
            k *= 4
            continue
        # When the block is already known to be too small, the answer is a bound
        # whatever is done: refine a little, not to convergence.
        capped = sig[k - 1] < si.separated and b < free
        sig, X = si.settle(X, b, k, tol, 4 if capped else _ITER_STEPS)
        sig = sig[:k]
        nulls = int(np.count_nonzero(sig <= tol))
        if stop_at_first_null and nulls > 0:
            return sig, STOPPED
        if nulls < k and (sig[-1] >= si.separated or b >= free):
            return sig, COMPLETE
        if k >= k_cap or b >= free:
            return sig, CAPPED
        k *= 2


def largest_singular(R: sp.csr_array) -> float:
    """``sigma_max`` of a sparse ``R``: Lanczos on ``R^T R`` (relative accuracy ~1e-8).

    The start vector is random (seeded by :data:`RANDOM_SEED`): a fixed one such as
    all ones is a translation, in the kernel of ``R`` exactly when the products are
    exact (positions on a coarse grid), and ARPACK then stops with "starting vector
    is zero". If ARPACK still fails, the dense eigenvalues decide up to
    :data:`_DENSE_FALLBACK` columns.

    Examples
    --------
    >>> import scipy.sparse as sps
    >>> round(largest_singular(sps.csr_array(np.diag([3.0, 1.0, 2.0]))), 6)
    3.0

    Raises
    ------
    FormationError
        ARPACK failed on a matrix too large for the dense fallback.
    """
    if R.shape[0] == 0 or R.nnz == 0:
        return 0.0
    A = R.T.tocsr() @ R
    N = A.shape[0]
    if N <= 2:
        return _dense_largest(A)
    v0 = np.random.default_rng(RANDOM_SEED).standard_normal(N)
    try:
        lam = spla.eigsh(A, k=1, which="LA", tol=1e-8, ncv=min(N, 20), v0=v0, return_eigenvectors=False)
    except spla.ArpackError as exc:  # also ArpackNoConvergence, its subclass
        if N > _DENSE_FALLBACK:
            raise FormationError(
                f"the largest singular value of the rigidity matrix was not found (d n = {N}): {exc}"
            ) from None
        return _dense_largest(A)
    return math.sqrt(max(float(lam[0]), 0.0))


#: Most columns for which a failed Lanczos run falls back to dense eigenvalues of
#: ``R^T R`` (seconds at 4000, 128 MB; ARPACK is not known to fail there once the start
#: vector is random, so this is a safety net).
_DENSE_FALLBACK = 4000


def _dense_largest(A: sp.csr_array) -> float:
    return math.sqrt(max(float(np.linalg.eigvalsh(A.toarray())[-1]), 0.0))
