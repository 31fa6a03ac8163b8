"""Delaunay formations (2D and 3D) and closing ranks in them.

Delaunay edges are recomputed here straight from scipy.spatial.Delaunay, isostasy is
re-checked by an exact rank modulo another prime written here (no core), and the
minimum total length is checked by brute force on small sets and by the matroid
optimality certificate (every non-link Delaunay edge is at least as long as every link
of the circuit it closes) on larger ones.
"""

import json
from itertools import combinations
from math import comb

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import Delaunay

import closeranks as cr
from closeranks.cli import main
from closeranks.constructions import conditioned, qhull, triangulation
from closeranks.model import kinds
from closeranks.verify import is_isostatic_independently, rank_mod_p, relative_rows, valid_repairs


# ----------------------------------------------------------------------------- helpers
def scipy_edges(points):
    """Delaunay edges of ``points`` as a set of index frozensets, directly from scipy."""
    tri = Delaunay(np.asarray(points, dtype=float))
    out = set()
    for s in tri.simplices.tolist():
        out.update(frozenset(p) for p in combinations(s, 2))
    return out


def live_delaunay(f):
    """Delaunay edges of the current vehicles of ``f``, as id frozensets."""
    ids, pos, _ = f.to_arrays()
    return {frozenset((ids[a], ids[b])) for a, b in map(tuple, scipy_edges(pos))}


def link_set(f):
    return {frozenset(e) for e in f.links}


def total_length(f, links=None):
    return sum(f.link_length(a, b) for a, b in (f.links if links is None else links))


def points(n, dim, seed):
    return np.random.default_rng(seed).random((n, dim))


def index_links(f):
    ids, _, links = f.to_arrays()
    assert ids == list(range(len(ids)))
    return {frozenset(e) for e in links.tolist()}


# ----------------------------------------------------------------------------- triangulation
@pytest.mark.parametrize("dim,n", [(2, 300), (3, 120)])
def test_triangulation_is_scipys_delaunay(dim, n):
    pts = points(n, dim, 1)
    f = cr.delaunay_formation(pts)
    assert index_links(f) == scipy_edges(pts)
    assert f.kind == "delaunay-triangulation"
    rep = f.check()
    assert rep["rigid"] and not rep["isostatic"] and rep["redundant_links"]
    assert rep["delaunay_links"] == f.n_links
    assert {frozenset(map(int, e)) for e in cr.delaunay_edges(pts)} == scipy_edges(pts)


# ----------------------------------------------------------------------------- minimal edge
def optimality_certificate(f, pts):
    """Matroid optimality of a basis B of the Delaunay edges: for every non-link Delaunay
    edge e, each link of the unique circuit of B + e is no longer than e."""
    lk = index_links(f)
    for e in sorted(scipy_edges(pts), key=lambda e: tuple(sorted(e))):
        if e in lk:
            continue
        a, b = sorted(e)
        g = f.copy()
        g.add_link(a, b)
        circuit = g.redundant_links()
        assert frozenset((a, b)) in {frozenset(c) for c in circuit}
        le = f.link_length(a, b)
        assert all(f.link_length(u, v) <= le + 1e-12 for u, v in circuit), f"shorter basis exists via {e}"


@pytest.mark.parametrize(
    "dim,n,certify",
    [
        (2, 30, True),
        pytest.param(2, 300, True, marks=pytest.mark.slow),
        (3, 30, True),
        pytest.param(3, 60, True, marks=pytest.mark.slow),
        pytest.param(3, 150, False, marks=pytest.mark.slow),
    ],
)
def test_minimal_edge_is_isostatic_delaunay_and_minimum(dim, n, certify):
    pts = points(n, dim, 2)
    f = cr.delaunay_formation(pts, kind="minimal-delaunay-edge")
    assert f.kind == "minimal-delaunay-edge"
    assert index_links(f) <= scipy_edges(pts)
    assert f.n_links == dim * n - dim * (dim + 1) // 2
    assert f.is_isostatic() and is_isostatic_independently(f)
    assert f.check()["delaunay_links"] == f.n_links
    if certify:
        optimality_certificate(f, pts)


