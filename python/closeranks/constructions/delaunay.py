"""Delaunay formations (Eren, Belhumeur & Morse 2002, §4–5).

Three kinds (:mod:`closeranks.model.kinds`), all built on the Delaunay edges of
:mod:`closeranks.constructions.qhull`:

``"delaunay-triangulation"``
    Every Delaunay edge is a link. Rigid, not minimal.
``"minimal-delaunay-triangulation"`` (2D)
    Henneberg vertex additions, each new vehicle linked to both ends of an existing link
    so that the new triangle has the smallest circumcircle (Delaunay triangles first),
    then edge flips that raise the minimum angle and keep the formation isostatic
    (:mod:`closeranks.constructions.triangulation`).
``"minimal-delaunay-edge"``
    An isostatic formation all of whose links are Delaunay edges, of minimum total
    length: matroid greedy over the Delaunay edges by length in the generic rigidity
    matroid (one exact elimination over a prime field, pivoting in length order), which
    is exactly the minimum. ``method="incremental"`` is the paper's construction, for
    comparison; ``method="conditioned"`` chooses the links for the conditioning of the
    formation at its positions instead of their length
    (:mod:`closeranks.constructions.conditioned`).

The formation's :attr:`~closeranks.Formation.kind` says which, and survives a
save/load and ``closeranks lose``; :meth:`Formation.lose` then keeps the property (see
:mod:`closeranks.closing.delaunay`).
"""

from __future__ import annotations

import heapq
import warnings
from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np

from .. import _core
from ..errors import DegenerateError, FormationError
from ..model import GENERIC_SEED, Formation
from ..model.coords import check_dim
from ..model.kinds import (
    DELAUNAY_KINDS,
    DELAUNAY_TRIANGULATION,
    MINIMAL_DELAUNAY_EDGE,
    MINIMAL_DELAUNAY_TRIANGULATION,
    OLD_NAMES,
)
from ..validation import check_int, check_seed
from .conditioned import conditioned_edge_formation, nearest_attachment
from .qhull import adjacency, as_points, pair_keys, simplex_edges, triangulate
from .triangulation import minimal_triangulation

__all__ = [
    "delaunay_formation",
    "delaunay_kind",
    "random_delaunay_formation",
    "DELAUNAY_METHODS",
    "MAX_RANDOM_VEHICLES",
]

#: Most vehicles of :func:`random_delaunay_formation` (ten million: beyond, the points
#: and the triangulation alone need tens of gigabytes). Refused up front.
MAX_RANDOM_VEHICLES = 10_000_000

#: The ``method`` of a minimal Delaunay edge formation: how its links are chosen.
DELAUNAY_METHODS = ("greedy", "incremental", "conditioned")


