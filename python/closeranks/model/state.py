"""The state behind a :class:`~closeranks.Formation` and its internal API.

A formation keeps its vehicles in *slots* ``0, 1, 2, ...`` (a slot is never reused: a
lost vehicle leaves a dead slot), the positions as one ``(n_slots, d)`` array, and the
graph with its incremental rigidity state in a :class:`closeranks._core.Framework` on
the slots. :class:`FormationState` holds all of it and offers the small internal API
that the library's layers use (no module reads a Formation's private attributes):

``framework``
    The core :class:`~closeranks._core.Framework` on the slots. Layers may add or remove
    links on it directly (closing ranks does); vehicles are added and removed only
    through the Formation, which keeps ids and slots in step.
``slot(vid)``, ``id_at(slot)``, ``ids_at(slots)``, ``n_slots``
    Between vehicle ids and slots (``id_at`` is None for a dead slot).
``slot_positions``
    Read-only view of the positions by slot, shape ``(n_slots, d)``.
``forget_vehicle(vid)``
    After the core removed a vehicle's vertex (``Framework.lose``): drop its id.
``add_vehicles(ids, positions)``
    Many new vehicles at once, without links (a merge); returns the first new slot.
``checkpoint()``, ``rollback(checkpoint)``
    A copy of the rigidity state, and putting it back: a refused repair leaves the
    formation exactly as it was.
``snapshot()``, ``restore(snapshot)``
    The same for the whole state (ids, slots, positions, metadata, history too): an
    operation of several steps is all or nothing.
``set_maintainers(rows)``, ``maintainer_slot(a, b)``, ``maintained_slots()``, ``forget_maintainer(a, b)``
    Directed formations: who maintains each link, on slots (rows maintainer first).
``require_rigid(what)``, ``record(step)``
    Refuse a flexible formation (NotRigidError); append a step to the history.
"""

from __future__ import annotations

import copy as _copy
from collections.abc import Hashable, Iterable, Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from .. import _core
from ..errors import FormationError, InvalidLinkError, NotRigidError, UnknownVehicleError
from ..io.checks import MEMORY_ERRORS, Refusals, check_id, check_pairs, is_id
from ..validation import check_coordinates, real_array
from .coords import as_positions

if TYPE_CHECKING:
    pass

__all__ = ["FormationState", "PositionsView", "VehicleId", "GENERIC_SEED"]

_S = TypeVar("_S", bound="FormationState")

VehicleId = Hashable  # an int or a str

#: Seed of the random generic coordinates behind exact rigidity answers.
GENERIC_SEED = 0x5EED


class PositionsView(Mapping[VehicleId, np.ndarray]):
    """Live view ``{id: position}`` of a formation; assigning moves a vehicle."""

    def __init__(self, formation: FormationState) -> None:
        self._f = formation

    def __getitem__(self, vid: VehicleId) -> np.ndarray:
        view = self._f.slot_positions[self._f.slot(vid)].view()
        view.flags.writeable = False
        return view

    def __setitem__(self, vid: VehicleId, position: Sequence[float]) -> None:
        self._f.move_vehicle(vid, position)

    def __iter__(self) -> Iterator[VehicleId]:
        return iter(self._f.vehicles)

    def __len__(self) -> int:
        return self._f.framework.n_vertices

    def __repr__(self) -> str:
        items = ", ".join(f"{k!r}: {v.tolist()}" for k, v in list(self.items())[:6])
        more = ", ..." if len(self) > 6 else ""
        return f"{{{items}{more}}}"