def brute_force_min(pts):
    """Minimum total length of an isostatic set of Delaunay edges (float rank)."""
    n, d = pts.shape
    target = d * n - d * (d + 1) // 2
    edges = np.array(sorted(tuple(sorted(e)) for e in scipy_edges(pts)))
    lengths = np.linalg.norm(pts[edges[:, 0]] - pts[edges[:, 1]], axis=1)
    _, rows = relative_rows(n, np.zeros((0, 2), dtype=np.int64), edges, d, seed=3)  # one elimination
    best = np.inf
    for subset in combinations(range(len(edges)), target):
        if rank_mod_p(rows[list(subset)]) == target:
            best = min(best, float(lengths[list(subset)].sum()))
    return best


@pytest.mark.parametrize(
    "dim,n,seed",
    [
        (2, 6, 0),
        (2, 7, 1),
        pytest.param(2, 7, 2, marks=pytest.mark.slow),
        (2, 8, 3),
        pytest.param(3, 6, 0, marks=pytest.mark.slow),
        (3, 6, 1),
        pytest.param(3, 7, 5, marks=pytest.mark.slow),
    ],
)
def test_minimal_edge_equals_brute_force(dim, n, seed):
    pts = points(n, dim, seed)
    f = cr.delaunay_formation(pts, kind="minimal-delaunay-edge")
    assert total_length(f) == pytest.approx(brute_force_min(pts), rel=1e-12)


@pytest.mark.parametrize("dim,n", [(2, 150), (3, 45)])
def test_greedy_in_one_elimination_is_the_plain_greedy(dim, n):
    """The core's ordered elimination against one is_implicit test per edge (2D: pebble
    game, an independent oracle)."""
    pts = points(n, dim, 4)
    f = cr.delaunay_formation(pts, kind="minimal-delaunay-edge")
    g = cr.Formation(pts)
    order = sorted(scipy_edges(pts), key=lambda e: (np.linalg.norm(pts[min(e)] - pts[max(e)]), sorted(e)))
    for e in order:
        a, b = sorted(e)
        if not g.is_implicit(a, b):
            g.add_link(a, b)
    assert index_links(f) == index_links(g)


def test_greedy_basis_binding_checks_its_pairs():
    fw = cr._core.Framework(3, 1)
    fw.add_vertices(4)
    pairs = np.array([(0, 1), (1, 2), (0, 2), (2, 1), (0, 3)], dtype=np.uint32)
    assert fw.greedy_basis(pairs).tolist() == [True, True, True, False, True]
    fw.remove_vertex(3)
    with pytest.raises(cr.errors.UnknownVehicleError):
        fw.greedy_basis(pairs)
    with pytest.raises(cr.errors.InvalidLinkError):
        fw.greedy_basis(np.array([(1, 1)], dtype=np.uint32))


@pytest.mark.parametrize("dim,n", [(2, 150), (3, 40)])
def test_incremental_is_no_shorter_than_greedy(dim, n):
    pts = points(n, dim, 6)
    greedy = cr.delaunay_formation(pts, kind="minimal-delaunay-edge")
    inc = cr.delaunay_formation(pts, kind="minimal-delaunay-edge", method="incremental")
    assert inc.is_isostatic() and is_isostatic_independently(inc)
    assert index_links(inc) <= scipy_edges(pts)
    info = inc.meta["construction"]
    assert info["method"] == "incremental"
    assert info["length"] == pytest.approx(total_length(inc))
    assert info["length_before_flips"] >= info["length"] - 1e-12
    assert total_length(greedy) <= total_length(inc) + 1e-12


