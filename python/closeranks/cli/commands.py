"""The commands of ``closeranks``: each reads its arguments and returns an exit status."""

from __future__ import annotations

import argparse
import json
import os
import re
from collections.abc import Callable, Hashable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..constructions import henneberg, random_delaunay_formation
from ..demo import run_demo
from ..errors import UnknownVehicleError
from ..io.atomic import staged, write_json
from ..model import Formation
from ..model.kinds import DELAUNAY_KINDS, DELAUNAY_TRIANGULATION, MINIMAL_DELAUNAY_EDGE, MINIMAL_DELAUNAY_TRIANGULATION
from ..report import format_check
from ..simulation import ffmpeg_available, save_animation, save_shape_error, simulate
from ..viz import picture_format, save_plot

__all__ = [
    "GENERATORS",
    "UsageError",
    "cmd_check",
    "cmd_demo",
    "cmd_generate",
    "cmd_plot",
    "cmd_simulate",
    "emit",
    "input_size",
    "load_formation",
    "vehicle_id",
]


class UsageError(Exception):
    """Bad command-line usage (exit status 2)."""


def _gen_henneberg(args: argparse.Namespace) -> Formation:
    return henneberg(
        args.n,
        dim=args.dim,
        seed=args.seed,
        split_probability=args.split_probability,
        geometric=not args.uniform,
        conditioned=not args.nearest,
    )


def _gen_delaunay(kind: str) -> Callable[[argparse.Namespace], Formation]:
    """A Delaunay formation of ``kind`` on --n random points in the unit square (cube)."""

    def generate(args: argparse.Namespace) -> Formation:
        return random_delaunay_formation(
            args.n, args.dim, kind, seed=args.seed, method=args.delaunay_method or "greedy"
        )

    return generate


#: ``--method`` of ``closeranks generate`` → function(args) -> Formation: Henneberg, or
#: a Delaunay kind by its name (:data:`closeranks.model.kinds.DELAUNAY_KINDS`).
GENERATORS: dict[str, Callable[[argparse.Namespace], Formation]] = {
    "henneberg": _gen_henneberg,
    **{kind: _gen_delaunay(kind) for kind in DELAUNAY_KINDS},
}
#: Names ``--method`` took in earlier versions.
OLD_METHODS = {
    "delaunay": DELAUNAY_TRIANGULATION,
    "min-delaunay-triangulation": MINIMAL_DELAUNAY_TRIANGULATION,
    "min-delaunay-edge": MINIMAL_DELAUNAY_EDGE,
}


#: Largest --n of ``closeranks generate`` (what fits in the core's 32-bit slots).
MAX_GENERATE = 2**32 - 1


def method_name(raw: str) -> str:
    """``--method`` value, old names mapped to the current ones."""
    return OLD_METHODS.get(raw, raw)


def vehicle_id(f: Formation, raw: str) -> Hashable:
    """A command-line vehicle id, matched exactly: the string id ``raw``, or the int id
    whose decimal form is ``raw`` ("7" is 7, but "007", "7 " or an Arabic-Indic seven
    are only the string ids they spell). Both existing is ambiguous and refused."""
    as_int = int(raw) if _DECIMAL.fullmatch(raw) and str(int(raw)) == raw else None
    found = [v for v in ((as_int,) if as_int is not None else ()) + (raw,) if v in f]
    if len(found) > 1:
        raise UsageError(
            f"vehicle {raw!r} is ambiguous: the formation has both the integer id {as_int} and the string id {raw!r}"
        )
    if not found:
        raise UnknownVehicleError(f"vehicle {raw!r} is not in the formation")
    return found[0]


_DECIMAL = re.compile(r"-?[0-9]+")


def load_formation(args: argparse.Namespace, path: str) -> Formation:
    """Read a formation file, at most --max-input-size bytes."""
    return Formation.load(path, max_size=args.max_input_size)


def input_size(raw: str) -> int:
    """``--max-input-size``: bytes, or with a K, M or G suffix (powers of 1024)."""
    m = re.fullmatch(r"\s*([0-9]+)\s*([KMG]?)i?B?\s*", raw, re.IGNORECASE)
    if not m or int(m.group(1)) < 1:
        raise argparse.ArgumentTypeError(f"--max-input-size wants a positive size such as 200M, got {raw!r}")
    return int(m.group(1)) * 1024 ** " KMG".index((m.group(2) or " ").upper())


