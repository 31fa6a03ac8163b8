"""Lattice formations: well-conditioned isostatic formations for control experiments."""

from __future__ import annotations

from itertools import combinations

import numpy as np

from ..errors import FormationError
from ..model import Formation
from ..validation import check_number

__all__ = ["lattice_formation"]


def lattice_formation(
    n: int, dim: int = 2, *, spacing: float = 1.0, jitter: float = 0.08, seed: int | None = 0
) -> Formation:
    """A well-conditioned isostatic formation for control experiments.

    Points of a triangular (2D) or face-centred cubic (3D) lattice, jittered, are added
    in order of distance from the centre by Henneberg vertex additions, each new vehicle
    linked to ``dim`` nearby vehicles that are linked to each other (near-regular
    triangles or tetrahedra). Random Henneberg formations with nearest-neighbour links
    are often nearly degenerate at their positions (rigidity margin 1e-5 relative is
    common), and distance-based control converges at a rate set by that margin; these
    hold a relative margin of 2.7e-2 / 5.8e-3 / 2.3e-4 at 30 / 100 / 300 vehicles in 2D
    (2.6e-3 / 7.0e-4 / 1.0e-4 in 3D). Like every isostatic formation they soften as they
    grow (3D, 10^4 vehicles: 7.6e-10; docs/guide.md "Holding the shape where it
    stands"). The centre vehicle has a high degree.

    Parameters
    ----------
    n : int
        Number of vehicles (at least ``dim + 1``).
    dim : {2, 3}
    spacing : float
        Lattice spacing (the typical link length).
    jitter : float
        Standard deviation of the random offset of each point, relative to ``spacing``.
    seed : int, optional

    Examples
    --------
    >>> from closeranks.constructions import lattice_formation
    >>> f = lattice_formation(19)
    >>> f.is_isostatic(), max(f.degree(v) for v in f.vehicles) >= 6
    (True, True)
    """
    if dim not in (2, 3):
        raise FormationError(f"dim must be 2 or 3, got {dim!r}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < dim + 1:
        raise FormationError(f"n must be an integer of at least {dim + 1}, got {n!r}")
    spacing = check_number(spacing, "spacing", 0.0, strict=True)
    jitter = check_number(jitter, "jitter")
    r = int(np.ceil((2 * n) ** (1 / dim))) + 2
    g = np.arange(-r, r + 1)
    if dim == 2:
        i, j = np.meshgrid(g, g, indexing="ij")
        pts = np.stack([i + 0.5 * j, j * np.sqrt(3) / 2], axis=-1).reshape(-1, 2)
    else:
        i3, j3, k3 = np.meshgrid(g, g, g, indexing="ij")
        cube = np.stack([i3, j3, k3], axis=-1).reshape(-1, 3)
        pts = cube[cube.sum(axis=1) % 2 == 0] / np.sqrt(2)  # FCC, nearest distance 1
    radius = np.linalg.norm(pts, axis=1)
    angle = np.arctan2(pts[:, 1], pts[:, 0])
    pts = pts[np.lexsort((angle, np.round(radius, 9)))][:n]
    pts = (pts + np.random.default_rng(seed).normal(0.0, jitter, pts.shape)) * spacing
    f = Formation(pts[:dim], [(a, b) for a in range(dim) for b in range(a + 1, dim)], dim=dim)
    f.history = [
        {
            "step": "start",
            "vehicles": list(range(dim)),
            "links": [[a, b] for a in range(dim) for b in range(a + 1, dim)],
        }
    ]
    for w in range(dim, n):
        near = np.argsort(np.linalg.norm(pts[:w] - pts[w], axis=1))[: 3 * dim].tolist()
        pick = next(
            (list(c) for c in combinations(near, dim) if all(f.has_link(a, b) for a, b in combinations(c, 2))),
            near[:dim],
        )
        f.henneberg_add(w, pts[w], pick)
    f.name = f"lattice-{dim}d-{n}"
    return f