@pytest.mark.parametrize("dim,n,seed", [(2, 200, 1), (3, 80, 2), pytest.param(3, 200, 3, marks=pytest.mark.slow)])
def test_conditioned_is_isostatic_and_of_delaunay_edges(dim, n, seed):
    # Vertex additions only (Henneberg type I): isostatic by construction (Henneberg
    # 1911; Tay & Whiteley 1985), re-checked here by an independent exact rank.
    pts = points(n, dim, seed)
    f = cr.delaunay_formation(pts, kind="minimal-delaunay-edge", method="conditioned")
    assert f.n_links == dim * n - dim * (dim + 1) // 2
    assert f.is_isostatic() and is_isostatic_independently(f)
    info = f.meta["construction"]
    assert info["method"] == "conditioned" and f.kind == "minimal-delaunay-edge"
    others = index_links(f) - scipy_edges(pts)
    assert info["non_delaunay_links"] == len(others) <= dim * info["non_delaunay_additions"]
    if dim == 2:
        # In 2D some unplaced vehicle always has two placed Delaunay neighbours: around
        # a placed vehicle with placed and unplaced neighbours, some triangle of its fan
        # has one of each.
        assert info["non_delaunay_additions"] == 0 == len(others)
    assert 0 < info["min_attachment_score"] <= 1
    assert 0 < info["closed_attachments"] <= n - dim - 1
    again = cr.delaunay_formation(pts, kind="minimal-delaunay-edge", method="conditioned")
    assert link_set(again) == link_set(f)  # deterministic


def test_conditioned_falls_back_to_the_nearest_placed_vehicles():
    # A vehicle offered a single Delaunay edge cannot be added along Delaunay edges:
    # it is linked to its 3 nearest placed vehicles instead, and counted.
    pts = points(30, 3, 7)
    tri = Delaunay(pts)
    dt = qhull.simplex_edges(tri.simplices)
    far = int(np.argmax(np.linalg.norm(pts - np.median(pts, axis=0), axis=1)))
    at_far = np.flatnonzero((dt == far).any(axis=1))
    dt = np.delete(dt, at_far[1:], axis=0)
    links, info = conditioned.conditioned_edge_formation(pts, tri.simplices, dt)
    assert info["non_delaunay_additions"] >= 1
    f = cr.Formation(pts, links)
    assert f.is_isostatic() and is_isostatic_independently(f) and f.degree(far) >= 3


def random_losses(f, losses, seed):
    """Loses ``losses`` random vehicles of ``f`` one after another, checking each repair
    with :func:`check_common`; yields (vehicle, its degree, the formation before, repair)."""
    rng = np.random.default_rng(seed)
    for _ in range(losses):
        v = f.vehicles[int(rng.integers(f.n_vehicles))]
        k = f.degree(v)
        before = f.copy()
        r = f.lose(v)
        check_common(before, f, r)
        yield v, k, before, r


@pytest.mark.parametrize("dim,n,losses", [(2, 60, 20), (3, 40, 8)])
def test_conditioned_losses_keep_the_kind(dim, n, losses):
    f = cr.delaunay_formation(points(n, dim, 5), kind="minimal-delaunay-edge", method="conditioned")
    kept = 0
    for _, k, _, r in random_losses(f, losses, seed=6):
        assert len(r.added) == k - dim and r.isostatic and is_isostatic_independently(f)
        dt = live_delaunay(f)
        if r.delaunay:
            kept += 1
            assert all(frozenset(e) in dt for e in r.added)
        else:
            assert "Delaunay" in r.delaunay_reason
    assert kept >= losses // 2


# ----------------------------------------------------------------------------- minimal triangulation
def every_link_in_a_triangle(f):
    return all(set(f.neighbours(a)) & set(f.neighbours(b)) for a, b in f.links)


@pytest.mark.parametrize(
    "n,seed", [(40, 0), pytest.param(250, 1, marks=pytest.mark.slow), pytest.param(250, 2, marks=pytest.mark.slow)]
)
def test_minimal_triangulation(n, seed):
    pts = points(n, 2, seed)
    f = cr.delaunay_formation(pts, kind="minimal-delaunay-triangulation")
    assert f.kind == "minimal-delaunay-triangulation"
    assert f.is_isostatic() and is_isostatic_independently(f)
    assert every_link_in_a_triangle(f)
    info = f.meta["construction"]
    assert info["min_angle_deg"] >= info["min_angle_before_flips_deg"]
    assert f.check()["min_angle_deg"] == pytest.approx(info["min_angle_deg"])
    # Deterministic for given points.
    again = cr.delaunay_formation(pts.copy(), kind="minimal-delaunay-triangulation")
    assert link_set(again) == link_set(f)
    # Mostly Delaunay links (the fallback triangles are rare).
    assert f.check()["delaunay_links"] >= 0.95 * f.n_links


