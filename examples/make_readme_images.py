"""Make the README pictures from code: a repair before/after and a shape-error plot.

    python examples/make_readme_images.py            # writes docs/images/{repair,shape-error}.png
    python examples/make_readme_images.py -o DIR

Both are deterministic (fixed seeds).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import closeranks as cr
from closeranks.demo import SIMULATION_CASES, run_case
from closeranks.viz import figure, save_figure, save_shape_error


def repair_picture(path: Path) -> cr.Repair:
    """A 2D Henneberg formation loses its highest-degree vehicle and closes ranks."""
    f = cr.henneberg(30, dim=2, seed=7)
    v = max(f.vehicles, key=f.degree)
    g = f.copy()
    repair = g.lose(v)
    fig = figure(2, ncols=2, size=(11, 5.6), dpi=100)
    left, right = fig.axes
    cr.plot(f, ax=left, highlight=[v], title=f"before: vehicle {v} (degree {f.degree(v)}) is lost")
    cr.plot(g, before=f, ax=right, title=f"after closing ranks: {len(repair.added)} new links, isostatic again")
    save_figure(fig, path)
    return repair


def shape_error_picture(path: Path) -> tuple[float, float]:
    """Distance-based formation control under a persistent random disturbance: the
    demo's 2D case (the default generator's 30 vehicles, the two of highest degree lost
    at t = 5 and t = 20), with and without closing ranks."""
    case = SIMULATION_CASES[0]
    _, _, runs = run_case(case)
    save_shape_error(
        runs,
        path,
        side_by_side=False,
        size=(7.5, 4.0),
        title=f"Formation control after vehicle loss ({case.vehicles} vehicles, {case.dim}D)",
    )
    return runs[0].final_shape_error, runs[1].final_shape_error


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--output", default=str(Path(__file__).resolve().parent.parent / "docs" / "images"))
    out = Path(p.parse_args().output)
    out.mkdir(parents=True, exist_ok=True)
    r = repair_picture(out / "repair.png")
    a, b = shape_error_picture(out / "shape-error.png")
    print(f"wrote {out / 'repair.png'} (lost {r.vehicle}, added {r.added})")
    print(f"wrote {out / 'shape-error.png'} (final shape error {a:.3g} with closing ranks, {b:.3g} without)")


if __name__ == "__main__":
    main()
