"""Directed formations: who maintains each link, and the persistence queries.

In a directed formation link ``(i, j)`` is *maintained* by ``i``: vehicle ``i`` keeps
its distance to ``j`` (Hendrickx, Anderson, Delvenne & Blondel 2007). The rigidity
state stays undirected; the maintainers are kept beside it (see
:mod:`closeranks.model.state`). The persistence checks and :meth:`orient` live in
:mod:`closeranks.persistence`, reached through :mod:`closeranks.model.registry`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import FormationError, InvalidLinkError
from ..io.checks import MEMORY_ERRORS, links_to_index
from . import registry
from .graph import FormationGraph
from .state import VehicleId

__all__ = ["DirectedGraph"]


class DirectedGraph(FormationGraph):
    """Maintainers of the links, degrees and persistence (see :class:`~closeranks.Formation`)."""

    @property
    def links(self) -> list[tuple[VehicleId, VehicleId]]:
        """The links as ``(i, j)`` id pairs; in a directed formation ``i`` maintains."""
        return self.links_at(self.maintained_slots().tolist())

    def to_arrays(self) -> tuple[list[VehicleId], np.ndarray, np.ndarray]:
        """``(ids, positions, links)``: positions ``(n, d)`` in the order of ``ids``, links
        ``(m, 2)`` indices into ``ids`` (directed: rows (maintainer, other)). The fast
        way out for large formations."""
        slots = self._fw.vertices().astype(np.int64)
        order = np.full(len(self._ids), -1, dtype=np.int64)
        order[slots] = np.arange(slots.size)
        return self._live_ids(slots), self._pos[slots], order[self.maintained_slots()]

    def add_link(self, i: VehicleId, j: VehicleId) -> None:
        """Add the link ``(i, j)`` (directed: ``i`` maintains it); refuses self-links and
        existing links."""
        a, b = self._new_link_slots(i, j)
        self._fw.add_edge(a, b)
        if self.directed:
            self.set_maintainers([(a, b)])

    def add_links(self, links: Any) -> None:
        """Add several links (pairs of ids; directed: maintainer first) at once: all or
        none.

        Raises
        ------
        UnknownVehicleError
            A link names a vehicle that is not in the formation.
        InvalidLinkError
            A self-link, a link given twice, or one that exists already.
        """
        if not self.directed:
            super().add_links(links)
            return
        idx = links_to_index(links, self._slot, errors=MEMORY_ERRORS)  # validated, in the order given
        super().add_links(self.links_at(idx.tolist()))
        self.set_maintainers(idx)

    def remove_link(self, i: VehicleId, j: VehicleId) -> None:
        """Remove the link ``(i, j)``."""
        super().remove_link(i, j)
        self.forget_maintainer(self._slot[i], self._slot[j])

    def henneberg_split(
        self,
        link: tuple[VehicleId, VehicleId],
        vid: VehicleId,
        position: Sequence[float],
        others: Sequence[VehicleId],
    ) -> None:
        """Henneberg link split: remove ``link = (a, b)``, add a vehicle linked to
        ``a``, ``b`` and ``dim - 1`` other vehicles. Keeps an isostatic formation
        isostatic. Directed: the maintainer of ``(a, b)`` maintains its link to the new
        vehicle, which maintains the others, so no out-degree grows and a minimally
        persistent formation stays minimally persistent.

        Raises
        ------
        InvalidStepError
            If ``link`` is not a link, ``others`` are not ``dim - 1`` distinct vehicles
            other than ``a`` and ``b``, or the id exists.

        Examples
        --------
        >>> import closeranks as cr
        >>> f = cr.Formation({0: (0, 0), 1: (1, 0), 2: (0.5, 1)}, [(1, 0), (2, 0), (2, 1)],
        ...                  directed=True)
        >>> f.henneberg_split((2, 0), 3, (0.2, 0.5), [1])
        >>> f.maintainer(2, 3), f.out_degree(3), f.is_minimally_persistent()
        (2, 2, True)
        """
        keeper = self.maintainer(*link) if self.directed and self.has_link(*link) else None
        super().henneberg_split(link, vid, position, others)
        if keeper is not None:
            self.set_maintainers([(self._slot[keeper], self._slot[vid])])

    # ------------------------------------------------------------------ directed queries
    def maintainer(self, i: VehicleId, j: VehicleId) -> VehicleId:
        """The vehicle that maintains link ``(i, j)`` (``i`` or ``j``).

        Raises
        ------
        FormationError
            If the formation is not directed; InvalidLinkError if there is no such link.
        """
        a, b = self._directed_link(i, j)
        h = self.maintainer_slot(a, b)
        return self.id_at(a if h is None else h)

    def set_maintainer(self, i: VehicleId, j: VehicleId) -> None:
        """Make ``i`` the maintainer of the existing link ``(i, j)`` (or ``(j, i)``).

        Examples
        --------
        >>> import closeranks as cr
        >>> f = cr.Formation({0: (0, 0), 1: (1, 0)}, [(0, 1)], directed=True)
        >>> f.set_maintainer(1, 0)
        >>> f.links, f.out_degree(1)
        ([(1, 0)], 1)
        """
        a, b = self._directed_link(i, j)
        self.set_maintainers([(a, b)])

    def out_degree(self, vid: VehicleId) -> int:
        """Number of links ``vid`` maintains (directed formations)."""
        return int(self._degrees(vid)[0])

    def in_degree(self, vid: VehicleId) -> int:
        """Number of links maintained by others towards ``vid`` (directed formations)."""
        return int(self._degrees(vid)[1])

    def is_persistent(self) -> bool:
        """Whether the directed formation is *persistent*: its shape is kept when every
        vehicle only tries to keep the links it maintains (rigid and constraint
        consistent; Hendrickx, Anderson, Delvenne & Blondel 2007; in 3D Yu, Hendrickx,
        Fidan, Anderson & Blondel 2007). :func:`closeranks.persistence.persistence`
        gives the reason and a witness.

        Examples
        --------
        >>> import closeranks as cr
        >>> cr.henneberg(30, dim=2, seed=1, directed=True).is_persistent()
        True
        """
        answer: bool = registry.operation("is_persistent")(self)
        return answer

    def is_constraint_consistent(self) -> bool:
        """Whether every position where no vehicle can satisfy more of its own links is a
        realization (generically; Hendrickx et al. 2007)."""
        answer: bool = registry.operation("is_constraint_consistent")(self)
        return answer

    def is_minimally_persistent(self) -> bool:
        """Persistent with no link to spare: minimally rigid and no vehicle maintains
        more than ``dim`` links (Hendrickx et al. 2007; Yu et al. 2007)."""
        answer: bool = registry.operation("is_minimally_persistent")(self)
        return answer

    def is_structurally_persistent(self) -> bool:
        """Persistent and free of the partial equilibrium problem (Yu et al. 2007): the
        same as persistent in 2D; in 3D also at most one vehicle maintains no link."""
        answer: bool = registry.operation("is_structurally_persistent")(self)
        return answer

    def orient(
        self,
        leader: VehicleId | None = None,
        first_follower: VehicleId | None = None,
        second_follower: VehicleId | None = None,
    ) -> None:
        """Choose a maintainer for every link so that the formation is persistent, and
        make it directed (:func:`closeranks.persistence.orient`): an isostatic formation
        becomes minimally persistent, ``leader`` maintaining nothing and
        ``first_follower`` one link (3D: ``second_follower`` two, and the result is
        structurally persistent).

        Raises
        ------
        NotRigidError
            A flexible formation has no persistent orientation.
        FormationError
            When neither method finds one (redundant formations); nothing changes.

        Examples
        --------
        >>> import closeranks as cr
        >>> f = cr.henneberg(20, dim=3, seed=4)
        >>> f.orient(leader=0)
        >>> f.out_degree(0), f.is_structurally_persistent()
        (0, True)
        """
        registry.operation("orient")(self, leader, first_follower, second_follower)

    def _directed_link(self, i: VehicleId, j: VehicleId) -> tuple[int, int]:
        if not self.directed:
            raise FormationError("the formation is not directed (Formation(..., directed=True) or f.orient())")
        a, b = self.slot(i), self.slot(j)
        if a == b or not self._fw.has_edge(a, b):
            raise InvalidLinkError(f"there is no link ({i!r}, {j!r})")
        return a, b

    def _degrees(self, vid: VehicleId) -> tuple[int, int]:
        if not self.directed:
            raise FormationError("the formation is not directed (Formation(..., directed=True) or f.orient())")
        s = self.slot(vid)
        nbrs = self._fw.neighbors(s).tolist()
        out = sum(1 for u in nbrs if self.maintainer_slot(s, u) == s)
        return out, len(nbrs) - out