def test_flip_takes_the_better_diagonal():
    # A flat rhombus on its long diagonal (0-1): flipping to the short one (2-3) raises
    # the smallest angle from about 11.3 to about 22.6 degrees.
    pts = np.array([(-1.0, 0.0), (1.0, 0.0), (0.0, 0.2), (0.0, -0.2)])
    links = np.array([(0, 1), (0, 2), (1, 2), (0, 3), (1, 3)])
    before = qhull.min_link_angle(pts, links)
    out, flips = triangulation.angle_flips(pts, links, qhull.adjacency(4, qhull.delaunay_edges(pts)))
    assert flips == 1
    assert {frozenset(e) for e in out.tolist()} == {frozenset(e) for e in [(0, 2), (1, 2), (0, 3), (1, 3), (2, 3)]}
    after = qhull.min_link_angle(pts, out)
    assert before == pytest.approx(np.degrees(np.arctan(0.2)))
    assert after == pytest.approx(2 * np.degrees(np.arctan(0.2)))


@settings(max_examples=15)
@given(seed=st.integers(0, 10**6), n=st.integers(4, 60))
def test_flips_never_lower_the_minimum_angle(seed, n):
    f = cr.delaunay_formation(points(n, 2, seed), kind="minimal-delaunay-triangulation")
    info = f.meta["construction"]
    assert info["min_angle_deg"] >= info["min_angle_before_flips_deg"]
    assert f.is_isostatic()


# ----------------------------------------------------------------------------- closing ranks
def check_common(before, after, r):
    v = r.vehicle
    nbrs = set(before.neighbours(v))
    survivors = {e for e in link_set(before) if v not in e}
    now = link_set(after)
    assert v not in after
    assert survivors <= now
    assert now - survivors == {frozenset(e) for e in r.added}
    assert all(set(e) <= nbrs for e in r.added)
    assert r.rigid and after.is_rigid()
    assert r.length == pytest.approx(total_length(after, r.added))


@pytest.mark.parametrize("dim,n,losses", [(2, 80, 30), (3, 50, 15)])
def test_triangulation_stays_delaunay_through_losses(dim, n, losses, tmp_path):
    f = cr.delaunay_formation(points(n, dim, 8))
    rng = np.random.default_rng(9)
    for i in range(losses):
        if i == losses // 2:  # the kind survives a save/load
            f.save(tmp_path / "f.json")
            f = cr.Formation.load(tmp_path / "f.json")
        v = f.vehicles[int(rng.integers(f.n_vehicles))]
        before = f.copy()
        r = f.lose(v)
        check_common(before, f, r)
        assert link_set(f) == live_delaunay(f)
        assert r.delaunay is True and r.delaunay_reason is None
        assert r.to_dict()["delaunay"] is True


def brute_force_repair(before, v, dt_after):
    """Best (most Delaunay links, then least length) valid (k-d)-subset of candidates."""
    keys = [
        (-sum(frozenset(e) in dt_after for e in subset), sum(before.link_length(a, b) for a, b in subset))
        for subset in valid_repairs(before, v)
    ]
    return min(keys, default=None)


@pytest.mark.parametrize(
    "dim,n,kind,losses",
    [
        (2, 50, "minimal-delaunay-edge", 25),
        (2, 50, "minimal-delaunay-triangulation", 25),
        (3, 36, "minimal-delaunay-edge", 10),
    ],
)
@pytest.mark.slow
def test_minimal_kinds_prefer_delaunay_links(dim, n, kind, losses):
    f = cr.delaunay_formation(points(n, dim, 10), kind=kind)
    brute = 0
    for v, k, before, r in random_losses(f, losses, seed=11):
        assert len(r.added) == k - dim == r.deficiency
        assert r.isostatic and is_isostatic_independently(f)
        g = before.copy()
        g.remove_vehicle(v)
        for a, b in r.added:
            assert not g.is_implicit(a, b)
            g.add_link(a, b)
        dt = live_delaunay(f)
        n_dt = sum(frozenset(e) in dt for e in r.added)
        if r.delaunay:
            assert n_dt == len(r.added) and r.delaunay_reason is None
        else:
            assert n_dt < len(r.added) and "Delaunay" in r.delaunay_reason and r.delaunay_reason in r.notes
        n_cand = sum(1 for e in combinations(before.neighbours(v), 2) if not before.has_link(*e))
        if 0 < k - dim and comb(n_cand, k - dim) <= 300:  # brute force where it is cheap
            brute += 1
            best = brute_force_repair(before, v, dt)
            assert (-n_dt, r.length) == (best[0], pytest.approx(best[1], rel=1e-9))
    assert brute > 0


