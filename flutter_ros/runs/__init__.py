"""A recorded fin run and its report (``flutter-ros analyze``): regimes, frequencies and amplitudes against the
run's own model, the dominant frequency against speed for ramps, and the files they are written to."""

from flutter_ros.runs.report import BagReport, ChannelReport, analyze_fin_arrays, analyze_fin_run
from flutter_ros.runs.report_files import write_report

__all__ = ["BagReport", "ChannelReport", "analyze_fin_arrays", "analyze_fin_run", "write_report"]
