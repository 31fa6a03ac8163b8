"""The integration step of the formation-control simulation: the default gain, a step
that keeps RK4 stable on the gradient law, and the bound on the number of steps."""

from __future__ import annotations

import numpy as np

from ..errors import FormationError

__all__ = ["check_steps", "default_gain", "stable_dt"]


def default_gain(lengths: np.ndarray) -> float:
    """``1 / l^2``, ``l`` the median positive reference link length (1 without links):
    the gain that makes the gradient law's rate independent of the formation's scale.

    Examples
    --------
    >>> default_gain(np.array([0.0, 2.0, 2.0, 4.0]))
    0.25
    """
    pos_len = lengths[lengths > 0]
    return 1.0 / float(np.median(pos_len)) ** 2 if pos_len.size else 1.0


def stable_dt(reference: np.ndarray, links: np.ndarray, gain: float, lengths: np.ndarray | None = None) -> float:
    """The default RK4 step for the gradient law on these links: ``0.8 / (2 gain L)``.

    ``L`` is the largest eigenvalue of ``R^T R`` (R the rigidity matrix at the reference
    shape, with rows scaled to the reference lengths when ``lengths`` is given): exact
    for up to 400 vehicles, else the bound ``2 max_i sum_j d_ij^2``. The Jacobian at the
    reference is ``-2 gain R^T R``, so ``dt * |lambda| <= 0.8``, well inside the RK4
    stability interval (about 2.78 on the negative real axis).

    Examples
    --------
    >>> triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8]])
    >>> round(stable_dt(triangle, np.array([[0, 1], [1, 2], [0, 2]]), gain=1.0), 4)
    0.143
    """
    n, dim = reference.shape
    if links.shape[0] == 0:
        return 0.1
    e = reference[links[:, 0]] - reference[links[:, 1]]
    if lengths is not None:
        norm = np.linalg.norm(e, axis=1)
        e = e * np.divide(lengths, norm, out=np.zeros_like(norm), where=norm > 0)[:, None]
    if n <= 400:
        R = np.zeros((links.shape[0], dim * n))
        rows = np.arange(links.shape[0])
        for c in range(dim):
            R[rows, dim * links[:, 0] + c] = e[:, c]
            R[rows, dim * links[:, 1] + c] = -e[:, c]
        top = float(np.linalg.eigvalsh(R @ R.T)[-1])
    else:
        load = np.zeros(n)
        d2 = np.einsum("ij,ij->i", e, e)
        np.add.at(load, links[:, 0], d2)
        np.add.at(load, links[:, 1], d2)
        top = 2.0 * float(load.max())
    return 0.8 / (2.0 * gain * top) if top > 0 else 0.1


def check_steps(duration: float, dt: float, max_steps: int) -> None:
    """Refuse a run of more than ``max_steps`` integration steps, before any work.

    Examples
    --------
    >>> check_steps(10.0, 0.01, 1000)
    >>> check_steps(10.0, 0.001, 1000)
    Traceback (most recent call last):
    ...
    closeranks.errors.FormationError: the run needs 10000 integration steps (duration 10 / dt 0.001), more than max_steps=1000: give a larger dt or a shorter duration, or raise max_steps (--max-steps)
    """
    ratio = duration / dt
    if not np.isfinite(ratio) or np.ceil(ratio - 1e-9) > max_steps:
        count = f"{int(np.ceil(ratio - 1e-9))}" if np.isfinite(ratio) and ratio < 1e15 else f"{ratio:.3g}"
        raise FormationError(
            f"the run needs {count} integration steps (duration {duration:g} / dt {dt:g}), more than "
            f"max_steps={max_steps}: give a larger dt or a shorter duration, or raise max_steps (--max-steps)"
        )
