"""Reading a formation file (``closeranks.formation/1``): the bytes, at most
:data:`MAX_FILE_SIZE` of them, decoded and parsed by :func:`closeranks.io.fileformat.parse`
into a :class:`~closeranks.io.fileformat.ParsedFormation`, in tiers from the fastest.

Big files are decoded by orjson (a C JSON library, several times faster than the
standard one) with the cyclic garbage collector paused
(:func:`closeranks.io.fileformat.bulk`). The standard decoder stays the judge of what
orjson refuses or reads differently (integers beyond 64 bits, which orjson reads as
floats; nesting between the two libraries' limits), so every file is accepted or
refused exactly as by the standard library, with the same messages.

Before both, a file of the common shape (plain integer ids and numbers, nothing
unusual) is read in a first tier: the core scans its ``"vehicles"`` and ``"links"``
straight from the bytes into arrays (:func:`closeranks._core.scan_formation`, without
a Python object per vehicle or link) and orjson decodes only the rest. Anything that
tier does not take as it is (a string id, an escaped key, a check that fails) goes to
the tiers above, unchanged, so it alone never decides a refusal or its message.
"""

from __future__ import annotations

import json
import os
from collections.abc import Hashable
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from .. import _core
from ..errors import FormationError, FormationFileError
from .checks import check_pairs
from .fileformat import (
    ParsedFormation,
    bulk,
    check_header,
    distinct,
    in_range,
    parse,
    parsed_document,
    rows_of,
    within_bounds,
)

__all__ = ["MAX_FILE_SIZE", "read"]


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
        dim = check_header(doc, source)
    except (orjson.JSONDecodeError, FormationFileError):
        return None
    positions = positions if ids.size else positions.reshape(0, dim)
    if positions.shape[1] != dim or not within_bounds(positions):
        return None
    idx = in_range(ends, ids.size) if range_ids else rows_of(ends, distinct(ids))
    if idx is None:
        return None
    id_list: list[Hashable] = ids.tolist()
    try:
        check_pairs(idx, id_list, f"{source}: links", duplicates=False)
        parsed = parsed_document(doc, source, dim, id_list, positions, idx)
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
