"""Report of a recorded fin run: regime, frequencies and amplitudes of β, α and the hinge moment, checked against
the run's model, and the dominant frequency against flight speed for speed ramps (the paper's Fig. 4).

:func:`analyze_fin_run` takes the run's record (:func:`flutter_ros.runs.reader.read_fin_run`) and returns a
:class:`BagReport`, whose analyses are views of one uniformly resampled record; :func:`analyze_fin_arrays`
builds that record from plain arrays; :func:`flutter_ros.runs.report_files.write_report` writes the PNGs,
CSVs and JSON summary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from flutter_ros.analysis.portrait import PhasePortrait, exact_between_samples, phase_portrait
from flutter_ros.analysis.regime import RegimeCriteria, classify_response
from flutter_ros.analysis.resample import SampleSpacing, TransientRule, distinct_samples, interpolate, uniform_grid
from flutter_ros.analysis.response import ResponseAnalysis
from flutter_ros.analysis.speed_curve import FrequencySpeedCurve, frequency_vs_speed
from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.fin.sampling import run_config
from flutter_ros.model.config import FinConfig
from flutter_ros.runs.aliasing import SamplingAssessment, assess_sampling
from flutter_ros.runs.report_records import AngleUnit, BagReport, ChannelReport

__all__ = [
    "AngleUnit",
    "BagReport",
    "ChannelReport",
    "analyze_fin_arrays",
    "analyze_fin_run",
    "held_state_start",
]

#: states analysed for the regimes and figures (the last ones of a longer record): bounds the memory, about
#: 1.7 kB per analysed state (4.4 minutes at 500 Hz)
MAX_ANALYSED_SAMPLES = 2**17

#: the speed counts as ramped when its range exceeds this fraction of its largest magnitude
SPEED_RAMP_TOLERANCE = 0.01

#: channels analysed: name -> (symbol, is an angle, name of its rate in the CSV)
_CHANNELS: dict[str, tuple[str, bool, str | None]] = {
    "beta": ("β", True, "beta_dot"),
    "alpha": ("α", True, "alpha_dot"),
    "hinge_moment": ("M_h", False, None),
}


@dataclass(frozen=True)
class _Settings:
    """What every step of the report is asked for (the options of :func:`analyze_fin_run`)."""

    unit: AngleUnit
    window_duration: float | None
    criteria: RegimeCriteria | None
    transient: TransientRule
    seed: int

    @property
    def scale(self) -> float:
        """Radians to :attr:`unit`."""
        return 180.0 / math.pi if self.unit == "deg" else 1.0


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


# ---- the steps of the report, each on a record ----
def _channels(run: Trajectory) -> list[str]:
    """The report's channels the record holds: its angles, and the hinge moment if it has one."""
    return [name for name in _CHANNELS if name in run.mode_names or (name == "hinge_moment"
                                                                      and run.hinge_moment is not None)]


def _values(run: Trajectory, name: str) -> np.ndarray:
    """Channel ``name`` of the record [rad, N·m]."""
    if name == "hinge_moment":
        assert run.hinge_moment is not None
        return run.hinge_moment
    return run.coordinate(name)


def _until_divergence_hold(run: Trajectory, notes: list[str]) -> tuple[Trajectory, float | None]:
    """The record up to the sim's divergence hold (when at least 64 states precede it), and the stamp the hold
    starts at (None: no hold)."""
    angles = [name for name in ("beta", "alpha") if name in run.mode_names]
    rates = [run.rate(name) for name in angles if not np.all(np.isnan(run.rate(name)))]
    held = held_state_start(run.t, [run.coordinate(name) for name in angles], rates)
    if held is None:
        return run, None
    diverged_at = float(run.t[held])
    kept = "analysed up to that stamp" if held >= 64 else "too early to cut the record there"
    notes.append(f"the sim diverged at t = {diverged_at:.6g} s (its state held from there on): {kept}; "
                 "angles classified divergent")
    return (run.head(held) if held >= 64 else run), diverged_at


