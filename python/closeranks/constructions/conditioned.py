"""The well-conditioned minimal Delaunay edge formation (``method="conditioned"``).

Vertex additions (Henneberg type I, so the formation is isostatic by construction:
Henneberg 1911; Tay & Whiteley 1985) along Delaunay edges, chosen for the conditioning
of the formation at its positions rather than for length. It starts on the best-shaped
of the Delaunay simplices nearest to the centre of the points. Each unplaced vehicle
with ``d`` placed Delaunay neighbours has an attachment: the ``d`` of them (3D: among
the 8 nearest) whose unit directions from it have the largest smallest singular value
(large angles: no near-collinear 2D or near-coplanar 3D attachment), the score halved
unless they are already linked to each other (then the new vehicle closes a triangle /
tetrahedron), as the Henneberg generator's conditioned choice scores. The vehicles
whose attachment scores at least :data:`GOOD_ATTACHMENT` are added nearest to the start
first, so the formation grows compact; only when none does is the best-scoring one
added. A score only rises as more neighbours get placed, and is kept up to date.

When no unplaced vehicle has ``d`` placed Delaunay neighbours (possible in 3D only),
the one nearest to ``d`` placed vehicles is linked to them instead
(:func:`nearest_attachment`), and counted.
"""

from __future__ import annotations

import heapq
import math
from functools import lru_cache
from itertools import combinations
from typing import Any

import numpy as np

from ..errors import FormationError
from .qhull import adjacency

__all__ = ["conditioned_edge_formation", "nearest_attachment", "attachment_scores", "triple_scores", "GOOD_ATTACHMENT"]

#: Score factor of an attachment whose vehicles are not all linked to each other (the
#: one of the Rust generator's conditioned choice).
_OPEN_FACTOR = 0.5
#: How many Delaunay simplices nearest to the centre compete to be the start.
_START_CANDIDATES = 32
#: 3D: an attachment is chosen among the nearest this many placed Delaunay neighbours
#: (C(8, 3) = 56 triples to score; as the Henneberg generator's conditioned choice).
_NEAREST = 8
#: 3D: up to this many triples are scored with plain floats, more as arrays.
_FEW_TRIPLES = 10
#: An attachment scoring at least this is good enough to be taken in order of distance
#: from the start (compact growth); below it a vehicle waits for more placed neighbours.
#: Measured on seeds 1-6 in 2D and 1-3 in 3D (0.3-0.45 do about as well; 0.5 and above,
#: or pure best-score order, let the formation grow in arms and fans that bend).
GOOD_ATTACHMENT = 0.35


@lru_cache(maxsize=256)
def _subsets(k: int, d: int) -> np.ndarray:
    """All d-subsets of range(k), lexicographic, as a (C(k, d), d) array."""
    return np.array(list(combinations(range(k), d)), dtype=np.int64).reshape(-1, d)


def _subset_row(k: int, i: int, j: int, m: int) -> int:
    """Row of the 3-subset (i, j, m), i < j < m, in :func:`_subsets` ``(k, 3)``."""
    before_i = math.comb(k, 3) - math.comb(k - i, 3)
    before_j = math.comb(k - i - 1, 2) - math.comb(k - j, 2)
    return before_i + before_j + (m - j - 1)


def attachment_scores(directions: np.ndarray) -> np.ndarray:
    """Smallest singular value of each stacked ``(d, d)`` matrix of unit directions.

    Examples
    --------
    >>> import numpy as np
    >>> right = np.array([[[1.0, 0.0], [0.0, 1.0]]])
    >>> flat = np.array([[[1.0, 0.0], [np.cos(0.1), np.sin(0.1)]]])
    >>> np.round(attachment_scores(np.concatenate([right, flat])), 3).tolist()
    [1.0, 0.071]
    """
    return np.linalg.svd(directions, compute_uv=False)[:, -1]


