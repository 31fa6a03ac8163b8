#!/usr/bin/env python
"""The smallest rigid piece around a lost vehicle in an isostatic 2D formation.

Usage::

    python benchmarks/loss_piece.py                        # n = 1,000, 10,000, 100,000
    python benchmarks/loss_piece.py --sizes 1000 --losses 50

For each size, ``cr.henneberg(n, seed=1, conditioned=False)`` (the benchmark's
"geometric" family) and the same seeded random vehicles v: the vertex set T of the
smallest rigid subformation that holds v and all its neighbours. It is read off the
formation with every pair of v's neighbours linked: in an isostatic formation those
pairs are implied by T alone, and the redundant links are the circuits through them,
which span T. A loss whose piece is small is decided inside it (docs/design.md §4,
"2D losses decided in a rigid piece"); the table says how many are, and how big the
piece is for the others.
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

import closeranks as cr


def piece(f: cr.Formation, v: object) -> int:
    """Vehicles in the smallest rigid subformation holding ``v`` and its neighbours."""
    star = [v, *f.neighbours(v)]
    g = f.copy()
    for a, b in itertools.combinations(star[1:], 2):
        if not g.has_link(a, b):
            g.add_link(a, b)
    return len(set(star).union(*map(set, g.redundant_links())))


def pieces(n: int, losses: int, seed: int = 3) -> dict[str, float]:
    """Shares of degree-2 losses and of small pieces, and the others' piece sizes."""
    f = cr.henneberg(n, seed=1, conditioned=False, history=False)
    chosen = [f.vehicles[int(v)] for v in np.random.default_rng(seed).choice(n, size=losses, replace=False)]
    degree_two = [v for v in chosen if f.degree(v) == 2]
    sizes = np.array([piece(f, v) for v in chosen if f.degree(v) > 2])
    big = sizes[sizes > 16]
    return {
        "degree 2": len(degree_two) / losses,
        "piece <= 16": float((sizes <= 16).sum()) / losses,
        "others, median": float(np.median(big)) if big.size else 0.0,
        "others, quartiles": f"{np.percentile(big, 25):.0f}-{np.percentile(big, 75):.0f}" if big.size else "-",
        "largest": int(sizes.max()) if sizes.size else 0,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1_000, 10_000, 100_000])
    parser.add_argument("--losses", type=int, default=200)
    args = parser.parse_args()
    print("| n | degree 2 | piece of at most 16 | the others' piece, median (quartiles) | largest |")
    print("| --- | --- | --- | --- | --- |")
    for n in args.sizes:
        r = pieces(n, min(args.losses, n))
        print(
            f"| {n:,} | {r['degree 2']:.0%} | {r['piece <= 16']:.0%} | "
            f"{r['others, median']:,.0f} ({r['others, quartiles']}; {r['others, median'] / n:.1%} of n) | "
            f"{r['largest']:,} |"
        )


if __name__ == "__main__":
    main()
