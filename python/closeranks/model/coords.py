"""The checks of a formation's dimension and positions, shared by the data model and
the constructions."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import FormationError
from ..validation import MAX_COORDINATE, check_coordinates, real_array

__all__ = ["as_positions", "check_dim"]


def as_positions(coords: Any, dim: int | None) -> tuple[int, np.ndarray]:
    """``(d, (n, d) float array)`` of positions given as an array or a list of points.

    Refuses what is not real numbers (booleans, strings, complex numbers: NumPy would
    read ``True`` as 1 and drop an imaginary part). An empty ``(0, d)`` array gives its
    ``d``; other empty input needs ``dim``.

    Examples
    --------
    >>> as_positions([[0, 0], [1, 0.5]], None)
    (2, array([[0. , 0. ],
           [1. , 0.5]]))
    >>> as_positions([[0, True]], None)
    Traceback (most recent call last):
    ...
    closeranks.errors.FormationError: positions must be real numbers, got a bool
    """
    if dim is not None:
        check_dim(dim)
    pos = real_array(coords, "positions")
    if pos.size == 0:
        if dim is None and pos.ndim == 2 and pos.shape[1] in (2, 3):
            dim = int(pos.shape[1])
        if dim is None:
            raise FormationError("dim must be given for a formation without vehicles")
        pos = pos.reshape(0, dim)
    if pos.ndim != 2:
        raise FormationError(f"positions must be an (n, d) array, got shape {pos.shape}")
    d = pos.shape[1] if dim is None else dim
    if d not in (2, 3):
        raise FormationError(f"dim must be 2 or 3, got {d}")
    if pos.shape[1] != d:
        raise FormationError(f"positions have {pos.shape[1]} coordinates but dim is {d}")
    bad = np.flatnonzero(~np.isfinite(pos).all(axis=1))
    if bad.size:
        raise FormationError(f"position {int(bad[0])} is not finite: {pos[bad[0]].tolist()}")
    big = np.flatnonzero((np.abs(pos) > MAX_COORDINATE).any(axis=1))
    if big.size:
        check_coordinates(pos[big[0]], f"position {int(big[0])}")
    return d, pos


def check_dim(dim: Any) -> int:
    """``dim`` as 2 or 3 (an int: not a float, not a bool).

    Examples
    --------
    >>> check_dim(3)
    3
    >>> check_dim(3.0)
    Traceback (most recent call last):
    ...
    closeranks.errors.FormationError: dim must be 2 or 3, got 3.0
    """
    if isinstance(dim, (bool, np.bool_)) or not isinstance(dim, (int, np.integer)) or dim not in (2, 3):
        raise FormationError(f"dim must be 2 or 3, got {dim!r}")
    return int(dim)
