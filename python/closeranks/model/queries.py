"""The rigidity questions of a formation: generic rank and rigidity from the core's
incremental state, and the questions whose work lives in the layers above (components
in 3D, global rigidity, redundancy, the margin at the positions, the check report),
reached through :mod:`closeranks.model.registry`. :class:`~closeranks.Formation`
inherits them."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidLinkError
from . import registry
from .directed import DirectedGraph
from .state import VehicleId

if TYPE_CHECKING:
    from ..rigidity.margin import MarginResult

__all__ = ["RigidityQueries"]


class RigidityQueries(DirectedGraph):
    """The rigidity questions of :class:`~closeranks.Formation` (see there)."""

    def rank(self) -> int:
        """Generic rank of the rigidity matrix (2D: pebble game; 3D: exact, randomised)."""
        return self._fw.rank()

    def dof(self) -> int:
        """Degrees of freedom beyond the rigid motions (0 when rigid), generically."""
        return self._fw.dof()

    def is_rigid(self, at_positions: bool = False, *, tol: float | None = None) -> bool:
        """Whether the formation is rigid.

        Parameters
        ----------
        at_positions : bool
            False (default): generic rigidity of the graph, exact (2D: pebble game; 3D:
            rank over a prime field, wrong with probability at most
            :attr:`generic_error_bound` when it says flexible). True: infinitesimal
            rigidity at the actual positions, in floating point (see
            :meth:`rigidity_margin`).
        tol : float, optional
            Singular value threshold for ``at_positions=True``.

        Examples
        --------
        >>> import closeranks as cr
        >>> cr.henneberg(20, dim=2, seed=1).is_rigid()
        True
        """
        if at_positions:
            return self.rigidity_margin(tol=tol).rigid
        return self._fw.dof() == 0

    def is_isostatic(self, at_positions: bool = False, *, tol: float | None = None) -> bool:
        """Rigid with no redundant link (minimally rigid)."""
        if at_positions:
            m = self.rigidity_margin(tol=tol)
            return m.rigid and m.rank == self.n_links
        return self._fw.dof() == 0 and self._fw.rank() == self.n_links

    @property
    def generic_error_bound(self) -> float:
        """Probability bound that a generic 'flexible' verdict is wrong (0 in 2D, exact)."""
        return self._fw.error_bound()

    def redundant_links(self) -> list[tuple[VehicleId, VehicleId]]:
        """Links that lie in a rigidity circuit: removing any one keeps the rank."""
        return self.links_at(self._fw.redundant_edges().tolist())

    def rigid_components(self) -> list[list[VehicleId]]:
        """Vehicle sets of the maximal rigid sub-formations (2D, pebble game).

        Every vehicle lies in at least one: a vehicle without links is a rigid
        component on its own (as in PyRigi), listed after the others.

        Raises
        ------
        FormationError
            In 3D, where rigid components are not computed.

        Examples
        --------
        >>> import closeranks as cr
        >>> cr.Formation({3: (3, 3)}, []).rigid_components()
        [[3]]
        """
        if self.dim != 2:
            comps_nd: list[list[VehicleId]] = registry.operation("rigid_components")(self)
            return comps_nd
        comps = [self.ids_at(comp.tolist()) for comp in self._fw.rigid_components()]
        live = self._fw.vertices().astype(np.int64)
        alone = live[self._fw.degrees()[live] == 0]
        return comps + [[v] for v in self.ids_at(alone.tolist())]

    def is_globally_rigid(self, method: str = "auto") -> bool:
        """Whether the formation's shape is unique up to rigid motions (generic global
        rigidity): in 2D 3-connected and redundantly rigid (Jackson & Jordán 2005,
        exact), in 3D and up the randomised stress test (Gortler, Healy & Thurston 2010;
        a "no" is wrong with probability at most the bound of
        :func:`closeranks.rigidity.global_rigidity`, which also gives a witness).
        ``method``: "auto", "combinatorial" (2D) or "stress"."""
        answer: bool = registry.operation("is_globally_rigid")(self, method)
        return answer

    def is_redundantly_rigid(self, k: int = 1, kind: str = "link", method: str = "auto") -> bool:
        """Whether the formation stays rigid, without repair, after losing any at most
        ``k`` links (``kind="link"``) or vehicles (``kind="vehicle"``);
        :func:`closeranks.rigidity.redundancy` gives the set that breaks it."""
        answer: bool = registry.operation("is_redundantly_rigid")(self, k, kind, method)
        return answer

    def is_implicit(self, i: VehicleId, j: VehicleId) -> bool:
        """Whether ``(i, j)`` is an implicit link: not a link, but adding it would be
        redundant (its distance is already fixed, generically)."""
        a, b = self.slot(i), self.slot(j)
        if a == b:
            raise InvalidLinkError(f"({i!r}, {j!r}) is not a pair of distinct vehicles")
        if self._fw.has_edge(a, b):
            return False
        return not self._fw.is_independent(a, b)

    def rigidity_margin(self, *, tol: float | None = None) -> MarginResult:
        """Infinitesimal rigidity at the actual positions, with a margin
        (:func:`closeranks.rigidity.rigidity_margin` of :meth:`to_arrays`).

        Returns
        -------
        MarginResult
            ``margin`` (smallest non-trivial singular value of the rigidity matrix R(p);
            0 when not infinitesimally rigid), ``rigid``, ``rank``, ``tolerance``.

        Examples
        --------
        >>> import closeranks as cr
        >>> tri = cr.Formation({0: (0, 0), 1: (1, 0), 2: (0.5, 1)}, [(0, 1), (1, 2), (0, 2)])
        >>> tri.rigidity_margin().rigid
        True
        """
        result: MarginResult = registry.operation("rigidity_margin")(self, tol=tol)
        return result

    def check(self, at_positions: bool = False) -> dict[str, Any]:
        """A summary of the rigidity properties, as ``closeranks check --json`` prints it
        (:func:`closeranks.report.check_report`)."""
        report: dict[str, Any] = registry.operation("check")(self, at_positions=at_positions)
        return report
