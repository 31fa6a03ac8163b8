#!/usr/bin/env python
"""closeranks benchmarks, side by side with PyRigi 1.3 (docs/design.md §9).

Usage::

    python benchmarks/run.py                 # full run (~15 min on 2 cores): table + scaling plot
    python benchmarks/run.py --quick         # small sizes (< 2 min), no plot unless --plot
    python benchmarks/run.py --cutoff 60     # PyRigi cut-off in seconds (default 60)
    python benchmarks/run.py --only check-2d,lose-2d --json out.json
    python benchmarks/run.py --goals          # only the measurements with a round-two goal

Prints one table per run: task, n, family, closeranks time, PyRigi time (same run,
same graph, within the cut-off), ratio PyRigi / closeranks, closeranks peak memory,
and the docs/design.md §9 target with whether it is met. Then the fitted scaling exponent of
every task (time ~ n^alpha, least squares on log-log over the sizes measured) and,
on a full run (not ``--quick``, ``--goals`` or ``--only``; or with ``--plot PATH``), the
log-log plot ``docs/images/scaling.png``.

How it measures
---------------
* Every (task, n, family) runs in a fresh subprocess (``--child``), so memory peaks and
  caches do not leak between tasks, and a run that exceeds ``--timeout`` is killed and
  reported as ``> timeout``. PyRigi runs in its own subprocess with ``--cutoff``.
* The formation is generated first and *not* timed. Families: ``geometric``
  (``cr.henneberg(n, dim, seed=..., conditioned=False, history=False)``: the
  nearest-neighbour construction of the earlier rounds, kept so that numbers compare),
  ``conditioned`` (the default generator, well-conditioned steps), ``uniform``
  (random Henneberg choices, the fill-in worst case), ``unrelated`` (the geometric
  family's links, local in the construction order, with the positions shuffled among
  the vehicles: positions unrelated to the links, so the Hilbert order finds no
  locality) and ``delaunay`` (the full Delaunay triangulation of uniform points: about
  n redundant links; a plain formation for ``lose-2d/over-braced``); points uniform in
  the unit square for the Delaunay constructions.
* Timed work, with ``time.perf_counter``:

  - ``check-2d`` / ``check-3d``: ``cr.Formation(positions, links)`` from the arrays of
    :meth:`Formation.to_arrays` followed by ``is_rigid()``; the closeranks rigidity
    state is incremental, so building it *is* the check. The link rows are given in a
    random order (seeded; PyRigi gets the same list). ``check-2d/file-order`` keeps
    the row order ``to_arrays()`` and ``save()`` produce (what ``Formation.load``
    feeds back). PyRigi: ``pyrigi.Graph(edges).is_rigid(dim=2)`` (pebble game);
    3D ``is_rigid(dim=3)`` (its default, exact: rank over the integers at random
    integer coordinates) and ``is_rigid(dim=3, algorithm="numerical")`` (floating
    point), graph construction included on both sides.
  - ``lose-2d`` / ``lose-3d``: ``f.lose(v)`` for random live vehicles one after
    another on the same (live, incremental) formation; the median over the losses
    (and the 90th and 99th percentiles and maximum in the notes).
    ``lose-2d/over-braced``: the same on the ``delaunay`` family. ``lose-2d/clustered``: each
    next lost vehicle is a random former neighbour of the previous one (losses that
    hit one area, as an obstacle or an attack would).
  - ``persistent-2d`` / ``persistent-3d``: ``f.is_persistent()`` on a directed
    Henneberg formation (``directed=True``, minimally persistent);
    ``lose-persistent-2d`` / ``-3d``: ``f.lose(v)`` on it as for ``lose-2d`` (the new
    links get maintainers, the fewest existing ones change hands).
  - ``attrition-2d`` / ``attrition-3d``: lose half of the vehicles, one by one, in a
    random order; total time.
  - ``delaunay-min-edge``: ``cr.delaunay_formation(points, kind="minimal-delaunay-edge")``.
  - ``margin-2d`` / ``margin-3d``: ``f.rigidity_margin()`` (relative margin at the
    positions; the default isostatic path is the pinned LU of ``rigidity/margin.py``);
    the notes give the relative margin and the method.
  - ``stiffen-2d``: ``f.stiffen()`` (default target 1e-4) on a copy; the notes give the
    links added and the relative margin before and after (recomputed).
  - ``io-build`` / ``io-save`` / ``io-load``: ``cr.Formation(positions, links)``,
    ``f.save(path)`` and ``cr.Formation.load(path)`` (JSON file) separately; the
    rigidity state is built on the first question, so the io-load notes give the first
    ``is_rigid()`` after a load.
  - The operations and the questions before launch (benchmarks/operation_children.py),
    each on a fresh copy: ``augment-2d`` (uniform points, no links, range with about
    30 vehicles in reach), ``merge-2d`` (two Henneberg formations of n vehicles side by
    side), ``lose-together-2d`` (100 neighbouring vehicles lost in one call),
    ``globally-rigid-2d/3d`` and ``vertex-redundancy-2d`` on the Delaunay triangulation
    of uniform points (PyRigi: ``is_globally_rigid``, ``is_k_vertex_redundantly_rigid(1)``
    on the same graph), ``robustness-2d`` (``cr.robustness`` of a Henneberg formation).

  Work under 0.2 s is repeated up to 7 times (a fresh formation each time), dearer
  work until 12 s are spent; the median is reported (the minimum in the notes).
* Scaling exponents: least-squares slope of log(time) against log(n) over the sizes
  with n >= 1,000 (all sizes if fewer than three of those).
* Peak memory: ``VmHWM`` from ``/proc/self/status`` of the task's subprocess, reset
  with ``/proc/self/clear_refs`` (``5``) just before the timed work, so it is the
  resident-set high-water mark *during* the timed work (Rust allocations included;
  ``tracemalloc`` would miss them). Freed heap pages are handed back first
  (``malloc_trim``), so memory the work reuses from the generated formation counts. The table shows that peak and, in brackets, its
  increase over the resident set before the timed work. Where the reset is refused
  the value is the high-water mark of the whole subprocess (generation included) and
  is marked ``*``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from operation_children import MEASUREMENTS, PYRIGI_QUESTIONS

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PLOT = ROOT / "docs" / "images" / "scaling.png"

# --------------------------------------------------------------------------- tasks


@dataclass(frozen=True)
class Target:
    """A target at ``n``: an upper bound in seconds (on the median per loss for the
    losses), optionally on the 99th percentile of the losses too, and/or a PyRigi
    ratio. docs/design.md §9 set the first round; the second round's goals (``goal``)
    come with the number measured before it (``before``), printed beside them."""

    n: int
    seconds: float | None = None
    min_ratio: float | None = None
    family: str = "geometric"
    p99: float | None = None
    before: str | None = None
    goal: bool = False

    def describe(self) -> str:
        parts = []
        if self.seconds is not None:
            parts.append(f"{'<=' if self.goal else '<'} {_fmt_time(self.seconds)}")
        if self.p99 is not None:
            parts.append(f"p99 <= {_fmt_time(self.p99)}")
        if self.min_ratio is not None:
            parts.append(f">= {self.min_ratio:g}x PyRigi")
        text = " and ".join(parts)
        return f"{text} (was {self.before})" if self.before else text


def _goal(n: int, seconds: float, before: str, family: str = "geometric", p99: float | None = None) -> Target:
    return Target(n, seconds, family=family, p99=p99, before=before, goal=True)


@dataclass
class Task:
    name: str
    dim: int
    what: str  # the closeranks measurement
    sizes: dict[str, list[int]]  # family -> sizes (full run)
    quick: dict[str, list[int]]
    pyrigi: dict[str, list[int]] = field(default_factory=dict)  # pyrigi mode -> sizes (full)
    pyrigi_quick: dict[str, list[int]] = field(default_factory=dict)
    targets: list[Target] = field(default_factory=list)
    unit: str = "s"  # what the time column means: total / median per loss


TASKS: list[Task] = [
    Task(
        "check-2d",
        2,
        "check",
        sizes={
            "geometric": [1_000, 3_000, 10_000, 100_000, 300_000, 1_000_000],
            "uniform": [3_000, 100_000, 1_000_000],
        },
        quick={"geometric": [1_000, 3_000, 10_000, 30_000], "uniform": [3_000]},
        pyrigi={"2d": [300, 1_000, 3_000, 10_000]},
        pyrigi_quick={"2d": [1_000, 3_000]},
        targets=[Target(3_000, min_ratio=100.0), Target(1_000_000, seconds=5.0), _goal(1_000_000, 2.0, "4.7 s")],
    ),
    Task(
        "check-2d/file-order",
        2,
        "check-file-order",
        sizes={"geometric": [10_000, 30_000, 100_000]},
        quick={"geometric": [3_000, 10_000]},
    ),
    Task(
        "check-3d",
        3,
        "check",
        sizes={"geometric": [10, 50, 200, 1_000, 3_000, 10_000, 30_000], "uniform": [1_000, 10_000]},
        quick={"geometric": [10, 200, 1_000, 3_000], "uniform": [1_000]},
        pyrigi={"3d-exact": [10, 50], "3d-numerical": [200]},
        pyrigi_quick={"3d-exact": [10], "3d-numerical": [200]},
        targets=[
            Target(1_000, seconds=1.0),
            Target(10_000, seconds=20.0),
            _goal(10_000, 0.2, "690 ms", family="uniform"),
        ],
    ),
    Task(
        "lose-2d",
        2,
        "lose",
        sizes={
            "geometric": [1_000, 10_000, 100_000, 300_000, 1_000_000],
            "uniform": [10_000, 100_000, 1_000_000],
            "unrelated": [10_000, 100_000, 1_000_000],
        },
        quick={"geometric": [1_000, 10_000, 30_000], "uniform": [10_000], "unrelated": [10_000]},
        targets=[
            Target(100_000, seconds=0.002),
            *(
                _goal(1_000_000, 100e-6, before, family=family, p99=1e-3)
                for family, before in (("geometric", "3.8 ms"), ("uniform", "-"), ("unrelated", "-"))
            ),
        ],
        unit="median per loss",
    ),
    Task(
        "lose-2d/over-braced",
        2,
        "lose",
        sizes={"delaunay": [1_000, 4_000, 10_000]},
        quick={"delaunay": [1_000]},
        unit="median per loss",
    ),
    Task(
        "lose-2d/clustered",
        2,
        "lose-clustered",
        sizes={"geometric": [10_000, 100_000, 1_000_000]},
        quick={"geometric": [10_000, 30_000]},
        unit="median per loss",
    ),
    Task(
        "lose-3d",
        3,
        "lose",
        sizes={"geometric": [1_000, 3_000, 10_000, 30_000], "uniform": [10_000]},
        quick={"geometric": [300, 1_000, 3_000], "uniform": [1_000]},
        targets=[Target(10_000, seconds=1.0), _goal(10_000, 0.005, "47 ms")],
        unit="median per loss",
    ),
    Task(
        "attrition-2d",
        2,
        "attrition",
        sizes={"geometric": [1_000, 3_000, 10_000, 30_000, 100_000], "uniform": [10_000]},
        quick={"geometric": [1_000, 3_000, 10_000], "uniform": [3_000]},
        targets=[Target(10_000, seconds=2.0)],
    ),
    Task(
        "attrition-3d",
        3,
        "attrition",
        sizes={"geometric": [300, 1_000, 2_000, 3_000], "uniform": [1_000]},
        quick={"geometric": [100, 300, 1_000]},
        targets=[_goal(3_000, 1.5, "15.3 s")],
    ),
    Task(
        "delaunay-min-edge",
        2,
        "delaunay",
        sizes={"uniform points": [300, 1_000, 3_000, 10_000, 30_000]},
        quick={"uniform points": [300, 1_000]},
    ),
    Task(
        "margin-2d",
        2,
        "margin",
        sizes={"conditioned": [1_000, 10_000, 100_000]},
        quick={"conditioned": [1_000, 10_000]},
    ),
    Task(
        "margin-3d",
        3,
        "margin",
        sizes={"conditioned": [1_000, 10_000, 30_000]},
        quick={"conditioned": [1_000, 10_000]},
    ),
    Task(
        "stiffen-2d",
        2,
        "stiffen",
        sizes={"conditioned": [1_000, 10_000]},
        quick={"conditioned": [1_000]},
    ),
    Task(
        "io-build",
        2,
        "io-build",
        sizes={"geometric": [10_000, 100_000, 1_000_000]},
        quick={"geometric": [10_000, 100_000]},
    ),
    Task(
        "io-save",
        2,
        "io-save",
        sizes={"geometric": [10_000, 100_000, 1_000_000]},
        quick={"geometric": [10_000, 100_000]},
        targets=[_goal(1_000_000, 2.0, "6.3 s")],
    ),
    Task(
        "io-load",
        2,
        "io-load",
        sizes={"geometric": [10_000, 100_000, 1_000_000]},
        quick={"geometric": [10_000, 100_000]},
        targets=[_goal(1_000_000, 2.0, "9.3 s")],
    ),
]
# The operations beyond one loss and the questions before launch (benchmarks/operation_children.py).
TASKS += [
    Task(
        "augment-2d",
        2,
        "augment",
        sizes={"uniform points": [1_000, 10_000, 100_000]},
        quick={"uniform points": [1_000, 10_000]},
    ),
    Task("merge-2d", 2, "merge", sizes={"geometric": [1_000, 10_000, 100_000]}, quick={"geometric": [1_000, 10_000]}),
    Task(
        "lose-together-2d",
        2,
        "lose-together",
        sizes={"geometric": [1_000, 10_000, 100_000]},
        quick={"geometric": [1_000, 10_000]},
    ),
    Task(
        "globally-rigid-2d",
        2,
        "globally-rigid",
        sizes={"delaunay": [1_000, 10_000, 100_000]},
        quick={"delaunay": [1_000, 10_000]},
        pyrigi={"globally-rigid-2d": [100, 1_000]},
        pyrigi_quick={"globally-rigid-2d": [1_000]},
    ),
    Task(
        "globally-rigid-3d",
        3,
        "globally-rigid",
        sizes={"delaunay": [1_000, 10_000, 100_000]},
        quick={"delaunay": [1_000]},
        pyrigi={"globally-rigid-3d": [100, 1_000]},
        pyrigi_quick={"globally-rigid-3d": [1_000]},
    ),
    Task(
        "vertex-redundancy-2d",
        2,
        "vertex-redundancy",
        sizes={"delaunay": [1_000, 10_000, 100_000]},
        quick={"delaunay": [1_000]},
        pyrigi={"vertex-redundant-2d": [100, 1_000]},
        pyrigi_quick={"vertex-redundant-2d": [1_000]},
    ),
    Task(
        "robustness-2d",
        2,
        "robustness",
        sizes={"geometric": [1_000, 10_000, 100_000]},
        quick={"geometric": [1_000, 10_000]},
    ),
]
TASKS += [
    Task(
        "persistent-2d",
        2,
        "persistent",
        sizes={"geometric": [1_000, 10_000, 100_000]},
        quick={"geometric": [1_000, 10_000]},
    ),
    Task(
        "persistent-3d",
        3,
        "persistent",
        sizes={"geometric": [1_000, 10_000]},
        quick={"geometric": [1_000]},
    ),
    Task(
        "lose-persistent-2d",
        2,
        "lose-persistent",
        sizes={"geometric": [1_000, 10_000, 100_000]},
        quick={"geometric": [1_000, 10_000]},
        unit="median per loss",
    ),
    Task(
        "lose-persistent-3d",
        3,
        "lose-persistent",
        sizes={"geometric": [1_000, 10_000]},
        quick={"geometric": [1_000]},
        unit="median per loss",
    ),
]
TASK_BY_NAME = {t.name: t for t in TASKS}

LOSSES = 200  # random single losses measured for lose-2d (lose-3d: fewer, see _child_lose)
REPEAT_BELOW = 0.2  # seconds: work cheaper than this is repeated (up to MAX_REPEATS) ...
MAX_REPEATS = 7  # ... and dearer work until 12 s are spent, so big sizes get 1-2 runs
FIT_FROM = 1_000  # exponents are fitted on n >= FIT_FROM when 3 such sizes exist

# --------------------------------------------------------------------------- child side


def _status_kb(key: str) -> int | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


class _Memory:
    """Resident-set high-water mark of the timed work (see the module docstring)."""

    def __init__(self) -> None:
        import gc

        gc.collect()
        _malloc_trim()
        self.reset = False
        try:
            with open("/proc/self/clear_refs", "w") as fh:
                fh.write("5")
            self.reset = True
        except OSError:
            pass
        self.before = _status_kb("VmRSS")

    def result(self) -> dict[str, Any]:
        hwm = _status_kb("VmHWM")
        if hwm is None:  # not Linux: the whole process, from getrusage
            import resource

            hwm = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
            return {"peak_kb": hwm, "delta_kb": None, "whole_process": True}
        return {"peak_kb": hwm, "delta_kb": hwm - (self.before or 0), "whole_process": not self.reset}


def _malloc_trim() -> None:
    """Hand freed heap pages back to the OS (glibc; the Rust core uses the same
    allocator), so memory the timed work reuses shows up in its high-water mark."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


