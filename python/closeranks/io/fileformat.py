"""The formation file format ``closeranks.formation/1`` (JSON): reading, parsing and validation.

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
:class:`~closeranks.Formation`. Files are written by :func:`closeranks.io.writer.write_document`, through
the atomic writer of :mod:`closeranks.io.atomic`.

Validation works on whole arrays first (a million vehicles load in seconds) and only
walks element by element to *locate* a problem once it knows there is one, so every
refusal names the problem and where it is (``vehicles[3].position``, ``links[7]``).

Big files are decoded and encoded by orjson (a C JSON library, several times faster
than the standard one) with the cyclic garbage collector paused (:func:`bulk`). The
standard decoder stays the judge of what orjson refuses or reads differently (integers
beyond 64 bits, which orjson reads as floats; nesting between the two libraries'
limits), so every file is accepted or refused exactly as by the standard library,
with the same messages.

Before both, a file of the common shape (plain integer ids and numbers, nothing
unusual) is read in a first tier: the core scans its ``"vehicles"`` and ``"links"``
straight from the bytes into arrays (:func:`closeranks._core.scan_formation`, without
a Python object per vehicle or link) and orjson decodes only the rest. Anything that
tier does not take as it is (a string id, an escaped key, a check that fails) goes to
the tiers above, unchanged, so it alone never decides a refusal or its message.
"""

from __future__ import annotations

import gc
import json
import math
import os
from collections.abc import Collection, Hashable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from .. import _core
from ..errors import FormationError, FormationFileError, InvalidLinkError, UnknownVehicleError
from ..validation import MAX_COORDINATE

__all__ = [
    "FORMAT",
    "MAX_FILE_SIZE",
    "ParsedFormation",
    "Refusals",
    "FILE_ERRORS",
    "MEMORY_ERRORS",
    "parse",
    "read",
    "bulk",
    "check_id",
    "check_pairs",
    "links_to_index",
]

FORMAT = "closeranks.formation/1"
_KNOWN_KEYS = {"format", "dim", "vehicles", "links", "name", "kind", "meta", "history", "directed"}


@dataclass(frozen=True)
class Refusals:
    """The exception classes a validator raises: a document (a file, or a dict read as
    one) is refused with :class:`FormationFileError`; links and ids given in memory
    (``Formation(...)``, ``add_links``) with the classes of in-memory errors."""

    malformed: type[FormationError]
    unknown_vehicle: type[FormationError]
    invalid_link: type[FormationError]


#: Refusals of documents.
FILE_ERRORS = Refusals(FormationFileError, FormationFileError, FormationFileError)
#: Refusals of links and ids given in memory.
MEMORY_ERRORS = Refusals(FormationError, UnknownVehicleError, InvalidLinkError)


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


def check_id(value: object, where: str, errors: Refusals = FILE_ERRORS) -> Hashable:
    """Return ``value`` if it is a valid vehicle id (int or str, not bool), else raise."""
    if isinstance(value, bool) or not isinstance(value, (int, str, np.integer)):
        raise errors.malformed(
            f"{where}: vehicle id {value!r} is a {type(value).__name__}; ids are integers or strings"
        )
    return int(value) if isinstance(value, np.integer) else value


def links_to_index(
    links: Any,
    index: dict[Hashable, int],
    where: str = "links",
    *,
    indices: bool = False,
    duplicates: bool = True,
    errors: Refusals = FILE_ERRORS,
) -> np.ndarray:
    """Map links to an (m, 2) array of row indices, validating every pair.

    With ``indices=True`` the links are already row indices (an integer array, as
    :meth:`Formation.to_arrays` gives them) and are only range-checked; otherwise they
    are pairs of ids. Refuses malformed pairs, unknown vehicles, self-links and
    duplicated links (in either orientation), naming the offending entry. With
    ``duplicates=False`` the (sorting) duplicate check is left to the caller: the core
    refuses duplicates, and :func:`check_pairs` then names the entry. ``errors`` says
    which exception classes to raise (:data:`FILE_ERRORS` or :data:`MEMORY_ERRORS`).
    """
    if indices:
        arr = np.asarray(links)
        if arr.size == 0:
            arr = arr.reshape(0, 2)
        if arr.dtype.kind not in "iu" or arr.ndim != 2 or arr.shape[1] != 2:
            raise errors.malformed(
                f"{where}: expected an (m, 2) integer array of row indices, got {arr.dtype} {arr.shape}"
            )
        idx = arr.astype(np.int64, copy=False)
        bad = np.flatnonzero((idx < 0).any(axis=1) | (idx >= len(index)).any(axis=1))
        if bad.size:
            i = int(bad[0])
            raise errors.unknown_vehicle(
                f"{where}[{i}]: link {arr[i].tolist()} names a row that does not exist ({len(index)} vehicles)"
            )
    else:
        try:
            pairs = links.tolist() if isinstance(links, np.ndarray) else list(links)
        except TypeError:
            raise errors.malformed(f"{where}: expected a list of [id, id] pairs") from None
        idx = _pairs_via_dict(pairs, index, where, errors)
    check_pairs(idx, index, where, duplicates=duplicates, errors=errors)
    return idx


