"""Report of a recorded fin run: regime, frequencies and amplitudes of β, α and the hinge moment, and
the dominant frequency against flight speed for speed ramps (the paper's Fig. 4).

:func:`analyze_fin_arrays` computes from plain arrays (testable without a bag),
:func:`analyze_fin_run` takes a recorded run (:func:`flutter_ros.fin.run_reader.read_fin_run`), and
:func:`write_report` (:mod:`flutter_ros.analysis.report_files`) writes the PNGs, CSVs and JSON summary;
the speed-ramp curve is :mod:`flutter_ros.analysis.speed_curve`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from flutter_ros.analysis._util import as_1d, readonly
from flutter_ros.analysis.aliasing import assess_sampling
from flutter_ros.analysis.portrait import PhasePortrait, exact_between_samples, phase_portrait
from flutter_ros.analysis.regime import RegimeCriteria, classify_response
from flutter_ros.analysis.report_records import AngleUnit, BagReport, ChannelReport
from flutter_ros.analysis.resample import TransientRule, resample_uniform
from flutter_ros.analysis.response import ResponseAnalysis
from flutter_ros.analysis.speed_curve import FrequencySpeedCurve, frequency_vs_speed
from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.fin.sampling import run_config
from flutter_ros.model.config import FinConfig

__all__ = [
    "AngleUnit",
    "FrequencySpeedCurve",
    "ChannelReport",
    "BagReport",
    "frequency_vs_speed",
    "analyze_fin_arrays",
    "analyze_fin_run",
    "held_state_start",
    "write_report",
]

#: states analysed for the regimes and figures (the last ones of a longer record): bounds the memory, about
#: 1.7 kB per analysed state (4.4 minutes at 500 Hz)
MAX_ANALYSED_SAMPLES = 2**17

#: the speed counts as ramped when its range exceeds this fraction of its largest magnitude
SPEED_RAMP_TOLERANCE = 0.01

#: channels analysed: name -> (symbol, is an angle, name of the recorded derivative)
_CHANNELS: dict[str, tuple[str, bool, str | None]] = {
    "beta": ("β", True, "beta_dot"),
    "alpha": ("α", True, "alpha_dot"),
    "hinge_moment": ("M_h", False, None),
}


#: the phase diagram of β is drawn exact between the samples over at most this many of the last ones
EXACT_PORTRAIT_SAMPLES = 2000


@dataclass(frozen=True, eq=False)
class _ExactPortraitAnalysis(ResponseAnalysis):
    """A channel's analysis whose phase diagram is the exact one between the samples."""

    exact: PhasePortrait | None = None

    def phase_portrait(self) -> PhasePortrait:
        """The exact phase portrait (the samples' one when there is none)."""
        return self.exact if self.exact is not None else super().phase_portrait()


