"""The demo report page: ``DIR/index.html`` with pictures of every loss and repair, the
checks that passed, and formation-control simulations with and without closing ranks.

The page is self-contained: pictures are files in ``DIR/images`` referenced by relative
paths, there is no script and nothing is fetched, so it opens from disk in any browser.
Its HTML is in the template files of ``closeranks/demo/templates`` (package data,
:class:`string.Template` placeholders); this module fills them in.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from functools import cache
from html import escape
from pathlib import Path
from string import Template
from typing import Any

import numpy as np

from ..constructions import henneberg
from ..io.atomic import write_text
from ..model import Formation
from ..simulation import SimulationResult, simulate
from ..viz import save_animation, save_plot, save_shape_error
from .operations import Section

__all__ = ["write_demo_report", "demo_simulation", "run_case", "SimulationCase", "SIMULATION_CASES"]


@dataclass(frozen=True)
class SimulationCase:
    """One simulation of the report, run with and without closing ranks.

    The formation is ``henneberg(vehicles, dim, seed=seed)``, the library's default
    generator; each loss is (rank among the surviving vehicles by degree, time), so
    ``(0, t)`` loses the vehicle of highest degree at that point; ``disturbance`` is
    the standard deviation of each vehicle's constant disturbance velocity as a fraction
    of the median link length.
    """

    dim: int
    vehicles: int
    losses: tuple[tuple[int, float], ...]
    duration: float = 60.0
    disturbance: float = 0.01
    gif: bool = False
    seed: int = 0
    strategy: str = "stiffest"


#: The simulations of the report: the two vehicles of highest degree lost one after
#: the other. How much larger the error without repair ends depends on the seed
#: (measured over seeds 0-7 in the guide, "The demo"), through how well conditioned the
#: repaired formation is; "stiffest" repairs keep it better conditioned than "shortest".
SIMULATION_CASES = (
    SimulationCase(2, 30, ((0, 5.0), (0, 20.0)), gif=True),
    SimulationCase(3, 30, ((0, 5.0), (0, 20.0))),
)


#: The page's template files (package data).
TEMPLATES = Path(__file__).resolve().parent / "templates"


@cache
def _template(name: str) -> Template:
    return Template((TEMPLATES / name).read_text(encoding="utf-8"))


def _fill(name: str, **values: Any) -> str:
    return _template(name).substitute(values).rstrip("\n")


def _mark(ok: bool) -> str:
    return '<span class="ok">&#10003;</span>' if ok else '<span class="bad">&#10007;</span>'


def _links_text(links: Sequence[Sequence[Hashable]]) -> str:
    return ", ".join(f"{escape(str(a))}&ndash;{escape(str(b))}" for a, b in links) or "none"


def run_case(case: SimulationCase) -> tuple[Formation, dict[Hashable, float], list[SimulationResult]]:
    """The formation, the loss schedule and the two runs (with closing ranks, without
    repair) of one simulation case.

    Examples
    --------
    >>> from closeranks.demo import SimulationCase, run_case
    >>> f, schedule, (fixed, broken) = run_case(SimulationCase(2, 12, ((0, 1.0),), duration=4.0))
    >>> len(schedule), fixed.final_shape_error < broken.final_shape_error
    (1, True)
    """
    f = henneberg(case.vehicles, case.dim, seed=case.seed)
    f.name = f"henneberg-{case.dim}d-{case.vehicles}"
    g = f.copy()
    schedule: dict[Hashable, float] = {}
    for rank, t in case.losses:
        v = sorted(g.vehicles, key=lambda u: (-g.degree(u), str(u)))[rank]
        schedule[v] = t
        g.lose(v)
    runs = [
        simulate(
            f,
            schedule,
            repair=r,
            duration=case.duration,
            disturbance=disturbance_of(f, case),
            seed=case.seed,
            strategy=case.strategy,
        )
        for r in (True, False)
    ]
    return f, schedule, runs


def disturbance_of(f: Formation, case: SimulationCase) -> float:
    """The case's disturbance in position units: its fraction of the median link length."""
    _, pos, links = f.to_arrays()
    return case.disturbance * float(np.median(np.linalg.norm(pos[links[:, 0]] - pos[links[:, 1]], axis=1)))


