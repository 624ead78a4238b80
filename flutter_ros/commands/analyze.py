"""``flutter-ros analyze BAG``: figures, CSV and a JSON summary from a recorded bag."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_arguments", "run", "default_output_dir"]


def default_output_dir(bag: Path) -> Path:
    """``<bag>_analysis`` next to the bag (``run.mcap`` -> ``run_analysis``)."""
    stem = bag.stem if bag.suffix == ".mcap" else bag.name
    return bag.parent / f"{stem}_analysis"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``flutter-ros analyze``."""
    parser.add_argument("bag", type=Path, help="recorded bag (rosbag2 directory or .mcap file)")
    parser.add_argument(
        "-o", "--output-dir", type=Path, default=None, metavar="DIR",
        help="output folder (default: <bag>_analysis next to the bag)",
    )
    parser.add_argument(
        "--unit", choices=("deg", "rad"), default="deg", help="unit of the angles α, β in outputs (default: deg)"
    )
    parser.add_argument(
        "--window", type=float, default=None, metavar="SECONDS",
        help="sliding window of the frequency-vs-speed curve for speed ramps (default: 1/20 of the record)",
    )


def run(args: argparse.Namespace) -> int:
    """Read the bag, analyse β, α and the hinge moment, write PNGs, CSVs and summary.json; 0 on success."""
    from flutter_ros.bag.errors import BagError
    from flutter_ros.fin.run_reader import read_fin_run
    from flutter_ros.runs import analyze_fin_run, write_report

    try:
        run = read_fin_run(args.bag)
    except (BagError, OSError) as exc:
        print(f"flutter-ros analyze: cannot read {args.bag}: {exc}", file=sys.stderr)
        return 1
    try:
        report = analyze_fin_run(run, unit=args.unit, window_duration=args.window, source=str(args.bag))
    except ValueError as exc:
        print(f"flutter-ros analyze: cannot analyse {args.bag}: {exc}", file=sys.stderr)
        return 1
    out = args.output_dir if args.output_dir is not None else default_output_dir(args.bag)
    written = write_report(report, out)
    for c in report.channels:
        r = c.regime
        amp = "" if r.amplitude is None else f", amplitude {r.amplitude.half_peak_to_peak:.4g} {c.unit}"
        alias = "" if c.alias_of is None else f" (possible alias of the model's {c.alias_of:.4g} Hz mode)"
        print(f"{c.name}: {r.label}, dominant frequency {r.dominant_frequency:.4g} Hz{alias}{amp}")
    for note in report.notes:
        print(f"note: {note}")
    print(f"wrote {len(written)} files to {out}")
    return 0