def _with_exact_portrait(channels: list[ChannelReport], config: FinConfig | None, speed_mps: float | None,
                         tt: np.ndarray, values: dict[str, np.ndarray], derivs: dict[str, np.ndarray], t0: float,
                         scale: float, notes: list[str]) -> list[ChannelReport]:
    """β's phase diagram from the model's closed form between the recorded states, when the model and a
    constant speed are known and the states are one free trajectory (checked sample by sample)."""
    from flutter_ros.integrate.exact import ExactStepper

    beta = next((c for c in channels if c.name == "beta" and c.analysis is not None), None)
    if beta is None or config is None or speed_mps is None or not all(
            k in values and k in derivs for k in ("alpha", "beta")):
        return channels
    omega0 = config.reference.omega0
    try:
        stepper = ExactStepper(config, config.reference.speed_from_si(speed_mps))
    except ValueError:
        return channels
    if tuple(stepper.system.mode_names) != ("alpha", "beta"):
        return channels
    steady = t0 + float(beta.regime.transient_time) if math.isfinite(beta.regime.transient_time) else t0
    k0 = max(int(np.searchsorted(tt, steady)), tt.size - EXACT_PORTRAIT_SAMPLES)
    if tt.size - k0 < 8:
        return channels
    states = np.column_stack([values["alpha"][k0:], values["beta"][k0:], derivs["alpha"][k0:] / omega0,
                              derivs["beta"][k0:] / omega0])

    def flow(x: np.ndarray, start: float, taus: np.ndarray) -> np.ndarray:
        stepper.set_state(x, omega0 * start)
        stepper.step(omega0 * float(taus[-1]))
        dense = stepper.dense_output()
        return np.array([dense(min(max(dense.t_min + omega0 * float(tau), dense.t_min), dense.t_max))
                         for tau in taus])

    exact = exact_between_samples(tt[k0:], states, flow)
    if exact is None:
        notes.append("beta: the recorded states are not one free trajectory of the model between samples (inputs "
                     "acted, or another model): its phase diagram is drawn from the samples")
        return channels
    t_dense, x_dense = exact
    portrait = phase_portrait(t_dense - t0, x_dense[:, 1] * scale, x_dense[:, 3] * omega0 * scale)
    analysis = beta.analysis
    assert analysis is not None
    wrapped = _ExactPortraitAnalysis(**{f.name: getattr(analysis, f.name) for f in fields(analysis) if f.init},
                                     exact=portrait)
    notes.append(f"beta: phase diagram exact between the samples (the model's closed form from each of the last "
                 f"{tt.size - k0} recorded states)")
    return [replace(c, analysis=wrapped) if c is beta else c for c in channels]


def _optional(name: str, values: npt.ArrayLike | None, n: int, notes: list[str]) -> np.ndarray | None:
    """``values`` as a float array if it has ``n`` samples; None (with a note if non-empty) otherwise."""
    if values is None:
        return None
    a = np.asarray(values, dtype=float).ravel()
    if a.size == 0:
        return None
    if a.size != n:
        notes.append(f"{name}: {a.size} samples for {n} state stamps, not used")
        return None
    return a


def held_state_start(t: np.ndarray, positions: list[np.ndarray], rates: list[np.ndarray]) -> int | None:
    """Index from which the recorded state is the sim's divergence hold, or None.

    After a divergence the node publishes the last state inside the bound again and again: positions that
    stay bit-identical while a rate is not zero, which no moving fin does. The hold is the tail run of
    identical samples (at least three) whose rates are not all zero.

    ``t`` are the sample times (its length is the record's), ``positions`` and ``rates`` the state's
    position and rate channels, each of that length (None if a length differs or there are no rates).
    """
    n = t.size
    if n < 3 or not rates or any(r.size != n for r in rates + positions):
        return None
    last = [a[-1] for a in positions + rates]
    if all(r[-1] == 0.0 for r in rates):
        return None
    same = np.ones(n, dtype=bool)
    for a, v in zip(positions + rates, last):
        same &= a == v
    if not same[-3:].all():
        return None
    changed = np.flatnonzero(~same)
    return 0 if changed.size == 0 else int(changed[-1]) + 1