def triple_scores(cosines: np.ndarray, subsets: np.ndarray) -> np.ndarray:
    """:func:`attachment_scores` of triples of unit directions, from their cosines.

    The Gram matrix of three unit rows is I + C (C the off-diagonal cosines), whose
    smallest eigenvalue has a closed form (the trigonometric solution of the cubic);
    vectorised, it is several times faster than a batched SVD of 3 x 3 matrices.

    Examples
    --------
    >>> import numpy as np
    >>> u = np.random.default_rng(0).normal(size=(5, 3))
    >>> u /= np.linalg.norm(u, axis=1, keepdims=True)
    >>> from itertools import combinations
    >>> subsets = np.array(list(combinations(range(5), 3)))
    >>> bool(np.allclose(triple_scores(u @ u.T, subsets), attachment_scores(u[subsets])))
    True
    """
    a = cosines[subsets[:, 0], subsets[:, 1]]
    b = cosines[subsets[:, 0], subsets[:, 2]]
    c = cosines[subsets[:, 1], subsets[:, 2]]
    p = np.sqrt((a * a + b * b + c * c) / 3.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        half_det = np.where(p > 1e-12, a * b * c / np.maximum(p, 1e-12) ** 3, 0.0)
    phi = np.arccos(np.clip(half_det, -1.0, 1.0)) / 3.0
    smallest = 1.0 + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    return np.sqrt(np.maximum(smallest, 0.0))


def triple_score(a: float, b: float, c: float) -> float:
    """:func:`triple_scores` of one triple with cosines ``a, b, c`` (plain floats: for a
    handful of triples, faster than arrays).

    Examples
    --------
    >>> round(triple_score(0.0, 0.0, 0.0), 12), round(triple_score(0.5, 0.5, 0.5), 6)
    (1.0, 0.707107)
    """
    p = math.sqrt((a * a + b * b + c * c) / 3.0)
    half_det = a * b * c / p**3 if p > 1e-12 else 0.0
    phi = math.acos(min(1.0, max(-1.0, half_det))) / 3.0
    return math.sqrt(max(0.0, 1.0 + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)))


def nearest_attachment(pts: np.ndarray, placed: np.ndarray, d: int) -> tuple[int, list[int]]:
    """The unplaced vehicle whose d nearest placed vehicles are nearest in total, and those."""
    P = np.flatnonzero(placed)
    U = np.flatnonzero(~placed)
    best: tuple[float, int, list[int]] | None = None
    for w in U.tolist():
        dd = np.linalg.norm(pts[P] - pts[w], axis=1)
        idx = np.lexsort((P, dd))[:d]
        total = float(dd[idx].sum())
        if best is None or (total, w) < (best[0], best[1]):
            best = (total, w, P[idx].tolist())
    if best is None:
        raise FormationError("internal error: no vehicle left to place")
    return best[1], best[2]


def conditioned_edge_formation(
    pts: np.ndarray, simplices: np.ndarray, dt: np.ndarray
) -> tuple[np.ndarray, dict[str, Any]]:
    """Links of the well-conditioned minimal Delaunay edge formation and how it was built."""
    growth = _Growth(pts, dt)
    growth.start(_start_simplex(pts, np.asarray(simplices, dtype=np.int64)))
    while growth.remaining:
        growth.step()
    links = np.array(sorted(growth.links), dtype=np.int64).reshape(-1, 2)
    info = {
        "non_delaunay_additions": growth.fallback,
        "closed_attachments": growth.closed,
        # None when the start simplex is the whole formation (no addition scored).
        "min_attachment_score": growth.worst if growth.worst < float("inf") else None,
    }
    return links, info


def _start_simplex(pts: np.ndarray, simplices: np.ndarray) -> list[int]:
    """The best-shaped of the Delaunay simplices nearest to the centre of the points:
    the largest smallest attachment score of a vertex to the others."""
    centre = np.median(pts, axis=0)
    far = np.linalg.norm(pts[simplices].mean(axis=1) - centre, axis=1)
    near = simplices[np.lexsort((np.arange(len(far)), far))[:_START_CANDIDATES]]
    d = pts.shape[1]
    best: tuple[float, list[int]] | None = None
    for simplex in near.tolist():
        quality = min(
            float(attachment_scores(_unit(pts[[u for u in simplex if u != v]] - pts[v])[None])[0]) for v in simplex
        )
        if best is None or quality > best[0]:
            best = (quality, sorted(simplex))
    if best is None or len(best[1]) != d + 1:
        raise FormationError("internal error: no Delaunay simplex to start from")
    return best[1]


def _unit(vectors: np.ndarray) -> np.ndarray:
    return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


