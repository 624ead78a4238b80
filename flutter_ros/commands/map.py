"""``flutter-ros map``: the regime over speed × one configuration parameter or initial condition, as
CSV/JSON tables and a regime picture (see :mod:`flutter_ros.studies.maps`)."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from flutter_ros.commands._config_arg import add_config_argument, load_config
from flutter_ros.integrate.methods import METHODS
from flutter_ros.model.config import RAD_PER_DEG


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``flutter-ros map`` to ``parser``."""
    add_config_argument(parser)
    parser.add_argument("--speeds", default="1:120:240",
                        help="speed axis U/(omega0 L): start:stop:count (ends included) and/or a comma list "
                        "[1:120:240]")
    parser.add_argument("--param", metavar="NAME", required=True,
                        help="second axis: a dotted configuration name, e.g. initial.alpha, freeplay.half_width, "
                        "wing.x_leading, wing.hinge_fraction")
    parser.add_argument("--values", required=True,
                        help="values of --param, same syntax as --speeds, in configuration units (angles in rad; "
                        "see --values-deg)")
    parser.add_argument("--values-deg", action="store_true", help="--values are in degrees (converted to rad)")
    parser.add_argument("--duration", type=float, default=400.0, help="time per point, units of omega0*t [400]")
    parser.add_argument("--dt", type=float, default=0.025, help="output step, units of omega0*t [0.025]")
    parser.add_argument("--chaos-exponent", type=float, default=0.005,
                        help="Lyapunov exponent per unit omega0*t above which a sustained response is chaotic "
                        "[0.005]")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes [CPU count]")
    parser.add_argument("--scheduler", metavar="ADDR", help="Dask distributed scheduler address (tcp://host:8786)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-figure", action="store_true", help="tables only")
    parser.add_argument("--method", choices=METHODS, default="compiled",
                        help="stepper: compiled (numba, all points at once), exact or henon (one stepper per point, "
                             "the slower reference) [compiled]")
    parser.add_argument("-o", "--output", metavar="DIR", default="map", help="output directory [map]")


def _check_output(folder: Path) -> None:
    """Refuse before computing if the output folder cannot be made or written."""
    from flutter_ros.integrate.jit_cache import writable

    if not writable(folder):
        raise SystemExit(f"flutter-ros map: cannot write to the output directory {folder}")


def run(args: argparse.Namespace) -> int:
    """Run ``flutter-ros map`` with the parsed ``args``; returns the exit code."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from flutter_ros.studies.maps import MapError, MapSettings, response_map
    from flutter_ros.studies.sweep_table import SweepError, parse_values

    out = Path(args.output)
    existed = out.exists()
    try:
        speeds = parse_values(args.speeds)
        values = parse_values(args.values)
        if args.values_deg:
            values = values * RAD_PER_DEG
        settings = MapSettings(duration=args.duration, dt=args.dt, chaos_exponent=args.chaos_exponent,
                               method=args.method)
        cfg = load_config(args)
        _check_output(out)
        response = response_map(cfg, speeds, args.param, values, settings=settings, workers=args.workers,
                                scheduler=args.scheduler, progress=not args.no_progress)
    except BaseException as exc:
        # a refused or interrupted map leaves no trace: the output folder the check made goes again
        if not existed and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        if isinstance(exc, (MapError, SweepError)):
            raise SystemExit(f"flutter-ros map: {exc}") from exc
        raise
    response.to_csv(out / "map.csv")
    response.to_json(out / "map.json")
    written = ["map.csv", "map.json"]
    if not args.no_figure:
        from flutter_ros.studies.map_figure import save_map_figure

        save_map_figure(response, out / "map.png")
        written.append("map.png")
    print(f"{response.values.size} x {response.speeds.size} points: "
          + ", ".join(f"{k} {v}" for k, v in response.counts().items()), file=sys.stderr)
    print("wrote " + ", ".join(str(out / w) for w in written))
    return 0