def analyze_fin_arrays(
    t: npt.ArrayLike,
    *,
    beta: npt.ArrayLike,
    alpha: npt.ArrayLike | None = None,
    hinge_moment: npt.ArrayLike | None = None,
    beta_dot: npt.ArrayLike | None = None,
    alpha_dot: npt.ArrayLike | None = None,
    speed_t: npt.ArrayLike | None = None,
    speed: npt.ArrayLike | None = None,
    unit: AngleUnit = "deg",
    window_duration: float | None = None,
    criteria: RegimeCriteria | None = None,
    transient: TransientRule | None = None,
    seed: int = 0,
    source: str | None = None,
    config: FinConfig | None = None,
) -> BagReport:
    """Analyse recorded fin signals given as arrays (the core of ``flutter-ros analyze``).

    The channels are resampled together onto a uniform grid (not-a-knot cubic spline, step = median
    stamp spacing, see :func:`~flutter_ros.analysis.resample.resample_uniform`), converted to
    ``unit``, and each is classified (:func:`~flutter_ros.analysis.regime.classify_response`) and
    given its three-panel figure. When the speed is ramped, β's dominant frequency is tracked
    against speed (:func:`frequency_vs_speed`).

    Parameters
    ----------
    t : array_like, shape (n,)
        State stamps [s], n >= 64.
    beta, alpha : array_like, shape (n,)
        Fin rotation β and body pitch α at ``t`` [rad]; ``alpha`` optional.
    hinge_moment : array_like, shape (n,), optional
        Structural hinge moment at ``t`` [N·m].
    beta_dot, alpha_dot : array_like, shape (n,), optional
        Recorded rates [rad/s]; used for the phase diagrams and Poincaré points.
    speed_t, speed : array_like, shape (m,), optional
        Flight-speed stamps [s] and values [m/s].
    unit : {"deg", "rad"}
        Unit of the angles in the outputs.
    window_duration : float, optional
        Sliding window of the frequency-vs-speed curve [s].
    criteria : RegimeCriteria, optional
    transient : TransientRule, optional
    seed : int
        Seed of the 0-1 test.
    source : str, optional
        Recorded in the summary.
    config : FinConfig, optional
        The run's model (from the bag's recorded parameters): its modes at the recorded speed are checked
        against the state rate's Nyquist frequency, and a dominant frequency where a mode above Nyquist folds
        to is flagged (``alias_of``, and every such spectral peak in ``aliased_peaks``), not reported as real.
        None: model unknown, noted.

    Returns
    -------
    BagReport
    """
    if unit not in ("deg", "rad"):
        raise ValueError(f"unit must be 'deg' or 'rad', got {unit!r}")
    rule = transient or TransientRule()
    tt = as_1d("t", t, min_size=64)
    n = tt.size
    notes: list[str] = []
    held = held_state_start(
        tt, [np.asarray(a, dtype=float).ravel() for a in (beta, alpha) if a is not None and np.size(a) == n],
        [np.asarray(a, dtype=float).ravel() for a in (beta_dot, alpha_dot) if a is not None and np.size(a) == n])
    diverged_at: float | None = None
    if held is not None:
        diverged_at = float(tt[held])
        kept = "analysed up to that stamp" if held >= 64 else "too early to cut the record there"
        notes.append(f"the sim diverged at t = {diverged_at:.6g} s (its state held from there on): {kept}; "
                     "angles classified divergent")
    if held is not None and held >= 64:

        def cut(a: npt.ArrayLike | None) -> npt.ArrayLike | None:
            return None if a is None or np.size(a) != n else np.asarray(a, dtype=float).ravel()[:held]
        beta_cut, alpha, hinge_moment, beta_dot, alpha_dot = (cut(a) for a in (beta, alpha, hinge_moment, beta_dot,
                                                                                alpha_dot))
        beta = np.empty(0) if beta_cut is None else beta_cut
        tt = tt[:held]
        n = tt.size
    scale = 180.0 / math.pi if unit == "deg" else 1.0
    given = {"beta": beta, "alpha": alpha, "hinge_moment": hinge_moment}
    rates = {"beta_dot": beta_dot, "alpha_dot": alpha_dot}
    values: dict[str, np.ndarray] = {}
    derivs: dict[str, np.ndarray] = {}
    for name, (_, _, rate_name) in _CHANNELS.items():
        a = _optional(name, given[name], n, notes)
        if a is None:
            continue
        values[name] = a  # SI: rad, rad/s, N·m (the analyses convert to ``unit``)
        r = _optional(rate_name, rates[rate_name], n, notes) if rate_name else None
        if r is not None:
            derivs[name] = r
    if "beta" not in values:
        raise ValueError("beta is required (n samples at the state stamps)")

    columns: dict[str, np.ndarray] = {"t [s]": tt}
    for name, (_, is_angle, rate_name) in _CHANNELS.items():
        if name in values:
            u = unit if is_angle else "N·m"
            columns[f"{name} [{u}]"] = values[name] * (scale if is_angle else 1.0)
            if name in derivs and rate_name is not None:
                columns[f"{rate_name} [{unit}/s]"] = derivs[name] * scale

    # memory stays bounded: the regimes and figures come from the last MAX_ANALYSED_SAMPLES states (the steady
    # part of a long run); the CSV keeps every state and a speed ramp's curve uses the whole record
    a0 = max(0, n - MAX_ANALYSED_SAMPLES)
    if a0:
        notes.append(f"long record: regimes and figures from its last {MAX_ANALYSED_SAMPLES} states "
                     f"(t >= {tt[a0]:.6g} s); series.csv has all {n}")
    values_all, tt_all = values, tt
    values = {k: v[a0:] for k, v in values.items()}
    derivs = {k: v[a0:] for k, v in derivs.items()}
    tt = tt[a0:]
    n = tt.size
    names = [k for k in values if np.all(np.isfinite(values[k]))]
    rate_names = [k for k in derivs if k in names and np.all(np.isfinite(derivs[k]))]
    stack = np.column_stack([values[k] for k in names] + [derivs[k] for k in rate_names]) if names else np.zeros(n)
    grid = resample_uniform(tt, stack, method="cubic")
    del stack
    sv_all = None if speed is None else np.asarray(speed, dtype=float).ravel()
    recorded_speed = float(np.nanmedian(sv_all)) if sv_all is not None and sv_all.size else None
    sampling = assess_sampling(1.0 / grid.median_interval, config, recorded_speed)
    sampling_note = sampling.note()
    if sampling_note:
        notes.append(sampling_note)
    if sampling.model_known and grid.max_gap > 0.5 / max(sampling.modes_hz):
        notes.append(f"gaps of up to {grid.max_gap * 1e3:.4g} ms between states (late ticks of a loaded machine): "
                     f"around them nothing above {0.5 / grid.max_gap:.4g} Hz is resolved (the model's highest mode "
                     f"is {max(sampling.modes_hz):.4g} Hz)")
    t0 = float(grid.t[0])
    tg = grid.t - t0
    col = {k: grid.x[:, i] for i, k in enumerate(names)}
    rate_col = {k: grid.x[:, len(names) + i] for i, k in enumerate(rate_names)}
    # the grid as one SI record: each channel's analysis is a view of it (a rate not recorded is NaN)
    modes = tuple(k for k in ("alpha", "beta") if k in col)
    unrecorded = np.full(tg.size, np.nan)
    grid_run = Trajectory(tg, np.column_stack([col[k] for k in modes] + [rate_col.get(k, unrecorded) for k in modes])
                          if modes else np.empty((tg.size, 0)), modes, units="si", hinge_moment=col.get("hinge_moment"))

    channels: list[ChannelReport] = []
    for name, (symbol, is_angle, _) in _CHANNELS.items():
        if name not in values:
            continue
        u = unit if is_angle else "N·m"
        label = f"{symbol} [{u}]"
        if name not in col:
            order = np.argsort(tt, kind="stable")
            raw = np.interp(grid.t, tt[order], values[name][order]) * (scale if is_angle else 1.0)
            result = classify_response(tg, raw, criteria=criteria, transient=rule, seed=seed)
            notes.append(f"{name}: non-finite samples; no figure")
            channels.append(ChannelReport(name, label, u, result, None, None))
            continue
        analysis = grid_run.analysis(name, transient=rule, angle_unit=unit, label=label)
        result = analysis.regime(criteria=criteria, seed=seed)
        if diverged_at is not None and is_angle:
            result = replace(result, regime="divergent", reason=f"the sim reported divergence (|alpha| or |beta| "
                             f"past limits.divergence_bound) at t = {diverged_at:.6g} s; {result.reason}")
        resolution = result.characteristic.resolution if result.characteristic is not None else 0.0
        tolerance = max(2 * resolution, 0.01 * sampling.nyquist)
        alias_of = sampling.alias_source(result.dominant_frequency, tolerance)
        peaks = () if result.characteristic is None else result.characteristic.frequency
        aliased = tuple((float(p), m) for p in peaks if (m := sampling.alias_source(float(p), tolerance)) is not None)
        if alias_of is not None:
            notes.append(f"{name}: dominant frequency {result.dominant_frequency:.4g} Hz is where the model's "
                         f"{alias_of:.4g} Hz mode folds to at {sampling.state_rate:.4g} Hz states: an alias, not a "
                         "frequency of the fin")
        channels.append(ChannelReport(name, label, u, result, result.characteristic, analysis, alias_of, aliased))

    channels = _with_exact_portrait(channels, config, recorded_speed, tt, values, derivs, t0, scale, notes)

    curve: FrequencySpeedCurve | None = None
    speed_range: tuple[float, float] | None = None
    st = None if speed_t is None else np.asarray(speed_t, dtype=float).ravel()
    sv = None if speed is None else np.asarray(speed, dtype=float).ravel()
    if st is not None and sv is not None and st.size and st.size == sv.size:
        ok = np.isfinite(st) & np.isfinite(sv)
        st, sv = st[ok], sv[ok]
        if st.size:
            order = np.argsort(st, kind="stable")
            st, sv = st[order], sv[order]
            speed_range = (float(sv.min()), float(sv.max()))
            columns["speed [m/s]"] = np.interp(tt_all, st, sv, left=np.nan, right=np.nan)
            magnitude = max(abs(speed_range[0]), abs(speed_range[1]))
            if st.size >= 2 and speed_range[1] - speed_range[0] > SPEED_RAMP_TOLERANCE * magnitude and "beta" in col:
                curve_t, curve_beta = tg, col["beta"] * scale
                if a0:  # the whole record, linearly onto the median step (one channel)
                    curve_t = tt_all[0] + grid.median_interval * np.arange(
                        int((tt_all[-1] - tt_all[0]) / grid.median_interval) + 1)
                    curve_beta = np.interp(curve_t, tt_all, values_all["beta"]) * scale
                    curve_t = curve_t - t0
                curve = frequency_vs_speed(
                    curve_t, curve_beta, st - t0, sv, window_duration=window_duration, criteria=criteria
                )
                notes.append(
                    "speed ramp: whole-record regimes mix speeds; frequency_vs_speed.csv has the regime per window"
                )
    elif st is not None and sv is not None and st.size != sv.size:
        notes.append(f"speed: {sv.size} values for {st.size} stamps, not used")

    return BagReport(
        channels=tuple(channels),
        frequency_vs_speed=curve,
        series={k: readonly(v) for k, v in columns.items()},
        unit=unit,
        t0=t0,
        resampled=grid,
        speed_range=speed_range,
        source=source,
        notes=tuple(notes),
        sampling=sampling,
    )