class _Growth:
    """The state of the construction: placed vehicles, links, the queue of candidates.

    The queue holds every unplaced vehicle with ``d`` placed Delaunay neighbours: first
    those whose best attachment scores at least :data:`GOOD_ATTACHMENT`, nearest to
    the start first (the formation grows compact, as the lattice and Henneberg
    generators do), then the others, best score first. A score only rises as
    neighbours get placed: one below the threshold is re-computed at once (its place in
    the queue may change), one above it when the vehicle is taken (its place cannot).
    """

    def __init__(self, pts: np.ndarray, dt: np.ndarray) -> None:
        n, d = pts.shape
        self.pts, self.d = pts, d
        self.coords: list[list[float]] = pts.tolist()
        self.dadj = adjacency(n, dt)
        self.linked: list[set[int]] = [set() for _ in range(n)]
        self.placed = [False] * n
        self.n_placed_nbrs = [0] * n
        self.version = [0] * n  # of the vehicle's live queue entry; 0: not queued
        self.dirty = [False] * n
        self.choice: dict[int, tuple[float, list[int], bool]] = {}
        self.heap: list[tuple[int, float, int, int]] = []
        self.origin = np.zeros(d)
        self.links: list[tuple[int, int]] = []
        self.remaining = n
        self.fallback = self.closed = 0
        self.worst = float("inf")

    def start(self, simplex: list[int]) -> None:
        self.origin = self.pts[simplex].mean(axis=0)
        for i, u in enumerate(simplex):
            self.place(u, simplex[:i])

    def place(self, w: int, attach: list[int]) -> None:
        self.placed[w] = True
        self.remaining -= 1
        for u in attach:
            self.links.append((min(u, w), max(u, w)))
            self.linked[u].add(w)
            self.linked[w].add(u)
        for x in self.dadj[w]:
            if self.placed[x]:
                continue
            self.n_placed_nbrs[x] += 1
            if self.version[x] and self.choice[x][0] >= GOOD_ATTACHMENT:
                self.dirty[x] = True
            elif self.n_placed_nbrs[x] >= self.d:
                self.offer(x)

    def offer(self, x: int) -> None:
        score, attach, closed = self.best_attachment(x)
        self.choice[x] = (score, attach, closed)
        self.dirty[x] = False
        self.version[x] += 1
        if score >= GOOD_ATTACHMENT:
            entry = (0, float(np.linalg.norm(self.pts[x] - self.origin)), x, self.version[x])
        else:
            entry = (1, -score, x, self.version[x])
        heapq.heappush(self.heap, entry)

    def best_attachment(self, x: int) -> tuple[float, list[int], bool]:
        """The best-scoring d placed Delaunay neighbours of x, their score, and whether
        they are all linked to each other."""
        cand = [u for u in self.dadj[x] if self.placed[u]]
        if self.d == 2:
            return self._best_pair(x, sorted(cand))
        if len(cand) > _NEAREST:
            near = np.linalg.norm(self.pts[cand] - self.pts[x], axis=1)
            cand = [cand[i] for i in np.lexsort((cand, near))[:_NEAREST].tolist()]
        cand.sort()
        subsets = _subsets(len(cand), 3)
        units = _unit(self.pts[cand] - self.pts[x])
        cosines = units @ units.T
        if len(subsets) <= _FEW_TRIPLES:
            cos = cosines.tolist()
            scores = [_OPEN_FACTOR * triple_score(cos[i][j], cos[i][m], cos[j][m]) for i, j, m in subsets.tolist()]
        else:
            scores = (_OPEN_FACTOR * triple_scores(cosines, subsets)).tolist()
        top = max(range(len(scores)), key=scores.__getitem__)
        best = (scores[top], [cand[i] for i in subsets[top].tolist()], False)
        # Closed attachments (triangles of links among the candidates) score in full.
        k, linked = len(cand), self.linked
        for i, j in combinations(range(k), 2):
            if cand[j] not in linked[cand[i]]:
                continue
            for m in range(j + 1, k):
                if cand[m] in linked[cand[i]] and cand[m] in linked[cand[j]]:
                    score = scores[_subset_row(k, i, j, m)] / _OPEN_FACTOR
                    if score > best[0]:
                        best = (score, [cand[i], cand[j], cand[m]], True)
        return best

    def _best_pair(self, x: int, cand: list[int]) -> tuple[float, list[int], bool]:
        """2D: for two unit directions at angle t the smallest singular value is
        sqrt(1 - |cos t|); plain floats, faster than arrays for a handful of pairs."""
        px, py = self.coords[x]
        units = []
        for u in cand:
            dx, dy = self.coords[u][0] - px, self.coords[u][1] - py
            length = math.hypot(dx, dy)
            units.append((dx / length, dy / length))
        best = (-1.0, cand[:2], False)
        for i, a in enumerate(cand):
            ax, ay = units[i]
            for j in range(i + 1, len(cand)):
                b = cand[j]
                score = math.sqrt(max(0.0, 1.0 - abs(ax * units[j][0] + ay * units[j][1])))
                closed = b in self.linked[a]
                if not closed:
                    score *= _OPEN_FACTOR
                if score > best[0]:
                    best = (score, [a, b], closed)
        return best

    def step(self) -> None:
        while self.heap:
            _, _, x, version = heapq.heappop(self.heap)
            if self.placed[x] or version != self.version[x]:
                continue
            if self.dirty[x]:  # still good enough for its place; choose again
                self.choice[x] = self.best_attachment(x)
            score, attach, closed = self.choice.pop(x)
            self.closed += int(closed)
            self.worst = min(self.worst, score)
            self.place(x, attach)
            return
        # No unplaced vehicle has d placed Delaunay neighbours (possible in 3D only).
        w, attach = nearest_attachment(self.pts, np.array(self.placed), self.d)
        self.choice.pop(w, None)
        self.fallback += 1
        self.place(w, attach)
