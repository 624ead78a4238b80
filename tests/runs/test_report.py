"""The recorded run's report on synthetic records and arrays: a chirp under a speed ramp (known instantaneous
frequency), channels, files, the run's model against the state rate, the divergence hold, long records."""

import csv
import json

import numpy as np
import pytest

from flutter_ros.analysis.speed_curve import frequency_vs_speed
from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.runs import analyze_fin_arrays, analyze_fin_run, write_report

F0, RATE = 2.0, 0.05  # chirp: instantaneous frequency F0 + RATE * t [Hz]
V0, ACCEL = 150.0, 2.0  # speed ramp V0 + ACCEL * t [m/s]
DURATION = 80.0


def chirp_phase(t):
    return 2 * np.pi * (F0 * t + 0.5 * RATE * t**2)


@pytest.mark.slow
def test_frequency_vs_speed_follows_the_chirp():
    dt = 0.005
    t = np.arange(0.0, DURATION, dt)
    speed_t = np.arange(0.0, DURATION + 0.1, 0.1)  # spans the record (held constant beyond its ends)
    curve = frequency_vs_speed(t, np.sin(chirp_phase(t)), speed_t, V0 + ACCEL * speed_t, window_duration=4.0)
    expected = F0 + RATE * (curve.speed - V0) / ACCEL  # f as a function of speed
    assert curve.resolution == pytest.approx(0.25)
    assert curve.t.size == 39
    np.testing.assert_allclose(curve.speed, V0 + ACCEL * curve.t, atol=1e-9)
    np.testing.assert_allclose(curve.frequency, expected, rtol=0, atol=curve.resolution / 2)


def synthetic(n_seconds=40.0, dt=0.002, seed=0, ramp=True):
    """Jittered state stamps; β a period-1 LCO, α a damped oscillation, the hinge moment a tone, the speed
    constant or a ramp, recorded with every state (as the node's flight condition is) [SI]."""
    rng = np.random.default_rng(seed)
    n = int(n_seconds / dt)
    t = 1000.0 + dt * np.arange(n) + rng.uniform(-0.3, 0.3, n) * dt
    tr = t - 1000.0
    th = 2 * np.pi * 3.0 * tr
    beta = np.deg2rad(0.1) * (np.cos(th) + 0.2 * np.cos(2 * th))
    beta_dot = np.deg2rad(0.1) * (-np.sin(th) - 0.4 * np.sin(2 * th)) * 2 * np.pi * 3.0
    w_alpha = 2 * np.pi * 0.42
    alpha = np.deg2rad(0.2) * np.exp(-0.3 * tr) * np.cos(w_alpha * tr)
    alpha_dot = np.deg2rad(0.2) * np.exp(-0.3 * tr) * (-0.3 * np.cos(w_alpha * tr) - w_alpha * np.sin(w_alpha * tr))
    speed = V0 + (ACCEL * tr if ramp else 0.0 * tr)
    return Trajectory.from_fin_arrays(t, alpha, alpha_dot, beta, beta_dot, 1.5 * np.sin(th), airspeed_mps=speed)


def test_channels_classified_and_converted():
    s = synthetic(ramp=False)
    deg = analyze_fin_run(s, unit="deg")
    rad = analyze_fin_run(s, unit="rad")
    by_name = {c.name: c for c in deg.channels}
    assert set(by_name) == {"beta", "alpha", "hinge_moment"}
    beta = by_name["beta"].regime
    assert beta.regime == "limit_cycle" and beta.period_multiple == 1
    assert beta.dominant_frequency == pytest.approx(3.0, abs=by_name["beta"].characteristic.resolution / 2)
    # cos th + 0.2 cos 2th: max 1.2, min -0.8 -> 1/2 p-p = 1.0 (x 0.1 deg)
    assert beta.amplitude.half_peak_to_peak == pytest.approx(0.1, rel=1e-4)
    assert by_name["alpha"].regime.regime == "damped"
    assert by_name["hinge_moment"].regime.amplitude.half_peak_to_peak == pytest.approx(1.5, rel=1e-4)
    rad_beta = {c.name: c for c in rad.channels}["beta"].regime.amplitude.half_peak_to_peak
    assert beta.amplitude.half_peak_to_peak / rad_beta == pytest.approx(180 / np.pi, rel=1e-9)
    assert deg.frequency_vs_speed is None  # constant speed
    assert deg.t0 == pytest.approx(1000.0, abs=0.002)
    assert by_name["beta"].analysis.xdot is not None and by_name["alpha"].analysis.xdot is not None
    without_rate = analyze_fin_arrays(s.t, beta=s.beta, alpha=s.alpha, beta_dot=s.beta_rate)
    assert {c.name: c for c in without_rate.channels}["alpha"].analysis.xdot is None


