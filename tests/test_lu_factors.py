"""The core's kernels of the margin (closeranks.rigidity.pinned): the triangular solves on
SuperLU's factors give SuperLU's solutions, nested dissection gives an order, and
malformed input is refused cleanly."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import closeranks as cr
from closeranks import _core
from closeranks.rigidity.matrix import rigidity_matrix, trivial_basis
from closeranks.rigidity.pinned import pinned_operator


def _factors(lu):
    parts = [(m.indptr.astype(np.int64), m.indices.astype(np.uint32), m.data) for m in (lu.L, lu.U)]
    return _core.LUFactors(*parts[0], *parts[1])


@pytest.mark.parametrize("k", [1, 4, 7])
def test_block_solves_match_superlu(k):
    rng = np.random.default_rng(k)
    A = (sp.random(300, 300, density=0.02, random_state=k) + 5 * sp.identity(300)).tocsc()
    lu = spla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=1.0)  # rows pivoted, columns kept
    B = rng.standard_normal((300, k))
    into = np.empty(300, np.int64)
    into[lu.perm_r] = np.arange(300)
    x = _factors(lu).solve(np.ascontiguousarray(B[into]))
    assert np.allclose(x, lu.solve(B), rtol=1e-10, atol=1e-12)
    y = _factors(lu).solve_transposed(np.ascontiguousarray(B))[lu.perm_r]
    assert np.allclose(y, lu.solve(B, trans="T"), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_pinned_operator_is_the_pseudo_inverse(dim):
    # Above the dense size, both orders (2D COLAMD, 3D nested dissection): the operator
    # of the core's solves against the pseudo-inverse of R^T R off the trivial motions.
    _, pos, links = cr.henneberg(180, dim, seed=4, history=False).to_arrays()
    pc = pos - pos.mean(axis=0)
    R, T = rigidity_matrix(pc, links).tocsr(), trivial_basis(pc)
    Y = np.random.default_rng(0).standard_normal((R.shape[1], 3))
    Y -= T @ (T.T @ Y)
    want = np.linalg.pinv((R.T @ R).toarray()) @ Y
    assert np.allclose(pinned_operator(R, T, pc, links)(Y), want, rtol=1e-8, atol=1e-8 * np.abs(want).max())


def test_malformed_factors_are_refused_without_a_crash():
    one = np.ones(3)
    good = (np.array([0, 1, 2, 3], np.int64), np.array([0, 1, 2], np.uint32), one)
    wrong_side = (np.array([0, 1, 2, 3], np.int64), np.array([0, 0, 2], np.uint32), one)
    out_of_range = (np.array([0, 2, 3, 4], np.int64), np.array([0, 7, 1, 2], np.uint32), np.ones(4))
    with pytest.raises(cr.FormationError, match="wrong side"):
        _core.LUFactors(*wrong_side, *good)
    with pytest.raises(cr.FormationError, match="wrong side"):
        _core.LUFactors(*out_of_range, *good)
    singular = (good[0], good[1], np.array([1.0, 0.0, 1.0]))
    with pytest.raises(cr.FormationError, match="singular"):
        _core.LUFactors(*good, *singular)
    with pytest.raises(cr.FormationError, match="block"):
        _core.LUFactors(*good, *good).solve(np.ones((4, 2)))


def test_nested_dissection_is_an_order_and_refuses_bad_edges():
    _, pos, links = cr.henneberg(400, 3, seed=2, history=False).to_arrays()
    order = _core.nested_dissection(pos, links.astype(np.uint32), 32)
    assert sorted(order.tolist()) == list(range(400))
    with pytest.raises(cr.FormationError, match="beyond"):
        _core.nested_dissection(pos, np.array([[0, 400]], np.uint32), 32)
