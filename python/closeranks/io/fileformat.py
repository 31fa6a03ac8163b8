"""The formation file format ``closeranks.formation/1`` (JSON): parsing and validation.

A file is::

    {
      "format": "closeranks.formation/1",
      "dim": 2,
      "vehicles": [{"id": 1, "position": [0.0, 0.0]}, {"id": 2, "position": [1.0, 0.2]}],
      "links": [[1, 2]]
    }

with optional ``"directed"`` (``true``: each link is listed maintainer first; absent or
``false``: undirected, as every older file), ``"name"``, ``"kind"`` (``"plain"`` when absent, or a Delaunay kind:
see :mod:`closeranks.model.kinds`), ``"meta"`` (a free object, the user's) and
``"history"`` (the Henneberg steps that built it). Unknown top-level keys are kept on a
round trip. This module works on plain arrays and dicts; it knows nothing of
:class:`~closeranks.Formation`. Files are read by :func:`closeranks.io.reading.read`
and written by :func:`closeranks.io.writer.write_document`, through the atomic writer of
:mod:`closeranks.io.atomic`; the checks of ids and links are those of
:mod:`closeranks.io.checks`.

Validation works on whole arrays first (a million vehicles load in seconds) and only
walks element by element to *locate* a problem once it knows there is one, so every
refusal names the problem and where it is (``vehicles[3].position``, ``links[7]``).

Big documents are built, decoded and encoded with the cyclic garbage collector paused
(:func:`bulk`).
"""

from __future__ import annotations

import gc
import math
from collections.abc import Hashable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _core
from ..errors import FormationFileError
from ..validation import MAX_COORDINATE
from .checks import check_id, check_pairs, links_to_index

__all__ = [
    "FORMAT",
    "ParsedFormation",
    "parse",
    "bulk",
]

FORMAT = "closeranks.formation/1"
_KNOWN_KEYS = {"format", "dim", "vehicles", "links", "name", "kind", "meta", "history", "directed"}


@dataclass
class ParsedFormation:
    """A validated formation document, as arrays."""

    dim: int
    ids: list[Hashable]
    positions: np.ndarray  # (n, dim) float64
    links: np.ndarray  # (m, 2) int64 indices into ids
    name: str | None = None
    #: The top-level ``"kind"`` as written (None when absent); the model checks it.
    kind: str | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    history: list[Any] | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    source: str = "formation"
    #: Whether the rows of ``links`` are (maintainer, other).
    directed: bool = False


def parse(doc: Any, source: str = "formation") -> ParsedFormation:
    """Validate a decoded JSON document and return it as arrays.

    Parameters
    ----------
    doc : object
        The decoded JSON value.
    source : str
        Used in messages (usually the file name).

    Raises
    ------
    FormationFileError
        Naming the problem and where it is.
    """
    dim = check_header(doc, source)
    vehicles = doc.get("vehicles")
    if not isinstance(vehicles, list):
        raise FormationFileError(f'{source}: "vehicles" must be a list of {{"id", "position"}} objects')
    table = _core.vehicle_table(vehicles, dim)  # one pass, or None for anything unusual
    if table is not None and within_bounds(table[1]):
        ids, positions = table
    else:
        ids, coords = _vehicle_columns(vehicles, source)
        positions = _positions(coords, dim, source)
    range_ids = _is_range(ids)
    int_ids = None if range_ids else _int_ids(ids)
    index = None if range_ids or int_ids is not None else _index(ids, source)
    links = doc.get("links", [])
    if not isinstance(links, list):
        raise FormationFileError(f'{source}: "links" must be a list of [id, id] pairs')
    if range_ids:
        idx = _range_links(links, len(ids))
    else:
        idx = None if int_ids is None else _int_links(links, int_ids)
    if idx is None:
        index = dict(zip(ids, range(len(ids)))) if index is None else index
        idx = links_to_index(links, index, where=f"{source}: links", duplicates=False)
    else:  # no id -> row dict to build (a tenth of a load at 10^6)
        check_pairs(idx, ids, f"{source}: links", duplicates=False)
    return parsed_document(doc, source, dim, ids, positions, idx)


