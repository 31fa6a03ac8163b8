"""Hostile input on the command line: bad files, bad arguments, outputs that
would destroy an input. The contract: exit status 2 and ONE line on stderr naming the
problem; never a traceback, a panic or an abort; never a half-written or an overwritten
input; nothing left behind by a refused command.

Fault injection (full disk, file-size limit, kill -9, planted symlinks, Ctrl-C) is in
test_faults.py; the library side in test_hostile_library.py.
"""

from __future__ import annotations

import json
import os
import stat
import threading
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import closeranks as cr
from hostile_helpers import (
    assert_one_line,
    assert_refused,
    cli,
    doc,
    formation_like_documents,
    leftovers,
    run,
    snapshot,
    strict_json,
    triangle_doc,
    write_doc,
)

GIB = 1 << 30


@pytest.fixture
def formation_file(tmp_path: Path) -> Path:
    path = tmp_path / "f.json"
    cr.henneberg(12, dim=2, seed=4).save(path)
    return path


# ---------------------------------------------------------------------- never write over an input
def test_plot_default_output_never_overwrites_the_input(tmp_path: Path) -> None:
    """`closeranks plot form.png` where form.png is a formation file: the default
    picture name is the input's own name. Refused; the input stays."""
    src = tmp_path / "form.png"
    cr.henneberg(8, dim=2, seed=1).save(src)
    before = snapshot(tmp_path)
    assert_refused(cli("plot", src), "form.png")
    assert snapshot(tmp_path) == before
    cr.Formation.load(src)


def test_lose_in_place_is_the_one_update_of_an_input(formation_file: Path) -> None:
    """`closeranks lose FILE -o FILE` (docs/guide.md): the file becomes the repaired
    formation, written atomically; other commands still refuse their input."""
    code, _, err = cli("lose", formation_file, "--vehicle", "1", "-o", formation_file)
    assert code == 0, err
    assert cr.Formation.load(formation_file).n_vehicles == 11
    before = formation_file.read_bytes()
    code, _, err = cli("lose-link", formation_file, "0", "2", "-o", formation_file)
    assert code == 2 and err.startswith("closeranks: error:") and "input file" in err
    assert formation_file.read_bytes() == before


