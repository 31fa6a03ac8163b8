"""Command line: outputs, --json, exit codes 0/1/2, one-line errors, inputs untouched."""

import json
import subprocess
import sys

import pytest

import closeranks as cr
from closeranks.cli import main

# Every test here starts the command in a new interpreter, as a user does (seconds each);
# tests/test_api.py runs the command line in-process in the quick loop.
pytestmark = pytest.mark.slow


def run(*args):
    p = subprocess.run([sys.executable, "-m", "closeranks.cli", *args], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def test_python_dash_m_closeranks_is_the_command():
    p = subprocess.run([sys.executable, "-m", "closeranks", "--version"], capture_output=True, text=True)
    assert (p.returncode, p.stdout.strip()) == (0, f"closeranks {cr.__version__}")
    p = subprocess.run([sys.executable, "-m", "closeranks", "lose"], capture_output=True, text=True)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1


@pytest.fixture
def formation_file(tmp_path):
    f = cr.henneberg(25, dim=2, seed=11)
    path = tmp_path / "f.json"
    f.save(path)
    return path


def test_generate_check_lose(tmp_path):
    out = tmp_path / "g.json"
    assert main(["generate", "--dim", "2", "--n", "30", "--method", "henneberg", "--seed", "3", "-o", str(out)]) == 0
    f = cr.Formation.load(out)
    assert f.n_vehicles == 30 and f.is_isostatic()
    code, stdout, _ = run("check", str(out), "--json", "--at-positions")
    assert code == 0
    rep = json.loads(stdout)
    for key in (
        "dim",
        "vehicles",
        "links",
        "rigid",
        "isostatic",
        "dof",
        "redundant_links",
        "rigid_components",
        "at_positions",
    ):
        assert key in rep
    assert rep["isostatic"] and rep["dof"] == 0 and rep["at_positions"]["margin"] > 0
    v = max(f.vehicles, key=f.degree)
    k = f.degree(v)
    code, stdout, _ = run("lose", str(out), "--vehicle", str(v), "--json", "-o", str(tmp_path / "h.json"))
    assert code == 0
    rep = json.loads(stdout)
    assert rep["removed"] == [v] and len(rep["added"]) == k - 2 and rep["isostatic"]
    assert rep["kept"] == f.n_links - k
    h = cr.Formation.load(tmp_path / "h.json")
    assert h.n_vehicles == 29 and h.is_isostatic()


def test_generate_to_stdout_is_a_formation():
    code, stdout, _ = run("generate", "--n", "6", "--seed", "1")
    assert code == 0
    f = cr.Formation.from_dict(json.loads(stdout))
    assert f.n_vehicles == 6 and f.is_isostatic()


def test_require_exit_status(tmp_path):
    f = cr.Formation({0: (0, 0), 1: (1, 0), 2: (0, 1), 3: (1, 1)}, [(0, 1), (1, 2), (2, 3)])
    p = tmp_path / "flex.json"
    f.save(p)
    assert run("check", str(p), "--require", "rigid")[0] == 1
    assert run("check", str(p))[0] == 0
    f.add_link(0, 3)
    f.add_link(0, 2)
    f.add_link(1, 3)
    f.save(p)
    assert run("check", str(p), "--require", "rigid")[0] == 0
    assert run("check", str(p), "--require", "isostatic")[0] == 1


def test_require_inf_rigid_of_a_degenerate_formation_exits_1(tmp_path):
    # A valid file that is not infinitesimally rigid (flattened onto a line: more flexes and
    # self-stresses than the sparse path counts) exited 2, the sparse path's refusal; it
    # lacks the property, so 1, with the normal report. Oracle for "not rigid": numpy's
    # SVD of R (tests/test_at_positions.py compares the ranks).
    f = cr.henneberg(600, dim=2, seed=1)
    g = cr.Formation({v: (p[0], 0.0) for v, p in f.positions.items()}, f.links)
    p = tmp_path / "flat.json"
    g.save(p)
    code, stdout, stderr = run("check", str(p), "--require", "inf-rigid")
    assert (code, stderr) == (1, "") and "NOT infinitesimally rigid" in stdout
    code, stdout, _ = run("check", str(p), "--at-positions", "--json")
    rep = json.loads(stdout)["at_positions"]
    assert code == 0 and rep["rigid"] is False and rep["margin"] == 0.0


def assert_usage_error(code, stdout, stderr, fragment):
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert fragment in lines[0]
    assert "Traceback" not in stderr


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["check"], "file"),
        (["frobnicate"], "invalid choice"),
        (["generate", "--n", "x"], "invalid int"),
        (["generate", "--n", "1", "--dim", "2"], "n must be"),
        (["generate", "--n", "5", "--split-probability", "2"], "split_probability"),
        ([], "missing command"),
    ],
)
def test_usage_errors(args, fragment):
    assert_usage_error(*run(*args), fragment)


def test_bad_inputs_exit_2_and_leave_files(tmp_path, formation_file):
    original = formation_file.read_bytes()
    bad = tmp_path / "bad.json"
    bad.write_text("{oops")
    assert_usage_error(*run("check", str(bad)), "not valid JSON")
    assert_usage_error(*run("check", str(tmp_path / "missing.json")), "no such file")
    assert_usage_error(*run("remove", str(formation_file), "--vehicle", "999"), "999")
    assert_usage_error(*run("remove", str(formation_file), "--vehicle", "3", "--vehicle", "3"), "twice")
    assert_usage_error(*run("remove", str(formation_file), "--vehicle", "3", "--max-range", "-1"), "max_range")
    assert_usage_error(
        *run("remove", str(formation_file), "--vehicle", "3", "-o", str(tmp_path / "no" / "x.json")), "does not exist"
    )
    assert formation_file.read_bytes() == original


def test_lose_max_range_too_small_fails_cleanly(tmp_path, formation_file):
    f = cr.Formation.load(formation_file)
    v = next(v for v in f.vehicles if f.degree(v) >= 4)
    out = tmp_path / "out.json"
    code, stdout, stderr = run("lose", str(formation_file), "--vehicle", str(v), "--max-range", "1e-6", "-o", str(out))
    assert_usage_error(code, stdout, stderr, "missing")
    assert not out.exists()


def test_string_ids_on_the_command_line(tmp_path):
    f = cr.Formation(
        {"a": (0, 0), "b": (1, 0), "c": (0.5, 1), "d": (1.5, 1)},
        [("a", "b"), ("b", "c"), ("a", "c"), ("b", "d"), ("c", "d")],
    )
    p = tmp_path / "s.json"
    f.save(p)
    code, stdout, _ = run("remove", str(p), "--vehicle", "d", "--json")
    assert code == 0 and json.loads(stdout)["removed"] == ["d"]


def test_check_json_of_a_single_vehicle_is_valid_json(tmp_path):
    p = tmp_path / "one.json"
    cr.Formation({"solo": (0.0, 0.0)}, []).save(p)
    code, stdout, _ = run("check", str(p), "--json", "--at-positions")
    assert code == 0
    rep = json.loads(stdout, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert rep["rigid"] and rep["at_positions"]["rigid"] and rep["at_positions"]["margin"] is None
    code, stdout, _ = run("check", str(p), "--at-positions")
    assert code == 0 and "n/a" in stdout
