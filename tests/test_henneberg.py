"""Henneberg steps, random Henneberg formations, recovery of a Henneberg sequence."""

import numpy as np
import pytest

import closeranks as cr


def test_steps_and_refusals():
    f = cr.Formation({0: (0, 0), 1: (1, 0)}, [(0, 1)])
    f.history = [{"step": "start", "vehicles": [0, 1], "links": [[0, 1]]}]
    f.henneberg_add(2, (0.5, 1), [0, 1])
    f.henneberg_split((0, 2), 3, (0, 1), [1])
    assert f.is_isostatic() and not f.has_link(0, 2) and f.degree(3) == 3
    assert f.history[-1] == {"step": "split", "vehicle": 3, "link": [0, 2], "links": [0, 2, 1]}
    with pytest.raises(cr.InvalidStepError, match="needs 2 distinct"):
        f.henneberg_add(4, (2, 2), [0])
    with pytest.raises(cr.InvalidStepError, match="needs 2 distinct"):
        f.henneberg_add(4, (2, 2), [0, 0])
    with pytest.raises(cr.InvalidStepError, match="not in the formation"):
        f.henneberg_add(4, (2, 2), [0, 9])
    with pytest.raises(cr.InvalidStepError, match="exists already"):
        f.henneberg_add(3, (2, 2), [0, 1])
    with pytest.raises(cr.InvalidStepError, match="is not a link"):
        f.henneberg_split((0, 2), 4, (2, 2), [1])
    with pytest.raises(cr.InvalidStepError, match="needs 3 distinct"):
        f.henneberg_split((0, 1), 4, (2, 2), [0])
    assert 4 not in f and f.is_isostatic()
    g = cr.replay(f.history, f.positions)
    assert {frozenset(e) for e in g.links} == {frozenset(e) for e in f.links}


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("geometric", [True, False])
def test_random_formations_are_isostatic(dim, geometric):
    for seed in range(5):
        f = cr.henneberg(80, dim=dim, seed=seed, geometric=geometric, split_probability=0.5)
        assert f.n_links == dim * 80 - dim * (dim + 1) // 2 and f.is_isostatic()
        g = cr.replay(f.history, f.positions)
        assert {frozenset(e) for e in g.links} == {frozenset(e) for e in f.links}
        kinds = {s["step"] for s in f.history}
        assert kinds == {"start", "add", "split"}


def test_deterministic_by_seed():
    a, b = cr.henneberg(50, seed=3), cr.henneberg(50, seed=3)
    assert a.links == b.links and np.array_equal(a.to_arrays()[1], b.to_arrays()[1])
    assert cr.henneberg(50, seed=4).links != a.links


@pytest.mark.parametrize(
    "bad, fragment",
    [
        ({"n": 1}, "n must be"),
        ({"n": 5, "dim": 4}, "dim must be"),
        ({"n": 5, "split_probability": -0.1}, "split_probability"),
    ],
)
def test_generator_errors(bad, fragment):
    with pytest.raises(cr.FormationError, match=fragment):
        cr.henneberg(**bad)


@pytest.mark.parametrize("seed", range(10))
def test_recovery_replays_to_the_same_formation(seed):
    f = cr.henneberg(60, seed=seed, geometric=seed % 2 == 0, split_probability=0.6, history=False)
    steps = cr.henneberg_sequence(f)
    assert steps[0]["step"] == "start" and len(steps) == 59
    g = cr.replay(steps, f.positions)
    assert {frozenset(e) for e in g.links} == {frozenset(e) for e in f.links}


def test_recovery_of_a_relabelled_laman_graph_and_refusal():
    f = cr.Formation(
        {f"v{i}": p for i, p in enumerate(np.random.default_rng(1).random((6, 2)))},
        [
            ("v0", "v1"),
            ("v1", "v2"),
            ("v2", "v0"),
            ("v3", "v0"),
            ("v3", "v1"),
            ("v4", "v3"),
            ("v4", "v2"),
            ("v5", "v4"),
            ("v5", "v0"),
        ],
    )
    assert f.is_isostatic()
    steps = cr.henneberg_sequence(f)
    assert {frozenset(e) for e in cr.replay(steps, f.positions).links} == {frozenset(e) for e in f.links}
    f.remove_link("v5", "v0")
    with pytest.raises(cr.FormationError, match="only an isostatic formation"):
        cr.henneberg_sequence(f)


def test_split_probability_default_depends_on_the_construction():
    # Conditioned (the default): vertex additions only, because link splits soften the
    # formation as it grows (docs/guide.md "Holding the shape where it stands").
    f = cr.henneberg(200, seed=1)
    assert {s["step"] for s in f.history} == {"start", "add"}
    assert f.meta["generator"]["split_probability"] == 0.0
    for options in ({"conditioned": False}, {"geometric": False}):
        g = cr.henneberg(200, seed=1, **options)
        assert "split" in {s["step"] for s in g.history}
        assert g.meta["generator"]["split_probability"] == 0.3
    assert "split" in {s["step"] for s in cr.henneberg(200, seed=1, split_probability=0.3).history}