def _series(run: Trajectory, settings: _Settings) -> dict[str, np.ndarray]:
    """The CSV columns at the state stamps: t, each channel in the report's unit and its rate when recorded."""
    columns: dict[str, np.ndarray] = {"t [s]": run.t}
    for name in _channels(run):
        _, is_angle, rate_name = _CHANNELS[name]
        if is_angle:
            columns[f"{name} [{settings.unit}]"] = run.coordinate(name) * settings.scale
            rate = run.rate(name)
            if rate_name is not None and not np.all(np.isnan(rate)):
                columns[f"{rate_name} [{settings.unit}/s]"] = rate * settings.scale
        else:
            columns[f"{name} [N·m]"] = _values(run, name)
    return columns


def _analysed_part(run: Trajectory, notes: list[str]) -> Trajectory:
    """The last :data:`MAX_ANALYSED_SAMPLES` states: memory stays bounded (the steady part of a long run); the
    CSV keeps every state and a speed ramp's curve uses the whole record."""
    first = max(0, run.t.size - MAX_ANALYSED_SAMPLES)
    if first:
        notes.append(f"long record: regimes and figures from its last {MAX_ANALYSED_SAMPLES} states "
                     f"(t >= {run.t[first]:.6g} s); series.csv has all {run.t.size}")
    return run.tail(MAX_ANALYSED_SAMPLES)


def _frozen(values: np.ndarray) -> np.ndarray:
    """A read-only copy of ``values`` (the report's columns cannot change under it)."""
    out = np.array(values, dtype=float)
    out.setflags(write=False)
    return out


def _speed_samples(run: Trajectory) -> tuple[np.ndarray, np.ndarray] | None:
    """The recorded flight speed, its finite samples in time order: (stamps [s], U∞ [m/s]), or None."""
    if run.airspeed_mps is None:
        return None
    ok = np.isfinite(run.t) & np.isfinite(run.airspeed_mps)
    stamps, speeds = run.t[ok], run.airspeed_mps[ok]
    order = np.argsort(stamps, kind="stable")
    return (stamps[order], speeds[order]) if stamps.size else None


def _sampling(spacing: SampleSpacing, config: FinConfig | None, run: Trajectory,
              notes: list[str]) -> SamplingAssessment:
    """The state rate (``spacing``'s) against the run's model at the recorded speed (the median of ``run``'s),
    with what it does not resolve noted."""
    speeds = run.airspeed_mps
    recorded_speed = float(np.nanmedian(speeds)) if speeds is not None and speeds.size else None
    sampling = assess_sampling(1.0 / spacing.median_interval, config, recorded_speed)
    sampling_note = sampling.note()
    if sampling_note:
        notes.append(sampling_note)
    if sampling.model_known and spacing.max_gap > 0.5 / max(sampling.modes_hz):
        notes.append(f"gaps of up to {spacing.max_gap * 1e3:.4g} ms between states (late ticks of a loaded machine): "
                     f"around them nothing above {0.5 / spacing.max_gap:.4g} Hz is resolved (the model's highest mode "
                     f"is {max(sampling.modes_hz):.4g} Hz)")
    return sampling


def _channel_report(record: Trajectory, finite: bool, name: str, settings: _Settings, sampling: SamplingAssessment,
                    diverged_at: float | None, notes: list[str]) -> ChannelReport:
    """Regime, characteristic frequencies, aliasing and figure of channel ``name`` on the uniform ``record``
    (``finite``: the channel is finite throughout the analysed part; else it is classified without a figure)."""
    symbol, is_angle, _ = _CHANNELS[name]
    unit = settings.unit if is_angle else "N·m"
    label = f"{symbol} [{unit}]"
    if not finite:
        values = _values(record, name) * (settings.scale if is_angle else 1.0)
        result = classify_response(record.t, values, criteria=settings.criteria, transient=settings.transient,
                                   seed=settings.seed)
        notes.append(f"{name}: non-finite samples; no figure")
        return ChannelReport(name, label, unit, result, None, None)
    analysis = record.analysis(name, transient=settings.transient, angle_unit=settings.unit, label=label)
    result = analysis.regime(criteria=settings.criteria, seed=settings.seed)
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
    return ChannelReport(name, label, unit, result, result.characteristic, analysis, alias_of, aliased)


#: the phase diagram of β is drawn exact between the samples over at most this many of the last ones
EXACT_PORTRAIT_SAMPLES = 2000


@dataclass(frozen=True, eq=False)
class _ExactPortraitAnalysis(ResponseAnalysis):
    """A channel's analysis whose phase diagram is the exact one between the samples."""

    exact: PhasePortrait | None = None

    def phase_portrait(self) -> PhasePortrait:
        """The exact phase portrait (the samples' one when there is none)."""
        return self.exact if self.exact is not None else super().phase_portrait()


