"""The measurements of benchmarks/run.py for the operations beyond one loss (augment,
merge, losses together) and the questions asked before launch (global rigidity,
vertex redundancy, the robustness map), run in its child processes.

Each function gets the child's spec, run.py's generator of the spec's formation (the one
the PyRigi side uses too, so both time the same graph) and its timer, and returns the
measured time, every repetition's time, a note, and the untimed build time.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

import closeranks as cr

#: (spec) -> (formation, seconds to build): run.py's generator of the spec's family.
Generate = Callable[[dict[str, Any]], tuple[cr.Formation, float]]
#: (fn, setup) -> (median, every time, last result): run.py's timer, fn(setup()) untimed setup.
Timed = Callable[..., tuple[float, list[float], Any]]
#: What a measurement returns: (median time, every time, note, seconds to build).
Measured = tuple[float, list[float], str, float]


def _globally_rigid(spec: dict[str, Any], generate: Generate, timed: Timed) -> Measured:
    f, gen = generate(spec)
    med, times, ok = timed(lambda g: g.is_globally_rigid(), f.copy)
    return med, times, f"{f.n_links} links, globally rigid: {ok}", gen


def _vertex_redundancy(spec: dict[str, Any], generate: Generate, timed: Timed) -> Measured:
    f, gen = generate(spec)
    med, times, ok = timed(lambda g: g.is_redundantly_rigid(1, "vehicle"), f.copy)
    return med, times, f"{f.n_links} links, 1-vertex-redundant: {ok}", gen


def _robustness(spec: dict[str, Any], generate: Generate, timed: Timed) -> Measured:
    f, gen = generate(spec)
    med, times, m = timed(cr.robustness, lambda: f)
    s = m.summary()
    return med, times, f"{s['vehicles_safe']} vehicles safe, worst loss adds {s['links_needed_max']} links", gen


def _augment(spec: dict[str, Any], generate: Generate, timed: Timed) -> Measured:
    n, dim = spec["n"], spec["dim"]
    pts = np.random.default_rng(spec["seed"]).random((n, dim))
    reach = math.sqrt(30.0 / (math.pi * n))  # about 30 vehicles within range of each
    med, times, change = timed(lambda g: g.augment(max_range=reach), lambda: cr.Formation(pts, []))
    return med, times, f"from no links, range {reach:.3g}: {len(change.added)} links", 0.0


def _merge(spec: dict[str, Any], generate: Generate, timed: Timed) -> Measured:
    f, gen = generate(spec)
    g0, _ = generate({**spec, "seed": spec["seed"] + 1})
    shift = np.zeros(spec["dim"])
    shift[0] = 1.001
    g = cr.Formation(
        {f"g{v}": np.asarray(p) + shift for v, p in g0.positions.items()}, [(f"g{a}", f"g{b}") for a, b in g0.links]
    )
    g.is_rigid()  # its rigidity state, built on demand, is not part of the merge
    med, times, change = timed(lambda h: h.merge(g), f.copy)
    return med, times, f"two formations of {spec['n']:,}: {len(change.added)} links between them", gen


def _cluster(f: cr.Formation, start: Any, size: int) -> list[Any]:
    """``size`` vehicles nearest ``start`` by hops (a local failure)."""
    seen, queue = {start}, deque([start])
    while queue and len(seen) < size:
        for u in f.neighbours(queue.popleft()):
            if u not in seen and len(seen) < size:
                seen.add(u)
                queue.append(u)
    return list(seen)


def _lose_together(spec: dict[str, Any], generate: Generate, timed: Timed) -> Measured:
    f, gen = generate(spec)
    rng = np.random.default_rng(spec["seed"])
    lost = _cluster(f, f.vehicles[int(rng.integers(f.n_vehicles))], 100)
    med, times, change = timed(lambda h: h.lose(lost), f.copy)
    return med, times, f"100 neighbouring vehicles lost together: {len(change.added)} links", gen


#: Measurement name (Task.what in run.py) -> function.
MEASUREMENTS: dict[str, Callable[[dict[str, Any], Generate, Timed], Measured]] = {
    "globally-rigid": _globally_rigid,
    "vertex-redundancy": _vertex_redundancy,
    "robustness": _robustness,
    "augment": _augment,
    "merge": _merge,
    "lose-together": _lose_together,
}

#: PyRigi's side of the analysis tasks: mode -> (call on its Graph, label).
PYRIGI_QUESTIONS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "globally-rigid-2d": (lambda g: g.is_globally_rigid(dim=2), ""),
    "globally-rigid-3d": (lambda g: g.is_globally_rigid(dim=3), ""),
    "vertex-redundant-2d": (lambda g: g.is_k_vertex_redundantly_rigid(1, dim=2), ""),
}
