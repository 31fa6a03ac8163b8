"""The checks of vehicle ids and links, shared by formation documents and formations
built in memory: which exception classes a refusal raises (:class:`Refusals`), an id
(:func:`check_id`), and links mapped to row indices and checked (:func:`links_to_index`,
:func:`check_pairs`), every refusal naming the offending entry. Documents are parsed by
:mod:`closeranks.io.fileformat`; ``Formation(...)`` and ``add_links`` check with
:data:`MEMORY_ERRORS`.
"""

from __future__ import annotations

from collections.abc import Collection, Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import FormationError, FormationFileError, InvalidLinkError, UnknownVehicleError

__all__ = [
    "Refusals",
    "FILE_ERRORS",
    "MEMORY_ERRORS",
    "check_id",
    "check_pairs",
    "links_to_index",
]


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


def is_id(value: object) -> bool:
    """Is ``value`` of a vehicle id's type (int or str, not bool)? A lookup by any other
    value finds nothing: ``True`` and ``1.0`` would otherwise name vehicle ``1``."""
    return isinstance(value, (int, str, np.integer)) and not isinstance(value, bool)


def check_id(value: object, where: str, errors: Refusals = FILE_ERRORS) -> Hashable:
    """Return ``value`` if it is a valid vehicle id (int or str, not bool), else raise."""
    if not is_id(value):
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
            if not is_id(end):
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