def _refuse_overwriting_inputs(output: str | os.PathLike[str], inputs: Sequence[str | None], command: str) -> None:
    """Never write over an input: refuse ``output`` when it is (a link to) one of them."""
    for name in inputs:
        if name is None:
            continue
        try:
            same = os.path.samefile(output, name)
        except OSError:  # one of them does not exist (yet): not the same file
            same = os.path.realpath(output) == os.path.realpath(name)
        if same:
            raise UsageError(
                f"{command}: the output {os.fspath(output)} is the input {name}; "
                "closeranks never writes over an input (choose another -o)"
            )


def emit(args: argparse.Namespace, payload: dict[str, Any], text: str) -> None:
    if args.json:
        print(json.dumps(payload, default=_json_default, allow_nan=False))
    else:
        print(text)


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def cmd_generate(args: argparse.Namespace) -> int:
    if not 1 <= args.n <= MAX_GENERATE:
        raise UsageError(f"generate: --n must be a positive integer of at most {MAX_GENERATE}, got {args.n}")
    if args.seed is not None and not 0 <= args.seed < 2**64:
        raise UsageError(f"generate: --seed must be an integer from 0 to 2**64 - 1, got {args.seed}")
    if args.delaunay_method is not None and args.method != MINIMAL_DELAUNAY_EDGE:
        raise UsageError(f"generate: --delaunay-method applies to --method {MINIMAL_DELAUNAY_EDGE} only")
    f = GENERATORS[args.method](args)
    if args.directed:
        f.orient()
    summary = {
        "method": args.method,
        "dim": f.dim,
        "vehicles": f.n_vehicles,
        "links": f.n_links,
        "isostatic": f.is_isostatic(),
        "rigid": f.is_rigid(),
        "output": args.output,
    }
    if args.output is None:
        print(json.dumps(f.to_dict()))
        return 0
    f.save(args.output)
    emit(
        args,
        summary,
        f"wrote {args.output}: {f.n_vehicles} vehicles, {f.n_links} links in {f.dim}D "
        f"({'isostatic' if summary['isostatic'] else 'rigid' if summary['rigid'] else 'flexible'})",
    )
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    f = load_formation(args, args.file)
    report = f.check(at_positions=args.at_positions or args.require == "inf-rigid")
    emit(args, report, format_check(report, args.file))
    if args.require == "rigid" and not report["rigid"]:
        return 1
    if args.require == "isostatic" and not report["isostatic"]:
        return 1
    if args.require == "inf-rigid" and not report["at_positions"]["rigid"]:
        return 1
    if args.require == "persistent" and not report.get("persistence", {}).get("persistent", False):
        return 1
    if args.require == "globally-rigid":
        gr = report["globally_rigid"]
        if not (f.is_globally_rigid() if gr is None else gr):
            return 1
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    summary = run_demo(Path(args.output), quiet=args.json)
    emit(args, summary, summary["text"])
    return 0 if summary["all_passed"] else 1


def cmd_plot(args: argparse.Namespace) -> int:
    out = args.output or str(Path(args.file).with_suffix(".png"))
    fmt = picture_format(out)  # refuse a bad suffix before any work
    _refuse_overwriting_inputs(out, [args.file, args.before], "plot")
    f = load_formation(args, args.file)
    before = load_formation(args, args.before) if args.before else None
    labels = True if args.labels else False if args.no_labels else None
    counts = save_plot(f, out, before=before, labels=labels, title=args.title)
    lost = [v for v in before.vehicles if v not in f] if before is not None else []
    payload = {"output": out, "format": fmt, "dim": f.dim, "vehicles": f.n_vehicles, "drawn": counts, "lost": lost}
    text = f"wrote {out}: {f.n_vehicles} vehicles, {counts.get('links', 0)} links"
    if before is not None:
        text += (
            f"; {len(lost)} lost vehicle(s), {counts.get('dropped', 0)} lost links, {counts.get('added', 0)} new links"
        )
    emit(args, payload, text)
    return 0


