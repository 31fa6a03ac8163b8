"""Henneberg constructions: random isostatic formations, and recovering the steps that
build a given isostatic 2D formation.

Steps are recorded in a formation's ``history`` as JSON-ready dicts::

    {"step": "start", "vehicles": [0, 1], "links": [[0, 1]]}
    {"step": "add", "vehicle": 2, "links": [0, 1]}                  # vertex addition
    {"step": "split", "vehicle": 5, "link": [1, 3], "links": [1, 3, 4]}  # link split
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .. import _core
from ..errors import FormationError, InvalidStepError
from ..model import Formation
from ..model.coords import check_dim
from ..validation import check_int, check_number, check_seed

#: Most vehicles a formation can have (slots are 32-bit in the core).
MAX_VEHICLES = 2**32 - 1

__all__ = ["henneberg", "henneberg_sequence", "replay"]


def henneberg(
    n: int,
    dim: int = 2,
    *,
    seed: int | None = None,
    split_probability: float | None = None,
    geometric: bool = True,
    history: bool = True,
    conditioned: bool = True,
    directed: bool = False,
) -> Formation:
    """A random isostatic formation built by Henneberg steps, with positions.

    Positions are uniform in the unit square (cube). With ``geometric=True`` vehicles
    are placed in order of distance from the centre and link to nearby placed vehicles
    (as vehicles link to those they can sense): by default the best-conditioned choice
    among the nearest (``conditioned``), else simply the nearest; with
    ``geometric=False`` every choice is uniform at random.

    Parameters
    ----------
    n : int
        Number of vehicles (at least ``dim``).
    dim : {2, 3}
    seed : int, optional
        Random seed; ``None`` draws a fresh one.
    split_probability : float, optional
        Probability that a step is a link split rather than a vertex addition. Default:
        0 for the ``conditioned`` construction (vertex additions only: link splits soften
        a formation as it grows, see ``conditioned``), 0.3 otherwise.
    geometric : bool
        Nearest-neighbour choices (default) or uniform ones.
    history : bool
        Record the steps in ``formation.history`` (turn off for millions of vehicles).
    conditioned : bool
        With ``geometric``: choose, among the 8 nearest placed vehicles, the attachment
        that keeps the formation well conditioned at its positions (default): a vertex
        addition to the ``dim`` vehicles whose links from the new one have the largest
        smallest singular value (large angles, no near-collinear or near-coplanar
        attachment; vehicles linked to each other preferred), and a drawn split only of
        a link the new vehicle lies along, held across it by its other links, and only
        if that scores at least half (3D: all) of the best addition's score, so fewer
        splits happen than ``split_probability`` draws. ``False``: the nearest
        vehicles as they come, the construction before this option (relative margin
        4.7e-11 at 1,000 vehicles in 2D: rigid on paper, nearly flexible where it
        stands). Relative margin of the default (vertex additions only) at 1,000
        vehicles, seeds 1-3: 4.0e-4..1.2e-3 in 2D (triangular lattice 1.3e-5) and
        4.2e-4..7.8e-4 in 3D (face-centred cubic lattice 3.1e-6); at 10^4 it stays above
        the lattices (2D 7.4e-6..1.8e-5 against 1.9e-6). Link splits soften it as it
        grows: with ``split_probability=0.3`` it is 5e-10..1.2e-8 at 10^4 in 2D.
    directed : bool
        A directed formation, minimally persistent at every step (Hendrickx, Fidan, Yu,
        Anderson & Blondel 2008 build every minimally persistent graph by such steps):
        the start is a leader, a first follower maintaining its link to it (3D: and a
        second maintaining its two); each added vehicle maintains its new links; a split
        link's maintainer maintains its link to the new vehicle, which maintains the
        others.

    Returns
    -------
    Formation
        Isostatic, ids ``0..n-1`` in the order of construction.

    Examples
    --------
    >>> import closeranks as cr
    >>> f = cr.henneberg(50, dim=2, seed=7)
    >>> f.n_links == 2 * 50 - 3, f.is_isostatic()
    (True, True)
    >>> f.history[1]["step"] in ("add", "split")
    True
    >>> g = cr.henneberg(50, dim=3, seed=7, directed=True)
    >>> g.is_minimally_persistent(), g.is_structurally_persistent()
    (True, True)
    """
    dim = check_dim(dim)
    n = check_int(n, "n", minimum=dim, maximum=MAX_VEHICLES)
    if split_probability is not None:
        split_probability = check_number(split_probability, "split_probability")
        if split_probability > 1.0:
            raise FormationError(f"split_probability must be in [0, 1], got {split_probability!r}")
    for flag, what in (
        (geometric, "geometric"),
        (history, "history"),
        (conditioned, "conditioned"),
        (directed, "directed"),
    ):
        if not isinstance(flag, (bool, np.bool_)):
            raise FormationError(f"{what} must be True or False, got {flag!r}")
    seed = int(np.random.default_rng().integers(2**63)) if seed is None else check_seed(seed)
    conditioned = bool(conditioned) and bool(geometric)
    if split_probability is None:
        split_probability = 0.0 if conditioned else 0.3
    points, edges, steps = _core.random_henneberg(
        int(n), dim, float(split_probability), bool(geometric), int(seed), conditioned
    )
    f = Formation(points, _maintained(steps) if directed else edges, dim=dim, directed=bool(directed))
    f.meta["generator"] = {
        "method": "henneberg",
        "geometric": bool(geometric),
        "split_probability": float(split_probability),
        "seed": int(seed),
        "conditioned": conditioned,
    }
    if history:
        f.history = [_step_dict(s, int) for s in steps]
    return f


def _maintained(steps: Sequence[tuple[Any, ...]]) -> np.ndarray:
    """The links of core Henneberg steps as rows (maintainer, other): each vehicle
    maintains its links to those before it, but a split link (a, b) maintained by a
    makes a maintain its link to the new vehicle."""
    keeper: dict[frozenset[int], int] = {}
    for step in steps:
        if step[0] == "start":
            vs = list(step[1])
            keeper.update({frozenset((a, b)): b for i, a in enumerate(vs) for b in vs[i + 1 :]})
            continue
        v = int(step[1])
        if step[0] == "split":
            a, b = (int(u) for u in step[2])
            held = keeper.pop(frozenset((a, b)))
            keeper[frozenset((held, v))] = held
        for u in step[-1]:
            keeper.setdefault(frozenset((v, int(u))), v)
    rows = [(h, next(iter(pair - {h}))) for pair, h in keeper.items()]
    return np.array(rows, dtype=np.int64).reshape(-1, 2)


def _step_dict(step: tuple[Any, ...], vid: Callable[[int], Hashable]) -> dict[str, Any]:
    """A core step (on slots) in the ``history`` format; ``vid(slot)`` names the vehicle."""
    kind = step[0]
    if kind == "start":
        vs = [vid(v) for v in step[1]]
        return {"step": "start", "vehicles": vs, "links": [[a, b] for i, a in enumerate(vs) for b in vs[i + 1 :]]}
    if kind == "add":
        return {"step": "add", "vehicle": vid(step[1]), "links": [vid(u) for u in step[2]]}
    a, b = step[2]
    return {"step": "split", "vehicle": vid(step[1]), "link": [vid(a), vid(b)], "links": [vid(u) for u in step[3]]}


def henneberg_sequence(f: Formation) -> list[dict[str, Any]]:
    """Henneberg steps that build the isostatic 2D formation ``f`` (every Laman graph
    has such a sequence), verified by replaying them.

    Returns
    -------
    list of dict
        Steps in the ``history`` format, the first a ``"start"``.

    Raises
    ------
    NotRigidError, FormationError
        If ``f`` is not isostatic or not 2D.

    Examples
    --------
    >>> import closeranks as cr
    >>> f = cr.henneberg(12, dim=2, seed=2, history=False)
    >>> steps = cr.henneberg_sequence(f)
    >>> sorted(map(sorted, cr.replay(steps, f.positions).links)) == sorted(map(sorted, f.links))
    True
    """
    if f.dim != 2:
        raise FormationError("Henneberg sequences are recovered for 2D formations only")
    if not f.is_isostatic():
        raise FormationError(
            f"only an isostatic formation has a Henneberg sequence; this one has {f.n_links} links, "
            f"rank {f.rank()} (dof {f.dof()})"
        )
    fw = f.framework
    steps = _core.recover_sequence_2d(f.n_slots, fw.vertices().tolist(), fw.edges())
    out = [_step_dict(s, f.id_at) for s in steps]
    rebuilt = replay(out, f.positions)
    if {frozenset(e) for e in rebuilt.links} != {frozenset(e) for e in f.links}:
        raise FormationError("internal error: the recovered Henneberg sequence does not rebuild the formation")
    return out


def replay(steps: Sequence[Mapping[str, Any]], positions: Mapping[Hashable, Any], dim: int | None = None) -> Formation:
    """Build the formation a sequence of Henneberg steps describes.

    Each step is checked (:class:`InvalidStepError` names the first invalid one).
    ``"lose"`` steps (recorded by :meth:`Formation.lose`) are replayed as losses, and
    ``"stiffen"`` steps (:meth:`Formation.stiffen`) add their links again.

    Examples
    --------
    >>> import closeranks as cr
    >>> steps = [{"step": "start", "vehicles": [0, 1], "links": [[0, 1]]},
    ...          {"step": "add", "vehicle": 2, "links": [0, 1]},
    ...          {"step": "split", "vehicle": 3, "link": [0, 2], "links": [0, 2, 1]}]
    >>> f = cr.replay(steps, {0: (0, 0), 1: (1, 0), 2: (0.5, 1), 3: (0, 1)})
    >>> f.is_isostatic(), f.has_link(0, 2)
    (True, False)
    """
    if isinstance(steps, (str, bytes, Mapping)) or not isinstance(steps, Iterable):
        raise InvalidStepError(f"steps must be a list of step objects, got {_short(steps)}")
    steps = list(steps)
    if not isinstance(positions, Mapping):
        raise InvalidStepError(f"positions must be a mapping {{id: coordinates}}, got {_short(positions)}")
    for i, s in enumerate(steps):
        if not isinstance(s, Mapping):
            raise InvalidStepError(f'step {i}: a step is an object with a "step" key, got {_short(s)}')
    if not steps or steps[0].get("step") != "start":
        raise InvalidStepError("a Henneberg sequence begins with a 'start' step")
    first = steps[0].get("vehicles")
    if isinstance(first, (str, bytes)) or not isinstance(first, Sequence):
        raise InvalidStepError(f'step 0: "vehicles" must be a list of vehicle ids, got {_short(first)}')
    try:
        f = Formation({v: positions[v] for v in first}, steps[0].get("links", []), dim=dim)
    except KeyError as exc:
        raise InvalidStepError(f"step 0: no position for vehicle {exc.args[0]!r}") from None
    except TypeError as exc:  # an unhashable id
        raise InvalidStepError(f"step 0: malformed ({exc})") from None
    except FormationError as exc:
        raise InvalidStepError(f"step 0: {exc}") from None
    f.history = [dict(steps[0])]
    for i, s in enumerate(steps[1:], start=1):
        kind = s.get("step")
        try:
            if kind == "add":
                f.henneberg_add(s["vehicle"], positions[s["vehicle"]], s["links"])
            elif kind == "split":
                a, b = s["link"]
                others = [u for u in s["links"] if u not in (a, b)]
                f.henneberg_split((a, b), s["vehicle"], positions[s["vehicle"]], others)
            elif kind == "lose":
                f.lose(s["vehicle"])
            elif kind == "stiffen":  # links Formation.stiffen added on purpose
                f.add_links([(a, b) for a, b in s["added"]])
                f.record(dict(s))
            else:
                raise InvalidStepError(f"unknown step kind {_short(kind)}")
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidStepError(f"step {i}: malformed ({exc})") from None
        except InvalidStepError as exc:
            raise InvalidStepError(f"step {i}: {exc}") from None
        except FormationError as exc:
            raise InvalidStepError(f"step {i}: {exc}") from None
    return f


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