def test_fallback_to_non_delaunay_links_is_reported():
    # A Henneberg formation labelled as a minimal Delaunay edge formation: where no
    # candidate is a Delaunay edge, the repair is the plain shortest one, and says so.
    f = cr.henneberg(40, dim=2, seed=3, history=False)
    f.kind = "minimal-delaunay-edge"
    seen_false = seen_true = 0
    for v in f.vehicles:
        if f.degree(v) <= 2:
            continue
        a, b = f.copy(), f.copy()
        b.meta.clear()
        r, plain = a.lose(v), b.lose(v)
        dt = live_delaunay(a)
        cands = [frozenset(e) for e in combinations(f.neighbours(v), 2) if not f.has_link(*e)]
        if not any(c in dt for c in cands):
            seen_false += 1
            assert r.delaunay is False and "0 of the" in r.delaunay_reason
            assert r.added == plain.added
            assert r.to_dict()["delaunay_reason"] == r.delaunay_reason
        elif r.delaunay:
            seen_true += 1
            assert all(frozenset(e) in dt for e in r.added)
            assert r.length >= plain.length - 1e-12
    assert seen_false and seen_true


def test_moved_vehicles_are_reported_in_a_triangulation():
    f = cr.delaunay_formation(points(40, 2, 12))
    v = f.vehicles[0]
    f.positions[v] = f.positions[v] + np.array([0.5, 0.5])  # the links no longer match
    r = f.lose(f.vehicles[5])
    assert r.delaunay is False
    assert "not the Delaunay triangulation" in r.delaunay_reason and r.delaunay_reason in r.notes


def test_lose_with_string_ids_and_max_range():
    pts = points(30, 2, 13)
    f = cr.delaunay_formation({f"v{i}": p for i, p in enumerate(pts)}, kind="minimal-delaunay-edge")
    assert f.vehicles[0] == "v0"
    v = max(f.vehicles, key=f.degree)
    r = f.lose(v, max_range=10.0)
    assert r.isostatic and all(isinstance(x, str) for e in r.added for x in e)
    g = cr.delaunay_formation(pts, kind="minimal-delaunay-edge", ids=[f"v{i}" for i in range(30)])
    assert link_set(g) - link_set(f) == {e for e in link_set(g) if v in e}
    with pytest.raises(cr.RepairError):
        g.lose(v, max_range=1e-6)
    assert v in g and g.is_isostatic()


# ----------------------------------------------------------------------------- degenerate input
DEGENERATE = {
    "collinear 2D": (np.column_stack([np.linspace(0, 1, 8), 2 * np.linspace(0, 1, 8) + 1]), "one line"),
    "coplanar 3D": (np.column_stack([np.random.default_rng(0).random((10, 2)), np.full(10, 0.5)]), "one plane"),
    "collinear 3D": (np.outer(np.linspace(0, 1, 6), [1.0, 2.0, 3.0]), "one line"),
    "coincident": (np.vstack([points(9, 2, 1), points(9, 2, 1)[4]]), "same position"),
    "too few 2D": (np.array([(0.0, 0.0), (1.0, 0.0)]), "at least 3"),
    "too few 3D": (np.array([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]), "at least 4"),
    "NaN": (np.vstack([points(6, 2, 1), [np.nan, 0.5]]), "non-finite"),
    "inf": (np.vstack([points(6, 3, 1), [0.5, np.inf, 0.5]]), "non-finite"),
}


