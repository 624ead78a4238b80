"""``flutter-ros replay BAG``: the ``replay`` node, from the ``flutter-ros`` command line."""

from __future__ import annotations

import argparse

from flutter_ros.ros import replay_node


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``flutter-ros replay`` to ``parser``."""
    replay_node.add_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run ``flutter-ros replay`` with the parsed ``args``; returns the exit code."""
    try:
        options = replay_node.options_from_args(args)
    except ValueError as err:
        print(f"flutter-ros replay: {err}")
        return 2
    return replay_node.replay(options)
