"""Hostile input to the library. The contract: bad input raises a
:class:`closeranks.FormationError` subclass naming the problem (never a raw TypeError,
ValueError, OverflowError, RecursionError, MemoryError or a Rust panic); a refused
operation leaves the formation exactly as it was; formations pickle and deep-copy.
"""

from __future__ import annotations

import copy
import json
import math
import os
import pickle
import re
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import closeranks as cr
from hostile_helpers import (
    deadline,
    doc,
    formation_like_documents,
    leftovers,
    same_formation,
    snapshot,
    state,
    triangle_doc,
    write_doc,
)

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "guide.md"


def triangle() -> cr.Formation:
    return cr.Formation({0: (0, 0), 1: (1, 0), 2: (0.5, 1)}, [(0, 1), (1, 2), (0, 2)])


def refused(fn, *words: str, kind: type = cr.FormationError, within: float = 60) -> str:
    """``fn()`` raises ``kind`` (a FormationError) whose message has ``words``, soon."""
    with pytest.raises(BaseException) as info:
        with deadline(within):
            fn()
    assert isinstance(info.value, kind), f"{type(info.value).__name__}: {info.value}"
    msg = str(info.value)
    for w in words:
        assert w.lower() in msg.lower(), f"{w!r} not in {msg!r}"
    return msg


