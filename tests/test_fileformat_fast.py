"""The fast file path (orjson, array-level ids, the garbage collector paused) reads and
writes exactly what the standard library path does: same documents accepted, same
refusals with the same messages, positions bit for bit, ids with their types."""

from __future__ import annotations

import gc
import json
import math
from pathlib import Path

import numpy as np
import orjson
import pytest

import closeranks as cr
from closeranks.io import fileformat, writer

HEAD = '{"format": "closeranks.formation/1", "dim": 2, '
TRIANGLE = '"vehicles": [{"id": 0, "position": [0, 0]}, {"id": 1, "position": [1, 0]}, {"id": 2, "position": [0, 1]}], "links": [[0, 1], [1, 2], [0, 2]]'


def _triangle_with(vehicle_ids: tuple[str, str, str] = ("0", "1", "2"), extra: str = "") -> str:
    a, b, c = vehicle_ids
    return (
        HEAD
        + f'"vehicles": [{{"id": {a}, "position": [0, 0]}}, {{"id": {b}, "position": [1, 0]}}, {{"id": {c}, "position": [0, 1]}}], '
        + f'"links": [[{a}, {b}], [{b}, {c}], [{a}, {c}]]'
        + extra
        + "}"
    )


# Texts on which orjson and the standard decoder differ, or that are refused.
TEXTS = {
    "plain": HEAD + TRIANGLE + "}",
    "id 2**64 (beyond orjson's integers)": _triangle_with((str(2**64), "1", "2")),
    "id 2**63 (unsigned 64 bits)": _triangle_with((str(2**63), "1", "2")),
    "id below -2**63": _triangle_with((str(-(2**63) - 1), "1", "2")),
    "string ids": _triangle_with(('"a"', '"\\u00e9"', '"c"')),
    "lone surrogate id": _triangle_with(('"\\ud800"', '"b"', '"c"')),
    "meta with a 30-digit integer": HEAD + TRIANGLE + f', "meta": {{"big": {10**30}, "neg": {-(10**25)}}}}}',
    "meta with a big float": HEAD + TRIANGLE + ', "meta": {"x": 1e300}}',
    "unknown key nested 950 deep": HEAD + TRIANGLE + ', "deep": ' + "[" * 950 + "]" * 950 + "}",
    "meta nested 950 deep": HEAD + TRIANGLE + ', "meta": {"d": ' + "[" * 950 + "]" * 950 + "}}",
    "history nested 950 deep": HEAD + TRIANGLE + ', "history": ' + "[" * 950 + "]" * 950 + "}",
    "integer coordinate 10**30": HEAD
    + '"vehicles": [{"id": 0, "position": [1000000000000000000000000000000, 0]}, {"id": 1, "position": [1, 0]}], "links": []}',
    "coordinate 1e400": HEAD + '"vehicles": [{"id": 0, "position": [1e400, 0]}], "links": []}',
    "integer coordinate of 400 digits": HEAD
    + '"vehicles": [{"id": 0, "position": [1'
    + "0" * 400
    + ', 0]}], "links": []}',
    "NaN": HEAD + '"vehicles": [{"id": 0, "position": [NaN, 0]}], "links": []}',
    "duplicate keys": HEAD + TRIANGLE + ', "name": "a", "name": "b"}',
    "minus zero": HEAD + '"vehicles": [{"id": -0, "position": [-0.0, 0]}], "links": []}',
    "trailing garbage": HEAD + TRIANGLE + "} x",
    "byte order mark": "\ufeff" + HEAD + TRIANGLE + "}",
    "float id": _triangle_with(("0.0", "1", "2")),
    "bool end": HEAD + TRIANGLE.replace("[0, 1]", "[true, 1]") + "}",
    "link to nobody": HEAD + TRIANGLE.replace("[0, 1]", "[0, 7]") + "}",
    "self-link": HEAD + TRIANGLE.replace("[0, 1]", "[1, 1]") + "}",
    "short link": HEAD + TRIANGLE.replace("[0, 1]", "[0]") + "}",
    "nested 100,000 deep": "[" * 100_000 + "]" * 100_000,
}


def _outcome(path: Path) -> tuple:
    """What reading ``path`` gives, in a form that compares types too."""
    try:
        p = fileformat.read(path)
    except cr.FormationFileError as exc:
        return ("refused", str(exc))
    typed = lambda x: json.dumps(x, sort_keys=False) + repr(type(x))  # noqa: E731
    return (
        "read",
        [(type(i).__name__, i) for i in p.ids],
        p.positions.tobytes(),
        p.links.tolist(),
        typed(p.meta),
        typed(p.history),
        typed(p.extra),
        p.name,
        p.kind,
    )


@pytest.mark.parametrize("name", list(TEXTS))
def test_fast_and_standard_decoding_agree(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "f.json"
    path.write_text(TEXTS[name], encoding="utf-8", errors="surrogatepass")
    fast = _outcome(path)

    def refuse(data: bytes) -> None:
        raise orjson.JSONDecodeError("forced", "", 0)

    monkeypatch.setattr(fileformat.orjson, "loads", refuse)
    assert _outcome(path) == fast
    assert gc.isenabled()


def test_ids_beyond_64_bits_are_read_exactly(tmp_path: Path) -> None:
    path = tmp_path / "f.json"
    path.write_text(_triangle_with((str(2**64), "1", "2")))
    assert cr.Formation.load(path).vehicles[0] == 2**64


def _tricky_positions(n: int) -> np.ndarray:
    rng = np.random.default_rng(5)
    scale = 10.0 ** rng.integers(-300, 149, size=(n, 2))
    pos = rng.standard_normal((n, 2)) * scale
    pos[:4] = [[-0.0, 5e-324], [0.1, 1 / 3], [1e149, -1e-300], [2.0**53 + 1, math.pi]]
    return pos


@pytest.mark.parametrize("ids", ["range", "strings and a big integer"])
def test_big_file_round_trip_is_exact(ids: str, tmp_path: Path) -> None:
    n = writer.COMPACT_ABOVE + 1  # written compact, through orjson
    _, _, links = cr.henneberg(n, 2, seed=3, history=False).to_arrays()
    pos = _tricky_positions(n)
    names = None if ids == "range" else [2**70] + [f"v{i}é" for i in range(1, n)]
    f = cr.Formation(pos, links, ids=names, meta={"big": 10**30, "x": [1.5, "y"]})
    path = tmp_path / "f.json"
    f.save(path)
    text = path.read_text(encoding="utf-8")
    assert text.count("\n") == 1  # compact
    assert json.loads(text) == f.to_dict()  # the same document, however encoded
    g = cr.Formation.load(path)
    want, got = f.to_arrays(), g.to_arrays()
    assert got[0] == want[0] and [type(v) for v in got[0]] == [type(v) for v in want[0]]
    assert got[1].tobytes() == want[1].tobytes()  # bit for bit, -0.0 and subnormals included
    np.testing.assert_array_equal(got[2], want[2])
    assert g.meta == f.meta and type(g.meta["big"]) is int
    assert gc.isenabled()


def test_big_document_that_is_not_json_is_refused_and_nothing_written(tmp_path: Path) -> None:
    n = writer.COMPACT_ABOVE + 1
    doc = {"format": fileformat.FORMAT, "dim": 2, "vehicles": [{"id": i, "position": [0.0, 0.0]} for i in range(n)]}
    doc["extra"] = [float("inf")]
    path = tmp_path / "f.json"
    with pytest.raises(cr.FormationFileError, match="cannot be written as JSON"):
        writer.write_document(path, doc)
    assert not path.exists() and gc.isenabled()