def demo_simulation(out: Path, case: SimulationCase) -> dict[str, Any]:
    """Run one report simulation (with and without repair) and write its pictures."""
    f, schedule, runs = run_case(case)
    dim, n = case.dim, case.vehicles
    stem = f"sim-{dim}d"
    images = {"shape_error": f"images/{stem}-shape-error.png", "formation": f"images/{stem}-formation.png"}
    save_plot(f, out / images["formation"], size=(4.5, 4.5), highlight=list(schedule), title=f.name)
    save_shape_error(runs, out / images["shape_error"], title=f"{dim}D, {n} vehicles")
    if case.gif:
        images["animation"] = f"images/{stem}.gif"
        save_animation(runs, out / images["animation"], frames=48, fps=10)
    a, b = runs[0].final_shape_error, runs[1].final_shape_error
    f.save(out / f"{stem}-formation.json")
    return {
        "dim": dim,
        "formation": f"{stem}-formation.json",
        "vehicles": n,
        "seed": case.seed,
        "strategy": case.strategy,
        "disturbance": disturbance_of(f, case),
        "disturbance_fraction": case.disturbance,
        "relative_margin": float(f.rigidity_margin().relative_margin),
        "losses": [{"vehicle": v, "time": t} for v, t in schedule.items()],
        "with_repair": runs[0].summary(),
        "without_repair": runs[1].summary(),
        "ratio": float(b / a) if a > 0 else None,
        "images": images,
    }


def write_demo_report(
    out: Path,
    summary: dict[str, Any],
    simulations: Sequence[SimulationCase] = SIMULATION_CASES,
    operations: Sequence[Section] = (),
) -> dict[str, Any]:
    """Write the pictures, the simulations and ``index.html`` for a demo summary (the
    dict :func:`closeranks.demo.run_demo` builds: ``cases`` with ``losses`` holding
    ``before``/``after`` formations, the repair and its checks).

    Parameters
    ----------
    out : Path
        The report folder.
    summary : dict
        ``{"all_passed": bool, "cases": [{"dim": d, "losses": [...]}, ...]}``.
    simulations : sequence
        The simulations (default :data:`SIMULATION_CASES`).
    operations : sequence of Section
        Sections of the other operations (:func:`closeranks.demo.operations.operation_sections`),
        shown after the losses under "Every operation of a formation's life".

    Returns
    -------
    dict
        ``{"html": "index.html", "images": [...], "simulations": [...], "text": [...]}``
        (paths relative to ``out``; ``text`` lines for the text report).

    Examples
    --------
    >>> import closeranks as cr, tempfile
    >>> from pathlib import Path
    >>> from closeranks.verify import verify_repair
    >>> f = cr.henneberg(8, dim=2, seed=1)
    >>> g = f.copy()
    >>> r = g.lose(max(g.vehicles, key=g.degree))
    >>> loss = {"degree": f.degree(r.vehicle), "repair": r.to_dict(), "checks": verify_repair(f, g, r),
    ...         "before": f.to_dict(), "after": g.to_dict()}
    >>> out = Path(tempfile.mkdtemp())
    >>> pages = write_demo_report(out, {"all_passed": True, "cases": [{"dim": 2, "losses": [loss]}]}, simulations=())
    >>> (out / "index.html").is_file(), len(pages["images"])
    (True, 3)
    """
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    images: list[str] = []
    cases = [_case_fields(out, case, images) for case in summary["cases"] if case["losses"]]
    sims, text, parts = [], [], {}
    for case in simulations:
        sim = demo_simulation(out, case)
        sims.append(sim)
        images += list(sim["images"].values())
        text.append(_simulation_line(sim))
        parts[case.dim] = _simulation_section(sim)
    # each dimension's simulation goes at the end of its section; any other at the end
    body = [_fill("case.html", **fields, simulation=parts.pop(fields["dim"], "")) for fields in cases]
    images += [src for sec in operations for src, _ in sec.pictures]
    if operations:
        body.append('<h2 id="operations">Every operation of a formation\'s life</h2>')
        body += [_operation_section(sec) for sec in operations]
    all_passed = bool(summary.get("all_passed"))
    page = _fill(
        "page.html",
        mark=_mark(all_passed),
        verdict="All" if all_passed else "Not all",
        sections=" &middot; ".join(
            [f'<a href="#d{c["dim"]}">{c["dim"]}D</a>' for c in summary["cases"]]
            + [f'<a href="#{sec.anchor}">{escape(sec.title)}</a>' for sec in operations]
        ),
        body="\n".join(body + list(parts.values())),
    )
    write_text(out / "index.html", page + "\n")
    return {"html": "index.html", "images": images, "simulations": sims, "text": text}