def _special_files(folder: Path) -> list[Path]:
    fifo = folder / "fifo"
    os.mkfifo(fifo)
    made = [fifo]
    if os.geteuid() == 0:  # a character device (as /dev/null is) needs root to make
        os.mknod(folder / "null", 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        made.append(folder / "null")
    return made


def test_an_output_that_is_a_device_or_a_pipe_is_written_into_not_replaced(
    formation_file: Path, tmp_path: Path
) -> None:
    """A rename over `-o /dev/null` would put a regular file in the device's place."""
    for target in _special_files(tmp_path):
        kind = stat.S_IFMT(target.stat().st_mode)
        received: list[bytes] = []
        reader = None
        if stat.S_ISFIFO(kind):
            reader = threading.Thread(target=lambda t=target, r=received: r.append(t.read_bytes()), daemon=True)
            reader.start()
        code, _, err = cli("lose", formation_file, "--vehicle", "1", "-o", target)
        if reader is not None:
            reader.join(timeout=10)
            assert received, f"nothing came through {target.name}"
            assert cr.Formation.from_dict(json.loads(received[0])).n_vehicles == 11
        assert code == 0, err
        assert stat.S_IFMT(target.stat().st_mode) == kind, f"{target.name} was replaced"


@pytest.mark.parametrize("which", ["file", "before", "hardlink", "symlink"])
def test_plot_explicit_output_never_overwrites_an_input(tmp_path: Path, which: str) -> None:
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    cr.henneberg(8, dim=2, seed=1).save(a)
    cr.henneberg(9, dim=2, seed=1).save(b)
    out = {"file": a, "before": b, "hardlink": tmp_path / "x.svg", "symlink": tmp_path / "y.svg"}[which]
    if which == "hardlink":
        os.link(a, out)
    elif which == "symlink":
        os.symlink(a, out)
    before = snapshot(tmp_path)
    assert_refused(cli("plot", a, "--before", b, "-o", out), "input")
    assert snapshot(tmp_path) == before


# ---------------------------------------------------------------------- --vehicle: an exact id wins
@pytest.fixture
def lookalike_ids(tmp_path: Path) -> Path:
    # int 7 and strings that int() reads as 7: "007", "7 " and ARABIC-INDIC DIGIT SEVEN
    d = doc(
        [(7, [0, 0]), ("007", [1, 0]), ("7 ", [0, 1]), ("\u0667", [1, 1.2])],
        [(7, "007"), ("007", "7 "), ("7 ", "\u0667"), (7, "7 "), ("007", "\u0667")],
    )
    return write_doc(tmp_path / "ids.json", d)


@pytest.mark.parametrize("raw, expected", [("007", "007"), ("7 ", "7 "), ("\u0667", "\u0667"), ("7", 7)])
def test_vehicle_exact_id_match_wins(lookalike_ids: Path, raw: str, expected: object) -> None:
    code, out, err = cli("remove", lookalike_ids, "--vehicle", raw, "--json")
    assert code == 0, err
    assert strict_json(out)["removed"] == [expected]


def test_vehicle_ambiguous_id_is_refused(tmp_path: Path) -> None:
    path = write_doc(
        tmp_path / "amb.json", doc([(7, [0, 0]), ("7", [1, 0]), (1, [0, 1])], [(7, "7"), ("7", 1), (7, 1)])
    )
    before = snapshot(tmp_path)
    assert_refused(cli("remove", path, "--vehicle", "7", "-o", tmp_path / "out.json"), "ambiguous")
    assert snapshot(tmp_path) == before


def test_vehicle_not_in_formation_is_refused(formation_file: Path) -> None:
    assert_refused(cli("remove", formation_file, "--vehicle", "0007"), "0007")


@pytest.mark.slow
def test_simulate_lose_exact_id(lookalike_ids: Path, tmp_path: Path) -> None:
    out = tmp_path / "sim"
    code, stdout, err = cli(
        "simulate",
        lookalike_ids,
        "--lose",
        "007@0.5",
        "--duration",
        "1",
        "--no-animation",
        "--no-progress",
        "--json",
        "-o",
        out,
    )
    assert code == 0, err
    summary = strict_json(stdout)
    assert summary["with_repair"]["losses"] == [{"time": 0.5, "vehicle": "007"}]


# ---------------------------------------------------------------------- sizes that cannot fit
@pytest.mark.slow
@pytest.mark.parametrize("method", ["henneberg", "delaunay"])
def test_generate_impossible_size_is_refused(tmp_path: Path, method: str) -> None:
    """10^9 vehicles cannot fit: refused up front (or the allocation failure is caught),
    never an abort. Run under a 4 GiB address-space limit to spare the machine."""
    out = tmp_path / "g.json"
    t = time.monotonic()
    result = run("generate", "--n", str(10**9), "--method", method, "-o", out, timeout=600, address_space=4 * GIB)
    assert_refused(result)
    assert time.monotonic() - t < 300
    assert not out.exists() and leftovers(tmp_path) == []


@pytest.mark.parametrize("n", [str(2**64), str(2**70), str(10**30)])
def test_generate_n_beyond_any_integer_type(n: str) -> None:
    assert_refused(cli("generate", "--n", n), "--n")


# ---------------------------------------------------------------------- unbounded work
@pytest.mark.parametrize("args", [("--dt", "1e-300"), ("--duration", "1e300"), ("--duration", "1e9", "--dt", "1e-3")])
def test_simulate_step_count_is_bounded(formation_file: Path, tmp_path: Path, args: tuple[str, ...]) -> None:
    out = tmp_path / "sim"
    t = time.monotonic()
    result = run(
        "simulate", formation_file, "--lose", "1@0.5", "--no-animation", "--no-progress", "-o", out, *args, timeout=120
    )
    assert_refused(result, "steps", "--max-steps")
    assert time.monotonic() - t < 60
    assert not out.exists()


def test_simulate_max_steps_option(formation_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "sim"
    assert_refused(
        cli(
            "simulate",
            formation_file,
            "--lose",
            "1@0.5",
            "--dt",
            "0.01",
            "--duration",
            "1",
            "--max-steps",
            "50",
            "--no-animation",
            "--no-progress",
            "-o",
            out,
        ),
        "100",
        "--max-steps",
    )
    assert not out.exists()
    assert_refused(cli("simulate", formation_file, "--lose", "1@0.5", "--max-steps", "0", "-o", out), "--max-steps")


@pytest.mark.slow
def test_simulate_max_steps_raised_runs(formation_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "sim"
    code, _, err = cli(
        "simulate",
        formation_file,
        "--lose",
        "1@0.5",
        "--dt",
        "0.01",
        "--duration",
        "1",
        "--max-steps",
        "100",
        "--no-animation",
        "--no-progress",
        "-o",
        out,
    )
    assert code == 0, err


def test_endless_input_is_bounded(tmp_path: Path) -> None:
    """A symlink to /dev/zero is read up to the documented limit, then refused (under a
    4 GiB address-space limit, so a regression cannot eat the machine's memory)."""
    zero = tmp_path / "zero.json"
    os.symlink("/dev/zero", zero)
    t = time.monotonic()
    assert_refused(run("check", zero, timeout=300, address_space=4 * GIB), "zero.json", "--max-input-size")
    assert time.monotonic() - t < 120


def test_max_input_size_option(formation_file: Path, tmp_path: Path) -> None:
    size = formation_file.stat().st_size
    assert_refused(cli("check", formation_file, "--max-input-size", str(size // 2)), "f.json", str(size // 2))
    code, _, err = cli("check", formation_file, "--max-input-size", str(size))
    assert code == 0, err
    zero = tmp_path / "zero.json"
    os.symlink("/dev/zero", zero)
    assert_refused(cli("check", zero, "--max-input-size", "1M"), "zero.json")
    assert_refused(cli("check", formation_file, "--max-input-size", "lots"), "--max-input-size")


# ---------------------------------------------------------------------- silently wrong
@pytest.mark.parametrize("position", [[True, 0], [0, False], ["0.5", "1e1"], [0.5, "1"], [[0], 1], [None, 0]])
@pytest.mark.parametrize("n", [3, 20_000])  # 20,000: the whole-array fast path
def test_positions_must_be_numbers(tmp_path: Path, position: list, n: int) -> None:
    vehicles = [(i, [float(i), float(i * i % 7)]) for i in range(n)]
    vehicles[-1] = (n - 1, position)
    path = write_doc(tmp_path / "p.json", doc(vehicles))
    assert_refused(cli("check", path), f"vehicles[{n - 1}].position")


@pytest.mark.parametrize("scale, offset", [(1e308, 0.0), (1e307, -1.5e308), (1e200, 0.0), (1e-300, 0.0), (1e-310, 0.0)])
def test_extreme_coordinates_strict_json(tmp_path: Path, scale: float, offset: float) -> None:
    """A sound triangle at extreme (finite) coordinates: either judged correctly
    (infinitesimally rigid, finite tolerance) or refused with a clear message; the
    --json output is strict JSON and nothing else is printed."""
    path = write_doc(tmp_path / "t.json", triangle_doc(scale, offset))
    code, out, err = run("check", path, "--at-positions", "--json", timeout=120)
    if code == 2:
        assert_one_line(err)
        assert "coordinate" in err.lower()
        return
    assert code == 0 and err == "", err
    report = strict_json(out)
    assert report["at_positions"]["rigid"] is True


# ---------------------------------------------------------------------- raw exceptions
def test_integer_coordinate_too_big_for_a_float(tmp_path: Path) -> None:
    path = write_doc(
        tmp_path / "big.json",
        None,
        raw='{"format": "closeranks.formation/1", "dim": 2, "vehicles": ['
        '{"id": 0, "position": [0, 0]}, {"id": 1, "position": [1' + "0" * 400 + ', 0]}], "links": []}',
    )
    assert_refused(cli("check", path), "vehicles[1].position")


def test_deeply_nested_json(tmp_path: Path) -> None:
    path = write_doc(tmp_path / "deep.json", None, raw="[" * 100_000 + "]" * 100_000)
    assert_refused(cli("check", path), "deep.json", "nest")


def test_truncated_json_message(tmp_path: Path) -> None:
    path = write_doc(tmp_path / "cut.json", None, raw='{"format": "closeranks.formation/1", "name": "abc')
    msg = assert_refused(cli("check", path), "cut.json", "line 1")
    assert "at at" not in msg


@pytest.mark.parametrize("seed", ["-1", str(2**64), str(2**70)])
def test_generate_bad_seed(seed: str) -> None:
    assert_refused(cli("generate", "--n", "5", "--seed", seed), "seed")


@pytest.mark.parametrize("seed", ["-1", "-99999999999999999999999"])
def test_simulate_bad_seed(formation_file: Path, tmp_path: Path, seed: str) -> None:
    out = tmp_path / "sim"
    assert_refused(
        cli(
            "simulate", formation_file, "--lose", "1@0.5", "--seed", seed, "--no-animation", "--no-progress", "-o", out
        ),
        "seed",
    )
    assert not out.exists()


def test_simulate_refused_leaves_no_folder(formation_file: Path, tmp_path: Path) -> None:
    """A run refused before it starts (the formation cannot lose every vehicle) makes
    no output folder."""
    out = tmp_path / "sim"
    assert_refused(cli("simulate", formation_file, "--lose", "1@99", "--duration", "1", "-o", out), "after the end")
    assert not out.exists()


# ---------------------------------------------------------------------- write errors name the path
def test_generate_output_is_a_folder(tmp_path: Path) -> None:
    target = tmp_path / "taken.json"
    target.mkdir()
    msg = assert_refused(cli("generate", "--n", "5", "--seed", "1", "-o", target), "taken.json")
    assert ".tmp" not in msg
    assert leftovers(tmp_path) == []


def test_plot_output_is_a_folder(formation_file: Path, tmp_path: Path) -> None:
    target = tmp_path / "pic.png"
    target.mkdir()
    msg = assert_refused(cli("plot", formation_file, "-o", target), "pic.png")
    assert ".tmp" not in msg
    assert leftovers(tmp_path) == []


# ---------------------------------------------------------------------- property tests
_PROPERTY = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)


@_PROPERTY
@given(text=formation_like_documents(), command=st.sampled_from(["check", "check-json", "remove", "plot"]))
def test_property_random_documents_on_the_command_line(
    tmp_path_factory: pytest.TempPathFactory, text: str, command: str
) -> None:
    folder = tmp_path_factory.mktemp("doc")
    src = folder / "in.json"
    src.write_text(text, encoding="utf-8")
    before = snapshot(folder)
    out = folder / "out.svg" if command == "plot" else folder / "out.json"
    args = {
        "check": ["check", src, "--at-positions"],
        "check-json": ["check", src, "--json"],
        "remove": ["remove", src, "--vehicle", "0", "-o", out],
        "plot": ["plot", src, "-o", out, "--no-labels"],
    }[command]
    code, stdout, err = cli(*args)
    assert code in (0, 1, 2), (code, err)
    after = snapshot(folder)
    assert after.pop("in.json") == before["in.json"], "the input was changed"
    if code == 2:
        assert_one_line(err)
        assert after == {}, f"a refused command left {sorted(after)}"
    else:
        assert err == "", err
        assert set(after) <= {"out.json", "out.svg"}
        if command == "check-json":
            strict_json(stdout)


_NASTY_ARGS = st.sampled_from(
    [
        "",
        " ",
        "-1",
        "0",
        "1",
        "2",
        "3",
        "nan",
        "inf",
        "-inf",
        "1e-300",
        "1e300",
        "abc",
        "2**70",
        str(2**64),
        str(2**70),
        str(-(2**70)),
        "\u0663",
        "0x10",
        "1_000",
        "1,2",
        "1,nan",
        "0@1",
        "1@-1",
        "007",
        "7 ",
        "\u0667",
        "1" + "0" * 400,
    ]
)
_arg_values = st.one_of(
    _NASTY_ARGS,
    _NASTY_ARGS,
    st.integers(-3, 40).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(max_size=5),
)


def usually(*good: str) -> st.SearchStrategy[str]:
    """A valid value most of the time (so that the others are reached), else anything."""
    return st.one_of(st.sampled_from(good), st.sampled_from(good), _arg_values)


@_PROPERTY
@example(n="5", seed="-1", dim="2", split="0.3", method="henneberg")
@example(n="5", seed=str(2**70), dim="2", split="0.3", method="henneberg")
@example(n=str(2**70), seed="1", dim="2", split="0.3", method="henneberg")
@given(
    n=usually("3", "5", "12"),
    seed=usually("0", "1", "42"),
    dim=usually("2", "3"),
    split=usually("0.3", "0", "1"),
    method=st.sampled_from(["henneberg", "delaunay", "min-delaunay-edge", "nope"]),
)
def test_property_random_generate_arguments(
    tmp_path_factory: pytest.TempPathFactory, n: str, seed: str, dim: str, split: str, method: str
) -> None:
    folder = tmp_path_factory.mktemp("gen")
    out = folder / "g.json"
    try:
        size = int(n)
    except ValueError:
        size = 0
    if 200 < size < 2**64:  # a real (slow) request, not hostile input
        return
    code, _, err = cli(
        "generate", "--n", n, "--seed", seed, "--dim", dim, "--split-probability", split, "--method", method, "-o", out
    )
    assert code in (0, 2), (code, err)
    if code == 2:
        assert_one_line(err)
        assert snapshot(folder) == {}
    else:
        cr.Formation.load(out)
        assert set(snapshot(folder)) == {"g.json"}


@_PROPERTY
@example(vehicle="007", max_range="2", strategy="shortest")
@given(
    vehicle=usually("0", "3", "7"),
    max_range=usually("0.5", "2", "100"),
    strategy=st.sampled_from(["shortest", "low-degree", "cheap"]),
)
def test_property_random_remove_arguments(
    tmp_path_factory: pytest.TempPathFactory, vehicle: str, max_range: str, strategy: str
) -> None:
    folder = tmp_path_factory.mktemp("rm")
    src = folder / "f.json"
    cr.henneberg(12, dim=2, seed=4).save(src)
    before = snapshot(folder)
    code, stdout, err = cli(
        "remove",
        src,
        "--vehicle",
        vehicle,
        "--max-range",
        max_range,
        "--strategy",
        strategy,
        "-o",
        folder / "out.json",
        "--json",
    )
    assert code in (0, 2), (code, err)
    after = snapshot(folder)
    assert after.pop("f.json") == before["f.json"]
    if code == 2:
        assert_one_line(err)
        assert after == {}
    else:
        assert set(after) == {"out.json"}
        assert [str(v) for v in strict_json(stdout)["removed"]] == [vehicle], "not the vehicle named"


@pytest.mark.slow
@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
)
@given(
    lose=usually("1@0.5", "2@0"),
    dt=usually("0.01", "0.05"),
    duration=usually("1", "0.5"),
    seed=usually("0", "3"),
    noise=usually("0", "0.01"),
    velocity=usually("0,0", "0.1,0"),
    frames=usually("2", "5"),
)
def test_property_random_simulate_arguments(
    tmp_path_factory: pytest.TempPathFactory,
    lose: str,
    dt: str,
    duration: str,
    seed: str,
    noise: str,
    velocity: str,
    frames: str,
) -> None:
    folder = tmp_path_factory.mktemp("sim")
    src = folder / "f.json"
    cr.henneberg(6, dim=2, seed=2).save(src)
    before = snapshot(folder)
    code, _, err = cli(
        "simulate",
        src,
        "--lose",
        lose,
        "--dt",
        dt,
        "--duration",
        duration,
        "--seed",
        seed,
        "--noise",
        noise,
        "--velocity",
        velocity,
        "--frames",
        frames,
        "--max-steps",
        "3000",
        "--no-animation",
        "--no-progress",
        "-o",
        folder / "sim",
    )
    assert code in (0, 2), (code, err)
    after = snapshot(folder)
    assert after.pop("f.json") == before["f.json"]
    if code == 2:
        assert_one_line(err)
        assert after == {}, sorted(after)
