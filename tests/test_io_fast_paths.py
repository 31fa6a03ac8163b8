"""The array-level save path (orjson numbers spliced into records by the core) writes
the very text orjson writes for the per-vehicle records, and save -> load gives back the
same formation, whatever the ids, dimension, direction and free data."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import closeranks as cr
from closeranks import _core
from closeranks.io import checks, reading, writer

#: Formations above this many vehicles are written compact, by the array-level path; the
#: tests lower the threshold (the real one is tested in test_fileformat_fast.py).
SMALL = 50
N = SMALL + 7


@pytest.fixture(autouse=True)
def _small_threshold(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(writer, "COMPACT_ABOVE", SMALL)


@functools.cache
def _arrays(dim: int) -> tuple[np.ndarray, np.ndarray]:
    _, pos, links = cr.henneberg(N, dim, seed=11, history=False).to_arrays()
    return pos, links


def _formation(case: str) -> cr.Formation:
    pos, links = _arrays(3 if case == "3d" else 2)
    ids: list | None = None
    if case == "gapped negative ints":
        ids = [7 * i - 5000 for i in range(N)]
    elif case == "ints near 2**63":
        ids = [2**63 - 1 - i for i in range(N)]
    elif case == "an int beyond 64 bits":
        ids = [2**64, *range(1, N)]
    elif case == "strings":
        ids = [f"v{i}" for i in range(N)]
    f = cr.Formation(pos, links, ids=ids, directed=case == "directed", name="n", meta={"k": [1, 2.5]})
    if case == "dead slots":
        for v in (3, N // 2, N - 1):
            f.remove_vehicle(v)
    if case == "history and unknown keys":
        f = cr.Formation.from_dict({**f.to_dict(), "history": [{"step": "x"}], "zz": {"a": None}})
    return f


CASES = [
    "range",
    "gapped negative ints",
    "ints near 2**63",
    "an int beyond 64 bits",
    "strings",
    "3d",
    "directed",
    "dead slots",
    "history and unknown keys",
]


@pytest.mark.parametrize("case", CASES)
def test_records_are_the_text_orjson_writes(case: str) -> None:
    f = _formation(case)
    arrays = f.to_arrays()
    fast = writer.encoded_members(*arrays)
    plain = writer.document_members(*arrays)
    if case in ("strings", "an int beyond 64 bits"):  # the per-vehicle path, unchanged
        assert fast == plain
        return
    assert all(isinstance(member, writer.JsonText) for member in fast)
    assert [bytes(member) for member in fast] == [orjson.dumps(member) for member in plain]


@pytest.mark.parametrize("case", CASES)
def test_save_writes_the_document_and_loads_back(case: str, tmp_path: Path) -> None:
    f = _formation(case)
    path = tmp_path / "f.json"
    f.save(path)
    assert path.read_text(encoding="utf-8").count("\n") == 1  # compact
    assert json.loads(path.read_text(encoding="utf-8")) == f.to_dict()
    g = cr.Formation.load(path)
    assert g.to_dict() == f.to_dict()
    assert g.is_rigid() == f.is_rigid() and g.directed == f.directed


def test_splicing_refuses_mismatched_arrays() -> None:
    with pytest.raises(cr.FormationError, match="3 coordinates for 2 ids in dimension 2"):
        _core.json_vehicles(b"[1,2]", b"[0.5,1,2]", 2)
    with pytest.raises(cr.FormationError, match="3 values do not make pairs"):
        _core.json_pairs(b"[1,2,3]")
    with pytest.raises(cr.FormationError, match="expected a flat JSON array"):
        _core.json_pairs(b"1,2")
    assert _core.json_vehicles(b"[]", b"[]", 3) == b"[]" and _core.json_pairs(b"[]") == b"[]"


_ID = st.one_of(st.integers(-(2**70), 2**70), st.text(max_size=4))
_COORD = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e149, max_value=1e149)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    ids=st.lists(_ID, min_size=0, max_size=12, unique=True),
    dim=st.sampled_from([2, 3]),
    seed=st.integers(0, 2**16),
    directed=st.booleans(),
    data=st.data(),
)
def test_random_formations_round_trip_on_both_paths(
    ids: list, dim: int, seed: int, directed: bool, data: st.DataObject, tmp_path: Path
) -> None:
    n = len(ids)
    pos = np.array(data.draw(st.lists(st.lists(_COORD, min_size=dim, max_size=dim), min_size=n, max_size=n)))
    rng = np.random.default_rng(seed)
    pairs = [(a, b) for a in range(n) for b in range(n) if a != b and rng.random() < 0.3]
    seen: set[frozenset[int]] = set()
    links = [(ids[a], ids[b]) for a, b in pairs if not (frozenset((a, b)) in seen or seen.add(frozenset((a, b))))]
    f = cr.Formation(dict(zip(ids, pos.reshape(n, dim))), links, dim=dim, directed=directed, meta={"s": seed})
    path = tmp_path / "f.json"
    with pytest.MonkeyPatch.context() as mp:
        for threshold in (1000, -1):  # indented; compact and array-level
            mp.setattr(writer, "COMPACT_ABOVE", threshold)
            f.save(path)
            assert json.loads(path.read_text(encoding="utf-8")) == f.to_dict()
            g = cr.Formation.load(path)
            assert g.to_dict() == f.to_dict()
            assert g.to_arrays()[1].tobytes() == f.to_arrays()[1].tobytes()
            assert [type(v) for v in g.vehicles] == [type(v) for v in f.vehicles]


def _document(n: int = 12, gapped: bool = False, **changes: Any) -> dict[str, Any]:
    """A valid document of ``n`` vehicles (ids 0..n-1, or with ``gapped`` 3i + 1, as a
    formation saved after losses; a path of links), then ``changes``."""
    vid = (lambda i: 3 * i + 1) if gapped else (lambda i: i)
    doc: dict[str, Any] = {
        "format": "closeranks.formation/1",
        "dim": 2,
        "vehicles": [{"id": vid(i), "position": [float(i), 0.5 * i]} for i in range(n)],
        "links": [[vid(i), vid(i + 1)] for i in range(n - 1)],
    }
    for path, value in changes.items():  # "vehicles.11.position": [...]
        *keys, last = path.split(".")
        target: Any = doc
        for k in keys:
            target = target[int(k)] if isinstance(target, list) else target[k]
        if isinstance(target, list):
            target[int(last)] = value
        else:
            target[last] = value
    return doc


# Corrupted files, the bad entry late in the file (the array-level passes stop there
# and hand over to the element-wise walk), and the message that names it.
CORRUPTED = {
    "bool coordinate": (
        _document(**{"vehicles.11.position": [1.0, True]}),
        "vehicles[11].position must be a list of 2 numbers, got [1.0, True]",
    ),
    "string coordinate": (
        _document(**{"vehicles.11.position": [1.0, "2"]}),
        "vehicles[11].position must be a list of 2 numbers",
    ),
    "three coordinates": (
        _document(**{"vehicles.11.position": [1.0, 2.0, 3.0]}),
        "vehicles[11].position has 3 coordinates; dim is 2",
    ),
    "coordinate beyond the bound": (
        _document(**{"vehicles.11.position": [1e200, 0.0]}),
        "vehicles[11].position has the coordinate 1e+200, beyond +-1e+150",
    ),
    "integer coordinate too large for a float": (
        _document(**{"vehicles.11.position": [10**400, 0]}),
        "vehicles[11].position has a coordinate too large for a float",
    ),
    "vehicle that is a list": (
        _document(**{"vehicles.11": [11, [0.0, 0.0]]}),
        'vehicles[11] must be an object with "id" and "position"',
    ),
    "vehicle without a position": (_document(**{"vehicles.11": {"id": 11}}), 'vehicles[11] has no "position"'),
    "bool id": (_document(**{"vehicles.11.id": True}), "vehicles[11].id: vehicle id True is a bool"),
    "duplicate id": (_document(**{"vehicles.11.id": 3}), "vehicles[11]: duplicate vehicle id 3 (also vehicles[3])"),
    "link with a bool end": (
        _document(**{"links.10": [10, True]}),
        "links[10]: link [10, True] names vehicle True, a bool",
    ),
    "link with a float end": (
        _document(**{"links.10": [10, 11.0]}),
        "links[10]: link [10, 11.0] names vehicle 11.0, a float",
    ),
    "link to a missing vehicle": (
        _document(**{"links.10": [10, 12]}),
        "links[10]: link [10, 12] names vehicle 12, which does not exist",
    ),
    "negative link end": (
        _document(**{"links.10": [-1, 10]}),
        "links[10]: link [-1, 10] names vehicle -1, which does not exist",
    ),
    "link of three": (_document(**{"links.10": [9, 10, 11]}), "links[10]: a link is a pair [id, id], got [9, 10, 11]"),
    "self-link": (_document(**{"links.10": [10, 10]}), "links[10]: self-link of vehicle 10"),
    "duplicated link": (_document(**{"links.10": [3, 2]}), "links[10]: duplicated link [3, 2] (also links[2])"),
    "gapped ids, a duplicate": (
        _document(gapped=True, **{"vehicles.11.id": 4}),
        "vehicles[11]: duplicate vehicle id 4 (also vehicles[1])",
    ),
    "gapped ids, a string id": (
        _document(gapped=True, **{"vehicles.11.id": "x"}),
        "links[10]: link [31, 34] names vehicle 34, which does not exist",
    ),
    "gapped ids, a link to a missing vehicle": (
        _document(gapped=True, **{"links.10": [31, 35]}),
        "links[10]: link [31, 35] names vehicle 35, which does not exist",
    ),
    "gapped ids, a bool end": (
        _document(gapped=True, **{"links.10": [True, 31]}),
        "links[10]: link [True, 31] names vehicle True, a bool",
    ),
    "gapped ids, a self-link": (_document(gapped=True, **{"links.10": [31, 31]}), "links[10]: self-link of vehicle 31"),
    "gapped ids, a duplicated link": (
        _document(gapped=True, **{"links.10": [10, 7]}),
        "links[10]: duplicated link [10, 7] (also links[2])",
    ),
    "gapped ids, an id beyond 64 bits": (
        _document(gapped=True, **{"vehicles.11.id": 2**64, "links.10": [31, 2**64]}),
        None,
    ),
    "valid, gapped ids": (_document(gapped=True), None),
    "valid, ids out of order": (_document(**{"vehicles.0.id": 11, "vehicles.11.id": 0}), None),
    "valid, integer coordinates and extra keys": (
        _document(**{"vehicles.5": {"id": 5, "position": [5, -2], "x": 1}}),
        None,
    ),
}


def _outcome(path: Path) -> tuple[str, Any]:
    try:
        f = cr.Formation.load(path)
    except cr.FormationFileError as exc:
        return "refused", str(exc)
    ids, pos, links = f.to_arrays()
    return "loaded", (ids, pos.tobytes(), links.tolist())


@pytest.mark.parametrize("name", list(CORRUPTED))
def test_corrupted_files_are_refused_as_by_the_element_walk(name: str, tmp_path: Path) -> None:
    doc, message = CORRUPTED[name]
    path = tmp_path / "f.json"
    path.write_text(json.dumps(doc))
    fast = _outcome(path)
    if message is None:  # the links mapped to rows as the id -> row dict maps them
        assert fast[0] == "loaded"
        index = {v["id"]: i for i, v in enumerate(doc["vehicles"])}
        np.testing.assert_array_equal(reading.read(path).links, checks.links_to_index(doc["links"], index))
    else:
        assert fast[0] == "refused" and fast[1].startswith(f"{path}: {message}")
    with pytest.MonkeyPatch.context() as mp:  # the passes of the core replaced by plain Python
        mp.setattr(_core, "scan_formation", lambda data: None)  # the tier before the decoded lists
        mp.setattr(_core, "vehicle_table", lambda vehicles, dim: None)
        mp.setattr(_core, "float_rows", lambda rows, width: _python_rows(rows, width, {float, int}, np.float64))
        mp.setattr(_core, "int_rows", lambda rows, width: _python_rows(rows, width, {int}, np.int64))
        mp.setattr(
            _core,
            "is_index_range",
            lambda ids: [type(i) for i in ids] == [int] * len(ids) and ids == [*range(len(ids))],
        )
        assert _outcome(path) == fast


def _python_rows(rows: list[Any], width: int, types: set[type], dtype: type) -> np.ndarray | None:
    """What the core's row passes compute, element by element."""
    if not all(type(r) is list and len(r) == width and all(type(x) in types for x in r) for r in rows):
        return None
    try:
        return np.array(rows, dtype=dtype).reshape(len(rows), width)
    except OverflowError:
        return None
