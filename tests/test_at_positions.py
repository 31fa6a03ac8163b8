"""Rigidity at the actual positions through the Formation API: where the generic answer
and the real formation differ (collinear / coplanar neighbours), lose(at_positions=True)
chooses differently and keeps the margin positive."""

import json

import numpy as np
import pytest

import closeranks as cr
from closeranks.cli import main
from closeranks.rigidity import margin as margin_module
from closeranks.rigidity.matrix import rigidity_matrix


def collinear_2d():
    # After V is lost, A-B-C lie on a line: the shortest generic repair A-B, A-C makes a
    # flat triangle (infinitesimally flexible); at the positions B-D must replace A-C.
    P = {"A": (0, 0), "B": (1, 0), "C": (2, 0), "D": (1, 2), "V": (1.3, 0.9)}
    links = [("B", "C"), ("A", "D"), ("C", "D")] + [("V", x) for x in "ABCD"]
    return cr.Formation(P, links)


def coplanar_3d():
    # After V is lost, E keeps links to A and B in the plane z = 0; the shortest generic
    # third link E-C is in that plane too (E could pop out of it); at the positions E-F.
    P = {"A": (0, 0, 0), "B": (1, 0, 0), "C": (0, 1, 0), "E": (0.6, 0.6, 0), "F": (0.3, 0.3, 1), "V": (0.5, 0.2, 0.6)}
    links = [
        ("A", "B"),
        ("A", "C"),
        ("B", "C"),
        ("A", "F"),
        ("B", "F"),
        ("C", "F"),
        ("E", "A"),
        ("E", "B"),
        ("V", "E"),
        ("V", "A"),
        ("V", "C"),
        ("V", "F"),
    ]
    return cr.Formation(P, links)


@pytest.mark.parametrize(
    "make, generic_pick, real_pick",
    [
        (collinear_2d, {frozenset("AB"), frozenset("AC")}, {frozenset("AB"), frozenset("BD")}),
        (coplanar_3d, {frozenset("CE")}, {frozenset("EF")}),
    ],
)
def test_generic_and_at_positions_differ(make, generic_pick, real_pick):
    f = make()
    assert f.is_isostatic() and f.is_rigid(at_positions=True)
    generic = f.copy()
    r = generic.lose("V")
    assert {frozenset(e) for e in r.added} == generic_pick
    assert generic.is_isostatic() and not generic.is_rigid(at_positions=True)
    assert generic.rigidity_margin().margin == 0.0

    real = f.copy()
    r2 = real.lose("V", at_positions=True)
    assert {frozenset(e) for e in r2.added} == real_pick
    assert real.is_isostatic() and real.is_rigid(at_positions=True)
    assert r2.margin_before > 0 and r2.margin_after > 0
    assert r2.margin_after == pytest.approx(real.rigidity_margin().margin)
    assert any("refused" in n for n in r2.notes)


def test_at_positions_with_no_usable_link_refuses_and_keeps_formation():
    f = collinear_2d()
    before = {frozenset(e) for e in f.links}
    with pytest.raises(cr.RepairError, match="1 missing") as exc:
        f.lose("V", at_positions=True, max_range=1.9)  # only A-B is short enough
    assert exc.value.missing == 1
    assert {frozenset(e) for e in f.links} == before and "V" in f


def test_flexible_at_positions_although_generically_rigid():
    f = cr.Formation({0: (0, 0), 1: (1, 0), 2: (2, 0)}, [(0, 1), (1, 2), (0, 2)])
    assert f.is_isostatic()
    m = f.rigidity_margin()
    assert not m.rigid and m.margin == 0.0 and m.tolerance > 0
    assert not f.is_rigid(at_positions=True)
    f.positions[1] = (1, 0.01)
    m2 = f.rigidity_margin()
    assert m2.rigid and 0 < m2.margin < 0.05


def _collinear(n):
    # A default formation flattened onto the x axis: about n flexes and n self-stresses,
    # more of both than the sparse path counts one by one.
    f = cr.henneberg(n, dim=2, seed=1)
    return cr.Formation({v: (p[0], 0.0) for v, p in f.positions.items()}, f.links)