def _parse_losses(f: Formation, raw: Sequence[str]) -> dict[Hashable, float]:
    losses: dict[Hashable, float] = {}
    for item in raw:
        vid, sep, when = item.rpartition("@")
        if not sep or not vid:
            raise UsageError(f"simulate: --lose wants ID@TIME, got {item!r}")
        try:
            t = float(when)
        except ValueError:
            raise UsageError(f"simulate: the time in --lose {item!r} is not a number") from None
        v = vehicle_id(f, vid)
        if v in losses:
            raise UsageError(f"simulate: vehicle {vid!r} is lost twice")
        losses[v] = t
    return losses


def default_disturbance(pos: np.ndarray, links: np.ndarray) -> float:
    """The command line's default disturbance: 1% of the median link length.

    :func:`closeranks.simulate` defaults to no disturbance (a formation at its
    reference shape then stays there). The command compares the runs with and without
    closing ranks, which differ only when something pushes the vehicles, so it adds a
    small persistent one by default (``--disturbance 0`` turns it off).
    """
    lengths = np.linalg.norm(pos[links[:, 0]] - pos[links[:, 1]], axis=1) if links.size else np.ones(1)
    scale = float(np.median(lengths)) or 1.0
    return 0.01 * scale


def cmd_simulate(args: argparse.Namespace) -> int:
    if args.frames < 2:
        raise UsageError("simulate: --frames must be at least 2")
    if args.max_steps < 1:
        raise UsageError(f"simulate: --max-steps must be a positive integer, got {args.max_steps}")
    f = load_formation(args, args.file)
    losses = _parse_losses(f, args.lose)
    velocity = None
    if args.velocity is not None:
        try:
            velocity = [float(x) for x in args.velocity.split(",")]
        except ValueError:
            raise UsageError(f"simulate: --velocity wants numbers separated by commas, got {args.velocity!r}") from None
    _, pos, links = f.to_arrays()
    disturbance = default_disturbance(pos, links) if args.disturbance is None else args.disturbance
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise UsageError(f"simulate: the output folder {out} is a file")
    names = [
        "shape-error.png",
        "trajectories-repair.npz",
        "trajectories-repair.csv",
        "trajectories-no-repair.npz",
        "trajectories-no-repair.csv",
    ]
    if not args.no_animation:
        names += ["animation.gif"] + (["animation.mp4"] if ffmpeg_available() else [])
    names.append("summary.json")
    written = [out / name for name in names]
    for path in written:
        _refuse_overwriting_inputs(path, [args.file], "simulate")
    common = dict(
        duration=args.duration,
        dt=args.dt,
        noise=args.noise,
        disturbance=disturbance,
        velocity=velocity,
        seed=args.seed,
        perturb=args.perturb,
        progress=not args.no_progress,
        max_steps=args.max_steps,
    )
    runs = [simulate(f, losses, repair=True, **common), simulate(f, losses, repair=False, **common)]
    summary = {"with_repair": runs[0].summary(), "without_repair": runs[1].summary()}
    made = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:  # every output is written, then all appear at once; on any failure none does
        with staged() as batch:
            tmp = {name: batch.path(out / name) for name in names}
            title = f"{Path(args.file).name}: shape error with and without closing ranks"
            save_shape_error(runs, tmp["shape-error.png"], title=title)
            for res, tag in zip(runs, ("repair", "no-repair")):
                res.save_npz(tmp[f"trajectories-{tag}.npz"])
                res.save_csv(tmp[f"trajectories-{tag}.csv"])
            for name in ("animation.gif", "animation.mp4"):
                if name in tmp:
                    save_animation(runs, tmp[name], frames=args.frames, progress=not args.no_progress)
            write_json(tmp["summary.json"], summary)
    except BaseException:
        if made:
            try:
                out.rmdir()
            except OSError:
                pass
        raise
    a, b = runs[0].final_shape_error, runs[1].final_shape_error
    ratio = f" ({b / a:.1f}x)" if a > 0 else ""
    lost = ", ".join(f"{v}@{t:g}" for v, t in losses.items())
    payload = {**summary, "output": str(out), "files": [str(p) for p in written]}
    emit(
        args,
        payload,
        f"lost {lost}; final shape error {a:.3g} with closing ranks, {b:.3g} without{ratio}; "
        f"wrote {len(written)} files to {out}",
    )
    return 0
