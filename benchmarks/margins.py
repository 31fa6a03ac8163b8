#!/usr/bin/env python
"""Relative rigidity margins of the generator families against n, and strategy
"stiffest" against "shortest" (the numbers of docs/guide.md "Holding the shape").

Usage::

    python benchmarks/margins.py                  # margins table + fitted exponents + plot
    python benchmarks/margins.py --repairs        # stiffest vs shortest after losses
    python benchmarks/margins.py --quick          # small sizes only, no plot
    python benchmarks/margins.py --family conditioned   # only the matching families, no plot

Margins: ``f.rigidity_margin().relative_margin`` (margin / sigma_max at the positions),
geometric mean over seeds 1-3 of the positive ones (0 when all three are flexible at
their positions; such sizes are left out of the fit and the plot), each family at n = 100, 300, 1,000, 3,000 (2D) and
100, 300, 1,000 (3D); the exponent ``alpha`` of ``margin ~ n^alpha`` is a least-squares
fit on log-log over those sizes. Plot: ``docs/images/margins.png``.

Repairs: each family at n = 200, the same 10 random vehicles (seeded) lost one by one
with ``at_positions=True``, once by ``strategy="shortest"`` and once by ``"stiffest"``;
reported are the geometric means over the losses of the relative margin after each
repair, the total length of the new links, their ratios, and the losses refused
(``RepairError``: no repair independent at the positions, a nearly degenerate formation).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

import closeranks as cr
from closeranks.simulation import lattice_formation

Family = Callable[[int, int], cr.Formation]


def _delaunay(kind: str, dim: int, method: str = "greedy") -> Family:
    return lambda n, seed: cr.delaunay_formation(np.random.default_rng(seed).random((n, dim)), kind=kind, method=method)


FAMILIES: dict[str, tuple[int, Family]] = {
    "henneberg 2D (default, conditioned)": (2, lambda n, s: cr.henneberg(n, seed=s, history=False)),
    "henneberg 2D conditioned=False": (2, lambda n, s: cr.henneberg(n, seed=s, conditioned=False, history=False)),
    "henneberg 2D split_probability=0.3": (
        2,
        lambda n, s: cr.henneberg(n, seed=s, split_probability=0.3, history=False),
    ),
    "lattice 2D (triangular)": (2, lambda n, s: lattice_formation(n, seed=s)),
    "minimal-delaunay-edge 2D": (2, _delaunay("minimal-delaunay-edge", 2)),
    "minimal-delaunay-edge 2D conditioned": (2, _delaunay("minimal-delaunay-edge", 2, "conditioned")),
    "minimal-delaunay-triangulation 2D": (2, _delaunay("minimal-delaunay-triangulation", 2)),
    "delaunay-triangulation 2D": (2, _delaunay("delaunay-triangulation", 2)),
    "henneberg 3D (default, conditioned)": (3, lambda n, s: cr.henneberg(n, 3, seed=s, history=False)),
    "henneberg 3D conditioned=False": (3, lambda n, s: cr.henneberg(n, 3, seed=s, conditioned=False, history=False)),
    "henneberg 3D split_probability=0.3": (
        3,
        lambda n, s: cr.henneberg(n, 3, seed=s, split_probability=0.3, history=False),
    ),
    "lattice 3D (FCC)": (3, lambda n, s: lattice_formation(n, 3, seed=s)),
    "minimal-delaunay-edge 3D": (3, _delaunay("minimal-delaunay-edge", 3)),
    "minimal-delaunay-edge 3D conditioned": (3, _delaunay("minimal-delaunay-edge", 3, "conditioned")),
}
SEEDS = (1, 2, 3)


def _gmean(values: list[float]) -> float:
    """Geometric mean of the positive values; 0.0 when none is (flexible at the positions)."""
    positive = [v for v in values if v > 0]
    return float(math.exp(np.mean(np.log(positive)))) if positive else 0.0


def margins(quick: bool, family: str | None = None) -> dict[str, dict[int, float]]:
    out: dict[str, dict[int, float]] = {}
    for name, (dim, make) in FAMILIES.items():
        if family is not None and family not in name:
            continue
        sizes = (100, 300) if quick else ((100, 300, 1000, 3000) if dim == 2 else (100, 300, 1000))
        out[name] = {n: _gmean([make(n, s).rigidity_margin().relative_margin for s in SEEDS]) for n in sizes}
        row = "  ".join(f"{v:.1e}" for v in out[name].values())
        print(f"{name:40s} {row}   alpha {_exponent(out[name]):+.2f}", flush=True)
    return out


def _exponent(series: dict[int, float]) -> float:
    """Slope of log(margin) on log(n) over the sizes with a positive margin (nan below 2)."""
    pts = [(n, v) for n, v in series.items() if v > 0]
    if len(pts) < 2:
        return float("nan")
    x, y = np.log([n for n, _ in pts]), np.log([v for _, v in pts])
    return float(np.polyfit(x, y, 1)[0])


def plot(data: dict[str, dict[int, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    for name, series in data.items():
        ax = axes[0] if FAMILIES[name][0] == 2 else axes[1]
        pts = [(n, v) for n, v in series.items() if v > 0]  # 0: flexible at the positions
        ax.loglog(*zip(*pts), "o-", label=f"{name} (n^{_exponent(series):.1f})")
    for ax, title in zip(axes, ("2D", "3D")):
        ax.axhline(1e-6, color="0.5", ls=":", lw=1)
        ax.set_title(f"{title}: relative rigidity margin (geometric mean, seeds 1-3)")
        ax.set_xlabel("vehicles n")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("margin / sigma_max")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def repairs() -> None:
    cases = {
        k: v
        for k, v in FAMILIES.items()
        if "conditioned=False" not in k and "split_probability" not in k and "delaunay-triangulation" not in k
    }
    for name, (_dim, make) in cases.items():
        f = make(200, 1)
        lost = np.random.default_rng(0).choice(np.asarray(f.vehicles), 10, replace=False).tolist()
        result = {}
        for strategy in ("shortest", "stiffest"):
            g = f.copy()
            rel, length, refused = [], 0.0, 0
            for v in lost:
                try:
                    r = g.lose(v, strategy=strategy, at_positions=True)
                except cr.RepairError:  # nearly degenerate there: no repair at the positions
                    refused += 1
                    continue
                rel.append(r.relative_margin_after)
                length += r.length
            result[strategy] = (_gmean(rel), length, refused)
        (a, la, ra), (b, lb, rb) = result["shortest"], result["stiffest"]
        print(
            f"{name:40s} shortest {a:.2e} (length {la:.3g}, {ra} refused)  stiffest {b:.2e} "
            f"(length {lb:.3g}, {rb} refused)  margin x{b / a:.2f}, length x{lb / la:.2f}",
            flush=True,
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--repairs", action="store_true")
    p.add_argument("--family", default=None, help="only the families whose name contains this (no plot)")
    args = p.parse_args()
    if args.repairs:
        repairs()
        return
    data = margins(args.quick, args.family)
    if not args.quick and args.family is None:
        plot(data, Path(__file__).resolve().parent.parent / "docs" / "images" / "margins.png")


if __name__ == "__main__":
    main()
