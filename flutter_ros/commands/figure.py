"""``flutter-ros figure``: the paper's Figs. 5-11 panels (β time history, phase diagram, PSD) at one speed."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from flutter_ros.commands._config_arg import add_config_argument, load_config
from flutter_ros.integrate.methods import METHODS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``flutter-ros figure`` to ``parser``."""
    add_config_argument(parser)
    parser.add_argument("--speed", dest="speed_nd", type=float, required=True,
                        help="non-dimensional speed V = U/(omega0 L) (not m/s)")
    parser.add_argument("--duration", type=float, default=400.0, help="duration in units of omega0*t [400]")
    parser.add_argument("--dt", type=float, default=0.01, help="output step in units of omega0*t [0.01]")
    parser.add_argument("--f-max", type=float, default=None,
                        help="upper frequency of the PSD panel, cycles per unit omega0*t (default: Nyquist)")
    parser.add_argument("--method", choices=METHODS, default="compiled",
                        help="stepper: exact (closed form), henon (the paper's RK4), compiled (numba) [compiled]")
    parser.add_argument("-o", "--output", metavar="DIR", default=".", help="output directory [.]")


def run(args: argparse.Namespace) -> int:
    """Run ``flutter-ros figure`` with the parsed ``args``; returns the exit code."""
    from flutter_ros.studies.figures import (
        regime_label,
        response_figure,
        response_regime,
        response_summary,
        save,
        simulate_response,
    )

    if not (args.speed_nd >= 0 and math.isfinite(args.speed_nd)):
        raise SystemExit(f"--speed must be finite and >= 0, got {args.speed_nd}")
    if not (args.duration > 0 and args.dt > 0 and args.duration / args.dt >= 64):
        raise SystemExit("--duration and --dt must be > 0 with at least 64 samples")
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    record = simulate_response(load_config(args), args.speed_nd, duration=args.duration, dt=args.dt,
                               method=args.method)
    stem = f"response_V{args.speed_nd:g}"
    regime = response_regime(record)
    png = save(response_figure(record, f_max=args.f_max, regime=regime), out / f"{stem}.png")
    summary = response_summary(record, regime)
    summary.update({"duration": args.duration, "dt": args.dt, "frequency_unit": "cycles per unit omega0*t",
                    "angle_unit": "deg"})
    js = out / f"{stem}.json"
    js.write_text(json.dumps(summary, indent=1, allow_nan=False, default=float))
    ch = summary["characteristic_frequencies"]
    freqs = ", ".join(f"{f:.4g}" for f in (ch["frequencies"] if ch else []))
    print(f"V = {args.speed_nd:g}: {regime_label(record, regime)}; characteristic frequencies: {freqs or 'none'}")
    print(f"wrote {png} and {js}")
    return 0