@pytest.mark.parametrize("case", sorted(DEGENERATE))
@pytest.mark.parametrize("kind", kinds.DELAUNAY_KINDS)
def test_degenerate_points_are_refused(case, kind):
    pts, words = DEGENERATE[case]
    if kind == "minimal-delaunay-triangulation" and pts.shape[1] == 3:
        kind = "minimal-delaunay-edge"
    with pytest.raises(cr.DegenerateError, match=words) as exc:
        cr.delaunay_formation(pts, kind=kind)
    assert isinstance(exc.value, cr.FormationError)


def test_nearly_collinear_never_leaks_a_qhull_error():
    from scipy.spatial import QhullError

    rng = np.random.default_rng(1)
    for eps in (1e-6, 1e-9, 1e-11, 1e-13, 1e-15):
        x = rng.random(20)
        pts = np.column_stack([x, 0.3 * x + eps * rng.standard_normal(20)])
        for kind in kinds.DELAUNAY_KINDS:
            try:
                f = cr.delaunay_formation(pts, kind=kind)
            except cr.DegenerateError:
                continue
            except QhullError:  # pragma: no cover - the failure this test exists for
                pytest.fail("a QhullError escaped")
            assert f.is_rigid()


@pytest.mark.parametrize(
    "kwargs,words",
    [
        ({"kind": "voronoi"}, "unknown Delaunay kind"),
        ({"kind": "minimal-delaunay-edge", "method": "fast"}, "unknown method"),
        ({"kind": "delaunay-triangulation", "method": "incremental"}, "minimal-delaunay-edge"),
        ({"kind": "minimal-delaunay-edge", "method": "Conditioned"}, "unknown method"),
        ({"kind": "minimal-delaunay-triangulation", "method": "conditioned"}, "minimal-delaunay-edge"),
    ],
)
def test_bad_arguments(kwargs, words):
    with pytest.raises(cr.FormationError, match=words):
        cr.delaunay_formation(points(10, 2, 0), **kwargs)


def test_minimal_triangulation_is_2d_only():
    with pytest.raises(cr.FormationError, match="2D only"):
        cr.delaunay_formation(points(10, 3, 0), kind="minimal-delaunay-triangulation")
    with pytest.raises(cr.FormationError, match="ids"):
        cr.delaunay_formation(points(10, 2, 0), ids=[1, 2])


# ----------------------------------------------------------------------------- check report
def brute_min_angle(f):
    best = None
    for v in f.vehicles:
        nb = f.neighbours(v)
        for a, b in combinations(nb, 2):
            u = f.positions[a] - f.positions[v]
            w = f.positions[b] - f.positions[v]
            ang = np.degrees(np.arccos(np.clip(u @ w / np.linalg.norm(u) / np.linalg.norm(w), -1, 1)))
            best = ang if best is None else min(best, ang)
    return best


@pytest.mark.parametrize("seed", [0, 1])
def test_check_reports_angles_and_delaunay_links(seed):
    f = cr.henneberg(40, dim=2, seed=seed, history=False)
    rep = f.check()
    assert rep["min_angle_deg"] == pytest.approx(brute_min_angle(f), abs=1e-9)
    dt = live_delaunay(f)
    assert rep["delaunay_links"] == sum(frozenset(e) in dt for e in f.links)
    g = cr.henneberg(30, dim=3, seed=seed, history=False)
    rep3 = g.check()
    assert rep3["min_angle_deg"] is None
    assert rep3["delaunay_links"] == sum(frozenset(e) in live_delaunay(g) for e in g.links)
    from closeranks.report import format_check

    assert "Delaunay edges" in format_check(rep, "f") and "smallest angle" in format_check(rep, "f")


def test_check_on_collinear_vehicles_has_no_delaunay_count():
    f = cr.Formation(np.column_stack([np.arange(4.0), np.zeros(4)]), [(0, 1), (1, 2), (2, 3)])
    rep = f.check()
    assert rep["delaunay_links"] is None and rep["min_angle_deg"] == pytest.approx(180.0)


