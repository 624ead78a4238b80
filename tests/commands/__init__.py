"""Tests of flutter_ros.commands: the ``flutter-ros`` subcommands, run through their parsers and ``run``."""
