"""3D losses through the pinned rigidity system kept between losses.

An isostatic formation in 3D keeps the elimination of an earlier formation, bordered
by the changes since (crates/core/src/bordered.rs; docs/design.md, "Closing ranks in
3D"). A copy of a formation starts without it, so losing a vehicle from a fresh copy
judges the loss from an elimination of the formation as it is: the two must choose the
same links, in the same order, loss after loss. The candidate links of a loss form a
matroid whose greedy basis depends only on the cost order (Eren, Belhumeur & Morse
2002, made optimal), not on which basis or pins the motions were computed from. The
Rust unit test ``bordered::tests::a_200_loss_run_agrees_with_a_rebuild_after_every_loss``
also compares every candidate's verdict with the motion oracle built afresh.
"""

import numpy as np
import pytest

import closeranks as cr


@pytest.mark.parametrize("strategy", ["shortest", "low-degree"])
def test_a_200_loss_run_chooses_what_a_fresh_elimination_chooses(strategy):
    f = cr.henneberg(300, dim=3, seed=4, conditioned=False, history=False)
    rng = np.random.default_rng(4)
    for _ in range(200):
        v = f.vehicles[int(rng.integers(f.n_vehicles))]
        fresh = f.copy()
        kept = f.lose(v, strategy=strategy)
        judged_afresh = fresh.lose(v, strategy=strategy)
        assert kept.added == judged_afresh.added
        assert sorted(f.links) == sorted(fresh.links)
    assert f.n_vehicles == 100
    assert f.is_isostatic()


def test_a_refused_loss_keeps_the_formation_and_the_next_losses_right():
    f = cr.henneberg(120, dim=3, seed=6, conditioned=False, history=False)
    rng = np.random.default_rng(6)
    for v in rng.permutation(np.asarray(f.vehicles))[:5].tolist():
        f.lose(v)
    v = max(f.vehicles, key=f.degree)
    links = sorted(f.links)
    with pytest.raises(cr.RepairError):
        f.lose(v, max_range=1e-9)
    assert sorted(f.links) == links
    for v in rng.permutation(np.asarray(f.vehicles))[:20].tolist():
        fresh = f.copy()
        assert f.lose(v).added == fresh.lose(v).added
    assert f.is_isostatic()


def test_an_over_braced_formation_is_judged_afresh():
    f = cr.henneberg(80, dim=3, seed=2, conditioned=False, history=False)
    a, b = next((u, w) for u in f.vehicles for w in f.vehicles if u < w and not f.has_link(u, w))
    f.add_link(a, b)
    assert not f.is_isostatic()
    before = f.n_links
    repair = f.lose(f.vehicles[5])
    assert f.is_rigid()
    assert f.n_links == before - len(repair.dropped) + len(repair.added)
