"""``flutter-ros sweep``: regime, dominant frequency, amplitudes and Lyapunov exponent over speed
(and a configuration parameter), as CSV/JSON tables and the Fig. 4 and bifurcation figures."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from flutter_ros.commands._config_arg import add_config_argument, load_config
from flutter_ros.integrate.methods import METHODS
from flutter_ros.model.config import RAD_PER_DEG


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``flutter-ros sweep`` to ``parser``."""
    add_config_argument(parser)
    parser.add_argument("--speeds", default="1:120:240",
                        help="speeds U/(omega0 L): start:stop:count (ends included) and/or a comma list [1:120:240]")
    parser.add_argument("--param", metavar="NAME", help="configuration parameter swept as well (dotted name, "
                        "e.g. freeplay.half_width, wing.hinge_fraction, wing.x_leading, initial.alpha)")
    parser.add_argument("--values", help="values of --param, same syntax as --speeds, in configuration units "
                        "(angles in rad; see --values-deg)")
    parser.add_argument("--values-deg", action="store_true", help="--values are in degrees (converted to rad)")
    parser.add_argument("--up", action="store_true",
                        help="continuation up in speed: each point starts from the previous one's final state")
    parser.add_argument("--down", action="store_true",
                        help="continuation up and then down in speed (hysteresis); implies --up")
    parser.add_argument("--independent", action="store_true",
                        help="also the independent points (each from the initial conditions; the default "
                        "when neither --up nor --down is given)")
    parser.add_argument("--duration", type=float, default=400.0, help="time per point, units of omega0*t [400]")
    parser.add_argument("--dt", type=float, default=0.025, help="output step, units of omega0*t [0.025]")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes [CPU count]")
    parser.add_argument("--scheduler", metavar="ADDR", help="Dask distributed scheduler address (tcp://host:8786)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-figures", action="store_true", help="tables only")
    parser.add_argument("--method", choices=METHODS, default="compiled",
                        help="stepper: compiled (numba, all points at once), exact or henon (one stepper per point, "
                             "the slower reference) [compiled]")
    parser.add_argument("-o", "--output", metavar="DIR", default="sweep", help="output directory [sweep]")


def run(args: argparse.Namespace) -> int:
    """Run ``flutter-ros sweep`` with the parsed ``args``; returns the exit code."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from flutter_ros.studies.sweep import SweepError, SweepSettings, parse_values, sweep

    try:
        speeds = parse_values(args.speeds)
        values = None
        if args.param is not None:
            if args.values is None:
                raise SweepError("--param needs --values")
            values = parse_values(args.values)
            if args.values_deg:
                values = values * RAD_PER_DEG
        elif args.values is not None:
            raise SweepError("--values needs --param")
        directions: list[str] = []
        if args.independent or not (args.up or args.down):
            directions.append("independent")
        if args.up or args.down:
            directions.append("up")
        if args.down:
            directions.append("down")
        settings = SweepSettings(duration=args.duration, dt=args.dt, method=args.method)
        cfg = load_config(args)
        table = sweep(cfg, speeds, parameter=args.param, values=values, directions=directions, settings=settings,
                      workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress)
    except SweepError as exc:
        raise SystemExit(f"flutter-ros sweep: {exc}") from exc
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "sweep.csv")
    table.to_json(out / "sweep.json")
    written = ["sweep.csv", "sweep.json"]
    if not args.no_figures and speeds.size > 1:
        from flutter_ros.studies.figures import bifurcation_figure, frequency_speed_figure, save

        groups = [None] if args.param is None else sorted({r.value for r in table})
        for value in groups:
            sub = table if value is None else table.select(value=value)
            suffix = "" if value is None else f"_{args.param}={value:.6g}"
            save(frequency_speed_figure(sub, config=cfg), out / f"frequency_speed{suffix}.png")
            save(bifurcation_figure(sub), out / f"bifurcation{suffix}.png")
            written += [f"frequency_speed{suffix}.png", f"bifurcation{suffix}.png"]
    counts: dict[str, int] = {}
    for r in table:
        counts[r.regime] = counts.get(r.regime, 0) + 1
    print(f"{len(table)} points: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())), file=sys.stderr)
    print("wrote " + ", ".join(str(out / w) for w in written))
    return 0
