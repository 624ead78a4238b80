"""Files of a :class:`~flutter_ros.runs.report_records.BagReport`: one PNG per channel, the
frequency-vs-speed PNG and CSV, the series CSV and ``summary.json`` (:func:`write_report`)."""

from __future__ import annotations

import gc
import json
from pathlib import Path

import numpy as np

from flutter_ros.extras import require
from flutter_ros.runs.report_records import BagReport, ChannelReport

__all__ = ["write_report"]

_CSV_BLOCK_ROWS = 65536
_AGG_CHUNK_VERTICES = 10_000


def _channel_title(c: ChannelReport) -> str:
    r = c.regime
    parts = [f"{c.label.split(' [')[0]}: {r.label}"]
    if np.isfinite(r.dominant_frequency):
        alias = f" (alias of the {c.alias_of:.4g} Hz mode)" if c.alias_of is not None else ""
        parts.append(f"dominant frequency {r.dominant_frequency:.4g} Hz{alias}")
    if r.amplitude is not None:
        parts.append(f"amplitude {r.amplitude.half_peak_to_peak:.4g} {c.unit}")
    return ", ".join(parts)


def write_report(report: BagReport, out_dir: str | Path, *, dpi: int = 110) -> tuple[Path, ...]:
    """Write a :class:`BagReport`: one PNG per channel, the frequency-vs-speed PNG and CSV, the
    series CSV and ``summary.json``.

    Parameters
    ----------
    report : BagReport
    out_dir : str or Path
        Output folder, created if missing; existing files of the same names are replaced.
    dpi : int
        Resolution of the PNGs.

    Returns
    -------
    tuple of Path
        Files written.
    """
    require("matplotlib", extra="plot", purpose="writing the report's figures")
    from matplotlib import rc_context
    from matplotlib.figure import Figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for c in report.channels:
        if c.analysis is None:
            continue
        fig = Figure(figsize=(15.0, 5.2))
        axes = fig.subplots(1, 3)
        fig.subplots_adjust(left=0.07, right=0.99, bottom=0.11, top=0.78, wspace=0.32)
        c.analysis.plot(list(axes), regime=c.regime, peaks=c.characteristic, title=_channel_title(c))
        path = out / f"{c.name}.png"
        # Agg renders a long line in chunks of vertices instead of in one path: the time history and phase
        # diagram of 2^17 states otherwise take about 1 kB per state while the PNG is drawn
        with rc_context({"agg.path.chunksize": _AGG_CHUNK_VERTICES}):
            fig.savefig(path, dpi=dpi)
        written.append(path)
        # a figure's axes and artists hold reference cycles: free it before the next one is drawn
        del fig, axes
        gc.collect()
    curve = report.frequency_vs_speed
    if curve is not None:
        fig = Figure(figsize=(7.5, 5.0), layout="constrained")
        ax = fig.subplots()
        curve.plot(ax)
        fig.suptitle("dominant frequency of β against flight speed")
        path = out / "frequency_vs_speed.png"
        fig.savefig(path, dpi=dpi)
        written.append(path)
        path = out / "frequency_vs_speed.csv"
        np.savetxt(
            path,
            np.column_stack([curve.t + report.t0, curve.speed, curve.frequency, np.array(curve.regime)]),
            delimiter=",", header="t_center [s],speed [m/s],dominant_frequency [Hz],regime", comments="", fmt="%s",
        )
        written.append(path)
    path = out / "series.csv"
    names = list(report.series)
    n = len(report.series[names[0]]) if names else 0
    with path.open("w", encoding="utf-8") as fh:
        fh.write(",".join(names) + "\n")
        # in blocks of rows: a long record's table is never stacked whole in memory (8 bytes a value per column)
        for start in range(0, n, _CSV_BLOCK_ROWS):
            block = np.column_stack([report.series[k][start:start + _CSV_BLOCK_ROWS] for k in names])
            np.savetxt(fh, block, delimiter=",", fmt="%.10g")
    written.append(path)
    path = out / "summary.json"
    summary = report.summary()
    summary["files"] = [p.name for p in written] + [path.name]
    path.write_text(json.dumps(summary, indent=2, ensure_ascii=False, allow_nan=False) + "\n", encoding="utf-8")
    written.append(path)
    return tuple(written)