def test_speed_ramp_gives_frequency_against_speed():
    rep = analyze_fin_run(synthetic(), window_duration=4.0)
    curve = rep.frequency_vs_speed
    assert curve is not None
    np.testing.assert_allclose(curve.frequency, 3.0, atol=curve.resolution / 2)
    np.testing.assert_allclose(curve.speed, V0 + ACCEL * curve.t, atol=0.05)
    assert set(curve.regime) == {"limit_cycle"}  # beta is the same period-1 LCO at every speed
    bands = curve.bands()
    assert len(bands) == 1 and bands[0]["regime"] == "limit_cycle"
    assert bands[0]["speed_from"] == pytest.approx(curve.speed[0])
    assert bands[0]["speed_to"] == pytest.approx(curve.speed[-1])
    assert any("speed ramp" in note for note in rep.notes)


@pytest.mark.slow
def test_write_report_files(tmp_path):
    s = synthetic()
    rep = analyze_fin_run(s, unit="deg", source="synthetic")
    paths = write_report(rep, tmp_path / "out")
    names = sorted(p.name for p in paths)
    assert names == sorted(
        ["beta.png", "alpha.png", "hinge_moment.png", "frequency_vs_speed.png", "frequency_vs_speed.csv",
         "series.csv", "summary.json"]
    )
    for p in paths:
        assert p.stat().st_size > 0
    assert (tmp_path / "out" / "beta.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((tmp_path / "out" / "summary.json").read_text(encoding="utf-8"))
    assert summary["channels"]["beta"]["regime"] == "limit_cycle"
    assert summary["channels"]["beta"]["period_multiple"] == 1
    assert summary["angle_unit"] == "deg" and summary["speed_m_s"]["ramp"] is True
    assert summary["frequency_vs_speed"]["regime_bands"][0]["regime"] == "limit_cycle"
    with open(tmp_path / "out" / "frequency_vs_speed.csv", newline="", encoding="utf-8") as fh:
        curve_rows = list(csv.reader(fh))
    assert curve_rows[0] == ["t_center [s]", "speed [m/s]", "dominant_frequency [Hz]", "regime"]
    assert len(curve_rows) == 1 + rep.frequency_vs_speed.t.size
    with open(tmp_path / "out" / "series.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t [s]", "beta [deg]", "beta_dot [deg/s]", "alpha [deg]", "alpha_dot [deg/s]",
                       "hinge_moment [N·m]", "speed [m/s]"]
    assert len(rows) == 1 + s.t.size
    np.testing.assert_allclose(float(rows[1][1]), np.rad2deg(s.beta[0]), rtol=1e-9)


def test_arrays_make_the_record_the_report_takes():
    """The array entry is the record entry: the same signals as arrays (speed at its own stamps, linearly onto
    the states) and as a record give the same report; the analysed record starts at the first state."""
    s = synthetic(n_seconds=10.0)
    stamps = s.t[::25]
    from_arrays = analyze_fin_arrays(s.t, beta=s.beta, alpha=s.alpha, beta_dot=s.beta_rate, alpha_dot=s.alpha_rate,
                                     hinge_moment=s.hinge_moment, speed_t=stamps, speed=s.airspeed_mps[::25])
    as_record = Trajectory.from_fin_arrays(s.t, s.alpha, s.alpha_rate, s.beta, s.beta_rate, s.hinge_moment,
                                           airspeed_mps=np.interp(s.t, stamps, s.airspeed_mps[::25], right=np.nan))
    from_record = analyze_fin_run(as_record)
    assert from_arrays.summary() == from_record.summary()
    assert from_record.record.t[0] == 0.0 and from_record.t0 == s.t[0]
    assert np.shares_memory(from_record.channels[0].analysis.t, from_record.record.t)


def test_mismatched_and_missing_channels():
    s = synthetic(n_seconds=10.0, ramp=False)
    rep = analyze_fin_arrays(s.t, beta=s.beta, alpha=s.alpha[:-3], hinge_moment=None)
    assert [c.name for c in rep.channels] == ["beta"]
    assert any("alpha" in note for note in rep.notes)
    with pytest.raises(ValueError):
        analyze_fin_arrays(s.t, beta=np.array([]))


# ---- the run's model against the state rate (aliasing), and the sim's divergence hold ----

from flutter_ros.fin.sampling import model_modes  # noqa: E402
from flutter_ros.fin.simulation import FinSimulation  # noqa: E402
from flutter_ros.model.config import FinConfig  # noqa: E402
from flutter_ros.studies.figures import response_regime, simulate_response  # noqa: E402


def node_states(cfg, speed_nd, duration, rate=500.0):
    """What the node publishes: FinSimulation stepped at 1 kHz, states every 1/rate s [SI]."""
    scales = cfg.reference
    sim = FinSimulation(cfg, scales.speed_to_si(speed_nd), divergence_bound=0.35)
    every = int(round(1000.0 / rate))
    rows = []
    for _ in range(int(round(duration * rate))):
        for _ in range(every):
            sim.advance(1_000_000)
        s = sim.sample(sim.sim_ns)
        rows.append((s.stamp_ns * 1e-9, s.alpha, s.beta, s.alpha_rate, s.beta_rate, s.hinge_moment))
    return np.array(rows).T


def report_of(cfg, cols, speed_si):
    t, alpha, beta, alpha_rate, beta_rate, hinge = cols
    return analyze_fin_arrays(t, beta=beta, alpha=alpha, beta_dot=beta_rate, alpha_dot=alpha_rate, hinge_moment=hinge,
                              speed_t=t[::50], speed=np.full(t[::50].size, speed_si), config=cfg, unit="rad")


def test_v2_states_at_the_default_rate_recover_the_fins_own_mode_and_200hz_states_are_flagged():
    """Paper Fig. 5 at V = 2: the fin's mode, 13.25 cycles per unit omega0 t = 132 Hz at omega0 = 10 rad/s, is
    a peak of beta's spectrum (beside the pitch mode, 0.42)."""
    cfg = FinConfig()
    w0 = cfg.reference.omega0
    cols = node_states(cfg, 2.0, duration=4.0, rate=500.0)
    report = report_of(cfg, cols, cfg.reference.speed_to_si(2.0))
    beta = report.channels[0]
    assert beta.name == "beta" and beta.alias_of is None and beta.aliased_peaks == () and report.sampling.resolved
    peaks = beta.characteristic.frequency / w0
    assert np.min(np.abs(peaks - 13.25)) < 0.1
    # the same run at 200 Hz states: 132 Hz folds to 200 - 132 Hz, flagged as the alias of that mode
    slow = report_of(cfg, node_states(cfg, 2.0, duration=4.0, rate=200.0), cfg.reference.speed_to_si(2.0))
    beta = slow.channels[0]
    assert np.min(np.abs(beta.characteristic.frequency / w0 - 13.25)) > 1.0  # above Nyquist: not in the spectrum
    ((peak, mode),) = {(round(p, 6), round(m, 6)) for p, m in beta.aliased_peaks}
    assert mode / w0 == pytest.approx(13.25, abs=0.1)
    assert peak == pytest.approx(200.0 - mode, abs=2 * beta.characteristic.resolution)
    assert not slow.sampling.resolved and any("do not resolve" in n for n in slow.notes)
    assert slow.summary()["channels"]["beta"]["aliased_peaks"][0]["mode_hz"] == pytest.approx(mode, abs=1e-6)


def test_unknown_model_is_noted_not_guessed():
    cfg = FinConfig()
    t, alpha, beta, alpha_rate, beta_rate, hinge = node_states(cfg, 2.0, duration=1.0)
    report = analyze_fin_arrays(t, beta=beta, alpha=alpha)
    assert not report.sampling.model_known and any("model unknown" in n for n in report.notes)


@pytest.mark.slow
@pytest.mark.parametrize("speed_nd, duration", [(5.0, 10.0), (13.0, 20.0), (20.0, 10.0), (None, 5.0)],
                         ids=["damped", "lco13", "lco20", "divergent"])
def test_node_states_are_classified_as_the_core_classifies_the_same_conditions(speed_nd, duration):
    """The bag path (500 Hz states of the node's stepping) against `flutter-ros figure` (the core at 1 kHz)."""
    from flutter_ros.model.system import AeroelasticSystem
    from flutter_ros.studies.flutter import flutter_point

    cfg = FinConfig()
    if speed_nd is None:  # 10 % above the configured model's linear flutter speed
        speed_nd = 1.1 * flutter_point(AeroelasticSystem(cfg)).speed
    w0 = cfg.reference.omega0
    core = simulate_response(cfg, speed_nd, duration=duration * w0, dt=0.01)
    core_result = response_regime(core)
    # the core's verdict: its stepper's divergence, else its classification of the response
    core_regime = "divergent" if core.diverged else core_result.regime
    report = report_of(cfg, node_states(cfg, speed_nd, duration), cfg.reference.speed_to_si(speed_nd))
    beta = report.channels[0]
    assert beta.regime.regime == core_regime
    if not core.diverged:
        assert beta.regime.period_multiple == core_result.period_multiple
    if core_regime == "limit_cycle":  # same frequency: core in cycles per unit omega0 t
        assert beta.regime.dominant_frequency == pytest.approx(core_result.dominant_frequency * w0,
                                                               abs=2 * beta.characteristic.resolution)
    assert model_modes(cfg, speed_nd).highest_hz < report.sampling.nyquist


def test_a_long_record_is_analysed_on_its_last_states_and_kept_whole_in_the_csv(monkeypatch):
    import flutter_ros.runs.report as report_module

    monkeypatch.setattr(report_module, "MAX_ANALYSED_SAMPLES", 5000)
    s = synthetic(ramp=False)  # 20000 states
    report = analyze_fin_run(s, unit="rad")
    assert report.spacing.n_source == 5000 and report.record.t[0] == 0.0
    assert report.series["t [s]"].size == s.t.size
    assert any("long record" in n for n in report.notes)
    beta = report.channels[0].regime
    assert beta.regime == "limit_cycle" and beta.dominant_frequency == pytest.approx(3.0, abs=0.1)
