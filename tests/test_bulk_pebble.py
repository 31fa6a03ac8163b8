"""The 2D bulk load (``Formation(positions, links)``: the pebble game fed along a Hilbert
curve, its vertices renumbered along it) against an exact rank that does not use the
core, and against the same links added one at a time.

Which links the game keeps depends on the order; the answers do not: an edge is
accepted exactly when it keeps the set independent in the generic 2D rigidity matroid
(Laman 1970 counts, decided by the pebble game of Jacobs & Hendrickson 1997), so the
rank, the redundant links and the rigid components are those of the links alone.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import closeranks as cr
from closeranks.verify import modular_generic_rank


def _random_links(n: int, density: float, seed: int) -> np.ndarray:
    """A random simple graph on n vehicles: over-braced pieces, flexible pieces and
    vehicles without links, in a random row order."""
    rng = np.random.default_rng(seed)
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n)], dtype=np.int64).reshape(-1, 2)
    keep = pairs[rng.random(len(pairs)) < density]
    return keep[rng.permutation(len(keep))]


@settings(max_examples=25)
@given(n=st.integers(2, 13), density=st.floats(0.0, 0.9), seed=st.integers(0, 10**6))
def test_bulk_load_matches_exact_rank_and_one_at_a_time(n, density, seed):
    links = _random_links(n, density, seed)
    positions = np.random.default_rng(seed + 1).random((n, 2))
    bulk = cr.Formation(positions, links)
    rank = modular_generic_rank(n, links, 2)
    assert bulk.rank() == rank
    # A link is redundant exactly when removing it keeps the rank.
    want = {
        frozenset(map(int, links[i]))
        for i in range(len(links))
        if modular_generic_rank(n, np.delete(links, i, axis=0), 2) == rank
    }
    assert {frozenset(e) for e in bulk.redundant_links()} == want
    single = cr.Formation(positions, [])
    for a, b in links.tolist():
        single.add_link(a, b)
    assert single.rank() == rank
    assert sorted(map(sorted, bulk.rigid_components())) == sorted(map(sorted, single.rigid_components()))


def test_bulk_load_of_a_large_over_braced_formation_matches_links_one_at_a_time():
    # Large and over-braced: long pebble searches, redundant links, flexible parts.
    f = cr.henneberg(20_000, 2, seed=3, history=False)
    _, positions, links = f.to_arrays()
    rng = np.random.default_rng(4)
    extra = rng.integers(0, 20_000, size=(300, 2))
    extra = extra[extra[:, 0] != extra[:, 1]]
    dropped = links[rng.random(len(links)) > 0.05]
    rows = np.unique(np.sort(np.vstack([dropped, extra]), axis=1), axis=0)
    rows = rows[rng.permutation(len(rows))]
    bulk = cr.Formation(positions, rows)
    single = cr.Formation(positions, [])
    for a, b in rows.tolist():
        single.add_link(a, b)
    assert bulk.rank() == single.rank() < 2 * 20_000 - 3
    assert sorted(bulk.redundant_links()) == sorted(single.redundant_links())
    assert sorted(map(sorted, bulk.rigid_components())) == sorted(map(sorted, single.rigid_components()))
