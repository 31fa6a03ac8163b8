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
from hypothesis import given
from hypothesis import strategies as st

import closeranks as cr
from closeranks.io import fileformat, reading, writer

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


def _described(p: fileformat.ParsedFormation) -> tuple:
    """A parsed document in a form that compares types and bits too."""
    typed = lambda x: json.dumps(x, sort_keys=False) + repr(type(x))  # noqa: E731
    return (
        p.dim,
        [(type(i).__name__, i) for i in p.ids],
        p.positions.dtype.str,
        p.positions.shape,
        p.positions.tobytes(),
        p.links.dtype.str,
        p.links.shape,
        p.links.tolist(),
        typed(p.meta),
        typed(p.history),
        typed(p.extra),
        p.name,
        p.kind,
        p.directed,
        p.source,
    )


def _outcome(path: Path) -> tuple:
    """What reading ``path`` gives, in a form that compares types too."""
    try:
        return ("read", _described(reading.read(path)))
    except cr.FormationFileError as exc:
        return ("refused", str(exc))


@pytest.mark.parametrize("name", list(TEXTS))
def test_fast_and_standard_decoding_agree(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "f.json"
    path.write_text(TEXTS[name], encoding="utf-8", errors="surrogatepass")
    fast = _outcome(path)
    monkeypatch.setattr(reading._core, "scan_formation", lambda data: None)  # orjson's tier
    assert _outcome(path) == fast

    def refuse(data: bytes) -> None:
        raise orjson.JSONDecodeError("forced", "", 0)

    monkeypatch.setattr(reading.orjson, "loads", refuse)  # the standard library alone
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


# The scanned tier (the core reads "vehicles" and "links" from the bytes, orjson the
# rest): it gives exactly what the standard path gives, or None and the other tiers read.

V3 = '"vehicles": [{"id": 0, "position": [0, 0]}, {"id": 1, "position": [1, 0]}, {"id": 2, "position": [0, 1]}]'
LINKS3 = '"links": [[0, 1], [1, 2], [0, 2]]'


def _with_positions(*rows: str) -> str:
    vehicles = ", ".join(f'{{"id": {i}, "position": [{row}]}}' for i, row in enumerate(rows))
    return HEAD + f'"vehicles": [{vehicles}], "links": []}}'


#: Edge cases of the scanner's grammar and numbers, with whether the scanned tier takes them.
EDGES: dict[str, tuple[str, bool]] = {
    "plain": (HEAD + TRIANGLE + "}", True),
    "minus zero integer coordinate": (_with_positions("-0, 0", "-0.0, -0e5"), True),
    "exponents": (_with_positions("1E5, 1e-400", "-1e-400, 2.5E+3", "1e-5, 0.1"), True),
    "coordinate 2**64": (_with_positions(f"{2**64}, {-(2**70)}"), True),
    "coordinate 1e200": (_with_positions("1e200, 0"), False),
    "coordinate Infinity": (_with_positions("Infinity, 0"), False),
    "coordinate with a leading zero": (_with_positions("01, 0"), False),
    "coordinate 1.": (_with_positions("1., 0"), False),
    "a string coordinate": (_with_positions('"1", 0'), False),
    "a bool coordinate": (_with_positions("true, 0"), False),
    "three coordinates in 2D": (_with_positions("0, 0, 0"), False),
    "widths differ": (_with_positions("0, 0", "0, 0, 0"), False),
    "3D": (HEAD.replace('"dim": 2', '"dim": 3') + V3.replace("]}", ", -0.5]}") + ", " + LINKS3 + "}", True),
    "3D with 2 coordinates": (HEAD.replace('"dim": 2', '"dim": 3') + TRIANGLE + "}", False),
    "whitespace everywhere": (
        " \t\r\n"
        + (HEAD + TRIANGLE + ', "meta": {"a": [1, {"b": null}]}}')
        .replace(",", " \t,\r\n ")
        .replace(":", "\n:\t")
        .replace("[", "[\r ")
        .replace("]", " \n]")
        .replace("{", "{ ")
        .replace("}", "\t}")
        + "\n\n",
        True,
    ),
    "keys in another order": (
        '{"links": [[0, 1], [1, 2]], "meta": {"x": 1}, "vehicles": [{"position": [0, 0], "id": 0}, '
        '{"position": [1, 0], "id": 1}, {"id": 2, "position": [0, 1]}], "dim": 2, "format": "closeranks.formation/1"}',
        True,
    ),
    "non-range int ids": (_triangle_with(("17", "-5", str(2**63 - 1))), True),
    "int ids with a duplicate": (_triangle_with(("17", "-5", "17")), False),
    "range ids with a duplicate": (_triangle_with(("0", "1", "1")), False),
    "unknown end, non-range ids": (_triangle_with(("17", "-5", "3")).replace("[17, -5]", "[17, 4]"), False),
    "self-link, non-range ids": (_triangle_with(("17", "-5", "3")).replace("[17, -5]", "[3, 3]"), False),
    "repeated link": (HEAD + TRIANGLE.replace("[0, 2]", "[1, 0]") + "}", True),
    "link end 2**64": (HEAD + TRIANGLE.replace("[0, 1]", f"[{2**64}, 1]") + "}", False),
    "link end below -2**63": (HEAD + TRIANGLE.replace("[0, 1]", f"[{-(2**63) - 1}, 1]") + "}", False),
    "float link end": (HEAD + TRIANGLE.replace("[0, 1]", "[0.0, 1]") + "}", False),
    "string link end": (HEAD + TRIANGLE.replace("[0, 1]", '["0", 1]') + "}", False),
    "link of three": (HEAD + TRIANGLE.replace("[0, 1]", "[0, 1, 2]") + "}", False),
    "id 1e0": (_triangle_with(("1e0", "1", "2")), False),
    "id -0": (_triangle_with(("-0", "1", "2")), True),
    "escaped vehicles key": (HEAD + V3.replace('"vehicles"', '"vehicl\\u0065s"') + ", " + LINKS3 + "}", False),
    "escaped links key": (HEAD + V3 + ", " + LINKS3.replace('"links"', '"link\\u0073"') + "}", False),
    "escaped format key": (HEAD.replace('"format"', '"form\\u0061t"') + TRIANGLE + "}", False),
    "duplicate vehicles key": (HEAD + '"vehicles": [], ' + TRIANGLE + "}", False),
    "duplicate links key": (HEAD + TRIANGLE + ', "links": []}', False),
    "duplicate name key": (HEAD + TRIANGLE + ', "name": "a", "name": "b"}', True),
    "duplicate id member": (HEAD + V3.replace('{"id": 0,', '{"id": 0, "id": 5,') + ', "links": []}', False),
    "duplicate position member": (
        HEAD + V3.replace('"position": [0, 0]', '"position": [0, 0], "position": [9, 9]') + "}",
        False,
    ),
    "extra member in a vehicle": (
        HEAD + V3.replace('{"id": 0,', '{"id": 0, "color": "red",') + ", " + LINKS3 + "}",
        False,
    ),
    "vehicle without a position": (HEAD + '"vehicles": [{"id": 0}], "links": []}', False),
    "trailing comma in vehicles": (HEAD + V3.replace("]}]", "]},]") + ", " + LINKS3 + "}", False),
    "trailing comma in a position": (HEAD + V3.replace("[0, 0]", "[0, 0,]") + ", " + LINKS3 + "}", False),
    "trailing comma in links": (HEAD + V3 + ", " + LINKS3.replace("]]", "],]") + "}", False),
    "trailing comma at the top level": (HEAD + TRIANGLE + ",}", False),
    "empty vehicles and links": (HEAD + '"vehicles": [], "links": []}', True),
    "no links": (HEAD + V3 + "}", True),
    "no vehicles": (HEAD + LINKS3 + "}", False),
    "links not a list": (HEAD + V3 + ', "links": {}}', False),
    "string ids": (_triangle_with(('"a"', '"b"', '"c"')), False),
    "brackets inside strings of meta": (
        HEAD + TRIANGLE + ', "meta": {"a": "]}", "b": "[{\\"", "c": [{"d": "}\\\\"}], "e": "\\u005d"}}',
        True,
    ),
    "unknown keys, history, name, kind, directed": (
        HEAD + TRIANGLE + ', "history": [{"step": "x", "v": [1, 2.5, null, true, false]}], "name": "n", '
        '"kind": "plain", "directed": true, "zz": {"k": [[], {}]}}',
        True,
    ),
    "directed not a bool": (HEAD + TRIANGLE + ', "directed": 1}', False),
    "name not a string": (HEAD + TRIANGLE + ', "name": 5}', False),
    "wrong format": (TEXTS["plain"].replace("formation/1", "formation/2"), False),
    "dim 4": (TEXTS["plain"].replace('"dim": 2', '"dim": 4'), False),
    "meta not an object": (HEAD + TRIANGLE + ', "meta": []}', False),
    "unknown key nested 150 deep": (HEAD + TRIANGLE + ', "deep": ' + "[" * 150 + "]" * 150 + "}", False),
    "invalid escape in meta": (HEAD + TRIANGLE + ', "meta": {"a": "\\x"}}', False),
    "control character in meta": (HEAD + TRIANGLE + ', "meta": {"a": "\t"}}', False),
    "lone surrogate in meta": (HEAD + TRIANGLE + ', "meta": {"a": "\\ud800"}}', False),
    "top level not an object": ("[" + TRIANGLE.split(": ", 1)[1] + "]", False),
}


def _standard(data: bytes, source: str = "f.json") -> tuple:
    """What the standard library path makes of ``data``: ("read", description) or
    ("refused", message)."""
    try:
        return ("read", _described(fileformat.parse(reading._decode_standard(data, Path(source)), source)))
    except cr.FormationFileError as exc:
        return ("refused", str(exc))


def _scanned_agrees(data: bytes, source: str = "f.json") -> bool:
    """Checks that the scanned tier gives what the standard path gives or None; whether
    it took the text."""
    with fileformat.bulk():
        got = reading._parse_scanned(data, source)
    if got is None:
        return False
    assert _standard(data, source) == ("read", _described(got))
    return True


@pytest.mark.parametrize("name", list(TEXTS) + list(EDGES))
def test_scanned_tier_agrees_with_the_standard_path(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text, taken = EDGES[name] if name in EDGES else (TEXTS[name], None)
    data = text.encode("utf-8", errors="surrogatepass")
    scanned = _scanned_agrees(data, str(tmp_path / "f.json"))
    if taken is not None:
        assert scanned == taken
    path = tmp_path / "f.json"
    path.write_bytes(data)
    assert _outcome(path) == _standard(data, str(path))
    monkeypatch.setattr(reading._core, "scan_formation", lambda data: None)  # orjson's tier
    assert _outcome(path) == _standard(data, str(path))
    assert gc.isenabled()


def test_scanned_tier_keeps_minus_zero_apart() -> None:
    got = reading._parse_scanned(EDGES["minus zero integer coordinate"][0].encode(), "f")
    assert got is not None
    assert [math.copysign(1.0, x) for x in got.positions.ravel()] == [1.0, 1.0, -1.0, -1.0]


def test_every_truncation_is_left_to_the_other_tiers() -> None:
    data = EDGES["unknown keys, history, name, kind, directed"][0].encode()
    assert _scanned_agrees(data)
    for end in range(len(data)):
        assert reading._parse_scanned(data[:end], "f") is None, end
        assert _standard(data[:end])[0] == "refused"


def test_read_decodes_only_the_rest_with_orjson(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "f.json"
    cr.henneberg(50, 2, seed=1).save(path)
    seen: list[bytes] = []
    loads = orjson.loads

    def spy(data: bytes) -> object:
        seen.append(data)
        return loads(data)

    monkeypatch.setattr(reading.orjson, "loads", spy)
    parsed = reading.read(path)
    assert len(parsed.ids) == 50 and len(seen) == 1
    assert b'"vehicles": []' in seen[0] and b"position" not in seen[0]


@pytest.mark.parametrize("ids", ["range", "strings and a big integer"])
def test_big_file_through_the_scanned_tier(ids: str, tmp_path: Path) -> None:
    n = writer.COMPACT_ABOVE + 1
    _, _, links = cr.henneberg(n, 3, seed=4, history=False).to_arrays()
    pos = np.concatenate([_tricky_positions(n), _tricky_positions(n)[:, :1]], axis=1)
    names = None if ids == "range" else [2**70] + [f"v{i}" for i in range(1, n)]
    path = tmp_path / "f.json"
    cr.Formation(pos, links, ids=names, meta={"m": [1, "]"]}).save(path)
    data = path.read_bytes()
    assert _scanned_agrees(data, str(path)) == (ids == "range")


INT64 = st.integers(-(2**63), 2**63 - 1)
SPECIAL = st.sampled_from([-0.0, 0.0, 5e-324, -5e-324, 0.1, 1e150, -1e150, 2.0**63, 1 / 3])


@st.composite
def _documents(draw: st.DrawFn, min_size: int = 0, coordinate: st.SearchStrategy = SPECIAL) -> dict:
    """A valid formation document: 2D or 3D, ids 0..n-1 or other distinct int64s, links
    in either orientation."""
    dim = draw(st.sampled_from([2, 3]))
    n = draw(st.integers(min_size, 12))
    ranged = draw(st.booleans())
    ids = list(range(n)) if ranged else draw(st.lists(INT64, min_size=n, max_size=n, unique=True))
    positions = draw(st.lists(st.lists(coordinate, min_size=dim, max_size=dim), min_size=n, max_size=n))
    pairs = [(a, b) for a in range(n) for b in range(a + 1, n)]
    chosen = draw(st.lists(st.sampled_from(pairs), unique=True, max_size=20)) if pairs else []
    links = [[ids[a], ids[b]] if draw(st.booleans()) else [ids[b], ids[a]] for a, b in chosen]
    vehicles = [{"id": i, "position": p} for i, p in zip(ids, positions)]
    return {"format": fileformat.FORMAT, "dim": dim, "vehicles": vehicles, "links": links}


COORDINATES = st.floats(-1e150, 1e150, allow_nan=False, allow_infinity=False) | st.integers(-(2**80), 2**80) | SPECIAL


@given(
    _documents(coordinate=COORDINATES),
    st.sampled_from([None, 0, 2, "\t"]),
    st.sampled_from([(", ", ": "), (",", ":"), (" ,\n", " :\r\n")]),
    st.randoms(use_true_random=False),
)
def test_random_documents_through_the_scanned_tier(doc: dict, indent: object, separators: tuple, rnd: object) -> None:
    items = list(doc.items()) + [("meta", {"s": "]}[{", "n": [1.5, None]})]
    rnd.shuffle(items)  # type: ignore[attr-defined]
    text = json.dumps(dict(items), indent=indent, separators=separators)  # type: ignore[arg-type]
    assert _scanned_agrees(text.encode())


@given(
    _documents(min_size=1, coordinate=st.floats(-1e6, 1e6, allow_nan=False) | SPECIAL.filter(lambda x: abs(x) < 1e6))
)
def test_random_formations_saved_then_read_through_the_scanned_tier(doc: dict) -> None:
    ids = [v["id"] for v in doc["vehicles"]]
    positions = np.array([v["position"] for v in doc["vehicles"]], dtype=float)
    f = cr.Formation(positions, [tuple(link) for link in doc["links"]], ids=ids, meta={"k": [1, "x"]})
    data = orjson.dumps(f.to_dict()) if len(ids) % 2 else json.dumps(f.to_dict(), indent=2).encode()
    assert _scanned_agrees(data)


#: A small file with all the members, non-range ids and free data, to mutate.
SMALL = (
    HEAD
    + '"vehicles": [{"id": 7, "position": [0.5, -0]}, {"position": [1e2, 0.0], "id": -3}, {"id": 12, "position": [0, 1]}], '
    + '"links": [[7, -3], [-3, 12]], "meta": {"a": "]}", "b": [1, {"c": null}]}, "history": [], "name": "s", "x": true}'
).encode()
BYTES = st.sampled_from(list(b'{}[],:"\\ -+.eE0123456789ux\t\n') + [0, 0x7F, 0xC3, 0xFF])


@given(
    st.lists(
        st.tuples(st.integers(0, 1 << 16), st.sampled_from(["set", "delete", "insert"]), BYTES), min_size=1, max_size=4
    )
)
def test_mutations_never_make_the_scanned_tier_accept_what_the_standard_path_refuses(edits: list) -> None:
    assert _scanned_agrees(SMALL)
    data = bytearray(SMALL)
    for at, op, byte in edits:
        if op == "insert":
            data.insert(at % (len(data) + 1), byte)
        elif data:
            at %= len(data)
            if op == "set":
                data[at] = byte
            else:
                del data[at]
    _scanned_agrees(bytes(data))
