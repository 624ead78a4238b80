"""The phase diagram exact between the samples: in a bag report of the node's states (β's channel) and in the
``flutter-ros figure`` panels — the closed form of the model from each sample, checked against the next one."""

from __future__ import annotations

import math

import numpy as np

from flutter_ros.analysis.portrait import exact_between_samples
from flutter_ros.fin.simulation import FinSimulation
from flutter_ros.model.config import FinConfig
from flutter_ros.runs.report import analyze_fin_arrays
from flutter_ros.studies.figures import exact_portrait, simulate_response


def _node_states(cfg: FinConfig, speed_nd: float, duration: float) -> np.ndarray:
    """What the node publishes at 1 kHz [SI]: t, α, β, α', β'."""
    sim = FinSimulation(cfg, cfg.reference.speed_to_si(speed_nd), divergence_bound=0.35)
    rows = []
    for _ in range(int(round(duration * 1000))):
        sim.advance(1_000_000)
        s = sim.sample(sim.sim_ns)
        rows.append((s.stamp_ns * 1e-9, s.alpha, s.beta, s.alpha_rate, s.beta_rate))
    return np.array(rows).T


def test_exact_between_samples_refuses_samples_of_another_flow() -> None:
    t = np.linspace(0.0, 1.0, 11)
    x = np.column_stack([np.cos(t), -np.sin(t)])  # x'' = -x
    rotation = lambda x0, t0, taus: np.array([[x0[0] * math.cos(s) + x0[1] * math.sin(s),  # noqa: E731
                                               -x0[0] * math.sin(s) + x0[1] * math.cos(s)] for s in taus])
    dense = exact_between_samples(t, x, rotation, subdivisions=4)
    assert dense is not None and dense[0].size == 10 * 4 + 1
    assert np.allclose(dense[1][:, 0], np.cos(dense[0]), atol=1e-14)
    assert exact_between_samples(t, x, lambda x0, t0, taus: np.array([x0 for _ in taus]), subdivisions=4) is None


def test_bag_report_draws_the_limit_cycle_exact_between_the_states() -> None:
    """LCO₁ at V = 25 published at 1 kHz: the 132 Hz fin mode gets 7–8 states a cycle, so the sampled phase
    diagram cuts the corners; the exact one reaches the orbit's true extremes."""
    cfg = FinConfig()
    t, alpha, beta, alpha_rate, beta_rate = _node_states(cfg, 25.0, duration=12.0)
    speed = cfg.reference.speed_to_si(25.0)
    report = analyze_fin_arrays(t, beta=beta, alpha=alpha, beta_dot=beta_rate, alpha_dot=alpha_rate,
                                speed_t=t[::50], speed=np.full(t[::50].size, speed), config=cfg, unit="rad")
    channel = report.channels[0]
    assert channel.name == "beta" and channel.analysis is not None
    assert any("exact between the samples" in n for n in report.notes)
    portrait = channel.analysis.phase_portrait()
    steady = t[-2000:]
    assert portrait.t.size > 10 * steady.size
    # max |β'| of the orbit: the exact diagram is above the samples' (the corners the samples cut)
    sampled = float(np.max(np.abs(beta_rate[-2000:])))
    assert float(np.max(np.abs(portrait.xdot))) > sampled
    assert np.isclose(portrait.x[-1], beta[-1], rtol=0, atol=1e-15)


def test_figure_portrait_is_the_exact_trajectory() -> None:
    cfg = FinConfig()
    record = simulate_response(cfg, 25.0, duration=60.0, dt=0.01)
    portrait = exact_portrait(record, cfg, start=50.0, subdivisions=8)
    intervals = record.t.size - 1 - int(np.searchsorted(record.t, 50.0))
    assert portrait.t.size == 8 * intervals + 1
    # the dense curve passes through the samples (degrees), and between them it is not their polygon
    k0 = int(np.searchsorted(record.t, 50.0))
    at_samples = portrait.x[::8]
    assert np.allclose(at_samples, np.degrees(record.states[k0:, 1]), rtol=1e-9, atol=1e-12)
    assert float(np.max(np.abs(portrait.xdot))) > float(np.max(np.abs(np.degrees(record.states[k0:, 3]))))


def test_bag_report_exact_diagram_from_wall_clock_stamps() -> None:
    """A real-time bag's stamps are nanoseconds since the epoch, read as float seconds: each is only known to
    2.4e-7 s (the float's spacing at 1.8e9 s), which moves a 132 Hz mode's state by more than the check's 1e-6.
    The same states at such stamps still give the exact diagram, and the stamps' spacing is all it allows: a
    state moved by a hundred times that spacing's effect is refused."""
    cfg = FinConfig()
    t, alpha, beta, alpha_rate, beta_rate = _node_states(cfg, 25.0, duration=12.0)
    epoch_ns = 1_798_181_001_000_000_000
    stamps = (epoch_ns + np.round(t * 1e9).astype(np.int64)) / 1e9  # as the run reader makes them
    assert float(np.spacing(stamps[-1])) > 2e-7
    speed = cfg.reference.speed_to_si(25.0)
    common = dict(alpha=alpha, alpha_dot=alpha_rate, speed_t=stamps[::50], speed=np.full(stamps[::50].size, speed),
                  config=cfg, unit="rad")
    report = analyze_fin_arrays(stamps, beta=beta, beta_dot=beta_rate, **common)
    assert any("exact between the samples" in n for n in report.notes), report.notes
    kicked = beta_rate.copy()
    kicked[-1000] += 100 * float(np.spacing(stamps[-1])) * float(np.max(np.abs(np.diff(beta_rate) / np.diff(t))))
    refused = analyze_fin_arrays(stamps, beta=beta, beta_dot=kicked, **common)
    assert any("not one free trajectory" in n for n in refused.notes), refused.notes
