"""Closing ranks (2D and 3D): the paper's cases, optimality, constraints, properties."""

from itertools import combinations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import closeranks as cr
from closeranks.verify import _brute_force_min_length, is_isostatic_independently


def check_repair(before, after, repair):
    v, d = repair.vehicle, before.dim
    k = before.degree(v)
    nbrs = set(before.neighbours(v))
    assert v not in after
    survivors = {frozenset(e) for e in before.links if v not in e}
    now = {frozenset(e) for e in after.links}
    assert survivors <= now, "a surviving link was dropped"
    assert now - survivors == {frozenset(e) for e in repair.added}
    assert len(repair.added) == k - d
    assert all(a in nbrs and b in nbrs for a, b in repair.added)
    g = before.copy()
    g.remove_vehicle(v)
    for a, b in repair.added:
        assert not g.is_implicit(a, b)
        g.add_link(a, b)
    assert is_isostatic_independently(after)
    assert repair.isostatic and repair.rigid
    np.testing.assert_allclose(repair.length, sum(after.link_length(a, b) for a, b in repair.added))


@pytest.mark.slow  # brute force over every valid repair for degrees up to 7
@given(
    seed=st.integers(0, 10**6),
    n=st.integers(5, 40),
    geometric=st.booleans(),
    pick=st.integers(0, 10**6),
    dim=st.sampled_from([2, 3]),
)
def test_repair_properties(seed, n, geometric, pick, dim):
    f = cr.henneberg(n, dim=dim, seed=seed, geometric=geometric, history=False)
    v = f.vehicles[pick % n]
    before = f.copy()
    r = f.lose(v)
    check_repair(before, f, r)
    if 0 < before.degree(v) - dim and before.degree(v) <= 7:
        assert r.length == pytest.approx(_brute_force_min_length(before, v), rel=1e-9, abs=1e-12)


def formation_with_degree(dim, k, seed=0):
    """A Henneberg formation with a vehicle of degree exactly k."""
    for s in range(seed, seed + 500):
        f = cr.henneberg(24, dim=dim, seed=s, history=False)
        hits = [v for v in f.vehicles if f.degree(v) == k]
        if hits:
            return f, hits[0]
    raise AssertionError(f"no vehicle of degree {k}")


@pytest.mark.parametrize("dim, k", [(2, 2), (2, 3), (2, 4), (2, 5), (2, 6), (3, 3), (3, 4), (3, 5), (3, 6), (3, 7)])
def test_paper_cases(dim, k):
    f, v = formation_with_degree(dim, k)
    before = f.copy()
    r = f.lose(v)
    assert len(r.added) == k - dim
    check_repair(before, f, r)


def test_degree_three_picks_one_of_the_three_pairs():
    f, v = formation_with_degree(2, 3)
    nbrs = f.neighbours(v)
    r = f.lose(v)
    assert len(r.added) == 1 and set(r.added[0]) <= set(nbrs)


def centre_of_a_square():
    """Vehicle "c" linked to the four corners of a square (an isostatic fan), the ids
    not in slot order. Losing c: the pair (e, a) is sqrt(2) long, (e, b) and (d, a)
    are both exactly 2 (a tie in cost and length)."""
    return cr.Formation(
        {"c": (0, 0), "e": (1, 0), "d": (0, 1), "b": (-1, 0), "a": (0, -1)},
        [("c", "e"), ("c", "d"), ("c", "b"), ("c", "a"), ("e", "d"), ("d", "b"), ("b", "a")],
    )


@pytest.mark.parametrize(
    "options",
    [{}, {"cost": lambda f, a, b: 0.0}, {"strategy": "low-degree"}, {"oracle": "motions"}],
    ids=["shortest", "equal-costs", "low-degree", "motions"],
)
def test_ties_go_to_the_pair_of_lower_slots(options):
    # (e, b) is slots (1, 3), (d, a) slots (2, 4): the tie goes to (e, b), whichever the
    # strategy (low-degree: both cost 5) and the oracle
    r = centre_of_a_square().lose("c", **options)
    assert r.added == [("e", "a"), ("e", "b")]


def test_core_lists_candidate_pairs_by_slots():
    # closing.core sorts the candidates stably by cost and length alone: the ties stay
    # in the order of Framework.candidate_pairs, which must be by slots (a < b, ascending)
    f = cr.henneberg(60, dim=3, seed=4, history=False)
    for v in f.vehicles[:30:3]:
        f.lose(v)
    fw = f.framework
    for s in fw.vertices().tolist():
        pairs = fw.candidate_pairs(s).tolist()
        assert pairs == sorted(pairs) and all(a < b for a, b in pairs)


