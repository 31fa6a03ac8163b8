"""The commands that change a formation: ``lose`` (several vehicles together by default,
``--one-by-one``, ``--strategy contraction``), ``lose-link``, ``augment``, ``merge`` and
``split``. Each reads formation files, writes the result with ``-o`` (never over an
input), prints a summary or with ``--json`` one object: the record's fields
(``removed``, ``dropped``, ``added``, ``cost``, ``length``, ``deficiency``, ``rigid``,
``isostatic``) and ``output``.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Hashable, Sequence
from typing import Any

from ..closing import CONTRACTION, Change, merge, strategy_names
from ..model import Formation
from .commands import UsageError, emit, load_formation, vehicle_id

__all__ = [
    "add_commands",
    "finish_output",
    "not_an_input",
    "cmd_lose",
    "cmd_lose_link",
    "cmd_augment",
    "cmd_merge",
    "cmd_split",
]

Command = Callable[[str, str, Sequence[str]], argparse.ArgumentParser]


def _state(f: Formation) -> str:
    return "isostatic" if f.is_isostatic() else "rigid" if f.is_rigid() else "flexible"


def _links(links: Sequence[tuple[Hashable, Hashable]]) -> str:
    return ", ".join(f"{a}-{b}" for a, b in links) or "none"


def _arrows(links: Sequence[tuple[Hashable, Hashable]]) -> str:
    return ", ".join(f"{a}->{b}" for a, b in links) or "none"


def not_an_input(output: str | None, inputs: Sequence[str]) -> None:
    """Refuse an output path that names one of the input files."""
    if output is None:
        return
    for path in inputs:
        if os.path.exists(output) and os.path.samefile(output, path):
            raise UsageError(f"closeranks: error: the output {output} is an input file: choose another name")


def _strategy_args(c: argparse.ArgumentParser, extra: Sequence[str] = ()) -> None:
    c.add_argument(
        "--strategy",
        choices=[*strategy_names(), *extra],
        default="shortest",
        help="cost of a new link (default shortest: minimum total length)"
        + ("; contraction: a former neighbour takes over the lost vehicle's links" if extra else ""),
    )
    c.add_argument("--max-range", type=float, default=None, help="longest allowed new link")


def add_commands(command: Command) -> None:
    """Adds the commands to the parser through ``command(name, help, aliases)``."""
    c = command("lose", "lose vehicles (together: one repair) and close ranks (alias: remove)", ["remove"])
    c.add_argument("file")
    c.add_argument("--vehicle", action="append", required=True, metavar="ID", help="a lost vehicle (repeatable)")
    _strategy_args(c, [CONTRACTION])
    c.add_argument("--one-by-one", action="store_true", help="several vehicles: one repair after each loss")
    c.add_argument("--takeover", default=None, metavar="ID", help="contraction: the neighbour that takes over")
    c.add_argument("--at-positions", action="store_true", help="keep the real formation infinitesimally rigid")
    c.add_argument("-o", "--output", default=None, help="write the repaired formation here")
    c.set_defaults(func=cmd_lose)

    c = command("lose-link", "a link fails, both vehicles fly on: the cheapest links that restore rigidity", [])
    c.add_argument("file")
    c.add_argument("a", metavar="A", help="one end of the lost link")
    c.add_argument("b", metavar="B", help="the other end")
    _strategy_args(c)
    c.add_argument("--hops", type=int, default=1, help="new links among vehicles within this many links of A or B")
    c.add_argument("-o", "--output", default=None, help="write the repaired formation here")
    c.set_defaults(func=cmd_lose_link)

    c = command("augment", "make any formation rigid with the fewest and cheapest new links", [])
    c.add_argument("file")
    _strategy_args(c)
    c.add_argument("-o", "--output", default=None, help="write the rigid formation here")
    c.set_defaults(func=cmd_augment)

    c = command("merge", "join formations with the fewest and cheapest links between them", [])
    c.add_argument("files", nargs="+", metavar="FILE", help="two or more formation files (ids must not clash)")
    _strategy_args(c)
    c.add_argument("-o", "--output", default=None, help="write the merged formation here")
    c.set_defaults(func=cmd_merge)

    c = command("split", "split a formation in two, each part made rigid among its own vehicles", [])
    c.add_argument("file")
    c.add_argument("--vehicle", action="append", required=True, metavar="ID", help="a vehicle of the part (repeatable)")
    _strategy_args(c)
    c.add_argument("-o", "--output", nargs=2, default=None, metavar=("PART", "REST"), help="write the two parts here")
    c.set_defaults(func=cmd_split)


def finish_output(args: argparse.Namespace, f: Formation, payload: dict[str, Any], lines: list[str]) -> int:
    """Write ``f`` to ``--output`` if given, then print the summary (or ``--json``)."""
    if args.output:
        f.save(args.output)
        lines.append(f"wrote {args.output}")
    payload["output"] = args.output
    emit(args, payload, "\n".join(lines))
    return 0


def cmd_lose(args: argparse.Namespace) -> int:
    # `lose FILE -o FILE` is the one in-place update (atomic: the writer renames).
    f = load_formation(args, args.file)
    ids = [vehicle_id(f, raw) for raw in args.vehicle]
    if len(set(ids)) != len(ids):
        raise UsageError(f"{args.command}: a vehicle is named twice")
    takeover = vehicle_id(f, args.takeover) if args.takeover is not None else None
    several = len(ids) > 1
    result = f.lose(
        ids if several else ids[0],
        strategy=args.strategy,
        max_range=args.max_range,
        at_positions=args.at_positions,
        one_by_one=args.one_by_one,
        takeover=takeover,
    )
    records = result if isinstance(result, list) else [result]
    added = [list(e) for r in records for e in r.added]
    payload: dict[str, Any] = {
        "removed": ids,
        "added": added,
        "kept": f.n_links - len(added),
        "rigid": f.is_rigid(),
        "isostatic": f.is_isostatic(),
        "repairs": [r.to_dict() for r in records],
        "formation": f.to_dict(),
    }
    lines = []
    for r in records:
        what = (
            f"lost {len(r.removed)} vehicles together ({', '.join(map(repr, r.removed))}; "
            f"{len(r.neighbours)} surviving former neighbours)"
            if isinstance(r, Change)
            else f"lost {r.vehicle!r} (degree {len(r.neighbours)})"
        )
        lines.append(f"{what}: added {len(r.added)} link(s): {_links(r.added)}  [length {r.length:.4g}]")
        if r.maintained is not None:  # directed: maintainer first
            lines.append(f"  maintained by: {_arrows(r.maintained)}; maintainer changed: {_arrows(r.changed or [])}")
        lines.extend(f"  note: {n}" for n in r.notes)
    lines.append(f"now {f.n_vehicles} vehicles, {f.n_links} links: {_state(f)}")
    return finish_output(args, f, payload, lines)


def cmd_lose_link(args: argparse.Namespace) -> int:
    not_an_input(args.output, [args.file])
    f = load_formation(args, args.file)
    a, b = vehicle_id(f, args.a), vehicle_id(f, args.b)
    r = f.lose_link(a, b, strategy=args.strategy, max_range=args.max_range, hops=args.hops)
    payload = {**r.to_dict(), "formation": f.to_dict()}
    lines = [
        f"lost the link {a}-{b}: added {len(r.added)} link(s): {_links(r.added)}  [length {r.length:.4g}]",
        *(f"  note: {n}" for n in r.notes),
        f"now {f.n_vehicles} vehicles, {f.n_links} links: {_state(f)}",
    ]
    return finish_output(args, f, payload, lines)


def cmd_augment(args: argparse.Namespace) -> int:
    not_an_input(args.output, [args.file])
    f = load_formation(args, args.file)
    before = _state(f)
    r = f.augment(max_range=args.max_range, strategy=args.strategy)
    payload = {**r.to_dict(), "formation": f.to_dict()}
    lines = [
        f"{before} before: added {len(r.added)} link(s)  [length {r.length:.4g}]",
        f"now {f.n_vehicles} vehicles, {f.n_links} links: {_state(f)}",
    ]
    return finish_output(args, f, payload, lines)


def cmd_merge(args: argparse.Namespace) -> int:
    if len(args.files) < 2:
        raise UsageError("merge: give two or more formation files")
    not_an_input(args.output, args.files)
    parts = [load_formation(args, p) for p in args.files]
    res = merge(parts, max_range=args.max_range, strategy=args.strategy)
    m = res.formation
    payload = {**res.to_dict(), "formation": m.to_dict()}
    lines = [
        f"merged {len(parts)} formations ({', '.join(str(p.n_vehicles) for p in parts)} vehicles): "
        f"added {len(res.added)} link(s) between them: {_links(res.added)}  [length {res.length:.4g}]",
        f"now {m.n_vehicles} vehicles, {m.n_links} links: {_state(m)}",
    ]
    return finish_output(args, m, payload, lines)


def cmd_split(args: argparse.Namespace) -> int:
    outputs = args.output or []
    for out in outputs:
        not_an_input(out, [args.file])
    if len(outputs) == 2 and os.path.abspath(outputs[0]) == os.path.abspath(outputs[1]):
        raise UsageError("split: the two outputs must differ")
    f = load_formation(args, args.file)
    part = [vehicle_id(f, raw) for raw in args.vehicle]
    if len(set(part)) != len(part):
        raise UsageError("split: a vehicle is named twice")
    res = f.split(part, max_range=args.max_range, strategy=args.strategy)
    payload: dict[str, Any] = {**res.to_dict(), "output": list(outputs) or None}
    lines = [f"cut {len(res.dropped)} link(s)"]
    for name, p, r in zip(("part", "rest"), res.parts, res.records):
        lines.append(
            f"{name}: {p.n_vehicles} vehicles, added {len(r.added)} link(s)  [length {r.length:.4g}]: {_state(p)}"
        )
    for out, p in zip(outputs, res.parts):
        p.save(out)
        lines.append(f"wrote {out}")
    if not outputs:
        payload["formations"] = [p.to_dict() for p in res.parts]
    emit(args, payload, "\n".join(lines))
    return 0
