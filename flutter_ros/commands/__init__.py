"""Sub-commands of ``flutter-ros``: each module has ``add_arguments(parser)`` and ``run(args) -> int``."""
