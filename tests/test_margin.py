"""Relative rigidity margin where a formation stands: the fast isostatic path
against dense SVD, the verdict, well-conditioned generators against the lattices,
stiffen against a brute force, strategy "stiffest" against "shortest", and a simulated
loss of the default generator's formation."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

import closeranks as cr
from closeranks.cli import main
from closeranks.closing.stiffen import _bounds, _candidates, _smallest_after, stiffen
from closeranks.rigidity import margin as margin_module
from closeranks.rigidity.margin import NEARLY_FLEXIBLE, is_infinitesimally_rigid, margin_verdict, rigidity_margin
from closeranks.rigidity.matrix import rigidity_matrix, trivial_basis
from closeranks.rigidity.modes import SoftModes, softest_modes
from closeranks.rigidity.pinned import inverse_iteration, pinned_operator
from closeranks.simulation import lattice_formation


def _arrays(f):
    _, pos, links = f.to_arrays()
    return pos, links


@pytest.mark.parametrize(
    "make",
    [
        pytest.param(lambda: lattice_formation(1000), marks=pytest.mark.slow),  # dense SVD of 2000 columns
        lambda: lattice_formation(330, 3),
        lambda: cr.henneberg(330, 3, seed=2),  # 3D: the nested-dissection order of the pinned LU
        lambda: cr.henneberg(330, 3, seed=2, split_probability=0),  # 3D vertex additions: clustered smallest values
        lambda: cr.henneberg(500, seed=1),
        lambda: cr.henneberg(500, seed=1, conditioned=False),
        lambda: cr.delaunay_formation(np.random.default_rng(1).random((450, 2)), kind="minimal-delaunay-edge"),
    ],
)
def test_sparse_margin_agrees_with_dense_svd(make):
    pos, links = _arrays(make())
    dense = rigidity_margin(pos, links, method="dense")
    sparse = rigidity_margin(pos, links, method="sparse")
    assert dense.rigid and sparse.rigid
    # Dense SVD itself is only accurate to ~eps * sigma_max: 1e-6 relative needs a
    # relative margin well above 1e-10.
    slack = 1e-6 + 10 * np.finfo(float).eps / dense.relative_margin
    assert abs(sparse.margin - dense.margin) <= slack * dense.margin
    assert abs(sparse.relative_margin - dense.relative_margin) <= slack * dense.relative_margin


def test_inverse_iteration_settles_or_gives_up_when_stalled():
    # Exact inverse iteration settles; the same operator with relative noise 1e-4 (an LU
    # too inaccurate for rtol 1e-10: Ritz values off by ~1e-8) stalls, and stop_stalled
    # ends it within a few steps instead of at the step limit.
    pos, links = _arrays(cr.henneberg(60, 3, seed=5, split_probability=0))
    pc = pos - pos.mean(axis=0)
    R, T = rigidity_matrix(pc, links), trivial_basis(pc)
    R = (R / np.linalg.norm(R.toarray(), 2)).tocsr()
    exact = pinned_operator(R, T, pc, links)
    rng = np.random.default_rng(0)
    calls = []

    def noisy(Y):
        calls.append(1)
        Z = exact(Y)
        return Z + 1e-4 * np.linalg.norm(Z, axis=0) * rng.standard_normal(Z.shape)

    sig, _, ok = inverse_iteration(R, T, exact, 1, 4, 1e-10, 60, stop_stalled=True)
    dense = rigidity_margin(pc, links, method="dense")
    assert ok and abs(sig[0] - dense.relative_margin) <= 1e-8 * dense.relative_margin
    _, _, ok = inverse_iteration(R, T, noisy, 1, 4, 1e-10, 60, stop_stalled=True)
    assert not ok and len(calls) < 20
    calls.clear()
    _, _, ok = inverse_iteration(R, T, noisy, 1, 4, 1e-10, 30)
    assert not ok and len(calls) == 30


def _flattened(n, dim, seed, off=1e-15):
    # A default formation with one vehicle of degree dim moved to the centroid of its
    # neighbours: a flex at the positions (collinear in 2D, coplanar in 3D). Then `off`
    # off the line (plane), far inside the tolerance: on the line exactly, rounding may
    # cancel to a zero pivot of the pinned LU (it does in 2D with SciPy 1.17), the case
    # of the test after the next.
    pos, links = _arrays(cr.henneberg(n, dim, seed=seed))
    degree = np.bincount(links.ravel(), minlength=n)
    v = int(np.flatnonzero(degree == dim)[-1])
    nb = [b if a == v else a for a, b in links[(links == v).any(axis=1)]]
    pos = pos.copy()
    pos[v] = pos[nb].mean(axis=0)
    span = pos[nb[1:]] - pos[nb[0]]
    normal = np.linalg.svd(span)[2][-1] if dim == 3 else np.array([-span[0, 1], span[0, 0]])
    pos[v] += off * normal / np.linalg.norm(normal)
    return pos, links


def test_sparse_path_on_grid_positions_agrees_with_svd():
    # sigma_max was found by Lanczos started from all ones, a translation: on positions on
    # a grid R @ 1 is exactly 0 and ARPACK stopped with "starting vector is zero". Oracle:
    # numpy's SVD of R, whose expected_rank-th value is the margin.
    two = rigidity_margin([[0, 0], [1, 0]], [[0, 1]], method="sparse")
    assert two.rigid and two.margin == pytest.approx(np.sqrt(2.0), rel=1e-9)
    pos, links = _arrays(cr.henneberg(120, seed=1))
    pos = np.round(pos * 64) / 64
    s = np.linalg.svd(rigidity_matrix(pos, links).toarray(), compute_uv=False)
    res = rigidity_margin(pos, links, method="sparse")
    assert res.method == "sparse" and res.rigid and res.rank == int(np.count_nonzero(s > res.tolerance))
    assert res.margin == pytest.approx(s[res.expected_rank - 1], rel=1e-9)
    assert res.sigma_max == pytest.approx(s[0], rel=1e-8)


@pytest.mark.slow
def test_default_path_on_a_coarse_grid_agrees_with_svd():
    # The default path of 1040 columns (sparse) on positions rounded to 1/8: many vehicles
    # coincide, more than 64 flexes and self-stresses; a dense SVD counts them. Oracle: numpy.
    f = cr.henneberg(520, dim=2, seed=1)
    g = cr.Formation({v: np.round(np.asarray(p) * 8) / 8 for v, p in f.positions.items()}, f.links)
    pos, links = _arrays(g)
    s = np.linalg.svd(rigidity_matrix(pos - pos.mean(axis=0), links).toarray(), compute_uv=False)
    res = g.rigidity_margin()
    assert res.rank_exact and res.rank == int(np.count_nonzero(s > res.tolerance)) < res.expected_rank
    assert not res.rigid and res.margin == 0.0 and s[res.expected_rank - 1] <= res.tolerance
    assert not g.is_rigid(at_positions=True)


@pytest.mark.parametrize("dim", [2, 3])
def test_a_flex_found_by_the_pinned_path(dim, monkeypatch):
    pos, links = _flattened(300 if dim == 2 else 200, dim, 4)
    dense = rigidity_margin(pos, links, method="dense")
    assert not dense.rigid and dense.rank == dense.expected_rank - 1
    assert not is_infinitesimally_rigid(pos, links, method="sparse")
    exact = rigidity_margin(pos, links, method="sparse")  # small: every flex counted
    assert (exact.rank, exact.rank_exact, exact.margin) == (dense.rank, True, 0.0)
    # Large (here: the limit lowered), the flexes found are counted, not all: an upper bound.
    monkeypatch.setattr(margin_module, "_COUNT_FLEXES_UP_TO", 100)
    bound = rigidity_margin(pos, links, method="sparse")
    assert not bound.rigid and not bound.rank_exact and bound.margin == 0.0
    assert dense.rank <= bound.rank < dense.expected_rank


@pytest.mark.parametrize("dim", [2, 3])
def test_a_flex_at_exactly_degenerate_positions_is_found_above_the_counting_limit(dim, monkeypatch):
    # Exactly on the line (plane). If the pinned LU meets an exact zero pivot, a big
    # formation (here: the limit lowered) looks for the flex through the LU moved by the
    # floor, instead of counting every flex by the shifted path (minutes at 10^5); the
    # flex found is certain (a Ritz value on R is an upper bound), the rank a bound.
    pos, links = _flattened(300 if dim == 2 else 200, dim, 4, off=0.0)
    dense = rigidity_margin(pos, links, method="dense")
    assert not dense.rigid
    monkeypatch.setattr(margin_module, "_COUNT_FLEXES_UP_TO", 100)
    bound = rigidity_margin(pos, links, method="sparse")
    assert not bound.rigid and not bound.rank_exact and bound.margin == 0.0
    assert dense.rank <= bound.rank < dense.expected_rank
    assert not is_infinitesimally_rigid(pos, links, method="sparse")


def test_verdict_and_threshold():
    assert margin_verdict(True, 1e-3).startswith("well conditioned")
    assert "nearly flexible" in margin_verdict(True, NEARLY_FLEXIBLE / 10)
    assert margin_verdict(False, 0.0).startswith("not infinitesimally rigid")
    f = cr.henneberg(1000, seed=1, conditioned=False)
    report = f.check(at_positions=True)["at_positions"]
    assert report["nearly_flexible"] and "nearly flexible" in report["verdict"]


def test_softest_modes_match_the_margin():
    pos, links = _arrays(lattice_formation(60))
    sig, V, smax = softest_modes(pos, links, k=3)
    m = rigidity_margin(pos, links)
    assert sig[0] == pytest.approx(m.margin, rel=1e-9) and smax == pytest.approx(m.sigma_max, rel=1e-9)
    assert V.shape == (120, 3)


@pytest.mark.parametrize("dim", [2, 3])
def test_soft_modes_with_added_links_keep_one_factorisation_and_agree(dim):
    # Above the dense limit: the pinned LU of the isostatic base with the added links as a
    # low-rank term, against the modes of the whole formation computed afresh.
    pos, links = _arrays(cr.henneberg(600 if dim == 2 else 400, dim, seed=5))
    modes = SoftModes(pos, links)
    assert modes.inverse is not None
    extra = [[0, 9], [3, 17], [20, 41]]
    modes.add(extra[:1])
    modes(4)
    modes.add(extra[1:])
    sig, _, smax = modes(4)
    ref, _, ref_smax = softest_modes(pos, np.vstack([links, extra]), 4)
    assert np.allclose(sig, ref, rtol=1e-6) and smax == pytest.approx(ref_smax, rel=1e-8)
    dense = rigidity_margin(pos, np.vstack([links, extra]), method="dense")
    assert sig[0] == pytest.approx(dense.margin, rel=1e-6)


def test_stiffen_scores_and_their_bounds_match_the_eigenvalues():
    # The smallest eigenvalue of diag(lam) + w w^T (the predicted margin of a candidate),
    # its closed-form bounds (Cauchy interlacing), and the bisection inside them.
    rng = np.random.default_rng(0)
    lam = np.sort(rng.random(8)) ** 3
    W = rng.standard_normal((300, 8)) * rng.random((300, 1)) ** 4
    ref = np.array([np.linalg.eigvalsh(np.diag(lam) + np.outer(w, w))[0] for w in W])
    lower, upper = _bounds(lam, W)
    assert np.all(lower <= ref * (1 + 1e-12)) and np.all(upper >= ref * (1 - 1e-12))
    assert np.allclose(_smallest_after(lam, W, np.maximum(lower, lam[0]), upper), ref, rtol=1e-9, atol=1e-15)
    assert np.allclose(_smallest_after(lam, W), ref, rtol=1e-9, atol=1e-15)


def _brute_minimum(pos, links, cand, target, most):
    for size in range(1, most + 1):
        for extra in itertools.combinations(range(len(cand)), size):
            new = np.vstack([links, cand[list(extra)]])
            if rigidity_margin(pos, new, method="dense").relative_margin >= target:
                return size
    return None


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_stiffen_reaches_target_with_few_links(seed):
    # Slack stated: at most one link more than the fewest a brute force needs.
    f = cr.henneberg(9, seed=seed, conditioned=False)
    pos, links = _arrays(f)
    before = rigidity_margin(pos, links, method="dense").relative_margin
    target = min(0.5, 3 * before)
    reach = float(np.linalg.norm(pos[links[:, 0]] - pos[links[:, 1]], axis=1).max())
    cand = _candidates(pos, links, reach)
    best = _brute_minimum(pos, links, cand, target, 4)
    s = stiffen(f, target)
    if best is None:
        assert not s.reached or len(s.added) > 4
        return
    assert s.reached
    pos2, links2 = _arrays(f)
    assert rigidity_margin(pos2, links2, method="dense").relative_margin >= target
    assert len(s.added) <= best + 1
    assert s.redundant_links == len(s.added)


def test_stiffen_budget_and_history_replay():
    f = cr.henneberg(80, seed=4)
    s = f.stiffen(target=0.5, max_links=3)
    assert len(s.added) == 3 and not s.reached and s.notes
    assert s.relative_margin_after > s.relative_margin_before
    g = cr.replay(f.history, f.positions)
    assert {frozenset(e) for e in g.links} == {frozenset(e) for e in f.links}
    with pytest.raises(cr.FormationError):
        f.stiffen(target=2.0)


# ------------------------------------------------------------------ generators


def _relative(f):
    return f.rigidity_margin().relative_margin


@pytest.mark.slow
def test_generators_at_1000_vehicles_within_10x_of_the_triangular_lattice():
    # The goal in 2D, seeds 1-3. The minimal Delaunay edge formation is left
    # out: its links are fixed by its definition (minimum total length), not chosen.
    goal = _relative(lattice_formation(1000)) / 10
    for seed in (1, 2, 3):
        assert _relative(cr.henneberg(1000, seed=seed)) >= goal
        pts = np.random.default_rng(seed).random((1000, 2))
        for kind in ("minimal-delaunay-triangulation", "delaunay-triangulation"):
            assert _relative(cr.delaunay_formation(pts, kind=kind)) >= goal, (kind, seed)


@pytest.mark.slow
def test_henneberg_3d_at_1000_vehicles_within_10x_of_the_fcc_lattice():
    goal = _relative(lattice_formation(1000, 3)) / 10
    for seed in (1, 2, 3):
        assert _relative(cr.henneberg(1000, 3, seed=seed)) >= goal


@pytest.mark.slow
def test_vertex_additions_alone_hold_10000_vehicles_where_splits_soften():
    # docs/guide.md: at 10^4 vehicles the default generator (vertex additions only)
    # stays above the triangular lattice (7.4e-6..1.8e-5 against 1.9e-6, seeds 1-3),
    # while link splits (split_probability=0.3) leave it nearly flexible (5e-10..1.2e-8).
    lattice = _relative(lattice_formation(10_000))
    default = _relative(cr.henneberg(10_000, seed=1, history=False))
    with_splits = _relative(cr.henneberg(10_000, seed=1, split_probability=0.3, history=False))
    assert default >= lattice >= 100 * with_splits


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_conditioned_minimal_delaunay_edge_within_10x_of_the_lattice(dim):
    # The well-conditioned variant of the minimal Delaunay edge formation, at 1,000
    # vehicles, seeds 1-3, against the lattice formation of the same n and seed
    # (triangular in 2D, face-centred cubic in 3D). Measured: 2D 5.7e-5, 1.3e-5, 5.0e-5
    # against the lattice's 3.9e-5, 3.1e-5, 1.1e-4 (at least 0.4x); 3D 3.5e-4, 6.0e-4,
    # 4.5e-4 against 3.8e-6, 7.1e-6, 5.6e-7 (84x and more). The minimum-length one
    # (method="greedy") is about 1.5e-7 in 2D and flexible at its positions in 3D.
    for seed in (1, 2, 3):
        goal = _relative(lattice_formation(1000, dim, seed=seed)) / 10
        pts = np.random.default_rng(seed).random((1000, dim))
        f = cr.delaunay_formation(pts, kind="minimal-delaunay-edge", method="conditioned")
        assert f.is_isostatic() and _relative(f) >= goal, seed


def test_conditioned_minimal_delaunay_edge_beats_the_minimum_length_one():
    for dim, n in ((2, 300), (3, 150)):
        pts = np.random.default_rng(4).random((n, dim))
        good = cr.delaunay_formation(pts, kind="minimal-delaunay-edge", method="conditioned")
        short = cr.delaunay_formation(pts, kind="minimal-delaunay-edge")
        assert _relative(good) > 10 * _relative(short)


def test_conditioned_choice_beats_the_nearest_vehicles():
    for seed in (1, 2):
        good = cr.henneberg(300, seed=seed)
        old = cr.henneberg(300, seed=seed, conditioned=False)
        assert good.is_isostatic() and good.meta["generator"]["conditioned"]
        assert _relative(good) > 100 * _relative(old)
    # uniform choices have no positions to condition on
    assert not cr.henneberg(50, seed=1, geometric=False).meta["generator"]["conditioned"]
    with pytest.raises(cr.FormationError):
        cr.henneberg(10, conditioned="yes")


# ------------------------------------------------------------------ stiffest


def test_stiffest_keeps_the_margin_with_the_same_number_of_links():
    gains = []
    for seed in (0, 1, 3):
        f = cr.henneberg(30, seed=seed)
        hub = max(f.vehicles, key=f.degree)
        a, b = f.copy(), f.copy()
        ra = a.lose(hub, at_positions=True)
        rb = b.lose(hub, strategy="stiffest", at_positions=True)
        assert len(rb.added) == len(ra.added) == f.degree(hub) - 2  # a minimum-size set either way
        assert b.is_isostatic() and rb.strategy == "stiffest"
        gains.append(rb.relative_margin_after / ra.relative_margin_after)
    assert min(gains) >= 1 and max(gains) > 10
    with pytest.raises(cr.FormationError, match="at_positions"):
        cr.henneberg(30, seed=0).lose(3, strategy="stiffest")


# ------------------------------------------------------------------ simulation


@pytest.mark.slow
def test_closing_ranks_of_a_generated_formation_ends_several_times_closer_to_shape():
    # 30 vehicles of the default generator lose their hub; the same disturbance seed
    # with and without closing ranks. Measured over seeds 0-4 (loss at 2, 40 time units):
    # 3.3x-9.8x with "stiffest" repairs (this case: 5.4x), 1.4x-2.6x with "shortest", whose
    # repaired formation is nearly as soft over this time span.
    f = cr.henneberg(30, seed=3)
    hub = max(f.vehicles, key=f.degree)
    _, pos, links = f.to_arrays()
    spacing = float(np.median(np.linalg.norm(pos[links[:, 0]] - pos[links[:, 1]], axis=1)))
    common = dict(duration=40, disturbance=0.01 * spacing, seed=0)
    fixed = cr.simulate(f, {hub: 2.0}, repair=True, strategy="stiffest", **common)
    broken = cr.simulate(f, {hub: 2.0}, repair=False, **common)
    before = fixed.times <= 2.0
    assert np.allclose(fixed.shape_error[before], broken.shape_error[before])  # same disturbance
    assert broken.final_shape_error >= 4 * fixed.final_shape_error


def test_cli_stiffen(tmp_path, capsys):
    src, out = tmp_path / "f.json", tmp_path / "g.json"
    cr.henneberg(60, seed=3, conditioned=False).save(src)
    assert main(["stiffen", str(src), "--target", "1e-2", "-o", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["reached"] and payload["relative_margin_after"] >= 1e-2 and payload["output"] == str(out)
    g = cr.Formation.load(out)
    assert g.n_links == 2 * 60 - 3 + len(payload["added"]) and _relative(g) >= 1e-2
    assert main(["stiffen", str(src), "--target", "3"]) == 2
    assert "target" in capsys.readouterr().err
    assert main(["stiffen", str(src), "--target", "0.5", "--max-links", "2"]) == 0
    assert "NOT reached" in capsys.readouterr().out