def delaunay_formation(
    points: Any,
    kind: str = DELAUNAY_TRIANGULATION,
    *,
    ids: Sequence[Hashable] | None = None,
    method: str = "greedy",
) -> Formation:
    """A Delaunay formation on the given vehicle positions.

    Parameters
    ----------
    points : array_like or dict
        ``(n, d)`` positions (d = 2 or 3), or ``{id: coordinates}``.
    kind : {"delaunay-triangulation", "minimal-delaunay-triangulation", "minimal-delaunay-edge"}
        ``"delaunay-triangulation"``: all Delaunay edges (rigid, not minimal).
        ``"minimal-delaunay-triangulation"`` (2D): Henneberg vertex additions on the
        smallest circumcircles (Delaunay triangles first), then min-angle-raising flips;
        isostatic. ``"minimal-delaunay-edge"``: isostatic, every link a Delaunay edge.
        (The names of earlier versions, ``"triangulation"``, ``"minimal-triangulation"``
        and ``"minimal-edge"``, still work, with a DeprecationWarning.)
    ids : sequence, optional
        Vehicle ids (default ``0..n-1``), for an array of points.
    method : {"greedy", "incremental", "conditioned"}
        For ``"minimal-delaunay-edge"``: ``"greedy"`` (default) gives the minimum total length
        exactly (matroid greedy over the Delaunay edges by length); ``"incremental"`` is
        the paper's construction: each new vehicle linked by its ``d`` shortest Delaunay
        links to vehicles already placed (a vertex addition, so none is implicit), then
        flips that exchange a link for a shorter nearby Delaunay edge while the
        formation stays isostatic. ``"conditioned"``: vertex additions along Delaunay
        edges chosen to keep the formation well conditioned at its positions: from a
        well-shaped simplex near the centre, each new vehicle linked to the ``d`` placed
        Delaunay neighbours whose directions from it are farthest from collinear (2D)
        or coplanar (3D), preferring ones linked to each other; vehicles with a good
        enough attachment are added nearest to the start first (compact growth), the
        others wait for more placed neighbours
        (:mod:`closeranks.constructions.conditioned`). Not of
        minimum length (about 30% longer), but far stiffer where it stands: relative
        margin at 1,000 random points 1.3e-5..5.7e-5 in 2D (the minimum-length one
        1.5e-7) and 3.5e-4..6.0e-4 in 3D (flexible at its positions).
        ``meta["construction"]["non_delaunay_links"]`` counts the links that are not
        Delaunay edges (3D only, when no unplaced vehicle had ``d`` placed Delaunay
        neighbours).

    Returns
    -------
    Formation
        Of :attr:`~closeranks.Formation.kind` ``kind`` (so that :meth:`~closeranks.Formation.lose`
        keeps the property), with ``meta["construction"]`` describing how it was built.

    Raises
    ------
    DegenerateError
        Collinear (2D) / coplanar (3D) or coincident points, fewer than d + 1, NaN/inf.
    FormationError
        Unknown kind or method, ``"minimal-delaunay-triangulation"`` in 3D.

    Examples
    --------
    >>> import numpy as np, closeranks as cr
    >>> pts = np.random.default_rng(0).random((30, 2))
    >>> f = cr.delaunay_formation(pts, kind="minimal-delaunay-edge")
    >>> f.is_isostatic(), f.kind
    (True, 'minimal-delaunay-edge')
    >>> c = cr.delaunay_formation(pts, kind="minimal-delaunay-edge", method="conditioned")
    >>> c.is_isostatic(), c.meta["construction"]["non_delaunay_links"]
    (True, 0)
    >>> t = cr.delaunay_formation(pts)
    >>> t.is_rigid(), t.is_isostatic()
    (True, False)
    """
    kind = delaunay_kind(kind)
    if method not in DELAUNAY_METHODS:
        raise FormationError(f"unknown method {method!r}; use one of {', '.join(DELAUNAY_METHODS)}")
    if method != "greedy" and kind != MINIMAL_DELAUNAY_EDGE:
        raise FormationError(f"method={method!r} applies to kind='minimal-delaunay-edge' only")
    pts, ids = _points_and_ids(points, ids)
    n, d = pts.shape
    if kind == MINIMAL_DELAUNAY_TRIANGULATION and d != 2:
        raise FormationError(
            "kind='minimal-delaunay-triangulation' is defined in 2D only (use 'minimal-delaunay-edge' in 3D)"
        )
    tri = triangulate(pts, ids)
    dt = simplex_edges(tri.simplices)
    links, construction = _links(kind, method, pts, tri.simplices, dt)
    f = Formation(pts, links, dim=d, ids=ids, kind=kind)
    if kind != DELAUNAY_TRIANGULATION:
        target = d * n - d * (d + 1) // 2
        if f.n_links != target or not f.is_isostatic():
            # The Delaunay graph of points in general position is rigid (shellable), so
            # this means the input was too degenerate for the triangulation to be meaningful.
            raise DegenerateError(
                f"the Delaunay graph of these {n} points is not rigid ({f.n_links} independent links "
                f"of {target}); the points are too degenerate"
            )
    key = pair_keys(links, n)
    construction["non_delaunay_links"] = int((~np.isin(key, pair_keys(dt, n))).sum())
    f.meta["construction"] = construction
    return f


def delaunay_kind(kind: str) -> str:
    """A Delaunay kind by its name (old names with a DeprecationWarning)."""
    if isinstance(kind, str) and kind in OLD_NAMES:
        warnings.warn(f"kind={kind!r} is deprecated; use kind={OLD_NAMES[kind]!r}", DeprecationWarning, stacklevel=3)
        return OLD_NAMES[kind]
    if kind not in DELAUNAY_KINDS:
        raise FormationError(f"unknown Delaunay kind {kind!r}; use one of {', '.join(DELAUNAY_KINDS)}")
    return kind


