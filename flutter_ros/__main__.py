"""``python -m flutter_ros`` runs the ``flutter-ros`` command line."""

import sys

from flutter_ros.cli import main

sys.exit(main())
