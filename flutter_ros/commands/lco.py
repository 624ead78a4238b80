"""``flutter-ros lco``: every periodic orbit of the fin over speed (or a configuration parameter), with its
Floquet multipliers and bifurcations, as CSV tables and a diagram (see :mod:`flutter_ros.studies.orbits`)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from flutter_ros.commands._config_arg import add_config_argument, load_config
from flutter_ros.model.config import RAD_PER_DEG

#: the files a run writes, in the output directory
OUTPUT_FILES = ("branches.csv", "points.csv", "bifurcations.csv", "starts.csv", "diagram.png")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``flutter-ros lco`` to ``parser``."""
    add_config_argument(parser)
    parser.add_argument("--speeds", default="5:114:219",
                        help="speeds U/(omega0 L) of the rows: start:stop:count (ends included) and/or a comma list; "
                        "their interval is searched [5:114:219]")
    parser.add_argument("--param", metavar="NAME",
                        help="continue in this dotted configuration field instead of the speed (e.g. "
                        "freeplay.half_width), at the one speed --speed")
    parser.add_argument("--values", help="values of --param (same syntax as --speeds), in configuration units "
                        "(angles in rad; see --values-deg)")
    parser.add_argument("--values-deg", action="store_true", help="--values are in degrees (converted to rad)")
    parser.add_argument("--speed", type=float, help="the fixed speed of a --param continuation")
    parser.add_argument("--seed-speeds", type=int, default=12,
                        help="speeds (or values) of the simulations that start the branches, spread over the "
                        "interval [12]")
    parser.add_argument("--max-doublings", type=int, default=1,
                        help="levels of a period-doubling cascade followed; deeper doublings are only listed [1]")
    parser.add_argument("--max-segments", type=int, default=16,
                        help="longest region sequence followed; longer orbits met in the simulations are listed in "
                        "starts.csv with their multipliers [16]")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-figure", action="store_true", help="tables only")
    parser.add_argument("-o", "--output", metavar="DIR", default="lco", help="output directory [lco]")


class _Bar:
    """A tqdm bar on stderr that follows the stages of the search (or nothing)."""

    def __init__(self, enabled: bool) -> None:
        self._bar: Any = None
        self._stage = ""
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                self._bar = None
            else:
                self._bar = tqdm(total=1, desc="lco", unit="step", file=sys.stderr)
        self._enabled = enabled

    def __call__(self, stage: str, done: int, total: int) -> None:
        if self._bar is not None:
            if stage != self._stage:
                self._stage = stage
                self._bar.set_description(f"lco: {stage}")
            self._bar.total = max(total, 1)
            self._bar.n = done
            self._bar.refresh()
        elif self._enabled:
            print(f"\rlco: {stage} {done}/{total}", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self._enabled:
            print(file=sys.stderr)


def _check_output(folder: Path) -> None:
    """Refuse before computing if the output folder cannot be made or written."""
    from flutter_ros.integrate.jit_cache import writable

    if not writable(folder):
        raise SystemExit(f"flutter-ros lco: cannot write to the output directory {folder}")


def run(args: argparse.Namespace) -> int:
    """Run ``flutter-ros lco`` with the parsed ``args``; returns the exit code."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from flutter_ros.studies.orbits import DiagramSettings, OrbitError, StartSettings, bifurcation_diagram
    from flutter_ros.studies.sweep_table import SweepError, parse_values

    out = Path(args.output)
    existed = out.exists()
    bar = _Bar(not args.no_progress)
    try:
        if args.param is not None:
            if args.values is None or args.speed is None:
                raise SystemExit("flutter-ros lco: --param needs --values and --speed")
            values = parse_values(args.values) * (RAD_PER_DEG if args.values_deg else 1.0)
        else:
            if args.values is not None or args.values_deg:
                raise SystemExit("flutter-ros lco: --values belongs to --param")
            values = parse_values(args.speeds)
        if args.seed_speeds < 1 or args.max_doublings < 0 or args.max_segments < 2:
            raise SystemExit("flutter-ros lco: --seed-speeds must be >= 1, --max-doublings >= 0, "
                             "--max-segments >= 2")
        cfg = load_config(args)
        _check_output(out)
        settings = DiagramSettings(starts=StartSettings(speeds=args.seed_speeds), max_doublings=args.max_doublings,
                                   max_segments=args.max_segments)
        diagram = bifurcation_diagram(cfg, values, parameter=args.param or "speed", speed=args.speed,
                                      settings=settings, progress=bar)
        bar.close()
        written = _write(diagram, out, figure=not args.no_figure)
    except BaseException as exc:
        bar.close()
        # a refused or interrupted run leaves no trace: the output folder the check made goes again
        if not existed and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        if isinstance(exc, (OrbitError, SweepError)):
            raise SystemExit(f"flutter-ros lco: {exc}") from exc
        raise
    stable = sum(1 for r in diagram.rows if r.orbit.stable)
    print(f"{len(diagram.branches)} branches, {len(diagram.bifurcations)} special points, {len(diagram.rows)} rows "
          f"({stable} stable) in {diagram.elapsed:.1f} s", file=sys.stderr)
    not_converged = [s for s in diagram.starts if s.outcome == "not_converged"]
    for s in not_converged:
        print(f"  a start at V = {s.speed:g} did not converge (residual {s.residual:.3g}): {s.message}",
              file=sys.stderr)
    print("wrote " + ", ".join(str(out / w) for w in written))
    return 0


def _write(diagram: Any, out: Path, figure: bool) -> list[str]:
    """All files written next to each other under temporary names, then renamed in one go: an interrupted
    write leaves the previous files (or none), never a mix of half-written ones."""
    import tempfile

    from flutter_ros.studies.orbits.tables import TABLE_FILES, bifurcations_csv, branches_csv, points_csv, starts_csv

    contents: dict[str, bytes] = {
        "branches.csv": branches_csv(diagram).encode(),
        "points.csv": points_csv(diagram).encode(),
        "bifurcations.csv": bifurcations_csv(diagram).encode(),
        "starts.csv": starts_csv(diagram).encode(),
    }
    if figure:
        import io

        from flutter_ros.studies.orbits.figure import diagram_figure

        buf = io.BytesIO()
        diagram_figure(diagram).savefig(buf, format="png", dpi=120)
        contents["diagram.png"] = buf.getvalue()
    out.mkdir(parents=True, exist_ok=True)
    umask = os.umask(0)
    os.umask(umask)
    temporary: dict[str, str] = {}
    try:
        for name, data in contents.items():
            fd, tmp = tempfile.mkstemp(dir=out, prefix=f".{name}.", suffix=".tmp")
            temporary[name] = tmp
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.chmod(tmp, 0o666 & ~umask)
        for name, tmp in temporary.items():
            os.replace(tmp, out / name)
    except BaseException:
        for tmp in temporary.values():
            Path(tmp).unlink(missing_ok=True)
        raise
    return [n for n in (*TABLE_FILES, "diagram.png") if n in contents]