# ---------------------------------------------------------------------- raw exceptions -> FormationError
BAD_CALLS = {
    "Formation(dim=2.0)": lambda: cr.Formation(np.zeros((3, 2)), dim=2.0),
    "Formation(dim=True)": lambda: cr.Formation(np.zeros((3, 2)), dim=True),
    "Formation(dim='2')": lambda: cr.Formation(np.zeros((3, 2)), dim="2"),
    "Formation(name=5)": lambda: cr.Formation(np.zeros((3, 2)), name=5),
    "Formation(name=b'x')": lambda: cr.Formation(np.zeros((3, 2)), name=b"x"),
    "Formation(meta=object)": lambda: cr.Formation(np.zeros((3, 2)), meta={"a": object()}),
    "Formation(meta=nan)": lambda: cr.Formation(np.zeros((3, 2)), meta={"a": float("nan")}),
    "Formation(meta=list)": lambda: cr.Formation(np.zeros((3, 2)), meta=[1, 2]),
    "Formation(meta=int key)": lambda: cr.Formation(np.zeros((3, 2)), meta={1: 2}),
    "lose(max_range='1')": lambda: cr.henneberg(10, seed=1).lose(3, max_range="1"),
    "lose(max_range=[1])": lambda: cr.henneberg(10, seed=1).lose(3, max_range=[1]),
    "lose(max_range=10**400)": lambda: cr.henneberg(10, seed=1).lose(3, max_range=10**400),
    "lose(cost=5)": lambda: cr.henneberg(10, seed=1).lose(3, cost=5),
    "lose(strategy=5)": lambda: cr.henneberg(10, seed=1).lose(3, strategy=5),
    "lose(oracle=[])": lambda: cr.henneberg(10, seed=1).lose(3, oracle=[]),
    "lose(unhashable)": lambda: cr.henneberg(10, seed=1).lose([[3]]),
    "henneberg_add(unhashable)": lambda: triangle().henneberg_add(3, (1, 1), [[0], 1]),
    "henneberg_add(neighbours=5)": lambda: triangle().henneberg_add(3, (1, 1), 5),
    "henneberg_split(unhashable)": lambda: triangle().henneberg_split(([0], 1), 3, (1, 1), [2]),
    "henneberg(seed=-1)": lambda: cr.henneberg(10, seed=-1),
    "henneberg(seed=2**64)": lambda: cr.henneberg(10, seed=2**64),
    "henneberg(seed='a')": lambda: cr.henneberg(10, seed="a"),
    "henneberg(seed=1.5)": lambda: cr.henneberg(10, seed=1.5),
    "henneberg(split_probability='a')": lambda: cr.henneberg(10, split_probability="a"),
    "henneberg(split_probability=True)": lambda: cr.henneberg(10, split_probability=True),
    "henneberg(dim=3.0)": lambda: cr.henneberg(10, dim=3.0),
    "henneberg(dim=[])": lambda: cr.henneberg(10, dim=[]),
    "henneberg(n=2**70)": lambda: cr.henneberg(2**70),
    "henneberg(n=10.0)": lambda: cr.henneberg(10.0),
    "replay(vehicles=5)": lambda: cr.replay([{"step": "start", "vehicles": 5}], {}),
    "replay(step=5)": lambda: cr.replay([5], {}),
    "replay(steps=5)": lambda: cr.replay(5, {}),
    "replay(links=5)": lambda: cr.replay([{"step": "start", "vehicles": [0, 1], "links": 5}], {0: (0, 0), 1: (1, 0)}),
    "replay(positions=5)": lambda: cr.replay([{"step": "start", "vehicles": [0, 1], "links": [[0, 1]]}], 5),
    "replay(add links=5)": lambda: cr.replay(
        [{"step": "start", "vehicles": [0, 1], "links": [[0, 1]]}, {"step": "add", "vehicle": 2, "links": 5}],
        {0: (0, 0), 1: (1, 0), 2: (0, 1)},
    ),
    "replay(split link=5)": lambda: cr.replay(
        [
            {"step": "start", "vehicles": [0, 1, 2], "links": [[0, 1], [1, 2], [0, 2]]},
            {"step": "split", "vehicle": 3, "link": 5, "links": [0, 1, 2]},
        ],
        {0: (0, 0), 1: (1, 0), 2: (0, 1), 3: (1, 1)},
    ),
    "replay(unhashable vehicle)": lambda: cr.replay([{"step": "start", "vehicles": [[0], 1]}], {0: (0, 0), 1: (1, 0)}),
    "simulate(seed=-1)": lambda: cr.simulate(triangle(), {}, duration=1, seed=-1),
    "simulate(seed='a')": lambda: cr.simulate(triangle(), {}, duration=1, seed="a"),
    "simulate(duration='1')": lambda: cr.simulate(triangle(), {}, duration=[1]),
    "simulate(losses=5)": lambda: cr.simulate(triangle(), 5, duration=1),
    "simulate(velocity='ab')": lambda: cr.simulate(triangle(), {}, duration=1, velocity="ab"),
    "simulate(max_frames=1e9)": lambda: cr.simulate(triangle(), {}, duration=1, max_frames=1e9),
    "from_dict(big int)": lambda: cr.Formation.from_dict(doc([(0, [10**400, 0])])),
    "from_dict(not a mapping)": lambda: cr.Formation.from_dict([1, 2]),
    "add_vehicle(unhashable)": lambda: triangle().add_vehicle([5], (1, 1)),
    "add_vehicle(complex)": lambda: triangle().add_vehicle(5, (1j, 0)),
    "add_vehicle(bool)": lambda: triangle().add_vehicle(5, (True, 0)),
    "add_vehicle(str)": lambda: triangle().add_vehicle(5, ("1", 0)),
    "add_vehicle(big int)": lambda: triangle().add_vehicle(5, (10**400, 0)),
    "positions[v]=str": lambda: triangle().positions.__setitem__(0, ("1", "2")),
    "positions[v]=bool": lambda: triangle().positions.__setitem__(0, (True, False)),
    "add_links(5)": lambda: triangle().add_links(5),
    "add_link(unhashable)": lambda: triangle().add_link([0], 1),
    "has_link(unhashable)": lambda: triangle().remove_link([0], 1),
    "Formation(complex array)": lambda: cr.Formation(np.array([[1 + 1j, 0], [0, 0], [1, 1]])),
    "Formation(complex dict)": lambda: cr.Formation({0: (1 + 0j, 0), 1: (0, 0)}),
    "Formation(str positions)": lambda: cr.Formation({0: ("0.5", "1"), 1: (0, 0)}),
    "Formation(bool positions)": lambda: cr.Formation({0: (True, False), 1: (0, 0)}),
    "Formation(object array)": lambda: cr.Formation(np.array([[object(), 0]], dtype=object)),
    "Formation(ids unhashable)": lambda: cr.Formation(np.zeros((2, 2)), ids=[[0], [1]]),
    "Formation(links=5)": lambda: cr.Formation(np.zeros((2, 2)), 5),
    "Formation(links float array)": lambda: cr.Formation(np.eye(2), np.array([[0.0, 1.0]])),
    "Formation(links huge index)": lambda: cr.Formation(np.eye(2), np.array([[0, 2**40]])),
    "Formation(links negative)": lambda: cr.Formation(np.eye(2), np.array([[0, -1]])),
    "rigidity_margin(tol='a')": lambda: triangle().rigidity_margin(tol="a"),
    "is_rigid(tol=-1)": lambda: triangle().is_rigid(at_positions=True, tol=-1.0),
    "save_plot(bad suffix)": lambda: cr.save_plot(triangle(), "/nonexistent/x.bmp"),
}