def _pairs_via_dict(pairs: Sequence[Any], index: dict[Hashable, int], where: str, errors: Refusals) -> np.ndarray:
    out = np.empty((len(pairs), 2), dtype=np.int64)
    for i, pair in enumerate(pairs):
        if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
            raise errors.malformed(f"{where}[{i}]: a link is a pair [id, id], got {pair!r}")
        a, b = pair
        for end in (a, b):
            # 1.0 == 1 and True == 1 as dict keys: refuse such ends by type, not by lookup
            if isinstance(end, bool) or not isinstance(end, (int, str, np.integer)):
                raise errors.malformed(
                    f"{where}[{i}]: link {list(pair)!r} names vehicle {end!r}, a {type(end).__name__}; ids are integers or strings"
                )
            if end not in index:
                raise errors.unknown_vehicle(
                    f"{where}[{i}]: link {list(pair)!r} names vehicle {end!r}, which does not exist"
                )
        out[i, 0] = index[a]
        out[i, 1] = index[b]
    return out


def check_pairs(
    idx: np.ndarray, index: Collection[Hashable], where: str, duplicates: bool = True, errors: Refusals = FILE_ERRORS
) -> None:
    """Refuse self-links and (with ``duplicates``) duplicated links in an (m, 2) index
    array; ``index`` holds the ids in row order (a list, or a dict id -> row)."""
    if idx.shape[0] == 0:
        return
    ids = None
    selfs = np.flatnonzero(idx[:, 0] == idx[:, 1])
    if selfs.size:
        i = int(selfs[0])
        ids = ids or list(index)
        raise errors.invalid_link(f"{where}[{i}]: self-link of vehicle {ids[idx[i, 0]]!r}")
    if not duplicates:
        return
    lo = np.minimum(idx[:, 0], idx[:, 1])
    hi = np.maximum(idx[:, 0], idx[:, 1])
    key = lo * (len(index) + 1) + hi
    order = np.argsort(key, kind="stable")
    dup = np.flatnonzero(key[order][1:] == key[order][:-1])
    if dup.size:
        first, second = sorted((int(order[dup[0]]), int(order[dup[0] + 1])))
        ids = list(index)
        a, b = ids[idx[second, 0]], ids[idx[second, 1]]
        short = where.rsplit(": ", 1)[-1]  # "links", without the file name again
        raise errors.invalid_link(f"{where}[{second}]: duplicated link [{a!r}, {b!r}] (also {short}[{first}])")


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
    dim = _header(doc, source)
    vehicles = doc.get("vehicles")
    if not isinstance(vehicles, list):
        raise FormationFileError(f'{source}: "vehicles" must be a list of {{"id", "position"}} objects')
    table = _core.vehicle_table(vehicles, dim)  # one pass, or None for anything unusual
    if table is not None and _within_bounds(table[1]):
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
    return _document(doc, source, dim, ids, positions, idx)


def _header(doc: Any, source: str) -> int:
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


def _document(
    doc: dict[str, Any], source: str, dim: int, ids: list[Hashable], positions: np.ndarray, idx: np.ndarray
) -> ParsedFormation:
    """The checked vehicles and links with the document's other members, checked (the
    last checks of :func:`parse`, shared with the scanned tier of :func:`read`)."""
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


def _within_bounds(positions: np.ndarray) -> bool:
    """Whether every coordinate is finite and within +-MAX_COORDINATE."""
    return positions.size == 0 or bool(np.isfinite(positions).all() and np.abs(positions).max() <= MAX_COORDINATE)


def _positions(coords: list[Any], dim: int, source: str) -> np.ndarray:
    arr = _table(coords, dim, integers=False)
    if arr is not None and _within_bounds(arr):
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
    return _in_range(_table(links, 2, integers=True), n)


def _in_range(ends: np.ndarray | None, n: int) -> np.ndarray | None:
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
    return _distinct(arr)


def _distinct(ids: np.ndarray) -> np.ndarray | None:
    """``ids`` (int64) when no two are equal, else None."""
    ordered = np.sort(ids)
    return None if (ordered[1:] == ordered[:-1]).any() else ids


def _int_links(links: list[Any], ids: np.ndarray) -> np.ndarray | None:
    """Links as row indices when every end is an int id of ``ids`` (distinct), by a
    binary search over the sorted ids instead of a dict lookup per end (four times
    faster at 10^6 vehicles); None when anything is off, so the element-wise path can
    name the entry."""
    return _rows_of(_table(links, 2, integers=True), ids)


def _rows_of(ends: np.ndarray | None, ids: np.ndarray | None) -> np.ndarray | None:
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


