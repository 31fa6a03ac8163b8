"""The array-level save path (orjson numbers spliced into records by the core) writes
the very text orjson writes for the per-vehicle records, and save -> load gives back the
same formation, whatever the ids, dimension, direction and free data."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import orjson
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import closeranks as cr
from closeranks import _core
from closeranks.io import writer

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