def analyze_fin_run(run: Trajectory, **options: Any) -> BagReport:
    """:func:`analyze_fin_arrays` on a recorded run (SI units; signals it lacks count as absent).

    The flight speed is taken at the state stamps (the ``airspeed_mps`` condition held there), and the
    model from the recorded parameters (``run.metadata["parameters"]``) unless ``config`` is given.

    Parameters
    ----------
    run : Trajectory
        Output of :func:`flutter_ros.fin.run_reader.read_fin_run`, or any SI record of the fin.
    **options
        Keyword options of :func:`analyze_fin_arrays` (``unit``, ``window_duration``, ...).

    Returns
    -------
    BagReport
    """
    if run.units != "si":
        raise ValueError("analyze_fin_run takes an SI record (units='si')")
    speed = run.airspeed_mps
    return analyze_fin_arrays(
        run.t,
        beta=run.beta,
        alpha=run.alpha,
        hinge_moment=run.hinge_moment,
        beta_dot=run.beta_rate,
        alpha_dot=run.alpha_rate,
        speed_t=None if speed is None else run.t,
        speed=speed,
        **({"config": run_config(run.metadata.get("parameters", {}) or {})} | options),
    )


def write_report(report: BagReport, out_dir: str | Path, *, dpi: int = 110) -> tuple[Path, ...]:
    """Write ``report``'s files (:func:`flutter_ros.analysis.report_files.write_report`, kept here for callers).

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
    from flutter_ros.analysis.report_files import write_report as write

    return write(report, out_dir, dpi=dpi)
