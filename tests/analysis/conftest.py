"""Test setup for flutter_ros.analysis: single-threaded BLAS and a headless matplotlib backend."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