def _case_fields(out: Path, case: dict[str, Any], images: list[str]) -> dict[str, Any]:
    """Pictures and template fields of one dimension's section."""
    dim = case["dim"]
    losses = case["losses"]
    built = Formation.from_dict(losses[0]["before"])
    img = f"images/{dim}d-built.png"
    save_plot(built, out / img, title=f"{dim}D: the built formation")
    images.append(img)
    sections = [_loss_section(out, dim, i, loss, images) for i, loss in enumerate(losses, start=1)]
    fields = {
        "dim": dim,
        "vehicles": built.n_vehicles,
        "links": built.n_links,
        "image": img,
        "state": "isostatic" if built.is_isostatic() else "not isostatic",
        "losses": "\n".join(sections),
    }
    return fields


def _loss_section(out: Path, dim: int, i: int, loss: dict[str, Any], images: list[str]) -> str:
    """The pictures before and after one loss, what the repair did and its checks."""
    before = Formation.from_dict(loss["before"])
    after = Formation.from_dict(loss["after"])
    rep = loss["repair"]
    v = rep["vehicle"]
    pb, pa = f"images/{dim}d-loss{i}-before.png", f"images/{dim}d-loss{i}-after.png"
    save_plot(before, out / pb, highlight=[v], title=f"before: vehicle {v} (degree {loss['degree']}) is lost")
    save_plot(after, out / pa, before=before, title=f"after: {len(rep['added'])} new link(s)")
    images += [pb, pa]
    k, d = loss["degree"], dim
    if rep["added"]:
        repair = (
            f"Its {k} links were lost; closing ranks added k&minus;d = {k}&minus;{d} = {k - d} link(s) between "
            f"former neighbours: <b>{_links_text(rep['added'])}</b> (total length {rep['length']:.4g}, the "
            "minimum by matroid greedy)."
        )
    else:
        repair = f"Its {k} links were lost; with k = d = {d} the rest stays isostatic and no new link is needed."
    checks = loss["checks"]
    rows = "".join(f"<tr><td>{_mark(c['passed'])}</td><td>{escape(c['check'])}</td></tr>" for c in checks)
    return _fill(
        "loss.html",
        index=i,
        vehicle=escape(str(v)),
        degree=k,
        before=pb,
        after=pa,
        repair=repair,
        passed=sum(c["passed"] for c in checks),
        total=len(checks),
        rows=rows,
    )


def _operation_section(sec: Section) -> str:
    """The HTML of one operation's section: text, pictures, checks."""
    figures = "".join(
        f'<figure><img src="{src}" alt="{escape(caption)}"><figcaption>{escape(caption)}</figcaption></figure>'
        for src, caption in sec.pictures
    )
    rows = "".join(f"<tr><td>{_mark(c['passed'])}</td><td>{escape(c['check'])}</td></tr>" for c in sec.checks)
    return _fill(
        "operation.html",
        anchor=sec.anchor,
        title=escape(sec.title),
        text=sec.text,
        figures=figures,
        passed=sum(c["passed"] for c in sec.checks),
        total=len(sec.checks),
        rows=rows,
    )


def _simulation_line(sim: dict[str, Any]) -> str:
    """The text report's line of one simulation."""
    a = sim["with_repair"]["final_shape_error"]
    b = sim["without_repair"]["final_shape_error"]
    plain = ", ".join(f"{x['vehicle']} at t={x['time']:g}" for x in sim["losses"])
    return (
        f"{sim['dim']}D simulation ({sim['vehicles']} vehicles, lose {plain}): final shape error "
        f"{a:.3g} with closing ranks, {b:.3g} without ({sim['ratio']:.1f}x)"
    )


def _simulation_section(sim: dict[str, Any]) -> str:
    """The HTML of one simulation."""
    lost = escape(", ".join(f"{x['vehicle']} at t={x['time']:g}" for x in sim["losses"]))
    animation = _fill("animation.html", src=sim["images"]["animation"]) if "animation" in sim["images"] else ""
    w, wo = sim["with_repair"], sim["without_repair"]
    return _fill(
        "simulation.html",
        dim=sim["dim"],
        disturbance=f"{sim['disturbance']:.2g}",
        fraction=f"{sim['disturbance_fraction']:.0%}",
        seed=sim["seed"],
        strategy=sim["strategy"],
        lost=lost,
        formation=sim["images"]["formation"],
        vehicles=sim["vehicles"],
        margin=f"{sim['relative_margin']:.3g}",
        shape_error=sim["images"]["shape_error"],
        animation=animation,
        final_with=f"{w['final_shape_error']:.3g}",
        max_with=f"{w['max_shape_error']:.3g}",
        final_without=f"{wo['final_shape_error']:.3g}",
        max_without=f"{wo['max_shape_error']:.3g}",
        ratio=f"{sim['ratio']:.1f}",
    )