def _points_and_ids(points: Any, ids: Sequence[Hashable] | None) -> tuple[np.ndarray, list[Hashable] | None]:
    pts, map_ids = as_points(points)
    if map_ids is not None:
        if ids is not None:
            raise FormationError("give ids either as the keys of points or as ids=, not both")
        ids = map_ids
    if ids is None:
        return pts, None
    ids = list(ids)
    if len(ids) != pts.shape[0]:
        raise FormationError(f"{len(ids)} ids for {pts.shape[0]} points")
    return pts, ids


def _links(
    kind: str, method: str, pts: np.ndarray, simplices: np.ndarray, dt: np.ndarray
) -> tuple[np.ndarray, dict[str, Any]]:
    """The links of a Delaunay formation of ``kind`` and how they were found."""
    construction: dict[str, Any] = {
        "method": method if kind == MINIMAL_DELAUNAY_EDGE else kind,
        "delaunay_edges": int(dt.shape[0]),
    }
    if kind == DELAUNAY_TRIANGULATION:
        return dt, construction
    if kind == MINIMAL_DELAUNAY_EDGE and method == "greedy":
        return _greedy_min_basis(pts, dt), construction
    if kind == MINIMAL_DELAUNAY_EDGE and method == "conditioned":
        links, info = conditioned_edge_formation(pts, simplices, dt)
    elif kind == MINIMAL_DELAUNAY_EDGE:
        links, info = _incremental_edge_formation(pts, dt)
    else:
        links, info = minimal_triangulation(pts, simplices, dt)
    construction.update(info)
    return links, construction