#: Largest formation file :func:`read` reads by default (bytes): 1 GiB, about ten
#: million vehicles. Anything longer (an input that never ends, such as a link to
#: /dev/zero) is refused once this much has been read; ``max_size`` raises the limit.
MAX_FILE_SIZE = 1 << 30


def read(path: str | os.PathLike[str], *, max_size: int = MAX_FILE_SIZE) -> ParsedFormation:
    """Read and validate a formation file.

    Parameters
    ----------
    path : path-like
    max_size : int
        Refuse a file longer than this many bytes (default :data:`MAX_FILE_SIZE`); at
        most ``max_size + 1`` bytes are ever read.

    Raises
    ------
    FormationFileError
        If the file cannot be read, is longer than ``max_size``, is not JSON (or nests
        too deeply), or is not a valid formation.
    """
    p = Path(path)
    if isinstance(max_size, bool) or not isinstance(max_size, (int, np.integer)) or max_size < 1:
        raise FormationError(f"max_size must be a positive number of bytes, got {max_size!r}")
    try:
        with open(p, "rb") as fh:
            data = fh.read(int(max_size) + 1)
    except FileNotFoundError:
        raise FormationFileError(f"{p}: no such file") from None
    except OSError as exc:
        raise FormationFileError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if len(data) > max_size:
        raise FormationFileError(
            f"{p}: longer than {int(max_size)} bytes, the limit on a formation file "
            "(raise it with max_size=, on the command line --max-input-size)"
        )
    with bulk():
        fast = _parse_scanned(data, str(p))
        if fast is None:
            fast = _parse_fast(data, str(p))
        return fast if fast is not None else parse(_decode_standard(data, p), source=str(p))


#: Nesting that orjson reads but the standard decoder (recursion limit 1000) may refuse.
_STANDARD_DEPTH = 900
#: Floats this large may be integers that orjson read as floats (beyond 64 bits).
_INT64_LIMIT = 2.0**63


def _parse_scanned(data: bytes, source: str) -> ParsedFormation | None:
    """The document as :func:`parse` makes it, its vehicles and links scanned from the
    bytes by the core and only the rest decoded by orjson (under a third of the time at 10^6
    vehicles); None where the other tiers must decide: the text is not of the plain
    common shape, or a check fails (they name the problem)."""
    scanned = _core.scan_formation(data)
    if scanned is None:
        return None
    rest, ids, positions, ends, range_ids = scanned
    try:
        doc = orjson.loads(rest)
        dim = _header(doc, source)
    except (orjson.JSONDecodeError, FormationFileError):
        return None
    positions = positions if ids.size else positions.reshape(0, dim)
    if positions.shape[1] != dim or not _within_bounds(positions):
        return None
    idx = _in_range(ends, ids.size) if range_ids else _rows_of(ends, _distinct(ids))
    if idx is None:
        return None
    id_list: list[Hashable] = ids.tolist()
    try:
        check_pairs(idx, id_list, f"{source}: links", duplicates=False)
        parsed = _document(doc, source, dim, id_list, positions, idx)
    except FormationFileError:
        return None
    return None if _read_differently([parsed.meta, parsed.history, parsed.extra]) else parsed


def _parse_fast(data: bytes, source: str) -> ParsedFormation | None:
    """The document as :func:`parse` makes it from orjson's decoding; None where the
    standard decoder must decide (orjson refuses the text, a refusal is to be named, or
    orjson may have read the text differently)."""
    try:
        doc = orjson.loads(data)
    except orjson.JSONDecodeError:
        return None
    try:
        parsed = parse(doc, source)
    except FormationFileError:
        return None
    if parsed.positions.size and np.abs(parsed.positions).max() >= _INT64_LIMIT:
        return None
    return None if _read_differently([parsed.meta, parsed.history, parsed.extra]) else parsed


def _read_differently(value: Any) -> bool:
    """Whether the free data (meta, history, unknown keys) holds what orjson may decode
    otherwise than the standard library: a float of 2^63 or more (an integer literal
    beyond 64 bits becomes a float), or nesting near the standard decoder's limit."""
    stack = [(value, 0)]
    while stack:
        v, depth = stack.pop()
        if isinstance(v, (dict, list)):
            if depth >= _STANDARD_DEPTH:
                return True
            stack.extend((x, depth + 1) for x in (v.values() if isinstance(v, dict) else v))
        elif isinstance(v, float) and abs(v) >= _INT64_LIMIT:
            return True
    return False


def _decode_standard(data: bytes, p: Path) -> Any:
    """The standard library's decoding, which names every refusal."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FormationFileError(f"{p}: not UTF-8 text (byte {exc.start})") from None
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise FormationFileError(f"{p}: not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise FormationFileError(f"{p}: not a formation: JSON nested too deeply") from None
    except ValueError as exc:
        raise FormationFileError(f"{p}: {exc}") from None


def _refuse_constant(name: str) -> float:
    raise ValueError(f"non-finite number {name} in the file (coordinates must be finite)")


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