def _timed(fn, setup=None) -> tuple[float, list[float], Any]:
    """Median time of ``fn(state)``, repeated while cheap; ``setup()`` (untimed) makes a
    fresh state before each call."""
    times: list[float] = []
    result = None
    while True:
        result = None  # the previous result is freed before the clock starts, not in it
        state = setup() if setup else None
        t0 = time.perf_counter()
        result = fn(state)
        times.append(time.perf_counter() - t0)
        total = sum(times)
        if len(times) >= MAX_REPEATS or total > 12.0 or (total > 2.0 and (len(times) >= 3 or times[-1] > REPEAT_BELOW)):
            break
    return statistics.median(times), times, result


def _generate(n: int, dim: int, family: str, seed: int, directed: bool = False):
    import numpy as np

    import closeranks as cr

    t0 = time.perf_counter()
    if family == "delaunay":
        pts = np.random.default_rng(seed).random((n, dim))
        _, pos, links = cr.delaunay_formation(pts, kind="delaunay-triangulation").to_arrays()
        f = cr.Formation(pos, links)  # plain: the pebble game's repairs, not Delaunay's
    else:
        conditioned = family == "conditioned"
        f = cr.henneberg(
            n, dim, seed=seed, geometric=family != "uniform", conditioned=conditioned, history=False, directed=directed
        )
        if family == "unrelated":
            _, pos, links = f.to_arrays()
            f = cr.Formation(pos[np.random.default_rng(seed).permutation(n)], links)
    if dim == 2:
        f.is_rigid()  # the pebble game waits for the first question: not for a timed one
    return f, time.perf_counter() - t0


