"""Types of the Rust binding ``closeranks._core`` (crates/python/src/).

The core works on vertex *slots* (``u32``): a slot is never reused after its vertex is
removed. Arrays of pairs are ``(m, 2)`` ``uint32`` arrays; arrays passed in must have
exactly that dtype. Errors are the exceptions of :mod:`closeranks.errors`.
"""

from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str

_U32 = npt.NDArray[np.uint32]
_F64 = npt.NDArray[np.float64]

class Framework:
    """Graph and rigidity state of a formation, on vertex slots: an incremental (2,3)
    pebble game in 2D, exact rank over GF(2^61 - 1) at random generic coordinates in 3D."""

    def __init__(self, dim: int, seed: int) -> None: ...
    def copy(self) -> Framework: ...
    @property
    def n_vertices(self) -> int: ...
    @property
    def n_edges(self) -> int: ...
    @property
    def n_slots(self) -> int: ...
    def add_vertices(self, count: int) -> int:
        """Adds ``count`` vertices; returns the first new slot."""
    def add_edge(self, u: int, v: int) -> None: ...
    def add_edges(self, edges: _U32, positions: npt.NDArray[np.float64] | None = None) -> None:
        """Adds the ``(m, 2)`` edges to the graph (all or none); the pebble game takes
        them on the first call that reads or changes it, in an order set by
        ``positions`` ``(n_slots, 2)`` when given."""
    def remove_edge(self, u: int, v: int) -> None: ...
    def remove_vertex(self, v: int) -> list[int]:
        """Removes a vertex and its edges; returns its former neighbours."""
    def has_edge(self, u: int, v: int) -> bool: ...
    def neighbors(self, v: int) -> _U32: ...
    def degree(self, v: int) -> int: ...
    def degrees(self) -> _U32:
        """Degree per slot (0 for dead slots)."""
    def vertices(self) -> _U32:
        """The live slots, ascending."""
    def edges(self) -> _U32: ...
    def coords(self) -> npt.NDArray[np.uint64]:
        """The generic coordinates, ``dim`` per slot."""
    def rank(self) -> int: ...
    def dof(self) -> int: ...
    def error_bound(self) -> float: ...
    def is_independent(self, u: int, v: int) -> bool: ...
    def greedy_basis(self, edges: _U32) -> npt.NDArray[np.bool_]:
        """Per pair, in the given order: not implied by the pairs before it."""
    def rigid_components(self) -> list[_U32]: ...
    def redundant_edges(self) -> _U32: ...
    def candidate_pairs(self, v: int) -> _U32:
        """Non-adjacent pairs of neighbours of ``v``, as (a, b) rows with a < b, in
        ascending order of (a, b) (the closing greedy's tie order relies on it)."""
    def candidates_by_length(self, v: int, positions: _F64) -> tuple[_U32, _F64]:
        """:meth:`candidate_pairs` of ``v`` with their lengths at ``positions``
        ``(n_slots, dim)``, shortest first (ties in pair order); the lengths have the
        bits of ``np.linalg.norm`` of the differences."""
    def lose(self, v: int, candidates: _U32, oracle: str = "auto") -> tuple[_U32, int, int, int | None]:
        """Loses ``v`` and closes ranks with the first independent ``candidates``:
        ``(added, deficiency, missing, restored slot or None)``."""

def random_henneberg(
    n: int, dim: int, split_probability: float, geometric: bool, seed: int, conditioned: bool = False
) -> tuple[npt.NDArray[np.float64], _U32, list[tuple[Any, ...]]]:
    """Random Henneberg formation: ``(points (n, d), edges (m, 2), steps)``; with
    ``conditioned`` (geometric only) the best-conditioned attachments among the nearest."""

def recover_sequence_2d(n_slots: int, vertices: list[int], edges: _U32) -> list[tuple[Any, ...]]:
    """A Henneberg sequence that builds the given Laman graph (2D)."""

# Whole-formation analyses (crates/python/src/analysis.rs): global rigidity, redundancy,
# rigid components in any dimension, robustness maps.
def global_rigidity(fw: Framework, method: str = "stress", seed: int = 0) -> dict[str, Any]:
    """Global rigidity by the stress test or (2D) combinatorially; a dict."""

def vertex_safety(fw: Framework, method: str = "auto", seed: int = 0) -> tuple[bool, npt.NDArray[np.bool_], float, str]:
    """Per live vertex: rigid without it? ``(rigid, safe, error_bound, method)``."""

def link_safety(fw: Framework, method: str = "auto") -> tuple[bool, npt.NDArray[np.bool_], float, str]:
    """Per link: rigid without it? ``(rigid, safe, error_bound, method)``."""

