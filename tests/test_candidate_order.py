"""The order the greedy tries candidates in: the core's one-call path for strategies
that order by length alone agrees, bit for bit, with the general NumPy path."""

import numpy as np
import pytest

import closeranks as cr
from closeranks.closing.core import _candidates, _shortest_candidates
from closeranks.closing.options import loss_options


def _general(f, slot, options):
    # A preference that marks nothing keeps the general path's (stable) order.
    return _candidates(f, slot, options, lambda cand: np.zeros(len(cand), dtype=bool))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("grid", [False, True])
@pytest.mark.parametrize("max_range", [None, 0.3])
def test_core_order_is_the_numpy_order(dim, grid, max_range):
    f = cr.henneberg(60, dim=dim, seed=4 + dim)
    if grid:  # positions on a coarse grid: many candidates of equal length (ties)
        _, pos, links = f.to_arrays()
        f = cr.Formation(np.round(pos * 4) / 4, links)
    options = loss_options("shortest", max_range, None, False, "auto")
    ties = 0
    for v in f.vehicles:
        slot = f.slot(v)
        fast, slow = _shortest_candidates(f, slot, max_range), _general(f, slot, options)
        assert fast.pairs.tolist() == slow.pairs.tolist(), v
        assert fast.lengths.tobytes() == slow.lengths.tobytes(), v
        assert fast.costs.tobytes() == slow.costs.tobytes()
        assert (fast.n_all, fast.preferred.tolist()) == (slow.n_all, slow.preferred.tolist())
        ties += len(fast.lengths) - len(set(fast.lengths.tolist()))
    assert (ties > 0) == grid


def test_a_strategy_registered_over_shortest_is_obeyed():
    from closeranks.closing import strategies

    f = cr.henneberg(30, dim=2, seed=1)
    slot = f.slot(max(f.vehicles, key=f.degree))
    original = strategies.strategy("shortest")
    try:
        strategies.register_strategy("shortest", lambda f, cand, lengths: -lengths)
        options = loss_options("shortest", None, None, False, "auto")
        c = _candidates(f, slot, options, None)
        assert c.lengths.tolist() == sorted(c.lengths.tolist(), reverse=True)
    finally:
        strategies.register_strategy("shortest", original)