@pytest.mark.parametrize("name", sorted(BAD_CALLS))
def test_bad_argument_raises_formation_error(name: str) -> None:
    refused(BAD_CALLS[name])


def test_deeply_nested_file(tmp_path: Path) -> None:
    path = write_doc(tmp_path / "deep.json", None, raw="[" * 100_000 + "]" * 100_000)
    refused(lambda: cr.Formation.load(path), "deep.json", kind=cr.FormationFileError)


def test_truncated_json_message(tmp_path: Path) -> None:
    path = write_doc(tmp_path / "cut.json", None, raw='{"format": "closeranks.formation/1", "name": "ab')
    msg = refused(lambda: cr.Formation.load(path), "cut.json", kind=cr.FormationFileError)
    assert "at at" not in msg


@pytest.mark.parametrize("meta", [{"a": object()}, {"a": float("nan")}, {"a": float("inf")}, "circular", {"a": {1, 2}}])
def test_meta_that_is_not_json_is_refused_at_save(tmp_path: Path, meta: object) -> None:
    """meta may be changed after construction: save() refuses what JSON cannot hold,
    with a FormationError, and writes nothing."""
    f = triangle()
    if meta == "circular":
        meta = {}
        meta["self"] = meta
    f.meta["x"] = meta
    refused(lambda: f.save(tmp_path / "m.json"), "meta")
    assert snapshot(tmp_path) == {}


@pytest.mark.parametrize("name", [5, b"x", ["a"], 1.5])
def test_name_must_be_a_string(tmp_path: Path, name: object) -> None:
    """A name save() cannot round-trip is refused when set (or at the latest when saved)."""
    f = triangle()
    try:
        f.name = name
    except cr.FormationError:
        return
    refused(lambda: f.save(tmp_path / "n.json"), "name")
    assert snapshot(tmp_path) == {}


def test_saved_file_always_loads(tmp_path: Path) -> None:
    f = cr.Formation(np.zeros((3, 2)) + np.arange(3)[:, None], name="ok", meta={"k": [1, 2, {"x": None}]})
    f.save(tmp_path / "a.json")
    assert state(cr.Formation.load(tmp_path / "a.json")) == state(f)


# ---------------------------------------------------------------------- silently wrong
@pytest.mark.parametrize("position", [[True, 0], ["0.5", "1e1"], [0.5, "1"], [[0.5], 1]])
@pytest.mark.parametrize("n", [3, 20_000])
def test_file_positions_must_be_numbers(position: list, n: int) -> None:
    vehicles = [(i, [float(i), float(i * i % 7)]) for i in range(n)]
    vehicles[-1] = (n - 1, position)
    refused(lambda: cr.Formation.from_dict(doc(vehicles)), f"vehicles[{n - 1}].position", kind=cr.FormationFileError)


@pytest.mark.parametrize("shape, dim", [((0, 2), 2), ((0, 3), 3)])
def test_empty_array_gives_its_dim(shape: tuple[int, int], dim: int) -> None:
    f = cr.Formation(np.zeros(shape))
    assert f.dim == dim and f.n_vehicles == 0


def test_empty_without_shape_still_asks_for_dim() -> None:
    refused(lambda: cr.Formation({}), "dim")


