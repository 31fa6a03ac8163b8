#!/usr/bin/env python
"""How far one random loss reaches in an isostatic 2D formation: the vehicles that are
no longer rigid with the largest rigid component once a vehicle is lost (no repair).

Usage::

    python benchmarks/loss_reach.py                       # n = 1,000, 10,000, 100,000
    python benchmarks/loss_reach.py --sizes 1000 --losses 10

For each size, ``cr.henneberg(n, seed=1, conditioned=False)`` (the benchmark's
"geometric" family), the same seeded random vehicles are lost one at a time from copies
(``remove_vehicle``: no repair) and ``rigid_components()`` of the rest is computed. The
table gives the median and largest number of vehicles outside the largest rigid
component, and the median number of rigid components. A repair whose independence
tests decide whether two vehicles are rigid together has to tell those vehicles apart,
so its work cannot be smaller than that region (docs/benchmarks.md, "Why a single
random 2D loss grows with n").
"""

from __future__ import annotations

import argparse

import numpy as np

import closeranks as cr


def reach(n: int, losses: int, seed: int = 3) -> dict[str, float]:
    """Median / largest count of vehicles outside the largest rigid component after one loss."""
    f = cr.henneberg(n, seed=1, conditioned=False, history=False)
    outside, components = [], []
    for v in np.random.default_rng(seed).choice(n, size=losses, replace=False):
        g = f.copy()
        g.remove_vehicle(f.vehicles[int(v)])
        sizes = [len(c) for c in g.rigid_components()]
        outside.append(g.n_vehicles - max(sizes))
        components.append(len(sizes))
    return {
        "median": float(np.median(outside)),
        "max": float(max(outside)),
        "components": float(np.median(components)),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[1_000, 10_000, 100_000])
    p.add_argument("--losses", type=int, default=30, help="random losses per size (default 30)")
    args = p.parse_args()
    print("| n | vehicles outside the largest rigid component, median | largest | rigid components, median |")
    print("| --- | --- | --- | --- |")
    for n in args.sizes:
        r = reach(n, args.losses)
        print(f"| {n:,} | {r['median']:,.0f} ({r['median'] / n:.1%}) | {r['max']:,.0f} | {r['components']:,.0f} |")


if __name__ == "__main__":
    main()
