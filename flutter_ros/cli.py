"""The ``flutter-ros`` command line: one sub-command per module in :mod:`flutter_ros.commands`."""

from __future__ import annotations

import argparse
import importlib
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

#: sub-command name -> (module under flutter_ros.commands, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "flutter": ("flutter", "linear flutter speed/frequency (eigenvalues and V-g) and in-vacuo frequencies"),
    "simulate": ("simulate", "integrate the nonlinear model at one speed and write a time history"),
    "figure": ("figure", "the paper's Fig. 5-11 panels (time history, phase diagram, PSD) at one speed"),
    "sweep": ("sweep", "regime / frequency / Lyapunov sweep over speed or a configuration parameter"),
    "map": ("map", "two-parameter response map: regime over speed x a configuration parameter or initial condition"),
    "lco": ("lco", "every periodic orbit (limit cycle), stable and unstable, continued in speed, with bifurcations"),
    "bag": ("bag", "inspect or repair a recorded rosbag2 MCAP bag"),
    "analyze": ("analyze", "figures, CSV and a JSON summary from a recorded bag"),
    "replay": ("replay", "republish a recorded bag on ROS 2 topics"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; only ``command``'s module is imported (all of them when None)."""
    parser = argparse.ArgumentParser(prog="flutter-ros", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module_name, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if command is None or command == name:
            module = importlib.import_module(f"flutter_ros.commands.{module_name}")
            module.add_arguments(p)
            p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``flutter-ros <command> ...`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code.

    The command's own code (0 when it returns nothing), or 2 for a configuration that cannot be built (the
    error on stderr); arguments argparse refuses raise SystemExit(2) after its usage message.
    """
    argv = sys.argv[1:] if argv is None else argv
    command = argv[0] if argv and argv[0] in COMMANDS else None
    args = build_parser(command or "").parse_args(argv)
    from flutter_ros.model.config import ConfigError

    try:
        return int(args._run(args) or 0)
    except ConfigError as exc:  # a model that cannot be built (e.g. an unreachable mass.flutter_speed)
        print(f"flutter-ros {args.command}: invalid configuration: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