# ----------------------------------------------------------------------------- command line
@pytest.mark.parametrize(
    "method,dim",
    [
        ("delaunay-triangulation", 2),
        ("delaunay-triangulation", 3),
        ("minimal-delaunay-triangulation", 2),
        ("minimal-delaunay-edge", 2),
        ("minimal-delaunay-edge", 3),
    ],
)
def test_cli_generate_check_lose(method, dim, tmp_path, capsys):
    out = tmp_path / "f.json"
    assert main(["generate", "--method", method, "--dim", str(dim), "--n", "40", "--seed", "4", "-o", str(out)]) == 0
    f = cr.Formation.load(out)
    assert f.kind == method and f.meta["generator"]["seed"] == 4
    assert json.loads(out.read_text())["kind"] == method  # its own key, meta left to the user
    assert index_links(f) <= scipy_edges(np.random.default_rng(4).random((40, dim)))
    capsys.readouterr()
    assert main(["check", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["delaunay_links"] == rep["links"]
    assert (rep["min_angle_deg"] is None) == (dim == 3)
    assert main(["check", str(out), "--require", "isostatic"]) == (1 if method == "delaunay-triangulation" else 0)
    capsys.readouterr()
    after = tmp_path / "g.json"
    command = "lose" if dim == 2 else "remove"  # the old name stays an alias
    assert main([command, str(out), "--vehicle", "3", "--vehicle", "17", "--json", "-o", str(after)]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert all(r["delaunay"] in (True, False) for r in payload["repairs"])
    g = cr.Formation.load(after)
    assert g.kind == f.kind
    if method == "delaunay-triangulation":
        assert link_set(g) == live_delaunay(g)
    else:
        assert g.is_isostatic()


def test_cli_generate_conditioned_minimal_delaunay_edge(tmp_path, capsys):
    out = tmp_path / "f.json"
    argv = ["generate", "--method", "minimal-delaunay-edge", "--dim", "3", "--n", "40", "--seed", "2"]
    assert main([*argv, "--delaunay-method", "conditioned", "-o", str(out)]) == 0
    f = cr.Formation.load(out)
    assert f.is_isostatic() and f.meta["construction"]["method"] == "conditioned"
    expected = cr.delaunay_formation(
        np.random.default_rng(2).random((40, 3)), kind="minimal-delaunay-edge", method="conditioned"
    )
    assert link_set(f) == link_set(expected)
    capsys.readouterr()
    for bad in (["--method", "henneberg"], ["--method", "delaunay-triangulation"]):
        assert main(["generate", "--n", "20", *bad, "--delaunay-method", "conditioned"]) == 2
        err = capsys.readouterr().err
        assert (
            "--delaunay-method applies to --method minimal-delaunay-edge" in err and len(err.strip().splitlines()) == 1
        )
    assert main([*argv, "--delaunay-method", "fastest"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_cli_refuses_degenerate_requests(capsys):
    assert main(["generate", "--method", "minimal-delaunay-triangulation", "--dim", "3", "--n", "10"]) == 2
    err = capsys.readouterr().err
    assert "2D only" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert main(["generate", "--method", "delaunay-triangulation", "--n", "2"]) == 2
    assert "at least 3" in capsys.readouterr().err


# ----------------------------------------------------------------------------- properties
@settings(max_examples=20)
@given(seed=st.integers(0, 10**6), n=st.integers(4, 30), dim=st.sampled_from([2, 3]), pick=st.integers(0, 10**6))
def test_random_point_sets(seed, n, dim, pick):
    pts = points(n, dim, seed)
    tri = cr.delaunay_formation(pts)
    assert index_links(tri) == scipy_edges(pts)
    m = cr.delaunay_formation(pts, kind="minimal-delaunay-edge")
    assert index_links(m) <= scipy_edges(pts) and m.is_isostatic()
    v = pick % n
    if n > dim + 1:
        r = tri.lose(v)
        assert link_set(tri) == live_delaunay(tri) and r.delaunay
        before = m.copy()
        r = m.lose(v)
        assert m.is_isostatic() and len(r.added) == before.degree(v) - dim
    c = cr.delaunay_formation(pts, kind="minimal-delaunay-edge", method="conditioned")
    assert c.is_isostatic() and len(index_links(c) - scipy_edges(pts)) == c.meta["construction"]["non_delaunay_links"]
    if n > dim + 1:
        degree = c.degree(v)
        r = c.lose(v)
        assert c.is_isostatic() and len(r.added) == degree - dim