def check_header(doc: Any, source: str) -> int:
    """The checks of a document before its vehicles (a JSON object, the format, the
    dim); the dim."""
    if not isinstance(doc, dict):
        raise FormationFileError(f"{source}: expected a JSON object at the top level, got {type(doc).__name__}")
    fmt = doc.get("format")
    if fmt != FORMAT:
        raise FormationFileError(f'{source}: "format" must be {FORMAT!r}, got {fmt!r}')
    dim = doc.get("dim")
    if isinstance(dim, bool) or not isinstance(dim, int) or dim not in (2, 3):
        raise FormationFileError(f'{source}: "dim" must be 2 or 3, got {dim!r}')
    return dim


def parsed_document(
    doc: dict[str, Any], source: str, dim: int, ids: list[Hashable], positions: np.ndarray, idx: np.ndarray
) -> ParsedFormation:
    """The checked vehicles and links with the document's other members, checked (the
    last checks of :func:`parse`, shared with the scanned tier of :func:`closeranks.io.reading.read`)."""
    name = doc.get("name")
    if name is not None and not isinstance(name, str):
        raise FormationFileError(f'{source}: "name" must be a string')
    kind = doc.get("kind")
    if kind is not None and not isinstance(kind, str):
        raise FormationFileError(f'{source}: "kind" must be a string, got {kind!r}')
    meta = doc.get("meta", {})
    if not isinstance(meta, dict):
        raise FormationFileError(f'{source}: "meta" must be an object')
    history = doc.get("history")
    if history is not None and not isinstance(history, list):
        raise FormationFileError(f'{source}: "history" must be a list of steps')
    directed = doc.get("directed", False)
    if not isinstance(directed, bool):
        raise FormationFileError(f'{source}: "directed" must be true or false, got {directed!r}')
    extra = {k: v for k, v in doc.items() if k not in _KNOWN_KEYS}
    _check_depth(extra, f"{source}: an unknown top-level key")
    return ParsedFormation(dim, ids, positions, idx, name, kind, meta, history, extra, source, directed)


#: Deepest nesting of lists and objects kept in "meta" and unknown keys (deeper data
#: would break copying and writing, which recurse).
MAX_DEPTH = 100


def _check_depth(value: Any, where: str) -> None:
    stack = [(value, 0)]
    while stack:
        v, depth = stack.pop()
        if isinstance(v, (dict, list)):
            if depth >= MAX_DEPTH:
                raise FormationFileError(f"{where} is nested more than {MAX_DEPTH} levels deep")
            stack.extend((x, depth + 1) for x in (v.values() if isinstance(v, dict) else v))


def _table(rows: list[Any], width: int, integers: bool) -> np.ndarray | None:
    """``rows`` as a (len(rows), width) array (int64 with ``integers``, else float64) when
    every row is a list of ``width`` ints (or, without ``integers``, ints and floats),
    else None. One pass in the core that checks each type exactly, because NumPy alone
    would read true as 1 and "0.5" as 0.5 (a third of a load at 10^6 vehicles as
    Python-level type checks and ``np.fromiter``)."""
    return _core.int_rows(rows, width) if integers else _core.float_rows(rows, width)


def _vehicle_columns(vehicles: list[Any], source: str) -> tuple[list[Hashable], list[Any]]:
    """The ids and the positions of the vehicle objects, as they are; refuses a vehicle
    that is not an object or lacks a key."""
    ids: list[Hashable] = []
    coords: list[Any] = []
    try:
        ids = [v["id"] for v in vehicles]
        coords = [v["position"] for v in vehicles]
    except (TypeError, KeyError):
        for i, v in enumerate(vehicles):
            if not isinstance(v, dict):
                raise FormationFileError(
                    f'{source}: vehicles[{i}] must be an object with "id" and "position"'
                ) from None
            for key in ("id", "position"):
                if key not in v:
                    raise FormationFileError(f'{source}: vehicles[{i}] has no "{key}"') from None
    return ids, coords


def within_bounds(positions: np.ndarray) -> bool:
    """Whether every coordinate is finite and within +-MAX_COORDINATE."""
    return positions.size == 0 or bool(np.isfinite(positions).all() and np.abs(positions).max() <= MAX_COORDINATE)