class FormationState:
    """Slots, positions, rigidity state, kind and metadata of a formation (see the
    module notes for the internal API). :class:`~closeranks.Formation` builds on it."""

    _dim: int
    _fw: _core.Framework
    _ids: list[VehicleId | None]
    _slot: dict[VehicleId, int]
    _pos: np.ndarray
    _view: np.ndarray | None  # read-only view of _pos[:n_slots], made on demand
    _kind: str
    _name: str | None
    meta: dict[str, Any]
    history: list[dict[str, Any]] | None
    _extra: dict[str, Any]
    #: Directed formations: slot pair (lo << 32 | hi) -> the slot of the vehicle that maintains
    #: the link; None for an undirected formation. Entries of links that are gone are
    #: ignored (not deleted), so that a rollback of the rigidity state finds them again.
    _maint: dict[int, int] | None

    def _init_state(
        self,
        dim: int,
        ids: list[VehicleId],
        index: dict[VehicleId, int],
        pos: np.ndarray,
        idx: np.ndarray,
        where: str = "links",
        errors: Refusals = MEMORY_ERRORS,
    ) -> None:
        self._dim = dim
        self._fw = _core.Framework(dim, GENERIC_SEED)
        self._fw.add_vertices(len(ids))
        self._ids = list(ids)
        self._slot = index
        self._pos = np.array(pos, dtype=np.float64, copy=True).reshape(len(ids), dim)
        self._view = None
        self._maint = None
        if idx.shape[0]:
            try:
                self._fw.add_edges(np.ascontiguousarray(idx, dtype=np.uint32), self._pos if dim == 2 else None)
            except InvalidLinkError:
                check_pairs(idx, index, where, errors=errors)  # the core refuses duplicates; name the entry
                raise

    @classmethod
    def _from_state(
        cls: type[_S],
        dim: int,
        ids: list[VehicleId],
        pos: np.ndarray,
        idx: np.ndarray,
        *,
        where: str,
        errors: Refusals,
        name: str | None,
        kind: str,
        meta: dict[str, Any],
        history: list[Any] | None,
        extra: dict[str, Any],
        directed: bool = False,
    ) -> _S:
        """A new formation of class ``cls`` from validated parts (a file, a document);
        ``directed``: the rows of ``idx`` are (maintainer, other)."""
        new = object.__new__(cls)
        new._init_state(dim, ids, dict(zip(ids, range(len(ids)))), pos, idx, where=where, errors=errors)
        if directed:
            new.set_maintainers(idx)
        new.name = name
        new._kind = kind
        new.meta = meta
        new.history = history
        new._extra = extra
        return new

    def _copied(self: _S) -> _S:
        """An independent copy of the whole state (rigidity state, kind, metadata)."""
        new = object.__new__(type(self))
        new._dim = self._dim
        new._fw = self._fw.copy()
        new._ids = list(self._ids)
        new._slot = dict(self._slot)
        new._pos = self._pos.copy()
        new._view = None
        new.name = self.name
        new._kind = self._kind
        new.meta = _copy.deepcopy(self.meta)
        new.history = _copy.deepcopy(self.history)
        new._extra = _copy.deepcopy(self._extra)
        new._maint = None if self._maint is None else dict(self._maint)
        return new

    # ------------------------------------------------------------ pickle, copy
    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle (multiprocessing, Dask) as the parts that rebuild the same state: slots
        (dead ones too), positions and links by slot, kind, name, metadata, history."""
        return (_rebuild, (type(self), self._get_state()))

    def __copy__(self: _S) -> _S:
        return self._copied()  # never a half-shared rigidity state

    def __deepcopy__(self: _S, memo: dict[int, Any]) -> _S:
        return self._copied()

    def _get_state(self) -> dict[str, Any]:
        n = len(self._ids)
        return {
            "version": 1,
            "dim": self._dim,
            "ids": list(self._ids),
            "positions": self._pos[:n].copy(),
            "links": self._fw.edges().astype(np.int64),
            "name": self._name,
            "kind": self._kind,
            "meta": self.meta,
            "history": self.history,
            "extra": self._extra,
            "maintainers": None if self._maint is None else self.maintained_slots(),
        }

    def _set_state(self, state: dict[str, Any]) -> None:
        if not isinstance(state, dict) or state.get("version") != 1:
            raise FormationError("cannot unpickle this formation: made by an incompatible version of closeranks")
        dim, ids = state["dim"], list(state["ids"])
        pos = np.asarray(state["positions"], dtype=np.float64).reshape(len(ids), dim)
        fw = _core.Framework(dim, GENERIC_SEED)
        fw.add_vertices(len(ids))
        for s, vid in enumerate(ids):
            if vid is None:
                fw.remove_vertex(s)
        links = np.ascontiguousarray(state["links"], dtype=np.uint32).reshape(-1, 2)
        if links.shape[0]:
            fw.add_edges(links, pos if dim == 2 else None)
        self._dim = dim
        self._fw = fw
        self._ids = ids
        self._slot = {vid: s for s, vid in enumerate(ids) if vid is not None}
        self._pos = pos
        self._view = None
        self._name = state["name"]
        self._kind = state["kind"]
        self.meta = state["meta"]
        self.history = state["history"]
        self._extra = state["extra"]
        self._maint = None
        if state.get("maintainers") is not None:
            self.set_maintainers(state["maintainers"])

    # ------------------------------------------------------------ read by every layer
    @property
    def name(self) -> str | None:
        """The formation's name (a string, or None), saved with it."""
        return self._name

    @name.setter
    def name(self, value: str | None) -> None:
        if value is not None and not isinstance(value, str):
            raise FormationError(f"name must be a string or None, got {value!r}")
        self._name = value

    @property
    def dim(self) -> int:
        """Dimension of the space the vehicles move in (2 or 3)."""
        return self._dim

    @property
    def vehicles(self) -> list[VehicleId]:
        """Vehicle ids, in the order they were added."""
        return [v for v in self._ids if v is not None]

    @property
    def framework(self) -> _core.Framework:
        """Internal API: the core graph and rigidity state, on slots."""
        return self._fw

    @property
    def n_slots(self) -> int:
        """Internal API: number of slots (live and dead); slot keys stay below it."""
        return len(self._ids)

    @property
    def slot_positions(self) -> np.ndarray:
        """Internal API: read-only ``(n_slots, d)`` positions by slot (dead slots: stale rows)."""
        view = self._view
        if view is None or view.shape[0] != len(self._ids) or view.base is not self._pos:
            view = self._pos[: len(self._ids)].view()
            view.flags.writeable = False
            self._view = view
        return view

    def slot(self, vid: VehicleId) -> int:
        """Internal API: the slot of vehicle ``vid``.

        Raises
        ------
        UnknownVehicleError
            If ``vid`` is not in the formation.
        """
        slot = self._slot.get(vid) if is_id(vid) else None
        if slot is None:
            raise UnknownVehicleError(f"vehicle {vid!r} is not in the formation")
        return slot

    def id_at(self, slot: int) -> VehicleId | None:
        """Internal API: the vehicle in ``slot`` (None for a dead slot)."""
        return self._ids[slot]

    def ids_at(self, slots: Iterable[int]) -> list[Any]:
        """Internal API: the vehicles in ``slots`` (e.g. ``fw.neighbors(s).tolist()``)."""
        ids = self._ids
        return [ids[s] for s in slots]

    def _live_ids(self, slots: np.ndarray) -> list[Any]:
        """The ids in the live ``slots`` (ascending, as ``fw.vertices()``): a copy of the
        id list when no slot is dead (a tenth of a save at 10^6 vehicles otherwise)."""
        return list(self._ids) if slots.size == len(self._ids) else self.ids_at(slots.tolist())

    def links_at(self, pairs: Iterable[Sequence[int]]) -> list[tuple[Any, Any]]:
        """Internal API: slot pairs as id pairs."""
        ids = self._ids
        return [(ids[a], ids[b]) for a, b in pairs]

    # ------------------------------------------------------------ directed formations
    @property
    def directed(self) -> bool:
        """Whether each link has the vehicle that maintains it (a persistent-formation
        model: Hendrickx, Anderson, Delvenne & Blondel 2007)."""
        return self._maint is not None

    def set_maintainers(self, pairs: Any) -> None:
        """Internal API: make the formation directed, the rows of ``pairs`` (slots) being
        (maintainer, other) of existing links; links not named keep their maintainer."""
        rows = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        maint = {} if self._maint is None else self._maint
        maint.update(zip(_pair_keys(rows).tolist(), rows[:, 0].tolist()))
        self._maint = maint

    def maintainer_slot(self, a: int, b: int) -> int | None:
        """Internal API: the slot maintaining the link of slots ``a``, ``b`` (None: the
        formation is undirected; a link no one named a maintainer for: the lower slot)."""
        if self._maint is None:
            return None
        lo, hi = (a, b) if a < b else (b, a)
        return self._maint.get(lo << 32 | hi, lo)

    def forget_maintainer(self, a: int, b: int) -> None:
        """Internal API: drop the maintainer of the link of slots ``a``, ``b``."""
        if self._maint is not None:
            lo, hi = (a, b) if a < b else (b, a)
            self._maint.pop(lo << 32 | hi, None)

    def maintained_slots(self) -> np.ndarray:
        """Internal API: the links as ``(m, 2)`` slot rows (maintainer, other), in the
        core's edge order (an undirected formation: the core's own rows). A link that a
        layer added without naming its maintainer is kept by its end in the lower slot."""
        edges = self._fw.edges().astype(np.int64).reshape(-1, 2)
        if self._maint is None or not len(edges):
            return edges
        keys = np.fromiter(self._maint.keys(), dtype=np.int64, count=len(self._maint))
        holders = np.fromiter(self._maint.values(), dtype=np.int64, count=len(self._maint))
        order = np.argsort(keys)
        keys, holders = keys[order], holders[order]
        want = _pair_keys(edges)
        at = np.minimum(np.searchsorted(keys, want), max(len(keys) - 1, 0))
        found = keys[at] == want if len(keys) else np.zeros(len(want), dtype=bool)
        holder = np.where(found, holders[at] if len(keys) else 0, np.minimum(edges[:, 0], edges[:, 1]))
        flip = holder != edges[:, 0]
        edges[flip] = edges[flip][:, ::-1]
        return edges

    # ------------------------------------------------------------ changed by the layers
    def move_vehicle(self, vid: VehicleId, position: Sequence[float]) -> None:
        """Move vehicle ``vid`` to ``position`` (what ``f.positions[vid] = p`` does)."""
        slot = self.slot(vid)
        self._pos[slot] = self._check_position(position, f"position of vehicle {vid!r}")

    def forget_vehicle(self, vid: VehicleId) -> None:
        """Internal API: drop ``vid`` after the core removed its vertex."""
        slot = self.slot(vid)
        del self._slot[vid]
        self._ids[slot] = None

    def add_vehicles(self, ids: Sequence[VehicleId], positions: Any) -> int:
        """Internal API: add vehicles without links, all or none (ids valid, new and
        distinct; one finite position per id); returns the slot of the first."""
        ids = [check_id(v, f"vehicle ids[{i}]", MEMORY_ERRORS) for i, v in enumerate(ids)]
        # the same checks as a new formation's positions (real, finite, within bounds)
        _, pos = as_positions(positions if len(ids) else np.zeros((0, self._dim)), self._dim)
        if pos.shape[0] != len(ids):
            raise FormationError(f"{len(ids)} vehicle ids for {pos.shape[0]} positions")
        seen: set[VehicleId] = set()
        for vid in ids:
            if vid in self._slot or vid in seen:
                raise FormationError(f"vehicle {vid!r} exists already")
            seen.add(vid)
        first = self._fw.add_vertices(len(ids))
        self._grow(first + len(ids))
        self._pos[first : first + len(ids)] = pos
        self._ids.extend(ids)
        self._slot.update({vid: first + i for i, vid in enumerate(ids)})
        return first

    def checkpoint(self) -> _core.Framework:
        """Internal API: a copy of the rigidity state, for :meth:`rollback`."""
        return self._fw.copy()

    def rollback(self, checkpoint: _core.Framework) -> None:
        """Internal API: put back the rigidity state of :meth:`checkpoint` (same slots,
        same generic coordinates). Ids and positions are not touched."""
        if checkpoint.n_slots != len(self._ids):
            raise FormationError("internal error: a checkpoint of another formation state")
        self._fw = checkpoint

    def require_rigid(self, what: str) -> None:
        """Internal API: raise :class:`NotRigidError` unless the formation is rigid."""
        dof = self._fw.dof()
        if dof:
            raise NotRigidError(
                f"{what} needs a rigid formation; this one has {dof} degree(s) of freedom "
                "(use remove_vehicle() to drop a vehicle without repair)"
            )

    def record(self, step: dict[str, Any]) -> None:
        """Internal API: append ``step`` to the history, if one is kept."""
        if self.history is not None:
            self.history.append(step)

    def snapshot(self) -> tuple[Any, ...]:
        """Internal API: the whole state (rigidity state, ids, slots, positions, kind,
        metadata, the length of the history), for :meth:`restore`: an operation of
        several steps that fails part-way leaves the formation exactly as it was."""
        history = None if self.history is None else len(self.history)
        return (
            self._fw.copy(),
            list(self._ids),
            dict(self._slot),
            self._pos.copy(),
            self._kind,
            self._name,
            _copy.deepcopy(self.meta),
            history,
            _copy.deepcopy(self._extra),
            None if self._maint is None else dict(self._maint),
        )

    def restore(self, snapshot: tuple[Any, ...]) -> None:
        """Internal API: put back the state of :meth:`snapshot`."""
        fw, ids, slot, pos, kind, name, meta, history, extra, maint = snapshot
        self._fw, self._ids, self._slot, self._pos, self._view = fw, ids, slot, pos, None
        self._maint = maint
        self._kind, self._name, self.meta, self._extra = kind, name, meta, extra
        if history is None:
            self.history = None
        elif self.history is not None:
            del self.history[history:]

    # ------------------------------------------------------------ model internals
    def _check_position(self, position: Sequence[float], what: str) -> np.ndarray:
        try:
            p = real_array([position], what)[0]
        except FormationError:
            raise FormationError(f"{what} must be {self._dim} real numbers, got {position!r}") from None
        if p.shape != (self._dim,):
            raise FormationError(f"{what} must be {self._dim} numbers, got {position!r}")
        if not np.isfinite(p).all():
            raise FormationError(f"{what} must be finite, got {position!r}")
        check_coordinates(p, what)
        return p

    def _grow(self, n_slots: int) -> None:
        if n_slots > self._pos.shape[0]:
            new = np.zeros((max(n_slots, 2 * self._pos.shape[0], 8), self._dim))
            new[: self._pos.shape[0]] = self._pos
            self._pos = new

    def _new_link_slots(self, i: VehicleId, j: VehicleId) -> tuple[int, int]:
        a, b = self.slot(i), self.slot(j)
        if a == b:
            raise InvalidLinkError(f"a link needs two distinct vehicles, got {i!r} twice")
        if self._fw.has_edge(a, b):
            raise InvalidLinkError(f"link ({i!r}, {j!r}) exists already")
        return a, b


def _pair_keys(rows: np.ndarray) -> np.ndarray:
    """One int64 per slot pair, the same in either order (slots are 32-bit)."""
    lo, hi = np.minimum(rows[:, 0], rows[:, 1]), np.maximum(rows[:, 0], rows[:, 1])
    return np.asarray(lo << 32 | hi, dtype=np.int64)


def _rebuild(cls: type, state: dict[str, Any]) -> FormationState:
    """Unpickle a formation (see :meth:`FormationState.__reduce__`)."""
    new: FormationState = object.__new__(cls)
    new._set_state(state)
    return new
