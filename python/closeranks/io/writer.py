"""Writing formation documents (``closeranks.formation/1``): the members from a
formation's arrays, and the document written atomically, indented for people and
compact above :data:`COMPACT_ABOVE` vehicles, big members encoded by orjson (with
integer ids: orjson's text of the flat arrays, spliced into records by the core)
(:mod:`closeranks.io.reading` reads them back)."""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np
import orjson

from .. import _core
from ..errors import FormationFileError
from . import atomic
from .fileformat import bulk

__all__ = ["COMPACT_ABOVE", "JsonText", "document_members", "encoded_members", "write_document"]

#: Documents with more vehicles than this are written compact (no indentation).
COMPACT_ABOVE = 10_000


def document_members(ids: list[Any], positions: np.ndarray, links: np.ndarray) -> tuple[list[Any], list[Any]]:
    """The ``"vehicles"`` and ``"links"`` of a document, from a formation's arrays (ids,
    (n, dim) positions, (m, 2) row indices).

    Examples
    --------
    >>> document_members(["a", "b"], np.array([[0.0, 0.0], [1.0, 0.5]]), np.array([[0, 1]]))
    ([{'id': 'a', 'position': [0.0, 0.0]}, {'id': 'b', 'position': [1.0, 0.5]}], [['a', 'b']])
    """
    vehicles = [{"id": vid, "position": p} for vid, p in zip(ids, positions.tolist())]
    id_array = np.empty(len(ids), dtype=object)
    id_array[:] = ids
    return vehicles, id_array[links].tolist()


class JsonText(bytes):
    """A member of a document that is JSON text already (UTF-8); written as it is."""


def encoded_members(ids: list[Any], positions: np.ndarray, links: np.ndarray) -> tuple[Any, Any]:
    """:func:`document_members` for :func:`write_document`: above :data:`COMPACT_ABOVE`
    vehicles with integer ids (within 64 bits) and finite positions, as
    :class:`JsonText`, made from the arrays without a Python object per vehicle or link
    (the per-vehicle records took most of a save at 10^6): orjson writes the numbers of
    flat arrays (in C) and the core splices them into records. The same JSON values
    either way, and the same text as orjson writes for the records.

    Examples
    --------
    >>> n = COMPACT_ABOVE + 1
    >>> vehicles, links = encoded_members(list(range(10, 10 + n)), np.zeros((n, 2)), np.array([[0, 1]]))
    >>> bytes(vehicles[:40]), bytes(links)
    (b'[{"id":10,"position":[0.0,0.0]},{"id":11', b'[[10,11]]')
    """
    id_array = _int_ids(ids) if len(ids) > COMPACT_ABOVE else None
    if id_array is None or not np.isfinite(positions).all():
        return document_members(ids, positions, links)
    numeric = orjson.OPT_SERIALIZE_NUMPY
    flat = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1)
    dim = positions.shape[1]
    vehicles = _core.json_vehicles(orjson.dumps(id_array, option=numeric), orjson.dumps(flat, option=numeric), dim)
    ends = np.ascontiguousarray(links, dtype=np.int64).reshape(-1)
    pairs = _core.json_pairs(orjson.dumps(id_array[ends], option=numeric))
    return JsonText(vehicles), JsonText(pairs)


def _int_ids(ids: list[Any]) -> np.ndarray | None:
    """The ids as an int64 array when they are all ints (not bools) within 64 bits, else None."""
    if not set(map(type, ids)) <= {int}:
        return None
    try:
        return np.fromiter(ids, dtype=np.int64, count=len(ids))
    except OverflowError:
        return None


def write_document(path: str | os.PathLike[str], doc: dict[str, Any]) -> None:
    """Write a formation document to ``path`` atomically: indented for people, compact
    above :data:`COMPACT_ABOVE` vehicles, with the vehicles and links encoded by orjson
    (ten times faster than the standard encoder; it writes the shortest text that reads
    back as the same float). The vehicles and links may be JSON text already
    (:func:`encoded_members`). Everything is encoded before the file is created."""
    vehicles = doc.get("vehicles", ())
    if not isinstance(vehicles, JsonText) and len(vehicles) <= COMPACT_ABOVE:
        atomic.write_json(path, doc, indent=1)
        return
    with bulk():
        pieces = [b"{"]
        for k, v in doc.items():
            pieces += [b", " if len(pieces) > 1 else b"", json.dumps(k).encode(), b": ", _encode_value(path, k, v)]
        pieces.append(b"}\n")
    with atomic.open_atomic(path, "wb") as fh:
        fh.writelines(pieces)


def _encode_value(path: str | os.PathLike[str], key: str, value: Any) -> bytes:
    """``value`` of the member ``key`` in JSON. The vehicles and links (finite floats,
    ids and pairs of ids) go through orjson, unless it refuses them (an id beyond 64
    bits); everything else through the standard encoder, which refuses NaN and
    infinity (orjson would write them as null)."""
    if isinstance(value, JsonText):
        return value
    if key in ("vehicles", "links"):
        try:
            return orjson.dumps(value)
        except orjson.JSONEncodeError:
            pass
    try:
        return json.dumps(value, allow_nan=False).encode()
    except (TypeError, ValueError, RecursionError) as exc:
        raise FormationFileError(f"{os.fspath(path)}: cannot be written as JSON: {exc}") from None