def _constant_speed(speed: tuple[np.ndarray, np.ndarray] | None) -> float | None:
    """The recorded flight speed [m/s] when it held one value (within :data:`SPEED_RAMP_TOLERANCE`), else None."""
    if speed is None:
        return None
    low, high = float(speed[1].min()), float(speed[1].max())
    return None if high - low > SPEED_RAMP_TOLERANCE * max(abs(low), abs(high)) else float(np.median(speed[1]))


def _with_exact_portrait(channels: list[ChannelReport], config: FinConfig | None, speed_mps: float | None,
                         analysed: Trajectory, t0: float, settings: _Settings,
                         notes: list[str]) -> list[ChannelReport]:
    """β's phase diagram from the model's closed form between the recorded states, when the model and a
    constant speed are known and the states are one free trajectory (checked sample by sample)."""
    from flutter_ros.integrate.exact import ExactStepper

    beta = next((c for c in channels if c.name == "beta" and c.analysis is not None), None)
    if beta is None or config is None or speed_mps is None or not {"alpha", "beta"} <= set(analysed.mode_names):
        return channels
    rates = [analysed.rate(name) for name in ("alpha", "beta")]
    if any(np.all(np.isnan(r)) for r in rates):
        return channels
    omega0 = config.reference.omega0
    try:
        stepper = ExactStepper(config, config.reference.speed_from_si(speed_mps))
    except ValueError:
        return channels
    if tuple(stepper.system.mode_names) != ("alpha", "beta"):
        return channels
    tt = analysed.t
    transient = float(beta.regime.transient_time)
    steady = t0 + transient if math.isfinite(transient) else t0
    k0 = max(int(np.searchsorted(tt, steady)), tt.size - EXACT_PORTRAIT_SAMPLES)
    if tt.size - k0 < 8:
        return channels
    states = np.column_stack([analysed.coordinate("alpha")[k0:], analysed.coordinate("beta")[k0:],
                              rates[0][k0:] / omega0, rates[1][k0:] / omega0])
    if not np.all(np.isfinite(states)) or np.any(np.diff(tt[k0:]) <= 0.0):
        return channels

    def flow(x: np.ndarray, start: float, taus: np.ndarray) -> np.ndarray:
        stepper.set_state(x, omega0 * start)
        stepper.step(omega0 * float(taus[-1]))
        dense = stepper.dense_output()
        return np.array([dense(min(max(dense.t_min + omega0 * float(tau), dense.t_min), dense.t_max))
                         for tau in taus])

    # times from the first sample (stamps since the epoch would cost the closed form its digits), each stamp
    # known to its float's spacing
    first = float(tt[k0])
    resolution = float(np.spacing(max(abs(float(tt[k0])), abs(float(tt[-1])))))
    exact = exact_between_samples(tt[k0:] - first, states, flow, time_resolution=resolution)
    if exact is None:
        notes.append("beta: the recorded states are not one free trajectory of the model between samples (inputs "
                     "acted, or another model): its phase diagram is drawn from the samples")
        return channels
    t_dense, x_dense = exact
    portrait = phase_portrait(t_dense + (first - t0), x_dense[:, 1] * settings.scale,
                              x_dense[:, 3] * omega0 * settings.scale)
    analysis = beta.analysis
    assert analysis is not None
    wrapped = _ExactPortraitAnalysis(**{f.name: getattr(analysis, f.name) for f in fields(analysis) if f.init},
                                     exact=portrait)
    notes.append(f"beta: phase diagram exact between the samples (the model's closed form from each of the last "
                 f"{tt.size - k0} recorded states)")
    return [replace(c, analysis=wrapped) if c is beta else c for c in channels]