def redundantly_rigid(fw: Framework, k: int, kind: str, method: str = "auto", seed: int = 0) -> dict[str, Any]:
    """Rigid after removing any at most ``k`` vertices / links; a dict with a witness."""

def rigid_components(fw: Framework, semantics: str = "induced", seed: int = 0) -> tuple[list[_U32], float]:
    """Rigid components in any dimension and the error bound."""

def vehicle_loss_map(
    fw: Framework,
    vehicles: _U32,
    candidates: _U32,
    offsets: npt.NDArray[np.uint64],
    oracle: str = "auto",
    positions: npt.NDArray[np.float64] | None = None,
) -> tuple[_U32, npt.NDArray[np.uint64], npt.NDArray[np.uint64], npt.NDArray[np.uint64]]:
    """Per vehicle, what losing it alone would do: ``(added, offsets, deficiency, missing)``."""

def link_loss_map(
    fw: Framework, links: _U32, candidates: _U32, offsets: npt.NDArray[np.uint64]
) -> tuple[_U32, npt.NDArray[np.uint64], npt.NDArray[np.uint64], npt.NDArray[np.uint64]]:
    """Per link, what its failure alone would need; as :func:`vehicle_loss_map`."""

def stress_test_error_bound(dim: int, n: int) -> float:
    """The stress test's bound on a wrong "not globally rigid"."""

def greedy_extension(
    dim: int, coords: npt.NDArray[np.uint64], kept: _U32, candidates: _U32
) -> tuple[npt.NDArray[np.bool_], int, int]:
    """Matroid greedy over ``candidates`` contracted by ``kept`` at generic ``coords``:
    ``(accepted, kept_rank, rank)``."""

def greedy_extension_2d(
    n_slots: int, kept: _U32, candidates: _U32, target: int
) -> tuple[npt.NDArray[np.bool_], int, int]:
    """The same in the plane by the pebble game, stopping at rank ``target``."""

def body_greedy(
    dim: int, coords: npt.NDArray[np.uint64], body: _U32, n_bodies: int, candidates: _U32
) -> npt.NDArray[np.bool_]:
    """Greedy over ``candidates`` between rigid parts (``body`` per slot)."""

def json_vehicles(ids: bytes, coords: bytes, dim: int) -> bytes:
    """``[{"id":..,"position":[..]},...]`` spliced from the flat JSON arrays ``ids`` and
    ``coords`` (``dim`` numbers per id)."""

def json_pairs(values: bytes) -> bytes:
    """``[[a,b],...]`` from the flat JSON array ``[a,b,...]``."""

def float_rows(rows: Any, width: int) -> npt.NDArray[np.float64] | None:
    """A list of lists of ``width`` Python floats and ints (not bools) as an (n, width)
    array; None for anything else."""

def int_rows(rows: Any, width: int) -> npt.NDArray[np.int64] | None:
    """A list of lists of ``width`` Python ints within 64 bits (not bools) as an (n, width)
    array; None for anything else."""

def is_index_range(values: Any) -> bool:
    """Whether ``values`` is exactly the list ``[0, 1, ..., n - 1]`` of Python ints."""

def vehicle_table(vehicles: Any, dim: int) -> tuple[list[Any], npt.NDArray[np.float64]] | None:
    """The ``"id"`` values and the ``"position"`` rows of a list of vehicle dicts; None
    when anything is not exactly that."""

def scan_formation(
    data: bytes,
) -> tuple[bytes, npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64], bool] | None:
    """The bytes of a formation file as (the text with the values of ``"vehicles"`` and
    ``"links"`` each replaced by ``[]``, the int64 ids, the (n, k) float64 positions, the
    (m, 2) int64 link ends, whether the ids are 0..n-1) when it has the plain common
    shape; None for anything else."""

class LUFactors:
    """The factors ``L`` (unit lower triangular: its stored diagonal is ignored) and
    ``U`` of an LU, in compressed sparse columns with their diagonals."""

    def __init__(
        self,
        l_indptr: npt.NDArray[np.int64],
        l_indices: _U32,
        l_values: npt.NDArray[np.float64],
        u_indptr: npt.NDArray[np.int64],
        u_indices: _U32,
        u_values: npt.NDArray[np.float64],
    ) -> None: ...
    def solve(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``(L U)^-1 B`` for a C-contiguous block ``B`` of shape ``(n, k)``."""
    def solve_transposed(self, b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """``(L U)^-T B`` for a C-contiguous block ``B`` of shape ``(n, k)``."""

def nested_dissection(points: npt.NDArray[np.float64], edges: _U32, leaf: int) -> _U32:
    """An elimination order of the vertices by geometric nested dissection (median
    splits of the widest coordinate, minimum vertex covers as separators), parts of at
    most ``leaf`` vertices left whole."""
