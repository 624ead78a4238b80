"""The compiled steppers (integrate/compiled.py) against the scalar ExactStepper, the independent
implementation: state by state, switch by switch, and the Lyapunov exponents of its tangent flow (a batch of
exact steppers, integrate/stepper_batch.py)."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from flutter_ros.integrate import make_batch
from flutter_ros.integrate.compiled import CompiledBatchStepper
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import LINEAR, AeroelasticSystem
from flutter_ros.studies.flutter import flutter_point

DT = 0.01
TOL = 1e-10
#: regular (non-chaotic) responses of the default fin: limit cycles of hundreds of switches
LCO_SPEEDS = [25.0, 50.0, 70.0, 100.0]
#: the bilinear pitch freeplay with a preload step (a discontinuous vector field, a saltation S ≠ I)
PRELOAD_PITCH = {"freeplay.dof": "alpha", "freeplay.inner_stiffness_ratio": 0.3, "freeplay.preload": 3e-4,
                 "freeplay.half_width": 0.002, "freeplay.offset": 2e-4,
                 "initial.alpha": 0.0, "initial.alpha_dot": 0.02, "initial.beta": 0.001}


def exact_history(cfg: FinConfig, speed: float, steps: np.ndarray, state: np.ndarray | None = None,
                  system: AeroelasticSystem | None = None) -> tuple[np.ndarray, ExactStepper]:
    stepper = ExactStepper(cfg, speed, system=system)
    if state is not None:
        stepper.set_state(state)
    xs = [stepper.state]
    for dt in steps:
        stepper.step(float(dt))
        xs.append(stepper.state)
    return np.array(xs), stepper


def assert_matches_exact(cfg: FinConfig, speeds: list[float], steps: np.ndarray, states: np.ndarray,
                         switch_count: np.ndarray, initial: np.ndarray | None = None, min_switches: int = 0) -> None:
    system = AeroelasticSystem(cfg)
    for j, speed in enumerate(speeds):
        xs, ref = exact_history(cfg, speed, steps, None if initial is None else initial[j], system)
        assert switch_count[j] == ref.switch_count >= min_switches, (speed, switch_count[j], ref.switch_count)
        np.testing.assert_allclose(states[:, j], xs, rtol=0, atol=TOL, err_msg=f"V = {speed}")


@pytest.mark.parametrize("threads", [1, 2])
def test_run_matches_exact_stepper_over_hundreds_of_switches(threads: int) -> None:
    cfg = FinConfig()
    n_steps = 6000
    run = CompiledBatchStepper(cfg, LCO_SPEEDS, threads=threads).run(n_steps, DT)
    assert_matches_exact(cfg, LCO_SPEEDS, np.full(n_steps, DT), run.states, run.switch_count, min_switches=300)


def test_step_matches_exact_stepper_and_reports_switches_per_step() -> None:
    cfg = FinConfig()
    batch = CompiledBatchStepper(cfg, LCO_SPEEDS[:2])
    refs = [ExactStepper(cfg, v) for v in LCO_SPEEDS[:2]]
    for _ in range(2000):
        switches = batch.step(DT)
        assert switches.tolist() == [r.step(DT) for r in refs]
    np.testing.assert_allclose(batch.states, np.array([r.state for r in refs]), rtol=0, atol=TOL)
    assert batch.regions.tolist() == [r.region for r in refs]
    assert batch.t == pytest.approx(2000 * DT)


@pytest.mark.slow
def test_randomised_step_lengths_take_the_exact_path() -> None:
    """Jittering ticks (one-off lengths, no table): the switch-by-switch path alone, against ExactStepper."""
    cfg = FinConfig()
    steps = np.random.default_rng(7).uniform(0.2 * DT, 3.0 * DT, 3000)
    batch = CompiledBatchStepper(cfg, LCO_SPEEDS)
    run = batch.run_steps(steps)
    assert_matches_exact(cfg, LCO_SPEEDS, steps, run.states, run.switch_count, min_switches=100)
    np.testing.assert_allclose(run.t, np.concatenate([[0.0], np.cumsum(steps)]))


@pytest.mark.parametrize("overrides", [PRELOAD_PITCH,
                                       {"freeplay.inner_stiffness_ratio": 0.25, "freeplay.preload": 2e-4,
                                        "initial.beta": 0.004}],
                         ids=["pitch-bilinear-preload", "fin-bilinear-preload"])
def test_bilinear_freeplay_with_preload(overrides: dict) -> None:
    cfg = FinConfig().replace_dotted(**overrides)
    speeds = [10.0, 35.0, 60.0]
    run = CompiledBatchStepper(cfg, speeds).run(3000, DT)
    assert run.switch_count.sum() >= 10
    assert_matches_exact(cfg, speeds, np.full(3000, DT), run.states, run.switch_count)


def test_band_edge_starts_and_all_regions() -> None:
    """Starts exactly on each edge (moving out, moving in, at rest) and in each region."""
    cfg = FinConfig()
    delta = cfg.freeplay.half_width
    x0 = np.array([[0.0, delta, 0.0, 0.01],       # upper edge, moving out
                   [0.0, delta, 0.0, -0.01],      # upper edge, moving in
                   [0.0, -delta, 0.0, 0.0],       # lower edge at rest: the acceleration decides
                   [0.001, 3 * delta, 0.0, 0.0],  # above
                   [0.0, -3 * delta, 0.002, 0.0],  # below
                   [0.0, 0.0, 0.0, 0.0]])         # equilibrium inside the band
    speeds = [70.0] * x0.shape[0]
    batch = CompiledBatchStepper(cfg, speeds, initial_states=x0)
    run = batch.run(2000, DT)
    assert_matches_exact(cfg, speeds, np.full(2000, DT), run.states, run.switch_count, initial=x0)


def test_above_flutter_divergence_is_held_like_exact_stepper() -> None:
    cfg = FinConfig()
    v_flutter = flutter_point(AeroelasticSystem(cfg)).speed
    speeds = [1.05 * v_flutter, 1.3 * v_flutter, 0.5 * v_flutter]
    batch = CompiledBatchStepper(cfg, speeds)
    run = batch.run(4000, DT)
    assert run.diverged.tolist() == [True, True, False]
    assert batch.status.tolist() == ["diverged", "diverged", "running"]
    assert np.all(np.abs(run.states[:, :, :2]) <= batch.divergence_bound)
    assert_matches_exact(cfg, speeds, np.full(4000, DT), run.states, run.switch_count)


def test_speed_change_clears_divergence_like_exact_stepper() -> None:
    cfg = FinConfig()
    v_flutter = flutter_point(AeroelasticSystem(cfg)).speed
    batch = CompiledBatchStepper(cfg, [40.0, 1.2 * v_flutter])
    refs = [ExactStepper(cfg, v) for v in (40.0, 1.2 * v_flutter)]
    for k in range(3000):
        if k == 1500:
            batch.set_speeds([70.0, 0.8 * v_flutter])
            refs[0].set_conditions(speed_nd=70.0)
            refs[1].set_conditions(speed_nd=0.8 * v_flutter)
        batch.step(DT)
        for r in refs:
            r.step(DT)
    assert batch.diverged.tolist() == [r.diverged for r in refs]
    np.testing.assert_allclose(batch.states, np.array([r.state for r in refs]), rtol=0, atol=TOL)


@pytest.mark.slow
def test_zero_speed_is_delegated_and_exact() -> None:
    """V = 0: inside the band the fin has no stiffness (no eigenbasis), so the trajectory runs on ExactStepper."""
    cfg = FinConfig().replace_dotted(**{"initial.beta": 0.003, "initial.beta_dot": 0.01})
    speeds = [0.0, 30.0]
    batch = CompiledBatchStepper(cfg, speeds)
    run = batch.run(2000, DT)
    assert_matches_exact(cfg, speeds, np.full(2000, DT), run.states, run.switch_count, min_switches=10)


def test_freeplay_disabled_is_the_linear_system() -> None:
    cfg = FinConfig().replace_dotted(**{"freeplay.enabled": False, "initial.beta": 0.01})
    batch = CompiledBatchStepper(cfg, [30.0, 60.0])
    run = batch.run(1000, DT)
    assert batch.regions.tolist() == [LINEAR, LINEAR]
    assert run.switch_count.tolist() == [0, 0]
    assert_matches_exact(cfg, [30.0, 60.0], np.full(1000, DT), run.states, run.switch_count)


def test_output_every_and_time_bookkeeping() -> None:
    cfg = FinConfig()
    batch = CompiledBatchStepper(cfg, [40.0])
    full = CompiledBatchStepper(cfg, [40.0]).run(1000, DT)
    run = batch.run(1000, DT, every=10)
    assert run.states.shape == (101, 1, 4)
    np.testing.assert_allclose(run.states[:, 0], full.states[::10, 0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(run.t, np.arange(101) * 10 * DT)
    assert batch.t == pytest.approx(1000 * DT)


@pytest.mark.slow
@pytest.mark.parametrize("overrides", [{}, PRELOAD_PITCH], ids=["paper", "pitch-bilinear-preload"])
def test_lyapunov_exponents_equal_the_exact_steppers(overrides: dict) -> None:
    """The kernels' tangent vector against the exact steppers' tangent flow (region exponentials, saltation
    matrices at the switches: integrate/exact.py), the same renormalisation and least-squares fit."""
    cfg = FinConfig().replace_dotted(**overrides)
    speeds = [10.0, 25.0, 60.0]
    n_steps, dt, transient = 8000, 0.025, 50.0
    compiled = CompiledBatchStepper(cfg, speeds, tangent=True).run(n_steps, dt, lyapunov_transient=transient)
    exact = make_batch("exact", cfg, speeds, tangent=True).run(n_steps, dt, lyapunov_transient=transient)
    assert compiled.lyapunov is not None and exact.lyapunov is not None
    assert np.all(np.isfinite(compiled.lyapunov))
    np.testing.assert_allclose(compiled.lyapunov, exact.lyapunov, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(compiled.lyapunov_endpoint, exact.lyapunov_endpoint, rtol=1e-6, atol=1e-9)
    # two independent implementations over 200 units of ω0·t: round-off grown along the limit cycle
    np.testing.assert_allclose(compiled.states, exact.states, rtol=0, atol=1e-9)
    assert compiled.switch_count.tolist() == exact.switch_count.tolist()


def test_a_trajectory_does_not_depend_on_the_threads_or_its_batch() -> None:
    """Each trajectory's arithmetic is its own (one private block of working arrays, the work split over
    the threads in an interleaved order): one thread, two threads, and the trajectory alone in a batch of
    one give the same bits — states, switches, status and Lyapunov fit — across damped, limit-cycle,
    chaotic and divergent speeds."""
    cfg = FinConfig()
    speeds = np.linspace(5.0, 130.0, 37)
    runs = [CompiledBatchStepper(cfg, speeds, tangent=True, threads=threads).run(3000, 0.025,
                                                                                  lyapunov_transient=20.0)
            for threads in (1, 2)]
    assert runs[0].diverged.any() and not runs[0].diverged.all()
    for field in ("states", "switch_count", "diverged", "lyapunov", "lyapunov_endpoint"):
        np.testing.assert_array_equal(getattr(runs[0], field), getattr(runs[1], field), err_msg=field)
    for j in (0, 17, 36):
        alone = CompiledBatchStepper(cfg, [speeds[j]], tangent=True).run(3000, 0.025, lyapunov_transient=20.0)
        np.testing.assert_array_equal(alone.states[:, 0], runs[1].states[:, j])
        assert alone.switch_count[0] == runs[1].switch_count[j]


def test_linear_region_exponent_is_the_largest_real_eigenvalue() -> None:
    cfg = FinConfig().replace_dotted(**{"freeplay.enabled": False})
    system = AeroelasticSystem(cfg)
    speed = 30.0
    expected = float(np.max(np.linalg.eigvals(system.state_space(speed, LINEAR)[0]).real))
    run = CompiledBatchStepper(cfg, [speed], tangent=True).run(20000, 0.025, lyapunov_transient=100.0)
    assert run.lyapunov[0] == pytest.approx(expected, abs=2e-3 * abs(expected) + 1e-4)


@pytest.mark.parametrize("kwargs", [{"threads": 0}, {"divergence_bound": -1.0}, {"half_widths": [-1.0]}])
def test_bad_construction_is_refused(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        CompiledBatchStepper(FinConfig(), [30.0], **kwargs)


def test_bad_steps_are_refused_and_leave_the_state() -> None:
    batch = CompiledBatchStepper(FinConfig(), [30.0])
    before = batch.states
    for bad in (math.nan, -0.01, math.inf):
        with pytest.raises(ValueError):
            batch.step(bad)
    with pytest.raises(ValueError):
        batch.run_steps(np.array([0.01, math.nan]))
    np.testing.assert_array_equal(batch.states, before)
    assert batch.t == 0.0


@pytest.mark.slow
def test_unwritable_cache_directory_gives_a_warning_not_a_crash(tmp_path) -> None:
    """NUMBA_CACHE_DIR under a regular file cannot be created (even by root): a JitCacheWarning names it
    and the kernels still run (cached elsewhere, or compiled in memory)."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    code = ("import warnings, numpy as np\n"
            "warnings.simplefilter('always')\n"
            "with warnings.catch_warnings(record=True) as caught:\n"
            "    from flutter_ros.integrate.compiled import CompiledBatchStepper\n"
            "print([str(w.message) for w in caught])\n"
            "from flutter_ros.model.config import FinConfig\n"
            "print(CompiledBatchStepper(FinConfig(), [30.0]).run(10, 0.01).states.shape)\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(blocker / "cache"))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "is not writable" in out.stdout and str(blocker / "cache") in out.stdout
    assert "(11, 1, 4)" in out.stdout


def test_jit_cache_directory_is_named_after_every_kernel_source(tmp_path) -> None:
    """numba keys a cached function on its own file only, so the cache directory carries a digest of all
    the kernel sources: every file of the package that defines a numba function is in KERNEL_SOURCES, the
    chosen directory is named after their digest, and the digest changes with any one file's content."""
    from pathlib import Path

    from flutter_ros.integrate import jit_cache

    package = Path(jit_cache.__file__).resolve().parent
    defining = {p.name for p in package.glob("*.py") if "@njit" in p.read_text()}
    assert defining and defining <= set(jit_cache.KERNEL_SOURCES)
    digest = jit_cache.sources_digest(tuple(package / name for name in jit_cache.KERNEL_SOURCES))
    if jit_cache.CACHE:
        assert jit_cache.CACHE_DIR is not None and jit_cache.CACHE_DIR.name == f"kernels-{digest}"
    files = [tmp_path / "a.py", tmp_path / "b.py"]
    for f in files:
        f.write_text("x = 1\n")
    before = jit_cache.sources_digest(files)
    files[1].write_text("x = 2\n")
    assert jit_cache.sources_digest(files) != before
    files[1].write_text("x = 1\n")
    assert jit_cache.sources_digest(files) == before