def _by_length(pts: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Edges sorted by length, ties by indices (deterministic)."""
    lengths = np.linalg.norm(pts[edges[:, 0]] - pts[edges[:, 1]], axis=1)
    return edges[np.lexsort((edges[:, 1], edges[:, 0], lengths))]


def _greedy_min_basis(pts: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """Minimum-length basis of the rigidity matroid on the Delaunay edges (matroid greedy).

    One exact elimination over F_p in the core at generic coordinates, with the pivot of
    every column taken from the shortest edge non-zero there, so its pivot rows are the
    greedy basis (each edge kept iff not implied by the shorter ones). In 2D it is also
    about ten times faster than the greedy with the incremental pebble game at 100 000
    points. An independent edge is misjudged with probability at most d n / p.
    """
    n, d = pts.shape
    edges = _by_length(pts, dt)
    fw = _core.Framework(d, GENERIC_SEED)
    fw.add_vertices(n)
    return edges[fw.greedy_basis(np.ascontiguousarray(edges, dtype=np.uint32))]


def _incremental_edge_formation(pts: np.ndarray, dt: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
    """The paper's construction: vertex additions along Delaunay edges, then flips."""
    n, d = pts.shape
    dadj = adjacency(n, dt)

    def dist(a: int, b: int) -> float:
        return float(np.linalg.norm(pts[a] - pts[b]))

    placed = np.zeros(n, dtype=bool)
    links: list[tuple[int, int]] = []
    shortest = _by_length(pts, dt)[0]
    a0, b0 = int(shortest[0]), int(shortest[1])
    start = [a0, b0]
    if d == 3:
        common = sorted(dadj[a0] & dadj[b0], key=lambda c: (dist(a0, c) + dist(b0, c), c))
        start.append(common[0])
    for i, u in enumerate(start):
        placed[u] = True
        links.extend((min(u, w), max(u, w)) for w in start[:i])

    def key(w: int) -> tuple[float, list[int]] | None:
        near = sorted((dist(w, u), u) for u in dadj[w] if placed[u])
        if len(near) < d:
            return None
        return sum(x for x, _ in near[:d]), [u for _, u in near[:d]]

    heap: list[tuple[float, int]] = []

    def offer(w: int) -> None:
        k = key(w)
        if k is not None:
            heapq.heappush(heap, (k[0], w))

    for u in start:
        for w in dadj[u]:
            if not placed[w]:
                offer(w)
    fallback = 0
    remaining = n - len(start)
    while remaining:
        w = -1
        while heap:
            cost, cand = heapq.heappop(heap)
            if placed[cand]:
                continue
            k = key(cand)
            if k is not None and k[0] == cost:  # not a stale entry
                w, nbrs = cand, k[1]
                break
        if w < 0:
            # No unplaced vehicle has d placed Delaunay neighbours (possible in 3D only):
            # link the cheapest one by its d nearest placed vehicles instead.
            w, nbrs = nearest_attachment(pts, placed, d)
            fallback += 1
        placed[w] = True
        remaining -= 1
        links.extend((min(w, u), max(w, u)) for u in nbrs)
        for x in dadj[w]:
            if not placed[x]:
                offer(x)
    links_arr = np.array(links, dtype=np.int64)
    before = float(np.linalg.norm(pts[links_arr[:, 0]] - pts[links_arr[:, 1]], axis=1).sum())
    links_arr, flips = _exchange_flips(pts, links_arr, dt, dadj)
    after = float(np.linalg.norm(pts[links_arr[:, 0]] - pts[links_arr[:, 1]], axis=1).sum())
    info = {"flips": flips, "length_before_flips": before, "length": after, "non_delaunay_additions": fallback}
    return links_arr, info


def _exchange_flips(pts: np.ndarray, links: np.ndarray, dt: np.ndarray, dadj: list[set[int]]) -> tuple[np.ndarray, int]:
    """Flips of the incremental construction: a non-link Delaunay edge e = (c, d)
    replaces a longer link among c, d and their common Delaunay neighbours when the
    formation stays isostatic; repeated until no flip shortens the formation."""
    n, dim = pts.shape
    fw = _core.Framework(dim, GENERIC_SEED)
    fw.add_vertices(n)
    fw.add_edges(np.ascontiguousarray(links, dtype=np.uint32))
    lk = {(int(a), int(b)) for a, b in links.tolist()}

    def length(e: tuple[int, int]) -> float:
        return float(np.linalg.norm(pts[e[0]] - pts[e[1]]))

    order = [tuple(e) for e in _by_length(pts, dt).tolist()]
    flips = 0
    changed = True
    while changed:
        changed = False
        for e in order:
            if e in lk:
                continue
            c, dd = e
            le = length(e)
            near = {c, dd} | (dadj[c] & dadj[dd])
            by_length = sorted(
                (
                    (length(g), g)
                    for g in ((min(x, y), max(x, y)) for x in near for y in near if x < y)
                    if g in lk and g != e
                ),
                reverse=True,
            )
            longer = [g for lg, g in by_length if lg > le]
            if not longer:
                continue
            g = _exchangeable(fw, dim, e, longer)
            if g is None:
                continue
            fw.remove_edge(*g)
            fw.add_edge(c, dd)
            lk.discard(g)
            lk.add(e)
            flips += 1
            changed = True
    out = np.array(sorted(lk), dtype=np.int64).reshape(-1, 2)
    return out, flips


def _exchangeable(
    fw: _core.Framework, dim: int, e: tuple[int, int], longer: list[tuple[int, int]]
) -> tuple[int, int] | None:
    """The first link of ``longer`` that ``e`` can replace keeping the rank, if any."""
    c, d = e
    if dim == 2:
        for g in longer:
            fw.remove_edge(*g)
            ok = fw.is_independent(c, d)
            fw.add_edge(*g)
            if ok:
                return g
        return None
    # 3D: the links e can replace are those of the unique circuit of G + e (one
    # elimination), instead of one rank per candidate link.
    fw.add_edge(c, d)
    circuit = {(int(a), int(b)) if a < b else (int(b), int(a)) for a, b in fw.redundant_edges().tolist()}
    fw.remove_edge(c, d)
    for g in longer:
        if g in circuit:
            return g
    return None


def random_delaunay_formation(
    n: int, dim: int = 2, kind: str = DELAUNAY_TRIANGULATION, *, seed: int | None = None, method: str = "greedy"
) -> Formation:
    """A Delaunay formation on ``n`` random points uniform in the unit square (cube);
    ``n`` at most :data:`MAX_RANDOM_VEHICLES`.

    Examples
    --------
    >>> from closeranks.constructions import random_delaunay_formation
    >>> f = random_delaunay_formation(40, 2, "minimal-delaunay-edge", seed=3)
    >>> f.is_isostatic(), f.meta["generator"]["seed"]
    (True, 3)
    """
    dim = check_dim(dim)
    n = check_int(n, "n", minimum=1, maximum=MAX_RANDOM_VEHICLES)
    seed = int(np.random.default_rng().integers(2**63)) if seed is None else check_seed(seed)
    kind = delaunay_kind(kind)
    pts = np.random.default_rng(seed).random((int(n), dim))
    f = delaunay_formation(pts, kind, method=method)
    f.meta["generator"] = {
        "method": kind,
        "seed": int(seed),
        "points": "uniform in the unit " + ("square" if dim == 2 else "cube"),
    }
    return f
