"""Distance-based formation control with vehicle losses, with and without closing ranks.

Vehicles are single integrators under the gradient law of Krick, Broucke & Francis
(2009), which holds the reference length ``d_ij`` of every link::

    dp_i/dt = -k * sum_j (|p_i - p_j|^2 - d_ij^2) (p_i - p_j)  +  v  +  w_i(t)

(``v`` a common formation velocity, ``w_i`` a disturbance), the negative gradient of
``V = k/4 * sum_links (|p_i - p_j|^2 - d_ij^2)^2``. Reference lengths come from the
formation's own positions (the reference shape). When a vehicle is lost it stops and
its links vanish; with ``repair=True`` the formation closes ranks
(:meth:`Formation.lose` on a copy) and each new link holds its length in the reference
shape.

A *directed* formation (``Formation(..., directed=True)``) runs the directed gradient
law: each vehicle descends only its own potential, the links it maintains,
``dp_i/dt = -k * sum_{j: i maintains (i, j)} (|p_i - p_j|^2 - d_ij^2)(p_i - p_j) + w_i``,
and ``v`` moves only the vehicles that maintain no link (the leader): the others follow
through their links. Its shape is held when the formation is persistent (Hendrickx,
Anderson, Delvenne & Blondel 2007; for cycle-free formations the law converges, Cao,
Anderson, Morse & Yu 2008); a rigid formation that is not constraint consistent drifts.

Integration is fixed-step classical Runge-Kutta (RK4). Measurement noise and the
disturbance are sampled once per step and held over it (zero-order hold, as a sampled
controller sees them). The default step is ``dt = 0.8 / (2 k L)``, ``L`` the largest
eigenvalue of ``R^T R`` (R the rigidity matrix at the reference shape, with every link
a repair could add: see :func:`stable_dt`). The Jacobian at the reference shape is
``-2 k R^T R``, so ``|lambda| dt <= 0.8``, well inside the RK4 stability interval
(about 2.78), which leaves room for transients; a run that blows up anyway raises.

Convergence is at a rate set by the *smallest* non-trivial eigenvalue of ``R^T R``
(the square of the rigidity margin): a nearly degenerate formation holds its shape
only weakly. The default :func:`closeranks.henneberg` and
:func:`closeranks.constructions.lattice_formation` build well-conditioned ones.

The shape error at time t is the RMS distance, over the vehicles still flying, between
their positions and the reference shape moved by the best proper rigid motion
(Kabsch/Procrustes, rotation and translation, no scaling, no reflection).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..closing.options import loss_options
from ..closing.strategies import STIFFEST
from ..errors import FormationError, UnknownVehicleError
from ..validation import check_int, check_number, check_seed, real_array
from .result import SimulationResult, shape_error
from .step import check_steps, default_gain, stable_dt

if TYPE_CHECKING:
    from ..closing import Repair
    from ..model import Formation

__all__ = ["simulate", "stable_dt", "MAX_FRAMES", "MAX_STEPS"]

#: Frames kept in a result at most (trajectories are thinned evenly beyond this).
MAX_FRAMES = 4000
#: Integration steps a run may take by default (``duration / dt``); a run that needs
#: more is refused before it starts (``max_steps=`` raises the bound).
MAX_STEPS = 1_000_000


def simulate(
    f: Formation,
    losses: Mapping[Hashable, float] | None = None,
    repair: bool = True,
    duration: float = 20.0,
    dt: float | None = None,
    noise: float = 0.0,
    disturbance: float | Callable[[float, np.ndarray], np.ndarray] = 0.0,
    velocity: Sequence[float] | None = None,
    seed: int | None = None,
    progress: bool = False,
    *,
    gain: float | None = None,
    initial: Mapping[Hashable, Sequence[float]] | np.ndarray | None = None,
    perturb: float = 0.0,
    strategy: str = "shortest",
    max_range: float | None = None,
    max_frames: int = MAX_FRAMES,
    max_steps: int = MAX_STEPS,
) -> SimulationResult:
    """Simulate distance-based formation control with vehicle losses.

    Parameters
    ----------
    f : Formation
        The formation; its positions are the reference shape. It is not changed.
    losses : {id: time}, optional
        Vehicles lost and when (``0 <= time <= duration``); simultaneous losses are
        handled in the order given.
    repair : bool
        Close ranks at each loss (new links hold their reference lengths) or not.
    duration : float
        Simulated time.
    dt : float, optional
        RK4 step; default :func:`stable_dt` (see the module notes).
    noise : float
        Standard deviation of the measurement noise on each relative position
        ``p_j - p_i`` a vehicle measures, fresh every step, independent at each end.
    disturbance : float or callable
        A float ``s``: every vehicle is pushed by its own constant random velocity
        drawn once from ``N(0, s^2 I)`` (a persistent disturbance such as a current or
        an actuator bias). A callable ``disturbance(t, positions) -> (n, d)`` gives
        the disturbance velocity itself (rows of lost vehicles are ignored).
    velocity : sequence of d floats, optional
        A constant velocity of the whole formation (directed: of the vehicles that
        maintain no link).
    seed : int, optional
        Seeds the disturbance, the perturbation and the noise (separate streams, so two
        runs with the same seed, with and without repair, see the same disturbance).
    progress : bool
        A tqdm progress bar.
    gain : float, optional
        ``k``; default ``1 / l^2`` with ``l`` the median reference link length, which
        makes the time scale independent of the formation's size.
    initial : {id: position} or (n, d) array, optional
        Start positions (default: the reference shape), in the order of
        ``f.to_arrays()[0]`` for an array.
    perturb : float
        Standard deviation of a random Gaussian offset added to every start position.
    strategy, max_range
        Passed to :meth:`Formation.lose` when repairing (``"stiffest"`` closes ranks at
        the reference positions, ``at_positions=True``).
    max_frames : int
        At most this many frames are recorded (evenly thinned; the last step always).
    max_steps : int
        Refuse a run that needs more integration steps than this (default
        :data:`MAX_STEPS`, a million), before it starts.

    Returns
    -------
    SimulationResult

    Raises
    ------
    FormationError
        Bad parameters, an unknown vehicle, a loss outside ``[0, duration]``, more
        than ``max_steps`` steps, or a run that diverged (then give a smaller ``dt``). With ``repair=True``, the errors of
        :meth:`Formation.lose` (e.g. :class:`NotRigidError` for a flexible formation).

    Examples
    --------
    >>> import closeranks as cr
    >>> from closeranks.simulation import lattice_formation
    >>> f = lattice_formation(7)
    >>> res = cr.simulate(f, duration=40, perturb=0.05, seed=1)
    >>> bool(res.shape_error[0] > 1e-2 and res.final_shape_error < 1e-5)
    True
    >>> v = max(f.vehicles, key=f.degree)
    >>> run = cr.simulate(f, {v: 1.0}, repair=True, duration=5, disturbance=0.01, seed=1)
    >>> len(run.repairs[0].added) == f.degree(v) - 2
    True
    """
    run = _Run(
        f,
        losses,
        repair,
        duration,
        dt,
        noise,
        disturbance,
        velocity,
        seed,
        gain,
        initial,
        perturb,
        strategy,
        max_range,
        max_frames,
        max_steps,
    )
    run.run(progress)
    return run.result()


class _Run:
    """One simulation: the setup (checked), the state advanced step by step, what is
    recorded. :func:`simulate` makes one, runs it and returns its result."""

    def __init__(
        self,
        f: Formation,
        losses: Mapping[Hashable, float] | None,
        repair: bool,
        duration: float,
        dt: float | None,
        noise: float,
        disturbance: float | Callable[[float, np.ndarray], np.ndarray],
        velocity: Sequence[float] | None,
        seed: int | None,
        gain: float | None,
        initial: Mapping[Hashable, Sequence[float]] | np.ndarray | None,
        perturb: float,
        strategy: str,
        max_range: float | None,
        max_frames: int,
        max_steps: int = MAX_STEPS,
    ) -> None:
        ids, reference, links = f.to_arrays()
        n, dim = reference.shape
        self.ids, self.reference, self.n, self.dim = ids, reference, n, dim
        self.slot = {v: i for i, v in enumerate(ids)}
        self.duration = check_number(duration, "duration", 0.0, strict=True)
        self.noise = check_number(noise, "noise")
        self.perturb = check_number(perturb, "perturb")
        if isinstance(max_frames, (bool, np.bool_)) or not isinstance(max_frames, (int, np.integer)) or max_frames < 2:
            raise FormationError(f"max_frames must be an integer >= 2, got {max_frames!r}")
        max_steps = check_int(max_steps, "max_steps", minimum=1)
        if not isinstance(repair, (bool, np.bool_)):
            raise FormationError(f"repair must be True or False, got {repair!r}")
        if repair:
            loss_options(strategy, max_range, at_positions=strategy == STIFFEST)  # refused now, not at the first loss
        if losses is not None and not isinstance(losses, Mapping):
            raise FormationError(f"losses must be a mapping {{vehicle: time}}, got {losses!r}")
        self.schedule = self._schedule(losses)
        lengths = np.linalg.norm(reference[links[:, 0]] - reference[links[:, 1]], axis=1) if links.size else np.zeros(0)
        self.gain = default_gain(lengths) if gain is None else gain
        self.gain = check_number(self.gain, "gain", 0.0, strict=True)
        step = self._default_dt(f, links) if dt is None else check_number(dt, "dt", 0.0, strict=True)
        check_steps(self.duration, step, max_steps)
        self.vel = np.zeros(dim) if velocity is None else real_array(velocity, "velocity")
        if self.vel.shape != (dim,) or not np.isfinite(self.vel).all():
            raise FormationError(f"velocity must be {dim} finite numbers, got {velocity!r}")
        self.seed = None if seed is None else check_seed(seed)
        rng_dist, rng_pert, self.rng_noise = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
        self._disturbance(disturbance, rng_dist)
        self.p = reference.copy() if initial is None else _positions_array(ids, initial, "initial", dim)
        if self.perturb > 0:
            self.p = self.p + rng_pert.normal(0.0, self.perturb, size=self.p.shape)
        self.repair, self.strategy, self.max_range = bool(repair), strategy, max_range
        self.g = f.copy()  # the formation whose graph evolves (repairs happen here)
        self.alive = np.ones(n, dtype=bool)
        self.la, self.lb, self.ld2 = links[:, 0].copy(), links[:, 1].copy(), lengths**2
        self.directed = f.directed  # links are then rows (maintainer, other)
        self._leaders()
        self.steps = max(1, int(np.ceil(self.duration / step - 1e-9)))
        self.dt = self.duration / self.steps  # land exactly on the end time
        self._frames(int(max_frames))
        self.applied: list[tuple[float, Hashable]] = []
        self.repairs: list[Repair] = []
        self.events: list[tuple[float, list[tuple[Hashable, Hashable]]]] = [(0.0, list(self.g.links))]
        self.next_loss = 0

    # ---------------------------------------------------------------- setup
    def _schedule(self, losses: Mapping[Hashable, float] | None) -> list[tuple[float, Hashable]]:
        schedule: list[tuple[float, Hashable]] = []
        for v, t in (losses or {}).items():
            if v not in self.slot:
                raise UnknownVehicleError(f"lost vehicle {v!r} is not in the formation")
            t = check_number(t, f"loss time of vehicle {v!r}")
            if t > self.duration:
                raise FormationError(
                    f"vehicle {v!r} is lost at t={t:g}, after the end of the run (duration {self.duration:g})"
                )
            schedule.append((t, v))
        schedule.sort(key=lambda tv: tv[0])  # stable: simultaneous losses keep their order
        if len(schedule) >= self.n:
            raise FormationError("every vehicle would be lost")
        return schedule

    def _default_dt(self, f: Formation, links: np.ndarray) -> float:
        # Links a repair may add (pairs of a lost vehicle's neighbours) only raise the top
        # eigenvalue, so include them: one step that stays stable for the whole run, the
        # same with and without repair.
        slot = self.slot
        extra = [
            (slot[a], slot[b])
            for _, v in self.schedule
            for i, a in enumerate(f.neighbours(v))
            for b in f.neighbours(v)[i + 1 :]
        ]
        every = np.unique(np.sort(np.vstack([links, np.array(extra, dtype=np.int64).reshape(-1, 2)]), axis=1), axis=0)
        return stable_dt(self.reference, every, self.gain)

    def _disturbance(
        self, disturbance: float | Callable[[float, np.ndarray], np.ndarray], rng: np.random.Generator
    ) -> None:
        n, dim = self.n, self.dim
        self.dist_fn: Callable[[float, np.ndarray], np.ndarray] | None
        if callable(disturbance):
            self.dist_fn = disturbance
            self.bias = np.zeros((n, dim))
            self.dist_param: Any = "callable"
        else:
            self.dist_param = check_number(disturbance, "disturbance")
            self.bias = rng.normal(0.0, self.dist_param, size=(n, dim)) if self.dist_param > 0 else np.zeros((n, dim))
            self.dist_fn = None

    def _frames(self, max_frames: int) -> None:
        steps = self.steps
        stride = max(1, int(np.ceil((steps + 1) / max_frames)))
        rec_steps = list(range(0, steps + 1, stride))
        if rec_steps[-1] != steps:
            rec_steps.append(steps)
        self.rec_index = {s: i for i, s in enumerate(rec_steps)}
        T = len(rec_steps)
        self.traj = np.full((T, self.n, self.dim), np.nan)
        self.link_err = np.zeros(T)
        self.times = np.array(rec_steps, dtype=np.float64) * self.dt

    # ---------------------------------------------------------------- dynamics
    def drift(self, x: np.ndarray, eta_a: np.ndarray | None, eta_b: np.ndarray | None, w: np.ndarray) -> np.ndarray:
        la, lb, ld2 = self.la, self.lb, self.ld2
        e = x[la] - x[lb]  # what a sees of b is -e; the law uses p_a - p_b
        u = np.zeros_like(x)
        if eta_a is None or eta_b is None:
            force = (np.einsum("ij,ij->i", e, e) - ld2)[:, None] * e
            np.add.at(u, la, -force)
            if not self.directed:
                np.add.at(u, lb, force)
        else:
            ea, eb = e + eta_a, -e + eta_b  # each end measures the relative position itself
            np.add.at(u, la, -(np.einsum("ij,ij->i", ea, ea) - ld2)[:, None] * ea)
            if not self.directed:
                np.add.at(u, lb, -(np.einsum("ij,ij->i", eb, eb) - ld2)[:, None] * eb)
        u *= self.gain
        u += w
        u[~self.alive] = 0.0
        return u

    def apply_losses(self, t_now: float) -> None:
        """Lose the vehicles due by ``t_now`` (closing ranks or not); update the links."""
        changed = False
        g, schedule = self.g, self.schedule
        while self.next_loss < len(schedule) and schedule[self.next_loss][0] <= t_now + 1e-9 * self.dt:
            t_loss, v = schedule[self.next_loss]
            self.next_loss += 1
            if self.repair:
                repair = g.lose(
                    v, strategy=self.strategy, max_range=self.max_range, at_positions=self.strategy == STIFFEST
                )
                self.repairs.extend(repair if isinstance(repair, list) else [repair])  # type: ignore[list-item]
            else:
                g.remove_vehicle(v)
            self.alive[self.slot[v]] = False
            self.applied.append((t_loss, v))
            changed = True
        if changed:
            cur = g.links
            self.events.append((t_now, list(cur)))
            slot = self.slot
            idx = np.array([[slot[a], slot[b]] for a, b in cur], dtype=np.int64).reshape(-1, 2)
            self.la, self.lb = idx[:, 0].copy(), idx[:, 1].copy()
            ref = self.reference
            self.ld2 = np.sum((ref[self.la] - ref[self.lb]) ** 2, axis=1)  # lengths in the reference shape
            self._leaders()

    def _leaders(self) -> None:
        """Which vehicles ``velocity`` moves: all, or in a directed formation those
        flying that maintain no link."""
        if self.directed:
            self.moved = ((np.bincount(self.la, minlength=self.n) == 0) & self.alive)[:, None]
        else:
            self.moved = np.ones((self.n, 1), dtype=bool)

    def record(self, step: int) -> None:
        k = self.rec_index[step]
        p, alive = self.p, self.alive
        self.traj[k][alive] = p[alive]
        if self.la.size:
            e = np.linalg.norm(p[self.la] - p[self.lb], axis=1) - np.sqrt(self.ld2)
            self.link_err[k] = float(np.sqrt(np.mean(e**2)))

    def advance(self, s: int) -> None:
        """One RK4 step from time ``s * dt``, noise and disturbance held over it."""
        t, dt, n, dim = s * self.dt, self.dt, self.n, self.dim
        p = self.p
        eta_a: np.ndarray | None = None
        eta_b: np.ndarray | None = None
        if self.la.size and self.noise > 0:
            eta = self.rng_noise.normal(0.0, self.noise, size=(2, self.la.size, dim))
            eta_a, eta_b = eta[0], eta[1]
        w = self.bias + self.vel * self.moved
        if self.dist_fn is not None:
            extra = np.asarray(self.dist_fn(t, p.copy()), dtype=np.float64)
            if extra.shape != (n, dim):
                raise FormationError(f"disturbance(t, positions) must return shape ({n}, {dim}), got {extra.shape}")
            w = w + extra
        k1 = self.drift(p, eta_a, eta_b, w)
        k2 = self.drift(p + 0.5 * dt * k1, eta_a, eta_b, w)
        k3 = self.drift(p + 0.5 * dt * k2, eta_a, eta_b, w)
        k4 = self.drift(p + dt * k3, eta_a, eta_b, w)
        self.p = p + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        if not np.isfinite(self.p[self.alive]).all():
            raise FormationError(f"the simulation diverged at t={t + dt:g}; give a smaller dt (now {dt:g})")

    def run(self, progress: bool) -> None:
        from tqdm.auto import tqdm

        steps = self.steps
        bar = tqdm(
            total=steps, disable=not progress, unit="step", desc="repair" if self.repair else "no repair", leave=False
        )
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging run raises below instead
            try:
                self.apply_losses(0.0)
                self.record(0)
                for s in range(steps):
                    self.advance(s)
                    self.apply_losses((s + 1) * self.dt)
                    if s + 1 in self.rec_index:
                        self.record(s + 1)
                    if progress and (s % 64 == 63 or s + 1 == steps):
                        bar.update(s + 1 - bar.n)
            finally:
                bar.close()

    def result(self) -> SimulationResult:
        traj, reference = self.traj, self.reference
        err = np.zeros(traj.shape[0])
        for k in range(traj.shape[0]):
            live = ~np.isnan(traj[k, :, 0])
            err[k] = shape_error(traj[k][live], reference[live])
        return SimulationResult(
            ids=list(self.ids),
            times=self.times,
            trajectories=traj,
            reference=reference,
            shape_error=err,
            link_error=self.link_err,
            losses=self.applied,
            repairs=self.repairs,
            link_events=self.events,
            repair=self.repair,
            dt=float(self.dt),
            gain=float(self.gain),
            params={
                "noise": self.noise,
                "disturbance": self.dist_param,
                "velocity": self.vel.tolist(),
                "seed": self.seed,
                "perturb": self.perturb,
                "duration": self.duration,
                "strategy": self.strategy,
                "max_range": self.max_range,
            },
        )


def _positions_array(ids: Sequence[Hashable], given: Any, what: str, dim: int) -> np.ndarray:
    if isinstance(given, Mapping):
        missing = [v for v in ids if v not in given]
        if missing:
            raise FormationError(f"{what}: no position for vehicle {missing[0]!r}")
        arr = real_array([given[v] for v in ids], what)
    else:
        arr = real_array(given, what)
    if arr.shape != (len(ids), dim):
        raise FormationError(f"{what} must have shape ({len(ids)}, {dim}), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise FormationError(f"{what} must be finite")
    return arr