def test_several_losses_in_a_row():
    f = cr.henneberg(60, dim=2, seed=5)
    lost = [7, 21, 33, 40, 2]
    repairs = f.lose(lost, one_by_one=True)
    assert [r.vehicle for r in repairs] == lost
    assert f.n_vehicles == 55 and is_isostatic_independently(f)
    assert f.history[-1] == {"step": "lose", "vehicle": 2, "added": [list(e) for e in repairs[-1].added]}


def test_attrition_to_the_end_stays_isostatic():
    f = cr.henneberg(30, dim=3, seed=8, history=False)
    rng = np.random.default_rng(1)
    while f.n_vehicles > 4:
        v = f.vehicles[int(rng.integers(f.n_vehicles))]
        f.lose(v)
        assert f.is_isostatic()
    assert is_isostatic_independently(f)


def test_max_range_refuses_and_leaves_formation_unchanged():
    f, v = formation_with_degree(2, 5)
    before = f.copy()
    with pytest.raises(cr.RepairError) as exc:
        f.lose(v, max_range=1e-9)
    assert exc.value.missing == 3
    assert "3 missing" in str(exc.value)
    assert set(f.vehicles) == set(before.vehicles)
    assert {frozenset(e) for e in f.links} == {frozenset(e) for e in before.links}
    assert f.is_isostatic()
    # the formation still works after the refused repair
    again = f.copy()
    check_repair(again, f, f.lose(v))


def test_max_range_restricts_and_stays_optimal():
    f, v = formation_with_degree(2, 5, seed=3)
    before = f.copy()
    nbrs = f.neighbours(v)
    lengths = sorted(f.link_length(a, b) for a, b in combinations(nbrs, 2) if not f.has_link(a, b))
    r = f.lose(v, max_range=lengths[-1])
    assert all(f.link_length(a, b) <= lengths[-1] for a, b in r.added)
    check_repair(before, f, r)


def test_low_degree_strategy_and_custom_cost():
    f, v = formation_with_degree(2, 6, seed=1)
    g = f.copy()
    h = f.copy()
    r1 = f.lose(v, strategy="low-degree")
    r2 = g.lose(v, cost=lambda form, a, b: -form.link_length(a, b))  # longest first: still k-2 links
    assert len(r1.added) == len(r2.added) == 4
    assert r2.length >= h.copy().lose(v).length
    assert f.is_isostatic() and g.is_isostatic()
    with pytest.raises(cr.FormationError, match="unknown strategy"):
        h.lose(v, strategy="fastest")


def test_rigid_not_minimal_adds_only_the_deficiency():
    f = cr.henneberg(20, dim=2, seed=4, history=False)
    extra = [(a, b) for a, b in combinations(f.vehicles, 2) if not f.has_link(a, b)][:15]
    for a, b in extra:
        f.add_link(a, b)
    assert f.is_rigid() and not f.is_isostatic()
    for v in list(f.vehicles)[:8]:
        before = f.copy()
        g = before.copy()
        g.remove_vehicle(v)
        needed = g.dof()
        r = f.lose(v)
        assert len(r.added) == needed == r.deficiency
        assert f.is_rigid()


def test_lose_flexible_formation_is_refused():
    f = cr.Formation({0: (0, 0), 1: (1, 0), 2: (0, 1), 3: (1, 1)}, [(0, 1), (1, 2), (2, 3)])
    with pytest.raises(cr.NotRigidError, match="degree"):
        f.lose(1)
    assert f.n_vehicles == 4


def test_unknown_vehicle():
    f = cr.henneberg(6, seed=1)
    with pytest.raises(cr.UnknownVehicleError, match="not in the formation"):
        f.lose(99)


@pytest.mark.parametrize("seed", range(12))
def test_pebble_and_motion_oracles_agree_in_2d(seed):
    f = cr.henneberg(40, dim=2, seed=seed, geometric=seed % 2 == 0, history=False)
    g = f.copy()
    rng = np.random.default_rng(seed)
    for v in rng.choice(f.vehicles, size=6, replace=False).tolist():
        a = f.lose(v)
        b = g.lose(v, oracle="motions")
        assert a.added == b.added