def test_is_rigid_at_positions_answers_when_the_rank_is_not_counted(monkeypatch):
    # is_rigid(at_positions=True) raised the sparse path's "rank not computed" instead of
    # answering False. The limits are lowered so that 300 columns take the paths of large
    # formations (the 600-vehicle case of tests/test_cli.py takes them as they are).
    g = _collinear(150)
    _, pos, links = g.to_arrays()
    s = np.linalg.svd(rigidity_matrix(pos - pos.mean(axis=0), links).toarray(), compute_uv=False)
    monkeypatch.setattr(margin_module, "DENSE_COLUMNS", 100)
    # Up to DENSE_RESCUE_COLUMNS a dense SVD counts the rank: exact, as numpy's (the oracle).
    exact = g.rigidity_margin()
    assert exact.method == "dense" and exact.rank_exact and not exact.rigid and exact.margin == 0.0
    assert exact.rank == int(np.count_nonzero(s > exact.tolerance))
    monkeypatch.setattr(margin_module, "DENSE_RESCUE_COLUMNS", 100)
    assert g.is_rigid(at_positions=True) is False
    bound = g.rigidity_margin()  # the rank is an upper bound of numpy's, and says "not rigid"
    assert bound.method == "sparse" and not bound.rank_exact and not bound.rigid and bound.margin == 0.0
    assert exact.rank <= bound.rank < bound.expected_rank
    # The array function keeps its documented refusal (a FormationError).
    with pytest.raises(cr.FormationError, match="self-stresses"):
        margin_module.rigidity_margin(pos, links)


def _near_degenerate_3d():
    # Vehicle 2 is 3e-9 off the plane x = 0.75 of vehicles 0, 1, 4 and 6: after losing
    # vehicle 3, the sets that each order accepts at the positions are each one link
    # short, and their union is not independent there.
    pos = {
        0: [0.75, 0.25, 0.5],
        1: [0.75, 0.5, 0.25],
        2: [0.7499999972145652, 0.5000000021118501, 0.37499999955246144],
        3: [0.25, 0.25, 0.25],
        4: [0.75, 0.75, 0.25],
        5: [1.0, 0.5, 0.5],
        6: [0.75, 0.25, 0.25],
    }
    links = [(0, 1), (0, 2), (0, 3), (0, 4), (0, 5), (0, 6), (1, 2), (1, 3), (2, 3)]
    links += [(2, 4), (2, 5), (3, 4), (3, 6), (4, 5), (4, 6)]
    return cr.Formation(pos, links)


def test_stiffest_refuses_where_shortest_does_near_degenerate_3d():
    # "stiffest" offered the exact core its set and then the given order's, each accepted
    # at the positions but one link short; the core completed them generically, a repair
    # flexible where it stands. Oracle: numpy's SVD of the survivors' rigidity matrix with
    # the two links it added, (1, 4) and (2, 6): rank 11 of 12.
    f = _near_degenerate_3d()
    assert f.is_rigid(at_positions=True)
    survivors = f.copy()
    survivors.remove_vehicle(3)
    _, pos, links = survivors.to_arrays()
    ids = list(survivors.vehicles)
    both = np.vstack([links, [[ids.index(1), ids.index(4)], [ids.index(2), ids.index(6)]]])
    s = np.linalg.svd(rigidity_matrix(pos, both).toarray(), compute_uv=False)
    assert np.count_nonzero(s > max(both.shape[0], s.size) * np.finfo(float).eps * s[0]) == 11
    with pytest.raises(cr.RepairError) as shortest:
        f.copy().lose(3, at_positions=True)
    g = f.copy()
    before = ({frozenset(e) for e in g.links}, {v: tuple(p) for v, p in g.positions.items()})
    with pytest.raises(cr.RepairError) as stiffest:
        g.lose(3, strategy="stiffest", at_positions=True)
    assert stiffest.value.missing == shortest.value.missing == 1
    assert ({frozenset(e) for e in g.links}, {v: tuple(p) for v, p in g.positions.items()}) == before


def test_cli_at_positions(tmp_path, capsys):
    p = tmp_path / "f.json"
    collinear_2d().save(p)
    assert main(["check", str(p), "--at-positions", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["at_positions"]["rigid"] and rep["at_positions"]["margin"] > 0
    assert main(["remove", str(p), "--vehicle", "V", "--at-positions", "--json", "-o", str(tmp_path / "g.json")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {frozenset(e) for e in out["added"]} == {frozenset("AB"), frozenset("BD")}
    assert out["repairs"][0]["margin_after"] > 0
    assert main(["check", str(tmp_path / "g.json"), "--require", "inf-rigid"]) == 0
    assert main(["remove", str(p), "--vehicle", "V", "-o", str(tmp_path / "h.json")]) == 0
    capsys.readouterr()
    assert main(["check", str(tmp_path / "h.json"), "--require", "inf-rigid"]) == 1