def _positions(coords: list[Any], dim: int, source: str) -> np.ndarray:
    arr = _table(coords, dim, integers=False)
    if arr is not None and within_bounds(arr):
        return arr
    for i, c in enumerate(coords):
        where = f"{source}: vehicles[{i}].position"
        if not isinstance(c, list) or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in c):
            raise FormationFileError(f"{where} must be a list of {dim} numbers, got {_short(c)}")
        if len(c) != dim:
            raise FormationFileError(f"{where} has {len(c)} coordinates; dim is {dim}")
        for x in c:
            try:
                finite = math.isfinite(float(x))
            except OverflowError:
                raise FormationFileError(f"{where} has a coordinate too large for a float: {_short(x)}") from None
            if not finite:
                raise FormationFileError(f"{where} has a non-finite coordinate (NaN or infinity): {c!r}")
            if abs(x) > MAX_COORDINATE:
                raise FormationFileError(
                    f"{where} has the coordinate {x:g}, beyond +-{MAX_COORDINATE:g}: lengths would overflow in "
                    "floating point; rescale the formation (another unit of length)"
                )
    raise FormationFileError(f"{source}: vehicle positions are malformed")


def _short(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (a coordinate may have 400 digits)."""
    try:
        text = repr(value)
    except ValueError:  # an int with more digits than repr allows
        text = f"<an integer of about {value.bit_length() * 0.30103:.0f} digits>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _index(ids: list[Any], source: str) -> dict[Hashable, int]:
    index: dict[Hashable, int] = {}
    for i, raw in enumerate(ids):
        vid = check_id(raw, f"{source}: vehicles[{i}].id")
        if vid in index:
            raise FormationFileError(
                f"{source}: vehicles[{i}]: duplicate vehicle id {vid!r} (also vehicles[{index[vid]}])"
            )
        index[vid] = i
    return index


def _is_range(ids: list[Any]) -> bool:
    """Ids exactly 0..n-1 as ints (the common file): valid and distinct, no per-id work."""
    return _core.is_index_range(ids)


def _range_links(links: list[Any], n: int) -> np.ndarray | None:
    """Links as row indices when every end is an int id in 0..n-1 (ids 0..n-1), in C
    loops; None when anything is off, so the element-wise path can name the entry."""
    return in_range(_table(links, 2, integers=True), n)


def in_range(ends: np.ndarray | None, n: int) -> np.ndarray | None:
    """The (m, 2) int ids ``ends`` as row indices when all are in 0..n-1 (ids 0..n-1)."""
    return None if ends is None or ((ends < 0) | (ends >= n)).any() else ends


def _int_ids(ids: list[Any]) -> np.ndarray | None:
    """Distinct int ids within 64 bits (a formation saved after losses) as an array; None
    for anything else, so :func:`_index` checks the ids one by one and names the problem."""
    if not set(map(type, ids)) <= {int}:
        return None
    try:
        arr: np.ndarray = np.fromiter(ids, dtype=np.int64, count=len(ids))
    except OverflowError:
        return None
    return distinct(arr)


def distinct(ids: np.ndarray) -> np.ndarray | None:
    """``ids`` (int64) when no two are equal, else None."""
    ordered = np.sort(ids)
    return None if (ordered[1:] == ordered[:-1]).any() else ids


def _int_links(links: list[Any], ids: np.ndarray) -> np.ndarray | None:
    """Links as row indices when every end is an int id of ``ids`` (distinct), by a
    binary search over the sorted ids instead of a dict lookup per end (four times
    faster at 10^6 vehicles); None when anything is off, so the element-wise path can
    name the entry."""
    return rows_of(_table(links, 2, integers=True), ids)


def rows_of(ends: np.ndarray | None, ids: np.ndarray | None) -> np.ndarray | None:
    """The (m, 2) int ids ``ends`` as rows of the distinct int64 ``ids``, by a binary
    search; None when an end is not one of them (or either is None)."""
    if ends is None or ids is None:
        return None
    if ids.size == 0:
        return None if ends.size else ends
    order = np.argsort(ids)
    ordered = ids[order]
    at = np.minimum(np.searchsorted(ordered, ends), ids.size - 1)
    return order[at] if (ordered[at] == ends).all() else None


@contextmanager
def bulk() -> Iterator[None]:
    """Pause the cyclic garbage collector while a big document is built, decoded or
    encoded: its millions of small lists and dicts hold no cycles, and the collector's
    passes over them took more than half of a load at 10^6 vehicles.

    Examples
    --------
    >>> import gc
    >>> with bulk():
    ...     gc.isenabled()
    False
    >>> gc.isenabled()
    True
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()
