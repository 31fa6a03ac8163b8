"""The operations of a formation's life as :class:`~closeranks.Formation` methods:
stiffening, losing vehicles (closing ranks), a lost link, augmentation, merging and
splitting. Their work lives in :mod:`closeranks.closing`; these methods reach it through
:mod:`closeranks.model.registry`, so the data model imports nothing above it."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING, Any, overload

from . import registry
from .queries import RigidityQueries
from .state import VehicleId

if TYPE_CHECKING:
    from ..closing.change import Change, SplitResult
    from ..closing.repair import Repair
    from ..closing.stiffen import Stiffening
    from .formation import Formation

__all__ = ["FormationOperations"]


class FormationOperations(RigidityQueries):
    """The operations of :class:`~closeranks.Formation` (see there)."""

    def stiffen(
        self, target: float | None = None, max_links: int | None = None, max_range: float | None = None
    ) -> Stiffening:
        """Add the fewest (and cheapest) links that raise the relative rigidity margin at
        the positions to ``target`` (default 1e-4), or as far as ``max_links`` can, new
        links joining vehicles at most ``max_range`` apart (default: the longest link);
        verified by recomputing the margin (:func:`closeranks.closing.stiffen.stiffen`).

        Returns
        -------
        Stiffening
            ``added``, ``relative_margin_before`` / ``_after``, ``reached``,
            ``redundant_links`` (the formation is no longer minimal, by choice).
        """
        result: Stiffening = registry.operation("stiffen")(self, target, max_links, max_range)
        return result

    # ------------------------------------------------------------------ closing ranks
    @overload
    def lose(
        self,
        vehicles: int | str,
        strategy: str = ...,
        max_range: float | None = ...,
        *,
        cost: Callable[[Formation, Any, Any], float] | None = ...,
        at_positions: bool = ...,
        oracle: str = ...,
        one_by_one: bool = ...,
        takeover: VehicleId | None = ...,
    ) -> Repair: ...

    @overload
    def lose(
        self,
        vehicles: Iterable[Any],
        strategy: str = ...,
        max_range: float | None = ...,
        *,
        cost: Callable[[Formation, Any, Any], float] | None = ...,
        at_positions: bool = ...,
        oracle: str = ...,
        one_by_one: bool = ...,
        takeover: VehicleId | None = ...,
    ) -> Change | list[Repair]: ...

    @overload
    def lose(
        self,
        vehicles: VehicleId,
        strategy: str = ...,
        max_range: float | None = ...,
        *,
        cost: Callable[[Formation, Any, Any], float] | None = ...,
        at_positions: bool = ...,
        oracle: str = ...,
        one_by_one: bool = ...,
        takeover: VehicleId | None = ...,
    ) -> Repair | Change | list[Repair]: ...

    def lose(
        self,
        vehicles: Any,
        strategy: str = "shortest",
        max_range: float | None = None,
        *,
        cost: Callable[[Formation, Any, Any], float] | None = None,
        at_positions: bool = False,
        oracle: str = "auto",
        one_by_one: bool = False,
        takeover: VehicleId | None = None,
    ) -> Repair | Change | list[Repair]:
        """Lose vehicles and close ranks.

        Every link not incident to the lost vehicles is kept; the fewest new links between
        their surviving former neighbours that make the formation rigid again are added
        (``k - d`` for one lost vehicle of degree ``k`` in an isostatic formation), chosen
        by matroid greedy so that their total cost is the minimum possible. Several
        vehicles are lost *together*, with one repair for the whole set: never more
        links and never a higher cost than losing them one after another. How, depends
        on :attr:`kind` (a Delaunay formation keeps its property); this is
        :func:`closeranks.closing.lose`.

        Parameters
        ----------
        vehicles : id or iterable of ids
            One vehicle (an int or a str), or several (a list, tuple, set, range, NumPy
            array...) lost at the same moment.
        strategy : str
            A name of :data:`closeranks.STRATEGIES`, the cost of a new link:
            ``"shortest"`` (default: its length, so the minimum total length) or
            ``"low-degree"`` (the current degrees of its two ends: spreads the new links
            over lightly loaded vehicles; ties broken by length). Or ``"contraction"``:
            closing ranks by edge contraction (Fidan, Hendrickx & Anderson), a former
            neighbour takes over the lost vehicle's links
            (:mod:`closeranks.closing.contraction`).
        max_range : float, optional
            Only links of at most this length (a communication or sensing radius).
        cost : callable, optional
            ``cost(formation, a, b) -> float`` for a custom additive cost.
        at_positions : bool
            Choose links that keep the formation infinitesimally rigid at its real
            positions (refuses links that are degenerate there); reports the margin.
        oracle : {"auto", "motions"}
            Independence test: "auto" is the incremental pebble game in 2D and the exact
            motion-vector oracle in 3D; "motions" uses the latter in 2D too (same links).
        one_by_one : bool
            Several vehicles: lose them one after another (a Repair each) instead of
            together.
        takeover : id, optional
            With ``strategy="contraction"``: the former neighbour that takes over.

        Returns
        -------
        Repair, Change or list of Repair
            A Repair for one vehicle; for several, one :class:`~closeranks.closing.Change`
            (the vehicles lost together) or, with ``one_by_one=True``, a list of Repair.

        Raises
        ------
        UnknownVehicleError, FormationError
            A vehicle that is not in the formation, or one named twice (refused before
            any loss).
        NotRigidError
            If the formation is not rigid before a loss.
        RepairError
            If ``max_range`` (or ``at_positions``) leaves too few usable links; the error
            says how many are missing and the formation is exactly as it was before that
            loss. Several vehicles are all or nothing: when one loss is refused (or
            interrupted), the formation is exactly as before the call (with
            ``one_by_one=True`` too: the earlier losses of the call are undone).

        Examples
        --------
        >>> import closeranks as cr
        >>> f = cr.henneberg(30, dim=2, seed=3)
        >>> v = max(f.vehicles, key=f.degree)
        >>> k = f.degree(v)
        >>> r = f.lose(v)
        >>> len(r.added) == k - 2 and f.is_isostatic()
        True
        """
        lose = registry.operation("lose")
        result: Repair | Change | list[Repair] = lose(
            self,
            vehicles,
            strategy,
            max_range,
            cost=cost,
            at_positions=at_positions,
            oracle=oracle,
            one_by_one=one_by_one,
            takeover=takeover,
        )
        return result

    def lose_link(
        self,
        a: VehicleId,
        b: VehicleId,
        max_range: float | None = None,
        *,
        candidates: Iterable[tuple[VehicleId, VehicleId]] | None = None,
        hops: int = 1,
        strategy: str = "shortest",
        cost: Callable[[Formation, Any, Any], float] | None = None,
    ) -> Change:
        """The link (a, b) fails, both vehicles fly on: keep every other link and add the
        fewest and cheapest links that make the formation rigid again (none if the link
        was redundant) (:func:`closeranks.closing.lose_link`).

        Parameters
        ----------
        a, b : id
            The ends of the lost link.
        max_range : float, optional
            Only new links of at most this length.
        candidates : iterable of id pairs, optional
            The pairs that may become links (default: the unlinked pairs of the vehicles
            within ``hops`` links of a or b, (a, b) itself excluded).
        hops : int
            How far from a and b the default candidates reach (1: their neighbours).
        strategy, cost
            The cost of a new link, as for :meth:`lose`.

        Returns
        -------
        Change
            ``dropped == [(a, b)]``, ``added``, ``cost``, ``length``, ``deficiency``, the
            verdict.

        Raises
        ------
        InvalidLinkError
            If (a, b) is not a link.
        NotRigidError
            If the formation is not rigid.
        RepairError
            If the candidates cannot restore rigidity (``missing`` says how many links
            are lacking); the formation is unchanged.

        Examples
        --------
        >>> import closeranks as cr
        >>> f = cr.henneberg(25, dim=3, seed=1)
        >>> r = f.lose_link(*f.links[0])
        >>> len(r.added), f.is_isostatic()
        (1, True)
        """
        result: Change = registry.operation("lose_link")(
            self, a, b, max_range, candidates=candidates, hops=hops, strategy=strategy, cost=cost
        )
        return result

    def augment(
        self,
        max_range: float | None = None,
        candidates: Iterable[tuple[VehicleId, VehicleId]] | None = None,
        strategy: str = "shortest",
        *,
        cost: Callable[[Formation, Any, Any], float] | None = None,
    ) -> Change:
        """Make the formation rigid, whatever it is now, with the fewest and cheapest new
        links (:func:`closeranks.closing.augment`): every link is kept; the candidates
        are every pair within ``max_range`` (a k-d tree finds them), or ``candidates``,
        or every pair (in rounds of a growing radius for ``"shortest"``).

        Returns
        -------
        Change
            ``added`` (cheapest first), ``cost``, ``length``, ``deficiency`` (the links
            that were missing), the verdict. A rigid formation gets nothing.

        Raises
        ------
        RepairError
            If it cannot be made rigid within range: ``missing`` links, and
            ``components``, the parts that stay apart (2D: rigid components; 3D:
            connected components). The formation is unchanged.
        UnknownVehicleError, InvalidLinkError
            A candidate naming an unknown vehicle, or a vehicle twice.

        Examples
        --------
        >>> import numpy as np, closeranks as cr
        >>> f = cr.Formation(np.random.default_rng(1).random((30, 2)))
        >>> r = f.augment(max_range=0.5)
        >>> len(r.added), f.is_isostatic()
        (57, True)
        """
        result: Change = registry.operation("augment")(self, max_range, candidates, strategy, cost=cost)
        return result

    def merge(
        self,
        other: Formation | Sequence[Formation],
        max_range: float | None = None,
        strategy: str = "shortest",
        *,
        cost: Callable[[Formation, Any, Any], float] | None = None,
    ) -> Change:
        """Join ``other`` (a formation, or several) into this one: its vehicles and links
        come in (the ids must not clash), and the fewest and cheapest links between the
        formations make the union rigid — 3 in the plane and 6 in space for two rigid
        formations (:func:`closeranks.closing.merge`). ``other`` is unchanged;
        :func:`closeranks.merge` makes a new formation instead.

        Returns
        -------
        Change
            ``joined`` (the vehicles that came in), ``added``, ``cost``, ``length``,
            ``deficiency``, the verdict.

        Raises
        ------
        FormationError
            Clashing ids, or another dimension; nothing changes.
        RepairError
            If the links within ``max_range`` cannot make the union rigid (``missing``);
            nothing changes.

        Examples
        --------
        >>> import numpy as np, closeranks as cr
        >>> f = cr.henneberg(12, dim=3, seed=1)
        >>> g = cr.Formation({f"g{v}": np.asarray(p) + 1.5 for v, p in f.positions.items()},
        ...                  [(f"g{a}", f"g{b}") for a, b in f.links])
        >>> r = f.merge(g)
        >>> len(r.added), f.n_vehicles, f.is_isostatic()
        (6, 24, True)
        """
        result: Change = registry.operation("merge")(self, other, max_range, strategy, cost=cost)
        return result

    def split(
        self,
        part: Iterable[VehicleId],
        max_range: float | None = None,
        strategy: str = "shortest",
        *,
        cost: Callable[[Formation, Any, Any], float] | None = None,
    ) -> SplitResult:
        """Split into two new formations, ``part`` and the rest, each made rigid with the
        fewest and cheapest new links among its own vehicles; this formation is
        unchanged (:func:`closeranks.closing.split`).

        Returns
        -------
        SplitResult
            ``parts`` (the part asked for, then the rest), ``records`` (per part),
            ``dropped`` (the links cut), ``added``, ``cost``, ``length``.

        Raises
        ------
        FormationError
            A part that is empty or everything, or names a vehicle twice or an unknown
            one.
        RepairError
            If a part cannot be made rigid within ``max_range``.

        Examples
        --------
        >>> import closeranks as cr
        >>> f = cr.henneberg(30, dim=2, seed=2)
        >>> res = f.split(f.vehicles[:10])
        >>> [p.is_isostatic() for p in res.parts], f.n_vehicles
        ([True, True], 30)
        """
        result: SplitResult = registry.operation("split")(self, part, max_range, strategy, cost=cost)
        return result
