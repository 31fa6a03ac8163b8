"""The :class:`Formation`: vehicles with positions and the links whose lengths they hold."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import FormationError
from ..io.checks import FILE_ERRORS, MEMORY_ERRORS, check_id, links_to_index
from ..io.fileformat import FORMAT, ParsedFormation, bulk, parse
from ..io.reading import MAX_FILE_SIZE, read
from ..io.writer import document_members, encoded_members, write_document
from ..validation import check_json
from .coords import as_positions
from .kinds import PLAIN, check_kind, kind_from_file
from .operations import FormationOperations
from .state import VehicleId

if TYPE_CHECKING:
    import networkx as nx


__all__ = ["Formation", "VehicleId", "require_formation"]


class Formation(FormationOperations):
    """A formation: vehicles at positions in R^d and the links between them.

    Mutable like a :class:`networkx.Graph`. It keeps its rigidity state and updates it
    when links or vehicles change: in 2D an incremental (2,3) pebble game, in 3D exact
    rank over a prime field at random generic coordinates (cached until a change). The
    state is built on the first question that needs it, so building a formation from
    arrays or a file costs only the graph.

    Parameters
    ----------
    positions : dict or array_like
        ``{id: coordinates}``, or an ``(n, d)`` array (ids ``0..n-1`` unless ``ids``).
    links : iterable of pairs or ndarray, optional
        Pairs of vehicle ids; or an ``(m, 2)`` integer :class:`numpy.ndarray` of *row
        indices* into the positions (the order of ``ids``), as :meth:`to_arrays` returns.
    dim : int, optional
        2 or 3; inferred from the positions when omitted.
    ids : sequence, optional
        Vehicle ids for an array of positions (ints or strings, unique).
    name : str, optional
    kind : str, optional
        ``"plain"`` (default) or a Delaunay kind (see :mod:`closeranks.model.kinds`):
        how :meth:`lose` closes ranks. Saved in the file under ``"kind"``.
    meta : dict, optional
        Free metadata (the user's), saved with the formation.
    directed : bool
        Each link ``(i, j)`` is maintained by ``i`` (persistent formations: see
        :meth:`is_persistent`). Saved in the file as ``"directed": true``.

    Raises
    ------
    FormationError
        For malformed input (the message names the entry): :class:`UnknownVehicleError`
        for a link to a missing vehicle, :class:`InvalidLinkError` for a self-link or a
        duplicated link.

    Notes
    -----
    For the library's layers, a Formation offers a small internal API (public names,
    not for everyday use): ``framework``, ``slot``, ``id_at``, ``ids_at``,
    ``links_at``, ``n_slots``, ``slot_positions``, ``forget_vehicle``, ``checkpoint``,
    ``rollback``, ``require_rigid`` and ``record``; see :mod:`closeranks.model.state`.
    Methods that need the layers above the data model (:meth:`lose`,
    :meth:`rigidity_margin`, :meth:`check`, the Jupyter picture) reach them through
    :mod:`closeranks.model.registry`.

    Examples
    --------
    >>> import closeranks as cr
    >>> f = cr.Formation({"a": (0, 0), "b": (1, 0), "c": (0.5, 0.8)},
    ...                  [("a", "b"), ("b", "c"), ("a", "c")])
    >>> f.is_isostatic()
    True
    >>> f.lose("c").added
    []
    >>> f.links
    [('a', 'b')]
    """

    def __init__(
        self,
        positions: Mapping[VehicleId, Sequence[float]] | np.ndarray | Sequence[Sequence[float]],
        links: Iterable[tuple[VehicleId, VehicleId]] | np.ndarray = (),
        dim: int | None = None,
        *,
        ids: Sequence[VehicleId] | None = None,
        name: str | None = None,
        kind: str = PLAIN,
        meta: dict[str, Any] | None = None,
        directed: bool = False,
    ) -> None:
        if isinstance(positions, Mapping):
            if ids is not None:
                raise FormationError("give ids either as the keys of positions or as ids=, not both")
            ids = list(positions.keys())
            coords: Any = list(positions.values())
        else:
            coords = positions
        doc_dim, pos = as_positions(coords, dim)
        checked: list[VehicleId]
        if ids is None:  # 0..n-1: valid and distinct by construction, no per-id checks
            checked = list(range(pos.shape[0]))
            index: dict[VehicleId, int] = dict(zip(checked, range(len(checked))))
        else:
            checked = [check_id(v, f"vehicle ids[{i}]", MEMORY_ERRORS) for i, v in enumerate(ids)]
            if len(checked) != pos.shape[0]:
                raise FormationError(f"{len(checked)} ids for {pos.shape[0]} positions")
            index = {}
            for i, vid in enumerate(checked):
                if vid in index:
                    raise FormationError(f"duplicate vehicle id {vid!r} (positions {index[vid]} and {i})")
                index[vid] = i
        indices = isinstance(links, np.ndarray) and links.dtype.kind in "iu"
        idx = links_to_index(links, index, indices=indices, duplicates=not indices, errors=MEMORY_ERRORS)
        self._init_state(doc_dim, checked, index, pos, idx)
        if not isinstance(directed, (bool, np.bool_)):
            raise FormationError(f"directed must be True or False, got {directed!r}")
        if directed:
            self.set_maintainers(idx)
        self.name = name
        self._kind = check_kind(kind)
        if meta is not None and not isinstance(meta, Mapping):
            raise FormationError(f"meta must be a dict of JSON data, got {type(meta).__name__}")
        check_json(dict(meta or {}), "meta")
        self.meta = dict(meta or {})
        self.history = None
        self._extra = {}

    # ------------------------------------------------------------------ basics
    @property
    def kind(self) -> str:
        """``"plain"`` or a Delaunay kind: chooses how :meth:`lose` closes ranks."""
        return self._kind

    @kind.setter
    def kind(self, value: str) -> None:
        self._kind = check_kind(value)

    # ------------------------------------------------------------------ conversion
    def copy(self) -> Formation:
        """An independent copy (positions, links, rigidity state, kind, metadata)."""
        return self._copied()

    def to_networkx(self) -> nx.Graph:
        """A :class:`networkx.Graph` (a :class:`networkx.DiGraph` with edges from the
        maintainer, for a directed formation) with node attribute ``"position"`` (a
        tuple) and edge attribute ``"length"``."""
        import networkx as nx

        g: nx.Graph[VehicleId] = (nx.DiGraph if self.directed else nx.Graph)(name=self.name or "")
        for vid in self.vehicles:
            g.add_node(vid, position=tuple(self._pos[self._slot[vid]].tolist()))
        for a, b in self.links:
            g.add_edge(a, b, length=self.link_length(a, b))
        return g

    @classmethod
    def from_networkx(
        cls, g: nx.Graph, positions: Mapping[VehicleId, Sequence[float]] | None = None, dim: int | None = None
    ) -> Formation:
        """Build a formation from a networkx graph (a DiGraph gives a directed
        formation, edges from the maintainer).

        Positions come from ``positions`` or, when omitted, from the node attribute
        ``"position"`` (or ``"pos"``).
        """
        if positions is None:
            found: dict[VehicleId, Sequence[float]] = {}
            for v, data in g.nodes(data=True):
                p = data.get("position", data.get("pos"))
                if p is None:
                    raise FormationError(f"node {v!r} has no 'position' attribute and no positions were given")
                found[v] = p
            positions = found
        missing = [v for v in g.nodes if v not in positions]
        if missing:
            raise FormationError(f"no position for node {missing[0]!r}")
        return cls(
            {v: positions[v] for v in g.nodes},
            list(g.edges()),
            dim=dim,
            name=g.graph.get("name") or None,
            directed=g.is_directed(),
        )

    def to_dict(self) -> dict[str, Any]:
        """The formation as a ``closeranks.formation/1`` document."""
        return self._document(document_members)

    def _document(self, members: Callable[[list[Any], np.ndarray, np.ndarray], tuple[Any, Any]]) -> dict[str, Any]:
        """The document, with the vehicles and links made by ``members`` from the arrays."""
        doc: dict[str, Any] = dict(self._extra)
        doc["format"] = FORMAT
        doc["dim"] = self.dim
        if self.name is not None:
            doc["name"] = self.name
        if self._kind != PLAIN:
            doc["kind"] = self._kind
        if self.meta:
            doc["meta"] = self.meta
        if self.directed:
            doc["directed"] = True
        doc["vehicles"], doc["links"] = members(*self.to_arrays())
        if self.history is not None:
            doc["history"] = self.history
        return doc

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any], source: str = "formation") -> Formation:
        """Build a formation from a ``closeranks.formation/1`` document (validated)."""
        return cls._from_parsed(parse(doc, source))

    @classmethod
    def _from_parsed(cls, p: ParsedFormation) -> Formation:
        kind, meta = kind_from_file(p.kind, p.meta, p.source)
        return cls._from_state(
            p.dim,
            list(p.ids),
            p.positions,
            p.links,
            where=f"{p.source}: links",
            errors=FILE_ERRORS,
            name=p.name,
            kind=kind,
            meta=dict(meta),
            history=p.history,
            extra=dict(p.extra),
            directed=p.directed,
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, max_size: int = MAX_FILE_SIZE) -> Formation:
        """Read a formation file (see :mod:`closeranks.io.fileformat`), refusing one
        longer than ``max_size`` bytes (default 1 GiB; an input that never ends, such
        as a link to /dev/zero, is refused once that much has been read).

        The whole file is validated first; then the formation is built as
        ``Formation(positions, links)`` builds it, its rigidity state left to the first
        question that needs it (in 2D the pebble game over every link, about 4-5 s of
        the first :meth:`is_rigid` at 10^6 vehicles). A link given twice is refused
        here, like any bad file.

        Raises
        ------
        FormationFileError
            Naming the problem and where it is.
        """
        with bulk():  # a million vehicles are millions of small objects, none in a cycle
            return cls._from_parsed(read(path, max_size=max_size))

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the formation to ``path`` atomically (never a half-written file).

        Raises
        ------
        FormationError
            If ``meta`` holds what a file cannot (not JSON data); nothing is written.
        OSError
            From the file system, naming ``path``.
        """
        check_json(self.meta, "meta")
        with bulk():
            write_document(path, self._document(encoded_members))


def require_formation(value: object, what: str) -> Formation:
    """``value`` if it is a :class:`Formation`, else a FormationError naming ``what``.

    >>> require_formation(3, "the formation to lose from")
    Traceback (most recent call last):
    ...
    closeranks.errors.FormationError: the formation to lose from must be a Formation, got a int: 3
    """
    if not isinstance(value, Formation):
        raise FormationError(f"{what} must be a Formation, got a {type(value).__name__}: {value!r}")
    return value
