"""The file format of docs/design.md §5: round trip, every refusal, atomic writes."""

import json
import os

import numpy as np
import pytest

import closeranks as cr
from closeranks.io.writer import write_document


def doc(**over):
    d = {
        "format": "closeranks.formation/1",
        "dim": 2,
        "vehicles": [
            {"id": 1, "position": [0.0, 0.0]},
            {"id": "b", "position": [1.0, 0.2]},
            {"id": 3, "position": [0.4, 1.0]},
        ],
        "links": [[1, "b"], ["b", 3], [3, 1]],
    }
    d.update(over)
    return d


def write(tmp_path, content, name="f.json"):
    p = tmp_path / name
    p.write_text(content if isinstance(content, str) else json.dumps(content))
    return p


def test_round_trip_keeps_everything(tmp_path):
    d = doc(name="trio", meta={"mission": "survey"}, history=[{"step": "start"}], custom={"x": [1, 2]})
    f = cr.Formation.from_dict(d)
    assert f.vehicles == [1, "b", 3]
    assert f.name == "trio" and f.meta == {"mission": "survey"}
    out = tmp_path / "g.json"
    f.save(out)
    back = json.loads(out.read_text())
    assert back["custom"] == {"x": [1, 2]}
    assert back["history"] == [{"step": "start"}]
    g = cr.Formation.load(out)
    assert set(map(frozenset, g.links)) == set(map(frozenset, f.links))
    np.testing.assert_array_equal(g.positions["b"], [1.0, 0.2])
    assert g.is_isostatic()


@pytest.mark.parametrize(
    "content, fragment",
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "JSON object"),
        (doc(format="other/1"), '"format"'),
        (doc(dim=4), '"dim" must be 2 or 3'),
        (doc(dim="2"), '"dim" must be 2 or 3'),
        (doc(vehicles={"a": 1}), '"vehicles" must be a list'),
        (doc(vehicles=[{"id": 1}]), 'vehicles[0] has no "position"'),
        (doc(vehicles=[{"position": [0, 0]}]), 'vehicles[0] has no "id"'),
        (
            doc(vehicles=[{"id": 1, "position": [0, 0]}, {"id": 1, "position": [1, 0]}], links=[]),
            "duplicate vehicle id 1",
        ),
        (doc(vehicles=[{"id": 1.5, "position": [0, 0]}], links=[]), "ids are integers or strings"),
        (doc(vehicles=[{"id": True, "position": [0, 0]}], links=[]), "ids are integers or strings"),
        (doc(links=[[1, "zz"]]), "links[0]"),
        (doc(links=[[1, 1]]), "self-link"),
        (doc(links=[[1, "b"], ["b", 1]]), "duplicated link"),
        (doc(links=[[1, "b", 3]]), "a link is a pair"),
        (doc(vehicles=[{"id": 1, "position": [0, 0, 0]}], links=[]), "has 3 coordinates; dim is 2"),
        (doc(vehicles=[{"id": 1, "position": [0, "x"]}], links=[]), "must be a list of 2 numbers"),
        (
            '{"format": "closeranks.formation/1", "dim": 2, "vehicles": [{"id": 1, "position": [NaN, 0]}], "links": []}',
            "non-finite",
        ),
        (
            '{"format": "closeranks.formation/1", "dim": 2, "vehicles": [{"id": 1, "position": [Infinity, 0]}], "links": []}',
            "non-finite",
        ),
        (doc(meta=[1]), '"meta" must be an object'),
    ],
)
def test_refusals_name_the_problem(tmp_path, content, fragment):
    p = write(tmp_path, content)
    with pytest.raises(cr.FormationFileError) as exc:
        cr.Formation.load(p)
    assert fragment in str(exc.value)
    assert str(p) in str(exc.value)


def test_missing_file(tmp_path):
    with pytest.raises(cr.FormationFileError, match="no such file"):
        cr.Formation.load(tmp_path / "nope.json")


def test_atomic_write_leaves_no_half_file(tmp_path, monkeypatch):
    target = tmp_path / "f.json"
    target.write_text("original")

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(OSError):
        write_document(target, {"a": 1})
    assert target.read_text() == "original"
    assert [p.name for p in tmp_path.iterdir()] == ["f.json"]


def test_unserialisable_leaves_target(tmp_path):
    target = tmp_path / "f.json"
    target.write_text("original")
    with pytest.raises(ValueError):
        write_document(target, {"x": float("nan")})
    assert target.read_text() == "original"
    assert len(list(tmp_path.iterdir())) == 1


@pytest.mark.slow
def test_large_formation_round_trip_by_arrays(tmp_path):
    n = 20000
    f = cr.henneberg(n, dim=2, seed=4, history=False)
    p = tmp_path / "big.json"
    f.save(p)
    g = cr.Formation.load(p)
    assert g.n_vehicles == n and g.n_links == 2 * n - 3 and g.is_isostatic()
    _, pos, links = g.to_arrays()
    _, pos0, links0 = f.to_arrays()
    np.testing.assert_allclose(pos, pos0)
    assert {tuple(sorted(e)) for e in links.tolist()} == {tuple(sorted(e)) for e in links0.tolist()}


def test_written_files_have_ordinary_permissions(tmp_path):
    target = tmp_path / "f.json"
    write_document(target, {"a": 1})
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    target.chmod(0o640)
    write_document(target, {"a": 2})
    assert target.stat().st_mode & 0o777 == 0o640


@pytest.mark.parametrize(
    "links, fragment",
    [
        ([[0, 1.0]], "names vehicle 1.0, a float; ids are integers or strings"),
        ([[0, True]], "names vehicle True, a bool"),
        ([[0, 7]], "names vehicle 7"),
        ([[0, 1, 2]], "a link is a pair"),
        ([[2, 2]], "links[0]: self-link of vehicle 2"),
        ([[0, 1], [1, 2], [1, 0]], "links[2]: duplicated link [1, 0] (also links[0])"),
        (["01"], "a link is a pair"),
    ],
)
def test_refusals_with_ids_0_to_n_minus_1(tmp_path, links, fragment):
    # ids 0..n-1 take the array fast path; its refusals must name the entry all the same
    d = doc(vehicles=[{"id": i, "position": [float(i), 0.5 * i * i]} for i in range(3)], links=links)
    with pytest.raises(cr.FormationFileError) as exc:
        cr.Formation.load(write(tmp_path, d))
    assert fragment in str(exc.value)


def test_fast_path_round_trip(tmp_path):
    d = doc(vehicles=[{"id": i, "position": [float(i), 0.5 * i * i]} for i in range(3)], links=[[0, 1], [2, 1], [0, 2]])
    f = cr.Formation.load(write(tmp_path, d))
    assert f.vehicles == [0, 1, 2] and f.is_isostatic() and f.has_link(1, 2)