def _speed_curve(run: Trajectory, record: Trajectory, whole: bool, spacing: SampleSpacing,
                 speed: tuple[np.ndarray, np.ndarray], t0: float, settings: _Settings,
                 notes: list[str]) -> FrequencySpeedCurve | None:
    """β's dominant frequency against speed in sliding windows, when the recorded ``speed`` samples ramp.

    The curve is of the whole record ``run``: the uniform ``record`` (times from ``t0``) when that was
    analysed ``whole``, else β linearly onto the analysed step (``spacing``'s median)."""
    stamps, speeds = speed
    low, high = float(speeds.min()), float(speeds.max())
    if stamps.size < 2 or high - low <= SPEED_RAMP_TOLERANCE * max(abs(low), abs(high)):
        return None
    if whole:
        curve_t, curve_beta = record.t, record.beta * settings.scale
    else:
        order, _ = distinct_samples(run.t)
        t, beta = run.t[order], run.beta[order]
        grid = uniform_grid(t, spacing, spacing.median_interval)
        curve_t, curve_beta = grid - t0, interpolate(t, beta, grid, "linear") * settings.scale
    notes.append("speed ramp: whole-record regimes mix speeds; frequency_vs_speed.csv has the regime per window")
    return frequency_vs_speed(curve_t, curve_beta, stamps - t0, speeds, window_duration=settings.window_duration,
                              criteria=settings.criteria)


def _analyze(run: Trajectory, notes: list[str], *, unit: AngleUnit = "deg", window_duration: float | None = None,
             criteria: RegimeCriteria | None = None, transient: TransientRule | None = None, seed: int = 0,
             source: str | None = None, config: FinConfig | None = None) -> BagReport:
    """The report's steps in order (options as in :func:`analyze_fin_run`; ``notes`` so far): divergence hold,
    CSV columns, analysed part, sampling, uniform record, channels, speed."""
    if unit not in ("deg", "rad"):
        raise ValueError(f"unit must be 'deg' or 'rad', got {unit!r}")
    if run.units != "si":
        raise ValueError("analyze_fin_run takes an SI record (units='si')")
    if "beta" not in run.mode_names:
        raise ValueError("beta is required (a record of the fin rotation)")
    if run.t.size < 64 or not np.all(np.isfinite(run.t)):
        raise ValueError(f"t needs at least 64 finite state stamps, got {run.t.size}")
    settings = _Settings(unit, window_duration, criteria, transient or TransientRule(), seed)
    model = config if config is not None else run_config(run.metadata.get("parameters", {}) or {})
    speed = _speed_samples(run)
    recorded = run
    run, diverged_at = _until_divergence_hold(run, notes)
    columns = _series(run, settings)
    analysed = _analysed_part(run, notes)
    _, spacing = distinct_samples(analysed.t)
    sampling = _sampling(spacing, model, recorded, notes)
    grid = analysed.resample(method="cubic")
    t0 = float(grid.t[0])
    record = grid.relative_to(t0)  # figure time axes start at the first analysed state
    channels = [_channel_report(record, bool(np.all(np.isfinite(_values(analysed, name)))), name, settings,
                                sampling, diverged_at, notes) for name in _channels(run)]
    if diverged_at is None:
        channels = _with_exact_portrait(channels, model, _constant_speed(speed), analysed, t0, settings, notes)
    curve = None
    if speed is not None:
        columns["speed [m/s]"] = np.interp(run.t, *speed, left=np.nan, right=np.nan)
        if np.all(np.isfinite(analysed.beta)):
            curve = _speed_curve(run, record, analysed.t.size == run.t.size, spacing, speed, t0, settings, notes)
    return BagReport(
        channels=tuple(channels),
        frequency_vs_speed=curve,
        series={k: _frozen(v) for k, v in columns.items()},
        unit=settings.unit,
        t0=t0,
        record=record,
        spacing=spacing,
        speed_range=None if speed is None else (float(speed[1].min()), float(speed[1].max())),
        source=source,
        notes=tuple(notes),
        sampling=sampling,
    )


