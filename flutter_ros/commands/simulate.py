"""``flutter-ros simulate``: a time history (t, α, α̇, β, β̇, hinge moment, region) at one speed."""

from __future__ import annotations

import argparse
import math
import sys

from flutter_ros.commands._config_arg import add_config_argument, load_config
from flutter_ros.integrate.methods import METHODS
from flutter_ros.studies.simulate import simulate


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``flutter-ros simulate`` to ``parser``."""
    add_config_argument(parser)
    parser.add_argument("--speed", dest="speed_nd", type=float, required=True,
                        help="non-dimensional speed V = U/(omega0 L) (not m/s)")
    parser.add_argument("--duration", type=float, required=True, help="duration in units of omega0*t")
    parser.add_argument("--dt", type=float, default=0.01, help="output step in units of omega0*t")
    parser.add_argument("--csv", metavar="FILE", help="write the time history here (default: stdout)")
    parser.add_argument("--method", choices=METHODS, default="exact",
                        help="stepper: exact (closed form), henon (the paper's RK4), compiled (numba) [exact]")


def run(args: argparse.Namespace) -> int:
    """Run ``flutter-ros simulate`` with the parsed ``args``; returns the exit code."""
    if not (args.speed_nd >= 0 and math.isfinite(args.speed_nd)):
        raise SystemExit(f"--speed must be finite and >= 0, got {args.speed_nd}")
    if not (args.duration > 0 and args.dt > 0):
        raise SystemExit("--duration and --dt must be > 0")
    resp = simulate(load_config(args), args.speed_nd, args.duration, args.dt, method=args.method)
    if args.csv:
        resp.to_csv(args.csv)
        print(f"wrote {len(resp.t)} samples to {args.csv} ({resp.switch_count} freeplay switches"
              f"{', DIVERGED' if resp.diverged else ''})")
    else:
        resp.write_csv(sys.stdout)
    return 0
