"""Bag report core on synthetic arrays: a chirp under a speed ramp (known instantaneous frequency), files."""

import csv
import json
from types import SimpleNamespace

import numpy as np
import pytest

from flutter_ros.analysis.bag_report import analyze_fin_arrays, analyze_fin_series, frequency_vs_speed, write_report

F0, RATE = 2.0, 0.05  # chirp: instantaneous frequency F0 + RATE * t [Hz]
V0, ACCEL = 150.0, 2.0  # speed ramp V0 + ACCEL * t [m/s]
DURATION = 80.0


def chirp_phase(t):
    return 2 * np.pi * (F0 * t + 0.5 * RATE * t**2)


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
    """Jittered state stamps; β a period-1 LCO, α a damped oscillation, the hinge moment a tone [SI]."""
    rng = np.random.default_rng(seed)
    n = int(n_seconds / dt)
    t = 1000.0 + dt * np.arange(n) + rng.uniform(-0.3, 0.3, n) * dt
    tr = t - 1000.0
    th = 2 * np.pi * 3.0 * tr
    beta = np.deg2rad(0.1) * (np.cos(th) + 0.2 * np.cos(2 * th))
    beta_dot = np.deg2rad(0.1) * (-np.sin(th) - 0.4 * np.sin(2 * th)) * 2 * np.pi * 3.0
    alpha = np.deg2rad(0.2) * np.exp(-0.3 * tr) * np.cos(2 * np.pi * 0.42 * tr)
    speed_t = 1000.0 + np.arange(0.0, n_seconds, 0.05)
    speed = V0 + (ACCEL * (speed_t - 1000.0) if ramp else 0.0 * speed_t)
    return SimpleNamespace(
        t=t, beta=beta, beta_dot=beta_dot, alpha=alpha, alpha_dot=np.array([]), hinge_moment=1.5 * np.sin(th),
        speed_t=speed_t, speed=speed,
    )


def test_channels_classified_and_converted():
    s = synthetic(ramp=False)
    deg = analyze_fin_series(s, unit="deg")
    rad = analyze_fin_series(s, unit="rad")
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
    assert by_name["beta"].analysis.xdot is not None and by_name["alpha"].analysis.xdot is None


def test_speed_ramp_gives_frequency_against_speed():
    rep = analyze_fin_series(synthetic(), window_duration=4.0)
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


def test_write_report_files(tmp_path):
    s = synthetic()
    rep = analyze_fin_series(s, unit="deg", source="synthetic")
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
    assert rows[0] == ["t [s]", "beta [deg]", "beta_dot [deg/s]", "alpha [deg]", "hinge_moment [N·m]", "speed [m/s]"]
    assert len(rows) == 1 + s.t.size
    np.testing.assert_allclose(float(rows[1][1]), np.rad2deg(s.beta[0]), rtol=1e-9)


def test_mismatched_and_missing_channels():
    s = synthetic(n_seconds=10.0, ramp=False)
    rep = analyze_fin_arrays(s.t, beta=s.beta, alpha=s.alpha[:-3], hinge_moment=None)
    assert [c.name for c in rep.channels] == ["beta"]
    assert any("alpha" in note for note in rep.notes)
    with pytest.raises(ValueError):
        analyze_fin_arrays(s.t, beta=np.array([]))