def _spec_formation(spec: dict[str, Any]):
    """:func:`_generate` for a child's spec."""
    return _generate(spec["n"], spec["dim"], spec["family"], spec["seed"])


def _shuffled_links(links, seed: int):
    import numpy as np

    return links[np.random.default_rng(seed).permutation(links.shape[0])]


def _emit(**kw: Any) -> None:
    print(json.dumps(kw), flush=True)


def child(spec: dict[str, Any]) -> None:
    """Run one measurement and print its result as one JSON line on stdout."""
    import numpy as np

    import closeranks as cr

    what, n, dim, family, seed = spec["what"], spec["n"], spec["dim"], spec["family"], spec["seed"]
    if what == "delaunay":
        pts = np.random.default_rng(seed).random((n, dim))
        cr.delaunay_formation(
            np.random.default_rng(0).random((20, dim)), kind="minimal-delaunay-edge"
        )  # imports, untimed
        mem = _Memory()
        med, times, f = _timed(lambda _: cr.delaunay_formation(pts, kind="minimal-delaunay-edge"))
        _emit(time=med, times=times, gen=0.0, notes=f"{f.n_links} links, isostatic={f.is_isostatic()}", **mem.result())
        return
    if what.startswith("pyrigi"):
        return _child_pyrigi(spec)
    if what in MEASUREMENTS:
        mem = _Memory()
        med, times, notes, gen = MEASUREMENTS[what](spec, _spec_formation, _timed)
        _emit(time=med, times=times, gen=gen, notes=notes, **mem.result())
        return

    f, gen = _generate(n, dim, family, seed, directed=what in ("persistent", "lose-persistent"))
    if what == "persistent":
        mem = _Memory()
        med, times, ok = _timed(lambda _: f.is_persistent())
        _emit(time=med, times=times, gen=gen, notes=f"persistent={ok}", **mem.result())
    elif what in ("check", "check-file-order"):
        _, pos, links = f.to_arrays()
        if what == "check":
            links = _shuffled_links(links, seed)
        del f
        mem = _Memory()
        med, times, ok = _timed(lambda _: cr.Formation(pos, links).is_rigid())
        if not ok:
            raise SystemExit("benchmark formation is not rigid")
        _emit(time=med, times=times, gen=gen, **mem.result())
    elif what in ("lose", "lose-clustered", "lose-persistent"):
        _child_lose(f, gen, spec)
    elif what == "attrition":
        order = np.random.default_rng(seed).permutation(np.asarray(f.vehicles))[: n // 2].tolist()
        mem = _Memory()
        t0 = time.perf_counter()
        added = 0
        for v in order:
            added += len(f.lose(v).added)
        dt = time.perf_counter() - t0
        _emit(
            time=dt,
            times=[dt],
            gen=gen,
            notes=f"{len(order)} losses, {added} links added, "
            f"{dt / len(order) * 1e3:.3g} ms/loss, isostatic={f.is_isostatic()}",
            **mem.result(),
        )
    elif what in ("margin", "stiffen"):
        _child_margin(f, gen, what)
    elif what.startswith("io-"):
        box = [f]
        del f  # so that _child_io can drop the only reference
        _child_io(box, gen, spec)
    else:
        raise SystemExit(f"unknown measurement {what!r}")


def _child_lose(f, gen: float, spec: dict[str, Any]) -> None:
    import numpy as np

    dim, n = spec["dim"], spec["n"]
    # 3D losses rebuild the motion oracle (sparse solves over the whole formation):
    # fewer of them keep the run short; the median is still over many.
    count = min(LOSSES if dim == 2 else 25 if n <= 10_000 else 9, n // 2)
    rng = np.random.default_rng(spec["seed"])
    order = rng.permutation(np.asarray(f.vehicles))[:count].tolist()
    clustered = spec["what"] == "lose-clustered"
    mem = _Memory()
    times = []
    v = order[0]
    for i in range(count):
        if not clustered:
            v = order[i]
        t0 = time.perf_counter()
        repair = f.lose(v)
        times.append(time.perf_counter() - t0)
        if clustered:  # the next loss is a former neighbour of this one (a local event)
            live = [u for u in repair.neighbours if u in f]
            v = live[int(rng.integers(len(live)))] if live else order[i + 1]
    t = np.array(times)
    p99 = float(np.percentile(t, 99))
    _emit(
        time=float(np.median(t)),
        times=times,
        p99=p99,
        gen=gen,
        notes=f"{count} losses: p90 {_fmt_time(float(np.percentile(t, 90)))}, p99 {_fmt_time(p99)}, "
        f"max {_fmt_time(float(t.max()))}, isostatic={f.is_isostatic()}",
        **mem.result(),
    )


def _child_margin(f, gen: float, what: str) -> None:
    """The relative margin at the positions, or stiffening a copy to the default target."""
    mem = _Memory()
    if what == "margin":
        med, times, m = _timed(lambda _: f.rigidity_margin())
        notes = f"relative margin {m.relative_margin:.2e} ({m.method})"
    else:
        med, times, st = _timed(lambda g: g.stiffen(), setup=f.copy)
        notes = (
            f"{len(st.added)} links: relative margin {st.relative_margin_before:.2e} -> "
            f"{st.relative_margin_after:.2e}, reached={st.reached}"
        )
    _emit(time=med, times=times, gen=gen, notes=notes, **mem.result())


def _child_io(box: list, gen: float, spec: dict[str, Any]) -> None:
    import closeranks as cr

    f = box.pop()
    _, pos, links = f.to_arrays()
    links = _shuffled_links(links, spec["seed"])
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "f.json")
        after = ""
        if spec["what"] == "io-build":
            del f
            mem = _Memory()
            med, times, _ = _timed(lambda _: cr.Formation(pos, links))
        elif spec["what"] == "io-save":
            mem = _Memory()
            med, times, _ = _timed(lambda _: f.save(path))
        else:
            f.save(path)
            del f
            mem = _Memory()
            med, times, g = _timed(lambda _: cr.Formation.load(path))
            if g.n_vehicles != spec["n"]:
                raise SystemExit("load lost vehicles")
            # The rigidity state waits for the first question: say what that costs.
            t0 = time.perf_counter()
            g.is_rigid()
            after = f"; then the first is_rigid() {_fmt_time(time.perf_counter() - t0)} (the rigidity state, built on demand)"
        notes = f"file {os.path.getsize(path) / 1e6:.1f} MB" if os.path.exists(path) else ""
        notes += after
        _emit(time=med, times=times, gen=gen, notes=notes, **mem.result())


def _child_pyrigi(spec: dict[str, Any]) -> None:
    import warnings

    import pyrigi

    mode = spec["what"].split(":", 1)[1]
    f, gen = _spec_formation(spec)
    _, _, links = f.to_arrays()
    edges = [tuple(e) for e in _shuffled_links(links, spec["seed"]).tolist()]
    del f
    if mode in PYRIGI_QUESTIONS:
        ask = PYRIGI_QUESTIONS[mode][0]
        mem = _Memory()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            answer = ask(pyrigi.Graph(edges))
            dt = time.perf_counter() - t0
        _emit(time=dt, times=[dt], gen=gen, answer=bool(answer), question=True, **mem.result())
        return
    kwargs = {"2d": {"dim": 2}, "3d-exact": {"dim": 3}, "3d-numerical": {"dim": 3, "algorithm": "numerical"}}[mode]
    mem = _Memory()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its RandomizedAlgorithmWarning
        t0 = time.perf_counter()
        ok = pyrigi.Graph(edges).is_rigid(**kwargs)
        dt = time.perf_counter() - t0
    if not ok and mode != "3d-numerical":
        raise SystemExit("PyRigi says the benchmark formation is flexible")
    # Its numerical check draws random float coordinates and can wrongly answer
    # "flexible" (rank lost to rounding); the time still counts, the answer is shown.
    _emit(time=dt, times=[dt], gen=gen, answer=bool(ok), **mem.result())


# --------------------------------------------------------------------------- parent side


@dataclass
class Row:
    task: str
    n: int
    family: str
    unit: str
    time: float | None = None  # None: failed or over the timeout
    timeout: float | None = None
    error: str | None = None
    gen: float | None = None
    peak_kb: int | None = None
    delta_kb: int | None = None
    whole_process: bool = False
    notes: str = ""
    pyrigi: dict[str, dict[str, Any]] = field(default_factory=dict)  # mode -> {time|cutoff}
    targets: list[Target] = field(default_factory=list)
    p99: float | None = None

    def target_text(self) -> str:
        return "; ".join(t.describe() for t in self.targets)

    def verdict(self) -> str:
        return "; ".join(self._verdict(t) for t in self.targets)

    def _verdict(self, t: Target) -> str:
        ok = self.time is not None
        if ok and t.seconds is not None:
            ok = self.time <= t.seconds if t.goal else self.time < t.seconds
        if ok and t.p99 is not None:
            ok = self.p99 is not None and self.p99 <= t.p99
        if t.min_ratio is not None:
            r = self.ratio_value()
            if r is None and ok:
                return "no PyRigi time"
            ok = ok and r is not None and r >= t.min_ratio
        return "met" if ok else "MISSED"

    def ratio_value(self) -> float | None:
        if self.time is None or not self.pyrigi:
            return None
        p = next(iter(self.pyrigi.values()))
        return p["time"] / self.time if p.get("time") is not None else None


def _run_child(spec: dict[str, Any], timeout: float) -> dict[str, Any]:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", json.dumps(spec)]
    env = dict(os.environ, PYTHONHASHSEED="0", OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, check=False)
    except subprocess.TimeoutExpired:
        return {"timeout": timeout}
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return {"error": tail[:200]}
    return json.loads(lines[-1])


def _seed(task: str, n: int, family: str) -> int:
    # Stable across runs and tasks of one (n, family), so PyRigi checks the same graph.
    base = {"geometric": 1, "uniform": 2, "uniform points": 3, "unrelated": 4, "delaunay": 5, "conditioned": 6}[family]
    return base * 1_000_003 + n


def plan(args) -> list[tuple[Task, str, int]]:
    chosen = [TASK_BY_NAME[x] for x in args.only.split(",")] if args.only else TASKS
    out = []
    for task in chosen:
        for family, sizes in (task.quick if args.quick else task.sizes).items():
            for n in sizes:
                if not args.goals or _goal_row(task, family, n):
                    out.append((task, family, n))
    return out


def _goal_row(task: Task, family: str, n: int) -> bool:
    """A row of the round-two goals: it has a goal, or it shows whether a goal's task
    is flat in n (the 2D losses from 10^4 on)."""
    if any(t.goal and t.n == n and t.family == family for t in task.targets):
        return True
    return task.name == "lose-2d" and n >= 10_000 and any(t.goal and t.family == family for t in task.targets)


def measure(args) -> list[Row]:
    rows: list[Row] = []
    items = plan(args)
    for i, (task, family, n) in enumerate(items, 1):
        spec = {
            "what": task.what,
            "n": n,
            "dim": task.dim,
            "family": "uniform" if family == "uniform points" else family,
            "seed": _seed(task.name, n, family),
        }
        t0 = time.perf_counter()
        res = _run_child(spec, args.timeout)
        row = Row(task.name, n, family, task.unit)
        _fill(row, res)
        row.targets = [t for t in task.targets if t.n == n and t.family == family]
        rows.append(row)
        for mode, sizes in (task.pyrigi_quick if args.quick else task.pyrigi).items():
            if args.no_pyrigi or family != next(iter(task.sizes)) or n not in sizes:
                continue
            pres = _run_child({**spec, "what": f"pyrigi:{mode}"}, args.cutoff)
            row.pyrigi[mode] = {
                "time": pres.get("time"),
                "cutoff": pres.get("timeout"),
                "error": pres.get("error"),
                "answer": pres.get("answer"),
                "question": pres.get("question", False),
            }
        _progress(
            f"[{i}/{len(items)}] {task.name} n={n} {family}: {_cell_time(row)} ({time.perf_counter() - t0:.1f} s wall)"
        )
    return rows


def _fill(row: Row, res: dict[str, Any]) -> None:
    row.time = res.get("time")
    row.timeout = res.get("timeout")
    row.error = res.get("error")
    row.gen = res.get("gen")
    row.peak_kb = res.get("peak_kb")
    row.delta_kb = res.get("delta_kb")
    row.whole_process = bool(res.get("whole_process"))
    row.notes = res.get("notes", "")
    row.p99 = res.get("p99")
    times = res.get("times", [])
    if row.time is not None and len(times) > 1 and "losses" not in row.notes:
        row.notes = (row.notes + "; " if row.notes else "") + f"median of {len(times)}, min {_fmt_time(min(times))}"


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# --------------------------------------------------------------------------- output


def _fmt_time(t: float | None) -> str:
    if t is None:
        return "-"
    if t < 1e-3:
        return f"{t * 1e6:.3g} µs"
    if t < 1:
        return f"{t * 1e3:.3g} ms"
    return f"{t:.3g} s"


def _cell_time(row: Row) -> str:
    if row.time is not None:
        return _fmt_time(row.time)
    if row.timeout is not None:
        return f"> {row.timeout:g} s (timeout)"
    return f"error: {row.error}"


def _cell_pyrigi(row: Row) -> str:
    cells = []
    for mode, p in row.pyrigi.items():
        label = {"3d-exact": "exact ", "3d-numerical": "numerical "}.get(mode, "")
        if p.get("time") is not None and p.get("question"):
            cells.append(f"{label}{_fmt_time(p['time'])} (answer {p.get('answer')})")
        elif p.get("time") is not None:
            cells.append(label + _fmt_time(p["time"]) + (" (said flexible: wrong)" if p.get("answer") is False else ""))
        elif p.get("cutoff") is not None:
            cells.append(f"{label}> {p['cutoff']:g} s (cut-off)")
        else:
            cells.append(f"{label}error: {p.get('error')}")
    return "; ".join(cells) or "-"


def _cell_ratio(row: Row) -> str:
    out = []
    for p in row.pyrigi.values():
        if row.time is None:
            out.append("-")
        elif p.get("time") is not None:
            out.append(f"{p['time'] / row.time:,.0f}x")
        elif p.get("cutoff") is not None:
            out.append(f"> {p['cutoff'] / row.time:,.0f}x")
        else:
            out.append("-")
    return "; ".join(out) or "-"


def _cell_memory(row: Row) -> str:
    if row.peak_kb is None:
        return "-"
    s = f"{row.peak_kb / 1024:.0f} MB"
    if row.delta_kb is not None:
        s += f" (+{max(row.delta_kb, 0) / 1024:.0f})"
    return s + ("*" if row.whole_process else "")


def table(rows: list[Row]) -> str:
    head = [
        "task",
        "n",
        "family",
        "closeranks",
        "PyRigi",
        "ratio",
        "peak RSS (+work)",
        "target",
        "",
        "generate",
        "notes",
    ]
    body = []
    for r in rows:
        body.append(
            [
                r.task,
                f"{r.n:,}",
                r.family,
                _cell_time(r) + (" /loss" if r.unit.startswith("median") and r.time is not None else ""),
                _cell_pyrigi(r),
                _cell_ratio(r),
                _cell_memory(r),
                r.target_text(),
                r.verdict(),
                _fmt_time(r.gen),
                r.notes,
            ]
        )
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"

    out = [line(head), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += [line(b) for b in body]
    return "\n".join(out)


def fit_exponents(rows: list[Row]) -> dict[str, tuple[float, list[tuple[int, float]], list[int]]]:
    """``{series: (alpha, [(n, t), ...], fitted sizes)}``: least-squares slope of log t
    on log n, for every series with at least three sizes measured."""
    series: dict[str, list[tuple[int, float]]] = {}
    for r in rows:
        if r.time is not None and r.time > 0:
            series.setdefault(f"{r.task} ({r.family})", []).append((r.n, r.time))
        for mode, p in r.pyrigi.items():
            if p.get("time"):
                series.setdefault(f"PyRigi {mode}", []).append((r.n, p["time"]))
    out = {}
    for name, pts in series.items():
        if len({n for n, _ in pts}) < 3:
            continue
        big = [(n, t) for n, t in pts if n >= FIT_FROM]
        fit = big if len({n for n, _ in big}) >= 3 else pts
        xs = [math.log(n) for n, _ in fit]
        ys = [math.log(t) for _, t in fit]
        mx, my = statistics.fmean(xs), statistics.fmean(ys)
        alpha = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
        out[name] = (alpha, sorted(pts), sorted(n for n, _ in fit))
    return out


def single_points(rows: list[Row]) -> dict[str, list[tuple[int, float]]]:
    """PyRigi measurements with fewer than three sizes (plotted as markers only)."""
    pts: dict[str, list[tuple[int, float]]] = {}
    for r in rows:
        for mode, p in r.pyrigi.items():
            if p.get("time"):
                pts.setdefault(f"PyRigi {mode}", []).append((r.n, p["time"]))
    return {k: v for k, v in pts.items() if len({n for n, _ in v}) < 3}


def replot(results: Path, path: Path) -> None:
    """Redraw the plot from a ``--json`` file without measuring again."""
    data = json.loads(results.read_text())
    rows = []
    for r in data["rows"]:
        row = Row(r["task"], r["n"], r["family"], r["unit"], time=r["time"])
        row.pyrigi = r["pyrigi"]
        rows.append(row)
    plot(fit_exponents(rows), path, single_points(rows))


def plot(
    exps: dict[str, tuple[float, list[tuple[int, float]], list[int]]],
    path: Path,
    singles: dict[str, list[tuple[int, float]]] | None = None,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 6), dpi=110)
    panels = [  # (axes, title, which series, where the legend covers nothing)
        (
            axes[0],
            "rigidity checks, construction, file I/O",
            lambda k: not k.startswith(("lose", "attrition")),
            "lower right",
        ),
        (
            axes[1],
            "closing ranks: one loss (median) and attrition (total)",
            lambda k: k.startswith(("lose", "attrition")),
            "center right",
        ),
    ]
    colours = plt.get_cmap("tab20").colors
    markers = "osD^v<>phX*"
    for ax, title, keep, where in panels:
        names = [k for k in sorted(exps) if keep(k)]
        for i, name in enumerate(names):
            alpha, pts, _ = exps[name]
            ns, ts = zip(*pts)
            ax.loglog(
                ns,
                ts,
                "--" if name.startswith("PyRigi") else "-",
                color=colours[(2 * i) % 20 + (i // 10) % 2],
                marker=markers[i % len(markers)],
                ms=4,
                label=f"{name}: n^{alpha:.2f}",
            )
        if keep("PyRigi"):
            for j, (name, pts) in enumerate(sorted((singles or {}).items())):
                ns, ts = zip(*pts)
                ax.loglog(
                    ns, ts, "x", color="black" if j == 0 else "dimgray", ms=7, mew=2, label=f"{name} (single size)"
                )
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("n (vehicles)")
        ax.set_ylabel("seconds")
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc=where)
    fig.suptitle("closeranks scaling; dashed / crosses: PyRigi 1.3 on the same graphs; exponent fitted on n >= 1,000")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def machine() -> dict[str, str]:
    import numpy as np

    info = {"python": platform.python_version(), "numpy": np.__version__, "nproc": str(os.cpu_count())}
    try:
        with open("/proc/cpuinfo") as fh:
            info["cpu"] = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), "?")
        with open("/proc/meminfo") as fh:
            kb = int(next(ln for ln in fh if ln.startswith("MemTotal")).split()[1])
            info["ram"] = f"{kb / 1024**2:.1f} GiB"
        info["load"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    except (OSError, StopIteration):
        pass
    try:
        info["rustc"] = subprocess.run(
            ["rustc", "--version"], capture_output=True, text=True, timeout=20, check=False
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        info["rustc"] = "?"
    from importlib import metadata

    import closeranks

    for pkg in ("scipy", "pyrigi"):
        try:
            info[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            info[pkg] = "not installed"
    core = Path(closeranks._core.__file__)
    info["closeranks"] = (
        f"{closeranks.__file__} (core {core.name}, built {time.strftime('%Y-%m-%d %H:%M', time.gmtime(core.stat().st_mtime))} UTC)"
    )
    try:
        info["git"] = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=20,
            check=False,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="small sizes only (under 2 minutes)")
    ap.add_argument("--cutoff", type=float, default=60.0, help="PyRigi cut-off per measurement, seconds (default 60)")
    ap.add_argument(
        "--timeout", type=float, default=120.0, help="closeranks time limit per measurement, seconds (default 120)"
    )
    ap.add_argument("--only", help="comma-separated task names: " + ", ".join(TASK_BY_NAME))
    ap.add_argument("--no-pyrigi", action="store_true", help="skip the PyRigi columns")
    ap.add_argument(
        "--goals", action="store_true", help="only the measurements with a round-two goal (and the 2D losses' sizes)"
    )
    ap.add_argument(
        "--plot",
        type=Path,
        help=f"write the scaling plot here (default {DEFAULT_PLOT.relative_to(ROOT)} for a full run, none for --quick)",
    )
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--json", type=Path, help="also write the raw results as JSON")
    ap.add_argument("--replot", type=Path, metavar="JSON", help="only redraw the plot from a --json file")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(json.loads(args.child))
        return 0
    if args.replot:
        replot(args.replot, args.plot or DEFAULT_PLOT)
        return 0
    if args.only and any(x not in TASK_BY_NAME for x in args.only.split(",")):
        ap.error(f"--only: tasks are {', '.join(TASK_BY_NAME)}")

    info = machine()
    t0 = time.perf_counter()
    rows = measure(args)
    wall = time.perf_counter() - t0
    print(
        "closeranks benchmarks "
        + ("(--quick) " if args.quick else "")
        + time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    )
    for k, v in info.items():
        print(f"  {k}: {v}")
    print(f"  PyRigi cut-off {args.cutoff:g} s, closeranks timeout {args.timeout:g} s, total wall time {wall:.0f} s\n")
    print(table(rows))
    exps = fit_exponents(rows)
    print(f"\nScaling exponents (time ~ n^alpha, least squares on log-log; sizes n >= {FIT_FROM:,} when three exist):")
    for name, (alpha, _, fitted) in sorted(exps.items()):
        print(f"  {name:38s} alpha = {alpha:.2f}   (fit on n = {', '.join(f'{n:,}' for n in fitted)})")
    # A partial run would overwrite the full run's plot with some of its lines.
    path = args.plot or (None if args.quick or args.goals or args.only else DEFAULT_PLOT)
    if path is not None and not args.no_plot and exps:
        plot(exps, path, single_points(rows))
        print(f"\nplot: {path}")
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "machine": info,
                    "wall": wall,
                    "rows": [
                        {
                            **{k: v for k, v in r.__dict__.items() if k != "targets"},
                            "target": r.target_text() or None,
                            "verdict": r.verdict(),
                        }
                        for r in rows
                    ],
                },
                indent=1,
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
