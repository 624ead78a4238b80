"""The ``--config`` option shared by the sub-commands: a ROS 2 parameter file (msg_config/sim.yaml format)."""

from __future__ import annotations

import argparse

from flutter_ros.model.config import ConfigError, FinConfig


def add_config_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--config FILE`` and the repeatable ``--set NAME=VALUE`` to ``parser``."""
    parser.add_argument("--config", metavar="FILE", help="ROS 2 parameter file with the model sections "
                        "(default: the paper's Table 1)")
    parser.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                        help="override one field by dotted name, e.g. freeplay.half_width=0.002 (repeatable)")


def load_config(args: argparse.Namespace) -> FinConfig:
    """The model of the parsed ``args``: Table 1, or ``--config``'s file, with the ``--set`` overrides;
    ``SystemExit`` with the reason for an invalid one."""
    import yaml

    cfg = FinConfig.from_params_file(args.config) if args.config else FinConfig()
    overrides = {}
    for item in args.set:
        name, sep, text = item.partition("=")
        if not sep:
            raise SystemExit(f"--set expects NAME=VALUE, got {item!r}")
        overrides[name] = yaml.safe_load(text)
    try:
        return cfg.replace_dotted(**overrides) if overrides else cfg
    except ConfigError as exc:
        raise SystemExit(f"invalid configuration: {exc}") from exc