def analyze_fin_run(
    run: Trajectory,
    *,
    unit: AngleUnit = "deg",
    window_duration: float | None = None,
    criteria: RegimeCriteria | None = None,
    transient: TransientRule | None = None,
    seed: int = 0,
    source: str | None = None,
    config: FinConfig | None = None,
) -> BagReport:
    """Analyse a recorded fin run (the core of ``flutter-ros analyze``).

    The run up to the sim's divergence hold, of which the last :data:`MAX_ANALYSED_SAMPLES` states, is
    resampled onto a uniform grid (:meth:`~flutter_ros.analysis.trajectory.Trajectory.resample`, not-a-knot
    cubic, step = median stamp spacing); each channel (β, α, the hinge moment) is classified
    (:func:`~flutter_ros.analysis.regime.classify_response`) on a view of that record in ``unit`` and given
    its three-panel figure. When the flight speed (``run.airspeed_mps``, at the state stamps) is ramped, β's
    dominant frequency is tracked against it (:func:`~flutter_ros.analysis.speed_curve.frequency_vs_speed`).

    Parameters
    ----------
    run : Trajectory
        An SI record of the fin (``units="si"``), n >= 64: the output of
        :func:`flutter_ros.runs.reader.read_fin_run`, or the one :func:`analyze_fin_arrays` builds.
    unit : {"deg", "rad"}
        Unit of the angles in the outputs.
    window_duration : float, optional
        Sliding window of the frequency-vs-speed curve [s].
    criteria : RegimeCriteria, optional
        Thresholds of the classification (in the channel's unit).
    transient : TransientRule, optional
        Transient discarded by the steady-state analyses.
    seed : int
        Seed of the 0-1 test.
    source : str, optional
        Recorded in the summary.
    config : FinConfig, optional
        The run's model; default the one its recorded parameters give (``run.metadata["parameters"]``,
        :func:`~flutter_ros.fin.sampling.run_config`). Its modes at the recorded speed are checked against the
        state rate's Nyquist frequency, and a dominant frequency where a mode above Nyquist folds to is flagged
        (``alias_of``, and every such spectral peak in ``aliased_peaks``), not reported as real. No model
        (a foreign bag): noted.

    Returns
    -------
    BagReport
    """
    return _analyze(run, [], unit=unit, window_duration=window_duration, criteria=criteria, transient=transient,
                    seed=seed, source=source, config=config)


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
    **options: Any,
) -> BagReport:
    """:func:`analyze_fin_run` of recorded fin signals given as arrays (testable without a bag).

    The arrays become one SI record: a channel whose length differs from ``t`` is left out with a note, a
    rate not given counts as not recorded, and the speed is taken at the state stamps (linearly interpolated
    from its own stamps, none outside their span).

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
    **options
        Keyword options of :func:`analyze_fin_run` (``unit``, ``window_duration``, ``criteria``, ``transient``,
        ``seed``, ``source``, ``config``; without ``config`` the model is unknown).

    Returns
    -------
    BagReport
    """
    times = np.asarray(t, dtype=float)  # 1-D, n >= 64 and finite: checked by the record and the report
    n = times.size
    notes: list[str] = []
    beta_a = _optional("beta", beta, n, notes)
    beta_rate = None if beta_a is None else _optional("beta_dot", beta_dot, n, notes)
    alpha_a = _optional("alpha", alpha, n, notes)
    alpha_rate = None if alpha_a is None else _optional("alpha_dot", alpha_dot, n, notes)
    moment = _optional("hinge_moment", hinge_moment, n, notes)
    if beta_a is None:
        raise ValueError("beta is required (n samples at the state stamps)")
    unrecorded = np.full(n, np.nan)  # a rate not given: not recorded
    coordinates = [beta_a] if alpha_a is None else [alpha_a, beta_a]
    rates = [beta_rate] if alpha_a is None else [alpha_rate, beta_rate]
    run = Trajectory(times, np.column_stack(coordinates + [unrecorded if r is None else r for r in rates]),
                     ("beta",) if alpha_a is None else ("alpha", "beta"), units="si", hinge_moment=moment,
                     airspeed_mps=_speed_at(times, speed_t, speed, notes))
    return _analyze(run, notes, **options)


def _speed_at(t: np.ndarray, stamps: npt.ArrayLike | None, speed: npt.ArrayLike | None,
              notes: list[str]) -> np.ndarray | None:
    """The speed [m/s] at the state stamps ``t``: linear between its finite samples, NaN outside their span."""
    if stamps is None or speed is None:
        return None
    st, sv = np.asarray(stamps, dtype=float).ravel(), np.asarray(speed, dtype=float).ravel()
    if st.size != sv.size:
        notes.append(f"speed: {sv.size} values for {st.size} stamps, not used")
        return None
    ok = np.isfinite(st) & np.isfinite(sv)
    st, sv = st[ok], sv[ok]
    if st.size == 0:
        return None
    order = np.argsort(st, kind="stable")
    return np.interp(t, st[order], sv[order], left=np.nan, right=np.nan)
