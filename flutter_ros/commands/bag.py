"""``flutter-ros bag info BAG`` and ``flutter-ros bag repair BAG``."""

from __future__ import annotations

import argparse
import sys

from flutter_ros.bag.errors import BagError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``flutter-ros bag`` to ``parser``."""
    actions = parser.add_subparsers(dest="bag_action", required=True, metavar="ACTION")
    info = actions.add_parser("info", help="topics, message counts, time range and QoS of a bag")
    info.add_argument("bag", help="bag directory or .mcap file")
    repair = actions.add_parser(
        "repair", help="recover the complete chunks of a bag whose recorder died (no footer / metadata.yaml)"
    )
    repair.add_argument("bag", help="bag directory (or a bare .mcap file)")


def run(args: argparse.Namespace) -> int:
    """Run ``flutter-ros bag`` with the parsed ``args``; returns the exit code."""
    try:
        if args.bag_action == "info":
            from flutter_ros.bag.reader import bag_info

            print(bag_info(args.bag).format())
            return 0
        from flutter_ros.bag.repair import repair_bag

        report = repair_bag(args.bag)
    except BagError as err:
        print(f"flutter-ros bag {args.bag_action}: {err}", file=sys.stderr)
        return 2 if args.bag_action == "repair" else 1
    if not report.rewritten and report.metadata_yaml is None:
        print(f"{report.bag} is complete: nothing to repair ({report.messages} messages).")
        return 0
    print(f"Recovered {report.messages} messages in {report.bag}:")
    for topic, count in report.per_topic.items():
        print(f"  {topic}: {count}")
    for original in report.originals:
        print(f"The unfinished original is kept as {original}; delete it once the repaired bag is checked.")
    return 0
