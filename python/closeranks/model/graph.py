"""The graph of a formation: vehicles, links and their edits (Henneberg steps included).

:class:`FormationGraph` is the middle floor of :class:`~closeranks.Formation`: on the
state of :class:`~closeranks.model.state.FormationState` it gives the read-only views
(positions, links, degrees) and the edits that keep ids, slots and the rigidity state in
step. The rigidity queries, closing ranks and conversions are on Formation itself.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Iterator, Sequence

import numpy as np

from ..errors import FormationError, InvalidLinkError, InvalidStepError
from ..io.checks import MEMORY_ERRORS, check_id, is_id, links_to_index
from . import registry
from .kinds import PLAIN
from .state import FormationState, PositionsView, VehicleId

__all__ = ["FormationGraph"]


class FormationGraph(FormationState):
    """Vehicles and links of a formation and their edits (see :class:`~closeranks.Formation`)."""

    @property
    def positions(self) -> PositionsView:
        """``{id: position}`` view; ``f.positions[i] = (x, y)`` moves vehicle ``i``."""
        return PositionsView(self)

    @property
    def links(self) -> list[tuple[VehicleId, VehicleId]]:
        """The links as ``(i, j)`` id pairs."""
        return self.links_at(self._fw.edges().tolist())

    @property
    def n_vehicles(self) -> int:
        return self._fw.n_vertices

    @property
    def n_links(self) -> int:
        return self._fw.n_edges

    def __len__(self) -> int:
        return self._fw.n_vertices

    def __contains__(self, vid: object) -> bool:
        return is_id(vid) and vid in self._slot

    def __iter__(self) -> Iterator[VehicleId]:
        return iter(self.vehicles)

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        kind = f" kind={self._kind}" if self._kind != PLAIN else ""
        kind += " directed" if self.directed else ""
        return f"<Formation{label} dim={self.dim}{kind} vehicles={self.n_vehicles} links={self.n_links}>"

    def _repr_png_(self) -> bytes | None:
        """A small picture for Jupyter (Agg, no pyplot state); None for an empty
        formation or more than 5,000 vehicles, so the text repr is shown instead."""
        if not 0 < self.n_vehicles <= 5000:
            return None
        png: bytes = registry.operation("render_png")(self)
        return png

    def has_link(self, i: VehicleId, j: VehicleId) -> bool:
        """Whether ``i`` and ``j`` are linked."""
        if i not in self or j not in self:
            return False
        return self._fw.has_edge(self._slot[i], self._slot[j])

    def neighbours(self, vid: VehicleId) -> list[VehicleId]:
        """Vehicles linked to ``vid``."""
        return self.ids_at(self._fw.neighbors(self.slot(vid)).tolist())

    def neighbors(self, vid: VehicleId) -> list[VehicleId]:
        """Deprecated spelling of :meth:`neighbours`."""
        warnings.warn("Formation.neighbors is deprecated; use neighbours", DeprecationWarning, stacklevel=2)
        return self.neighbours(vid)

    def degree(self, vid: VehicleId) -> int:
        """Number of links of ``vid``."""
        return self._fw.degree(self.slot(vid))

    def link_length(self, i: VehicleId, j: VehicleId) -> float:
        """Distance between vehicles ``i`` and ``j`` at their positions."""
        return float(np.linalg.norm(self._pos[self.slot(i)] - self._pos[self.slot(j)]))

    def to_arrays(self) -> tuple[list[VehicleId], np.ndarray, np.ndarray]:
        """``(ids, positions, links)``: positions ``(n, d)`` in the order of ``ids``, links
        ``(m, 2)`` indices into ``ids``. The fast way out for large formations."""
        slots = self._fw.vertices().astype(np.int64)
        order = np.full(len(self._ids), -1, dtype=np.int64)
        order[slots] = np.arange(slots.size)
        edges = self._fw.edges().astype(np.int64)
        return self._live_ids(slots), self._pos[slots], order[edges]

    # ------------------------------------------------------------------ mutation
    def add_vehicle(self, vid: VehicleId, position: Sequence[float]) -> None:
        """Add a vehicle with no links."""
        vid = check_id(vid, "vehicle id", MEMORY_ERRORS)
        if vid in self._slot:
            raise FormationError(f"vehicle {vid!r} exists already")
        pos = self._check_position(position, f"position of vehicle {vid!r}")
        slot = self._fw.add_vertices(1)
        self._grow(slot + 1)
        self._pos[slot] = pos
        self._ids.append(vid)
        self._slot[vid] = slot

    def add_link(self, i: VehicleId, j: VehicleId) -> None:
        """Add the link ``(i, j)``; refuses self-links and existing links."""
        a, b = self._new_link_slots(i, j)
        self._fw.add_edge(a, b)

    def add_links(self, links: Iterable[tuple[VehicleId, VehicleId]] | np.ndarray) -> None:
        """Add several links (pairs of ids) at once: all or none.

        Raises
        ------
        UnknownVehicleError
            A link names a vehicle that is not in the formation.
        InvalidLinkError
            A self-link, a link given twice, or one that exists already.
        """
        idx = links_to_index(links, self._slot, errors=MEMORY_ERRORS)
        for a, b in idx.tolist():
            if self._fw.has_edge(a, b):
                raise InvalidLinkError(f"link ({self._ids[a]!r}, {self._ids[b]!r}) exists already")
        if idx.shape[0]:
            positions = self._pos[: self._fw.n_slots] if self.dim == 2 else None
            self._fw.add_edges(np.ascontiguousarray(idx, dtype=np.uint32), positions)

    def remove_link(self, i: VehicleId, j: VehicleId) -> None:
        """Remove the link ``(i, j)``."""
        a, b = self.slot(i), self.slot(j)
        if not self._fw.has_edge(a, b):
            raise InvalidLinkError(f"there is no link ({i!r}, {j!r})")
        self._fw.remove_edge(a, b)

    def remove_vehicle(self, vid: VehicleId) -> list[VehicleId]:
        """Remove a vehicle and its links *without* closing ranks; returns its former
        neighbours. Use :meth:`lose` to keep the formation rigid."""
        nbrs = self._fw.remove_vertex(self.slot(vid))
        self.forget_vehicle(vid)
        return self.ids_at(nbrs)

    # ------------------------------------------------------------------ Henneberg steps
    def henneberg_add(self, vid: VehicleId, position: Sequence[float], neighbours: Sequence[VehicleId]) -> None:
        """Henneberg vertex addition: a new vehicle linked to ``dim`` existing ones.

        Keeps an isostatic formation isostatic.

        Raises
        ------
        InvalidStepError
            If the neighbours are not ``dim`` distinct existing vehicles, or the id exists.

        Examples
        --------
        >>> import closeranks as cr
        >>> f = cr.Formation({0: (0, 0), 1: (1, 0)}, [(0, 1)])
        >>> f.henneberg_add(2, (0.5, 1.0), [0, 1])
        >>> f.is_isostatic()
        True
        """
        nbrs = self._step_neighbours(vid, neighbours, self.dim, "vertex addition")
        self._step_vehicle(vid, position)
        for u in nbrs:
            self.add_link(vid, u)
        self.record({"step": "add", "vehicle": vid, "links": nbrs})

    def henneberg_split(
        self,
        link: tuple[VehicleId, VehicleId],
        vid: VehicleId,
        position: Sequence[float],
        others: Sequence[VehicleId],
    ) -> None:
        """Henneberg link split: remove ``link = (a, b)``, add a vehicle linked to
        ``a``, ``b`` and ``dim - 1`` other vehicles.

        Keeps an isostatic formation isostatic.

        Raises
        ------
        InvalidStepError
            If ``link`` is not a link, ``others`` are not ``dim - 1`` distinct vehicles
            other than ``a`` and ``b``, or the id exists.

        Examples
        --------
        >>> import closeranks as cr
        >>> f = cr.Formation({0: (0, 0), 1: (1, 0), 2: (0.5, 1)}, [(0, 1), (1, 2), (0, 2)])
        >>> f.henneberg_split((0, 1), 3, (0.5, -0.7), [2])
        >>> f.degree(3), f.has_link(0, 1), f.is_isostatic()
        (3, False, True)
        """
        if not (isinstance(link, (tuple, list)) and len(link) == 2):
            raise InvalidStepError(f"link split: the link must be a pair (a, b), got {link!r}")
        a, b = link
        if not self.has_link(a, b):
            raise InvalidStepError(f"link split: ({a!r}, {b!r}) is not a link of the formation")
        if isinstance(others, (str, bytes)) or not isinstance(others, Iterable):
            raise InvalidStepError(f"link split: the other vehicles to link to must be a list of ids, got {others!r}")
        nbrs = self._step_neighbours(vid, [a, b, *others], self.dim + 1, "link split")
        self._step_vehicle(vid, position)
        self.remove_link(a, b)
        for u in nbrs:
            self.add_link(vid, u)
        self.record({"step": "split", "vehicle": vid, "link": [a, b], "links": nbrs})

    def _step_neighbours(self, vid: VehicleId, nbrs: Sequence[VehicleId], count: int, what: str) -> list[VehicleId]:
        if isinstance(vid, bool) or not isinstance(vid, (int, str)):
            raise InvalidStepError(f"{what}: vehicle id {vid!r} must be an int or a str")
        if vid in self._slot:
            raise InvalidStepError(f"{what}: vehicle {vid!r} exists already")
        if isinstance(nbrs, (str, bytes)) or not isinstance(nbrs, Iterable):
            raise InvalidStepError(f"{what}: the vehicles to link to must be a list of ids, got {nbrs!r}")
        nbrs = [u.item() if isinstance(u, np.generic) else u for u in nbrs]
        bad = [u for u in nbrs if isinstance(u, bool) or not isinstance(u, (int, str))]
        if bad:
            raise InvalidStepError(f"{what}: {bad[0]!r} is not a vehicle id (ids are integers or strings)")
        if len(nbrs) != count or len(set(nbrs)) != count:
            raise InvalidStepError(f"{what} in {self.dim}D needs {count} distinct vehicles to link to, got {nbrs!r}")
        missing = [u for u in nbrs if u not in self._slot]
        if missing:
            raise InvalidStepError(f"{what}: vehicle {missing[0]!r} is not in the formation")
        return nbrs

    def _step_vehicle(self, vid: VehicleId, position: Sequence[float]) -> None:
        try:
            self.add_vehicle(vid, position)
        except FormationError as exc:
            raise InvalidStepError(str(exc)) from None