@pytest.mark.parametrize("scale, offset", [(1e308, 0.0), (1e307, -1.5e308), (1e200, 0.0), (1e-300, 0.0), (1e-310, 0.0)])
def test_extreme_coordinates_margin(scale: float, offset: float) -> None:
    """A sound triangle at extreme finite coordinates is judged infinitesimally rigid
    with a finite tolerance and no floating-point warning, or refused clearly."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            f = cr.Formation.from_dict(triangle_doc(scale, offset))
            m = f.rigidity_margin()
            report = f.check(at_positions=True)
        except cr.FormationError as exc:
            assert "coordinate" in str(exc).lower()
            return
    assert m.rigid and math.isfinite(m.tolerance) and math.isfinite(m.margin)
    json.dumps(report, allow_nan=False)  # strict JSON
    assert report["at_positions"]["rigid"] is True


# ---------------------------------------------------------------------- a refused operation changes nothing
def test_lose_the_same_vehicle_twice_is_refused_first() -> None:
    f = cr.henneberg(10, seed=1)
    before = state(f)
    refused(lambda: f.lose([7, 7]), "7")
    assert state(f) == before


def test_lose_list_with_unknown_vehicle_changes_nothing() -> None:
    f = cr.henneberg(10, seed=1)
    before = state(f)
    refused(lambda: f.lose([3, "nope"]), "nope", kind=cr.UnknownVehicleError)
    assert state(f) == before


def test_lose_list_failing_late_changes_nothing() -> None:
    """The second loss of a list cannot be repaired within max_range: the first is
    rolled back too, so the formation is exactly as before the call."""
    f = cr.henneberg(30, dim=2, seed=5)
    a = next(v for v in f.vehicles if f.degree(v) == 2)
    b = next(v for v in f.vehicles if f.degree(v) >= 5 and not f.has_link(a, v))
    before = state(f)
    refused(lambda: f.lose([a, b], max_range=1e-9), kind=cr.RepairError)
    assert state(f) == before
    assert f.is_isostatic()
    f.lose([a, b])  # and it still works afterwards


@pytest.mark.parametrize("call", ["max_range", "cost", "strategy", "oracle"])
def test_lose_bad_option_changes_nothing(call: str) -> None:
    f = cr.henneberg(12, seed=2)
    before = state(f)
    kwargs = {"max_range": "x", "cost": 5, "strategy": "cheapest", "oracle": "psychic"}
    refused(lambda: f.lose([1, 2], **{call: kwargs[call]}))
    assert state(f) == before


def test_refused_henneberg_steps_change_nothing() -> None:
    f = triangle()
    f.history = []
    before = state(f)
    for step in (
        lambda: f.henneberg_add(3, (1, 1), [[0], 1]),
        lambda: f.henneberg_add(3, ("x", 1), [0, 1]),
        lambda: f.henneberg_add(0, (1, 1), [1, 2]),
        lambda: f.henneberg_split((0, 1), 3, (1, 1), [0]),
        lambda: f.henneberg_split((0, 1), 3, (1, 1j), [2]),
    ):
        refused(step)
        assert state(f) == before


# ---------------------------------------------------------------------- pickle and deepcopy
def _mutated(dim: int) -> cr.Formation:
    f = cr.henneberg(20, dim=dim, seed=3)
    f.name = "swarm"
    f.meta["mission"] = {"leg": 2}
    f.lose(max(f.vehicles, key=f.degree))
    f.remove_vehicle(f.vehicles[0])
    f.add_vehicle("late", (0.5,) * dim)
    return f


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("how", ["pickle", "deepcopy", "copy"])
def test_formations_pickle_and_deepcopy(dim: int, how: str) -> None:
    f = _mutated(dim)
    g = {
        "pickle": lambda: pickle.loads(pickle.dumps(f)),
        "deepcopy": lambda: copy.deepcopy(f),
        "copy": lambda: copy.copy(f),
    }[how]()
    assert same_formation(g) == same_formation(f)
    assert (g.rank(), g.dof(), g.is_rigid(), g.is_isostatic()) == (f.rank(), f.dof(), f.is_rigid(), f.is_isostatic())
    assert sorted(map(sorted, map(lambda e: map(str, e), g.redundant_links()))) == sorted(
        map(sorted, map(lambda e: map(str, e), f.redundant_links()))
    )
    # independent: changing the copy leaves the original
    before = state(f)
    g.add_link("late", g.vehicles[1])
    g.positions["late"] = (9.0,) * dim
    assert state(f) == before
    # and it behaves like the original afterwards
    h = copy.deepcopy(f)
    v = max(f.vehicles, key=f.degree)
    if f.is_rigid():
        assert sorted(map(str, h.lose(v).added)) == sorted(map(str, f.copy().lose(v).added))


def test_pickle_all_protocols_and_delaunay() -> None:
    f = cr.delaunay_formation(np.random.default_rng(1).random((30, 2)))
    for proto in range(2, pickle.HIGHEST_PROTOCOL + 1):
        g = pickle.loads(pickle.dumps(f, protocol=proto))
        assert same_formation(g) == same_formation(f)
    v = max(f.vehicles, key=f.degree)
    assert sorted(map(str, pickle.loads(pickle.dumps(f)).lose(v).added)) == sorted(map(str, f.copy().lose(v).added))


def test_pickle_crosses_processes() -> None:
    """What multiprocessing does: pickle here, unpickle in another interpreter."""
    f = _mutated(3)
    code = (
        "import pickle, sys; f = pickle.loads(sys.stdin.buffer.read()); "
        "print(f.n_vehicles, f.n_links, f.rank(), f.is_rigid(), sorted(map(str, f.vehicles))[:3])"
    )
    p = subprocess.run([sys.executable, "-c", code], input=pickle.dumps(f), capture_output=True, timeout=300)
    assert p.returncode == 0, p.stderr.decode()[-2000:]
    assert (
        p.stdout.decode().strip()
        == f"{f.n_vehicles} {f.n_links} {f.rank()} {f.is_rigid()} {sorted(map(str, f.vehicles))[:3]}"
    )


# ---------------------------------------------------------------------- work that must stay linear
def test_henneberg_history_is_linear() -> None:
    """history=True costs about as much as history=False (it was quadratic: minutes at 10^5)."""
    n = 20_000
    t = time.perf_counter()
    cr.henneberg(n, seed=1, history=False)
    plain = time.perf_counter() - t
    t = time.perf_counter()
    with deadline(120, "henneberg(history=True)"):
        f = cr.henneberg(n, seed=1, history=True)
    with_history = time.perf_counter() - t
    assert len(f.history) == n - 1
    assert with_history < 5 * plain + 2.0, (with_history, plain)


def test_simulate_step_count_is_bounded() -> None:
    f = triangle()
    t = time.monotonic()
    refused(lambda: cr.simulate(f, {}, duration=1e300), "steps", "max_steps")
    refused(lambda: cr.simulate(f, {}, duration=1.0, dt=1e-300), "steps", "max_steps")
    refused(lambda: cr.simulate(f, {}, duration=1.0, dt=0.01, max_steps=10), "100", "max_steps")
    refused(lambda: cr.simulate(f, {}, duration=1.0, max_steps=0), "max_steps")
    assert time.monotonic() - t < 30
    with deadline(60):
        res = cr.simulate(f, {}, duration=1.0, dt=0.01, max_steps=100)
    assert res.times[-1] == pytest.approx(1.0)


def test_bounded_read(tmp_path: Path) -> None:
    zero = tmp_path / "zero.json"
    os.symlink("/dev/zero", zero)
    refused(lambda: cr.Formation.load(zero, max_size=1 << 20), "zero.json", kind=cr.FormationFileError)
    ok = tmp_path / "ok.json"
    triangle().save(ok)
    size = ok.stat().st_size
    refused(lambda: cr.Formation.load(ok, max_size=size - 1), "ok.json", kind=cr.FormationFileError)
    assert cr.Formation.load(ok, max_size=size).n_vehicles == 3


# ---------------------------------------------------------------------- write errors name the path
def test_save_error_names_the_path_asked_for(tmp_path: Path) -> None:
    target = tmp_path / "taken.json"
    target.mkdir()
    with pytest.raises((cr.FormationError, OSError)) as info:
        triangle().save(target)
    assert str(target) in str(info.value) and ".tmp" not in str(info.value)
    if isinstance(info.value, OSError) and info.value.filename is not None:
        assert os.fspath(info.value.filename) == str(target)
    assert leftovers(tmp_path) == []


def test_save_plot_error_names_the_path_asked_for(tmp_path: Path) -> None:
    target = tmp_path / "pic.svg"
    target.mkdir()
    with pytest.raises((cr.FormationError, OSError)) as info:
        cr.save_plot(triangle(), target)
    assert str(target) in str(info.value) and ".tmp" not in str(info.value)
    assert leftovers(tmp_path) == []


# ---------------------------------------------------------------------- threads
def test_guide_states_the_thread_safety_rule() -> None:
    text = GUIDE.read_text(encoding="utf-8")
    m = re.search(r"^## Safety\b(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert m, "docs/guide.md has no 'Safety' section"
    section = m.group(1).lower()
    for word in ("atomic", "thread", "max_steps", "max_size", "formationerror"):
        assert word in section, f"the Safety section does not mention {word!r}"


@pytest.mark.parametrize("dim", [2, 3])
def test_concurrent_readers(dim: int) -> None:
    """Several threads reading one formation at once (no writer) all see the same
    answers and never an exception (the core may release the GIL while it works)."""
    f = cr.henneberg(600 if dim == 2 else 300, dim=dim, seed=7)
    expected = (f.rank(), f.is_rigid(), state(f))
    errors: list[str] = []
    results: list[tuple] = []

    def read() -> None:
        try:
            for _ in range(4):
                g = f.copy()
                results.append((f.rank(), f.is_rigid(), state(f)))
                results.append((g.rank(), g.is_rigid(), state(g)))
                f.check()
                f.redundant_links()
        except BaseException as exc:
            errors.append(f"{type(exc).__name__}: {exc}")

    threads = [threading.Thread(target=read) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert all(r == expected for r in results)


@pytest.mark.parametrize("dim", [2, 3])
def test_copies_work_in_parallel_threads(dim: int) -> None:
    """The documented rule: one copy per thread (copies are independent)."""
    f = cr.henneberg(400 if dim == 2 else 200, dim=dim, seed=7)
    copies = [f.copy() for _ in range(4)]
    v = max(f.vehicles, key=f.degree)
    expected = sorted(map(str, f.copy().lose(v).added))
    errors: list[str] = []
    results: list[list[str]] = []

    def work(g: cr.Formation) -> None:
        try:
            g.check()
            g.redundant_links()
            results.append(sorted(map(str, g.lose(v).added)))
            g.rank()
        except BaseException as exc:
            errors.append(f"{type(exc).__name__}: {exc}")

    threads = [threading.Thread(target=work, args=(g,)) for g in copies]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == [] and results == [expected] * 4


def test_a_signal_handler_calling_the_busy_formation_is_refused_not_deadlocked() -> None:
    """Long work holds the formation's lock without the GIL and polls for signals; a
    handler run by that poll which calls the same formation gets RuntimeError (waiting
    for the lock its own thread holds would hang), and the formation stays usable."""
    f = cr.henneberg(2000, dim=3, seed=7, history=False)
    _, pos, links = f.to_arrays()
    g = cr.Formation(pos, links)  # 3D rank not computed yet: the elimination runs in g.rank()
    old = signal.signal(signal.SIGALRM, lambda signum, frame: g.n_links)
    signal.setitimer(signal.ITIMER_REAL, 0.001, 0.001)
    try:
        with pytest.raises(RuntimeError, match="from within a call on it in the same thread"):
            g.rank()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert g.rank() == f.rank() and g.n_links == f.n_links


# ---------------------------------------------------------------------- property tests
_anything = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(),
    st.text(max_size=4),
    st.binary(max_size=3),
    st.lists(st.integers(-3, 3), max_size=3),
    st.sampled_from([object(), {1: 2}, (1, 2), 1j, np.float64("nan"), np.int64(3), 10**400, [[1, 2], [3]]]),
)
_LIB = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _expect_clean(fn) -> object:
    """Success, or a FormationError, within a minute; anything else fails the property."""
    try:
        with deadline(60):
            return fn()
    except cr.FormationError:
        return None


@_LIB
@given(
    n=st.one_of(st.integers(-3, 60), _anything),
    dim=st.one_of(st.sampled_from([2, 3]), _anything),
    seed=st.one_of(st.integers(0, 2**64 - 1), _anything),
    split=st.one_of(st.floats(0, 1), _anything),
    geometric=_anything,
)
def test_property_henneberg_arguments(n, dim, seed, split, geometric) -> None:
    if isinstance(n, (int, np.integer)) and not isinstance(n, bool) and 100 < n < 2**64:
        return
    f = _expect_clean(lambda: cr.henneberg(n, dim=dim, seed=seed, split_probability=split, geometric=geometric))
    if f is not None:
        assert f.is_isostatic()


@_LIB
@given(
    positions=st.one_of(
        _anything,
        st.lists(st.lists(_anything, max_size=3), max_size=4),
        st.dictionaries(_anything.filter(lambda x: x.__hash__ is not None), _anything, max_size=3),
    ),
    links=st.one_of(_anything, st.lists(st.lists(_anything, max_size=3), max_size=3)),
    dim=_anything,
    name=_anything,
    meta=_anything,
)
def test_property_formation_arguments(
    tmp_path_factory: pytest.TempPathFactory, positions, links, dim, name, meta
) -> None:
    def build():
        return cr.Formation(positions, links, dim=dim, name=name, meta=meta)

    try:
        with deadline(60):
            f = build()
    except cr.FormationError:
        return
    except TypeError as exc:  # unhashable dict keys etc. never get this far: hypothesis filters them
        raise AssertionError(f"raw TypeError: {exc}") from None
    folder = tmp_path_factory.mktemp("fa")
    f.save(folder / "f.json")  # whatever was accepted saves, and loads back the same
    assert state(cr.Formation.load(folder / "f.json")) == state(f)


@_LIB
@given(
    vehicles=st.one_of(_anything, st.lists(st.one_of(st.integers(-2, 14), _anything), max_size=3)),
    strategy=st.one_of(st.sampled_from(["shortest", "low-degree"]), _anything),
    max_range=st.one_of(st.none(), st.floats(0.01, 2), _anything),
    at_positions=st.booleans(),
    oracle=st.one_of(st.sampled_from(["auto", "motions"]), _anything),
)
def test_property_lose_arguments(vehicles, strategy, max_range, at_positions, oracle) -> None:
    f = cr.henneberg(12, dim=2, seed=9)
    before = state(f)
    try:
        with deadline(60):
            f.lose(vehicles, strategy=strategy, max_range=max_range, at_positions=at_positions, oracle=oracle)
    except cr.FormationError:
        assert state(f) == before, "a refused loss changed the formation"
        return
    assert f.is_rigid()


@_LIB
@given(
    duration=st.one_of(st.floats(0.01, 2), _anything),
    dt=st.one_of(st.none(), st.floats(1e-3, 0.5), _anything),
    noise=st.one_of(st.floats(0, 0.1), _anything),
    seed=st.one_of(st.none(), st.integers(0, 10), _anything),
    velocity=st.one_of(st.none(), st.lists(st.floats(-1, 1), min_size=2, max_size=2), _anything),
    losses=st.one_of(st.none(), st.dictionaries(st.integers(0, 6), st.floats(0, 1), max_size=2), _anything),
    perturb=st.one_of(st.floats(0, 0.1), _anything),
)
def test_property_simulate_arguments(duration, dt, noise, seed, velocity, losses, perturb) -> None:
    f = cr.henneberg(6, dim=2, seed=2)
    before = state(f)
    res = _expect_clean(
        lambda: cr.simulate(
            f,
            losses,
            duration=duration,
            dt=dt,
            noise=noise,
            seed=seed,
            velocity=velocity,
            perturb=perturb,
            max_steps=2000,
        )
    )
    assert state(f) == before, "simulate changed its formation"
    if res is not None:
        assert np.isfinite(res.shape_error).all()


_steps = st.lists(
    st.dictionaries(
        st.sampled_from(["step", "vehicle", "vehicles", "link", "links", "x"]),
        st.one_of(
            st.sampled_from(["start", "add", "split", "lose"]), _anything, st.lists(st.integers(0, 5), max_size=4)
        ),
        max_size=5,
    )
    | _anything,
    max_size=4,
)


@_LIB
@given(
    steps=st.one_of(_steps, _anything),
    positions=st.one_of(st.just({i: (float(i), float(i * i % 5)) for i in range(6)}), _anything),
    dim=st.one_of(st.none(), _anything),
)
def test_property_replay_arguments(steps, positions, dim) -> None:
    _expect_clean(lambda: cr.replay(steps, positions, dim=dim))


@_LIB
@given(text=st.text(max_size=300) | st.binary(max_size=300).map(lambda b: b.decode("latin-1")))
def test_property_random_text_files(tmp_path_factory: pytest.TempPathFactory, text: str) -> None:
    folder = tmp_path_factory.mktemp("tx")
    p = folder / "x.json"
    p.write_text(text, encoding="utf-8", errors="surrogatepass")
    before = snapshot(folder)
    _expect_clean(lambda: cr.Formation.load(p))
    assert snapshot(folder) == before


@_LIB
@given(text=formation_like_documents())
def test_property_random_documents(tmp_path_factory: pytest.TempPathFactory, text: str) -> None:
    """Random (damaged) formation documents: loaded, or a FormationFileError; the file
    untouched, nothing written; what loads saves and loads back the same."""
    folder = tmp_path_factory.mktemp("rd")
    p = folder / "x.json"
    p.write_text(text, encoding="utf-8")
    before = snapshot(folder)
    try:
        f = cr.Formation.load(p)
    except cr.FormationFileError:
        assert snapshot(folder) == before
        return
    assert snapshot(folder) == before
    g = cr.Formation.from_dict(json.loads(text))
    assert state(g) == state(f)
    f.save(folder / "y.json")
    assert state(cr.Formation.load(folder / "y.json")) == state(f)


@pytest.mark.parametrize("make", ["array", "dict", "add_vehicle", "move", "rigidity_margin"])
def test_huge_coordinates_refused_everywhere(make: str) -> None:
    """The same bound on every way positions come in (so no computation overflows)."""
    big = (3e200, 0.0)
    calls = {
        "array": lambda: cr.Formation(np.array([big, (0, 0)])),
        "dict": lambda: cr.Formation({0: big, 1: (0, 0)}),
        "add_vehicle": lambda: triangle().add_vehicle(9, big),
        "move": lambda: triangle().positions.__setitem__(0, big),
        "rigidity_margin": lambda: cr.rigidity_margin(np.array([big, (0, 0)]), [[0, 1]]),
    }
    refused(calls[make], "3e+200")


@pytest.mark.parametrize("alias", [True, False, 1.0, 4.0, np.float64(2.0), np.True_])
def test_an_id_of_another_type_names_no_vehicle(alias):
    # True == 1 and 1.0 == 1 as dict keys: a lookup must not alias vehicle 1.
    f = cr.henneberg(8, dim=2, seed=1)
    before = state(f)
    assert alias not in f
    for call in (f.lose, f.remove_vehicle, f.neighbours, f.degree):
        with pytest.raises(cr.UnknownVehicleError):
            call(alias)
    with pytest.raises(cr.FormationError):
        f.add_link(0, alias)
    assert state(f) == before


@pytest.mark.parametrize("value", [None, 1j, "x", np.array([1.0, 2.0]), object()])
@pytest.mark.parametrize("operation", ["lose", "augment", "lose_link"])
def test_a_cost_that_is_no_number_is_refused(value, operation):
    f = cr.henneberg(8, dim=2, seed=1)
    if operation == "augment":
        f.remove_link(*f.links[0])
    before = state(f)
    calls = {
        "lose": lambda: f.lose(3, cost=lambda g, a, b: value),
        "augment": lambda: f.augment(cost=lambda g, a, b: value),
        "lose_link": lambda: f.lose_link(*f.links[0], cost=lambda g, a, b: value),
    }
    with pytest.raises(cr.FormationError, match="not a number"):
        calls[operation]()
    assert state(f) == before


def test_merge_and_lose_link_refuse_what_is_no_formation_or_pair_list():
    f = cr.henneberg(8, dim=2, seed=1)
    before = state(f)
    for call in (
        lambda: f.merge(5),
        lambda: f.merge([1, 2]),
        lambda: cr.merge([f, "x"]),
        lambda: cr.merge(5),
        lambda: f.lose_link(*f.links[0], candidates=5),
    ):
        with pytest.raises(cr.FormationError):
            call()
    assert state(f) == before


def test_contraction_of_a_vehicle_without_links_is_refused_cleanly():
    f = cr.Formation({"solo": (0.0, 0.0)}, [])
    with pytest.raises(cr.FormationError, match="no links"):
        f.lose("solo", strategy="contraction")
    assert f.vehicles == ["solo"]


def test_functional_forms_and_map_counts_refuse_what_is_no_formation_or_count():
    f = cr.henneberg(8, dim=2, seed=4)
    m = cr.robustness(f)
    before = state(f)
    for call in (
        lambda: m.worst_vehicles("a"),
        lambda: m.worst_vehicles(-1),
        lambda: m.worst_links(2.5),
        lambda: cr.robustness("f.json"),
        lambda: cr.lose("f.json", 1),
        lambda: cr.merge([f, 3]),
    ):
        with pytest.raises(cr.FormationError):
            call()
    assert len(m.worst_vehicles(3)) == 3 and m.worst_links(0) == []
    assert state(f) == before
