"""Exact propagation of the piecewise-linear aeroelastic system across freeplay switches.

In each region x' = A x + b is linear, so x(τ) = x_p + W e^{Λτ} W⁻¹ (x0 − x_p) exactly (eigenvector
form; the augmented matrix exponential where A is defective or singular, e.g. inside the band at
V = 0). A switch is the first τ at which the freeplay coordinate reaches a band edge: every step is
cut into pieces shorter than an eighth of the fastest period, a sign change of the edge distance or
an interior minimum below the edge brackets the crossing, and a safeguarded Newton iteration on
the analytic solution finds it to round-off. The stepper lands on the edge, switches region and
continues, any number of times per step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Guard, PiecewiseLinearSpring
from flutter_ros.model.system import LINEAR, AeroelasticSystem

__all__ = ["ExactStepper", "RegionPropagator", "StepperError"]

_MAX_SWITCHES_PER_STEP = 100_000


class StepperError(RuntimeError):
    """The stepper cannot continue (for example a sliding motion on a band edge with preload)."""


class RegionPropagator:
    """Closed-form solution of x' = A x + b for one region."""

    def __init__(self, a: np.ndarray, b: np.ndarray) -> None:
        self.a = a
        self.b = b
        self._rows: dict[int, np.ndarray] = {}
        lam, w = np.linalg.eig(a)
        self.rate = float(np.max(np.abs(lam))) if lam.size else 0.0
        self.modal = False
        if np.linalg.cond(w) < 1e7 and np.linalg.cond(a) < 1e12:
            self.lam = lam
            self.w = w
            self.winv = np.linalg.inv(w)
            self.xp = -np.linalg.solve(a, b)
            self.modal = True
        else:
            n = a.shape[0]
            aug = np.zeros((n + 1, n + 1))
            aug[:n, :n] = a
            aug[:n, n] = b
            self.aug = aug
        #: piece length: an eighth of the fastest period (or of the fastest time constant)
        self.max_piece = math.pi / (4.0 * self.rate) if self.rate > 0 else math.inf

    # ---- states ----
    def propagate(self, x0: np.ndarray, tau: float) -> np.ndarray:
        if self.modal:
            z = self.winv @ (x0 - self.xp)
            return self.xp + (self.w @ (z * np.exp(self.lam * tau))).real
        n = x0.size
        return (expm(self.aug * tau) @ np.append(x0, 1.0))[:n]

    def component(self, x0: np.ndarray, i: int, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x_i(τ), x_i'(τ), x_i''(τ) at the times ``taus`` (1-D array)."""
        return self.segment(x0, i).evaluate(taus)

    def segment(self, x0: np.ndarray, i: int) -> _Segment:
        """The trajectory from x0 in this region, with component i ready for fast evaluation."""
        if self.modal:
            return _ModalSegment(self, x0, i)
        return _ExpmSegment(self, x0, i)

    def component_rows(self, i: int) -> np.ndarray:
        """Real (6·2n, 2n) matrix R with R (x0 − x_p) = [Re c, Im c, Re c', Im c', Re c'', Im c''] per
        mode, where c_k = W_ik (W⁻¹ (x0 − x_p))_k, c' = λ c, c'' = λ² c (cached per component)."""
        rows = self._rows.get(i)
        if rows is None:
            c = self.w[i][:, None] * self.winv
            cd = self.lam[:, None] * c
            cdd = self.lam[:, None] * cd
            rows = self._rows[i] = np.vstack([c.real, c.imag, cd.real, cd.imag, cdd.real, cdd.imag])
        return rows


class _Segment:
    prop: RegionPropagator

    def evaluate(self, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def evaluate1(self, tau: float) -> tuple[float, float, float]:
        v, vd, vdd = self.evaluate(np.array([tau]))
        return float(v[0]), float(vd[0]), float(vdd[0])

    def state(self, tau: float) -> np.ndarray:
        raise NotImplementedError


class _ModalSegment(_Segment):
    """x(τ) = x_p + Re(W (z ∘ e^{λτ})); component i as x_i(0) + Σ c_k (e^{λ_k τ} − 1).

    Written with expm1 around the exact initial values, so that x_i and x_i' are exact at τ = 0 and
    accurate near it: a trajectory that starts on a band edge, tangent to it, must not see a
    round-off excursion beyond the edge as a crossing. Component i is evaluated in scalar
    arithmetic (a handful of modes: cheaper than numpy calls on arrays of four).
    """

    __slots__ = ("prop", "d", "x0i", "xd0i", "modes")

    def __init__(self, prop: RegionPropagator, x0: np.ndarray, i: int) -> None:
        self.prop = prop
        self.d = x0 - prop.xp
        n = x0.size // 2
        self.x0i = float(x0[i])
        self.xd0i = float(x0[n + i])
        coef = (prop.component_rows(i) @ self.d).reshape(6, -1)
        lam = prop.lam
        #: per mode (Re λ, Im λ, Re c, Im c, Re c', Im c', Re c'', Im c'')
        self.modes = list(zip(lam.real.tolist(), lam.imag.tolist(), *coef.tolist()))

    def evaluate(self, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = np.array([self.evaluate1(float(t)) for t in np.atleast_1d(taus)]).reshape(-1, 3)
        return out[:, 0], out[:, 1], out[:, 2]

    def evaluate1(self, tau: float) -> tuple[float, float, float]:
        """x_i, x_i', x_i'' at one time: e^{λτ} − 1 = expm1(στ)·cos ωτ + (cos ωτ − 1) + i e^{στ} sin ωτ,
        with cos ωτ − 1 = −2 sin²(ωτ/2)."""
        v = vd = vdd = 0.0
        for sr, si, cr, ci, cdr, cdi, cddr, cddi in self.modes:
            em = math.expm1(sr * tau)
            half = 0.5 * si * tau
            sh = math.sin(half)
            cm1 = -2.0 * sh * sh
            sn = 2.0 * sh * math.cos(half)
            re = em * (1.0 + cm1) + cm1
            im = (em + 1.0) * sn
            v += cr * re - ci * im
            vd += cdr * re - cdi * im
            vdd += cddr * (re + 1.0) - cddi * im
        return self.x0i + v, self.xd0i + vd, vdd

    def state(self, tau: float) -> np.ndarray:
        p = self.prop
        return p.xp + (p.w @ ((p.winv @ self.d) * np.exp(p.lam * tau))).real


class _ExpmSegment(_Segment):
    """Augmented matrix exponential, for defective or singular A (e.g. V = 0 inside the band)."""

    __slots__ = ("prop", "x0", "i")

    def __init__(self, prop: RegionPropagator, x0: np.ndarray, i: int) -> None:
        self.prop = prop
        self.x0 = x0
        self.i = i

    def evaluate(self, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xs = np.array([self.state(float(t)) for t in taus])
        xd = xs @ self.prop.a.T + self.prop.b
        xdd = xd @ self.prop.a.T
        return xs[:, self.i], xd[:, self.i], xdd[:, self.i]

    def state(self, tau: float) -> np.ndarray:
        return self.prop.propagate(self.x0, tau)


class _StepTable:
    """A step of about ``dt`` in one region, for the steps without a switch (most of them).

    The real matrix E with [x(τ); 1] = E(τ) [x0; 1] (the augmented matrix exponential) on the grid of
    :func:`_first_exit` for the table's own ``dt`` (pieces of at most an eighth of the fastest
    period): all of x(dt), and the freeplay coordinate and its rate at the interior grid points.
    :meth:`advance` returns the state after a step of length ``step`` when no guard can be crossed — no edge
    distance below zero at a grid point and no approach-then-recede of the edge distance between two
    (the tests that make :func:`_first_exit` look for a root) — and None otherwise, when the step is
    left to the exact switch-by-switch path.

    A step that differs from ``dt`` by at most one piece (a real-time tick's jitter) goes on from
    x(dt) by the closed form over step − dt: backwards if shorter (the grid then covers more than the
    step: conservative), forwards if longer, with the same two tests on that extra piece.
    """

    __slots__ = ("prop", "dt", "max_residual", "matrix", "xa", "n2", "i", "rows", "guards")

    def __init__(self, prop: RegionPropagator, guards: tuple[Guard, ...], i: int, dt: float) -> None:
        n2 = prop.a.shape[0]
        n = n2 // 2
        pieces = max(1, math.ceil(dt / prop.max_piece))
        taus = np.arange(pieces + 1) * (dt / pieces)
        taus[-1] = dt
        aug = np.zeros((n2 + 1, n2 + 1))
        aug[:n2, :n2] = prop.a
        aug[:n2, n2] = prop.b
        rows = [expm(aug * dt)[:n2]]
        rows += [expm(aug * float(t))[[i, n + i]] for t in taus[1:-1]]
        self.prop = prop
        self.dt = dt
        self.max_residual = min(prop.max_piece, dt)
        self.matrix = np.vstack(rows)
        self.xa = np.ones(n2 + 1)
        self.n2 = n2
        self.i = i
        # (q, q') row pairs of each grid point k = 1..pieces in the output of matrix @ [x; 1]
        self.rows = [(n2 + 2 * (k - 1), n2 + 2 * (k - 1) + 1) for k in range(1, pieces)] + [(i, n + i)]
        self.guards = [(g.sign, g.edge) for g in guards]

    def covers(self, step: float) -> bool:
        """Whether a step of this length can go through this table (|step − dt| at most one piece)."""
        return abs(step - self.dt) <= self.max_residual

    def advance(self, x: np.ndarray, step: float) -> np.ndarray | None:
        xa = self.xa
        xa[: self.n2] = x
        out = self.matrix @ xa
        vals = out.tolist() if self.guards else None
        if vals is not None:
            qd0 = float(x[self.rows[-1][1]])
            for sign, edge in self.guards:
                hd_prev = sign * qd0
                for r_q, r_qd in self.rows:
                    hd = sign * vals[r_qd]
                    if sign * (vals[r_q] - edge) < 0 or (hd_prev < 0 < hd):
                        return None
                    hd_prev = hd
        x_end = out[: self.n2]
        extra = step - self.dt
        if extra == 0.0:
            return x_end
        x_end = self.prop.propagate(x_end, extra)
        if extra > 0.0 and vals is not None:
            i, n = self.i, self.n2 // 2
            q, qd = float(x_end[i]), float(x_end[n + i])
            for sign, edge in self.guards:
                if sign * (q - edge) < 0 or (sign * vals[n + i] < 0 < sign * qd):
                    return None
        return x_end


@dataclass
class _Crossing:
    tau: float
    guard: Guard


def _first_exit(seg: _Segment, guards: tuple[Guard, ...], horizon: float) -> _Crossing | None:
    """Earliest τ in (0, horizon] at which some guard's h = sign·(x_i − edge) becomes negative."""
    pieces = max(1, math.ceil(horizon / seg.prop.max_piece))
    taus = np.arange(pieces + 1) * (horizon / pieces)
    taus[-1] = horizon
    grid = [seg.evaluate1(t) for t in taus.tolist()]
    xi = [v[0] for v in grid]
    xdi = [v[1] for v in grid]
    best: _Crossing | None = None
    for g in guards:
        h = [g.sign * (v - g.edge) for v in xi]
        hd = [g.sign * v for v in xdi]
        for k in range(pieces):
            lo, hi = taus[k], taus[k + 1]
            if best is not None and lo >= best.tau:
                break
            if h[k + 1] < 0:
                start = None
                if h[k] > 1e-9 * (abs(h[k + 1]) + abs(hd[k]) * (hi - lo)):
                    # off an edge: Newton from the root of the cubic Hermite interpolant (two to three
                    # iterations to round-off instead of four to six from the bracket end)
                    start = lo + (hi - lo) * _hermite_start(h[k], h[k + 1], hd[k] * (hi - lo), hd[k + 1] * (hi - lo))
                tau = _root(seg, g, lo, hi, derivative=False, start=start)
            elif hd[k] < 0 < hd[k + 1]:
                t_min = _root(seg, g, lo, hi, derivative=True)
                if g.sign * (seg.evaluate1(t_min)[0] - g.edge) >= 0:
                    continue
                tau = _root(seg, g, lo, t_min, derivative=False)
            else:
                continue
            if best is None or tau < best.tau:
                best = _Crossing(tau, g)
            break
    return best


def _hermite_start(h0: float, h1: float, d0: float, d1: float) -> float:
    """Root u in (0, 1) of the cubic Hermite interpolant with p(0) = h0 > 0 > p(1) = h1 and slopes
    d0, d1 per unit u (Newton from the secant point, clipped to the bracket). The scalar twin of
    :func:`flutter_ros.integrate.batch._hermite_root` for brackets off an edge (numpy calls on one element
    would cost more than the Newton evaluations this saves)."""
    a = 2.0 * h0 + d0 - 2.0 * h1 + d1
    b = -3.0 * h0 - 2.0 * d0 + 3.0 * h1 - d1
    u = h0 / (h0 - h1)
    for _ in range(4):
        slope = (3.0 * a * u + 2.0 * b) * u + d0
        if slope == 0.0:
            break
        u = min(1.0, max(0.0, u - (((a * u + b) * u + d0) * u + h0) / slope))
    return u if math.isfinite(u) else 1.0


def _root(seg: _Segment, g: Guard, lo: float, hi: float, derivative: bool, start: float | None = None) -> float:
    """Safeguarded Newton on h (or h') in [lo, hi], h(lo) ≥ 0 > h(hi) (h'(lo) < 0 < h'(hi)).

    Started at ``start`` when given and strictly inside the bracket, else at ``hi``. Returns the
    last Newton/bisection iterate, never a stale bracket end.
    """
    sign, edge = g.sign, g.edge

    def f(t: float) -> tuple[float, float]:
        v, vd, vdd = seg.evaluate1(t)
        if derivative:
            return sign * vd, sign * vdd
        return sign * (v - edge), sign * vd

    # h: the bracket's low end is where h > 0 (inside); h': where h' < 0 (still approaching the edge)
    low_side = -1.0 if derivative else 1.0
    t = start if start is not None and lo < start < hi else hi
    ft, dft = f(t)
    for _ in range(100):
        if ft == 0.0:
            return t
        if low_side * ft > 0:
            lo = t
        else:
            hi = t
        t_new = t - ft / dft if dft != 0.0 else 0.5 * (lo + hi)
        if not (lo < t_new < hi):
            t_new = 0.5 * (lo + hi)
        if abs(t_new - t) <= 4e-16 * max(1.0, abs(t)) or hi - lo <= 4e-16 * max(1.0, hi):
            return t_new
        t = t_new
        ft, dft = f(t)
    return t


class ExactStepper:
    """Stateful exact stepper (cf. :class:`scipy.integrate.OdeSolver`): ``step(dt)`` any number of switches.

    Parameters
    ----------
    config : FinConfig
        Model configuration; its ``initial`` section gives the initial state.
    speed : float
        Non-dimensional flight speed V = U∞/(ω0 L).
    divergence_bound : float
        |ξ| [rad] beyond which the response is declared divergent: the last state inside the bound
        (the start of the step that crossed it) is then held, never inf/NaN, until :meth:`reset` or
        a lower speed.
    system : AeroelasticSystem, optional
        Prebuilt matrices (to share between steppers).
    """

    def __init__(self, config: FinConfig, speed: float = 0.0, *, divergence_bound: float = math.radians(20.0),
                 system: AeroelasticSystem | None = None) -> None:
        self.system = system if system is not None else AeroelasticSystem(config)
        self.config = config
        self.divergence_bound = divergence_bound
        self._speed = float(speed)
        self._offset = config.freeplay.offset
        self._half_width = config.freeplay.half_width
        self._cache: dict[int, RegionPropagator] = {}
        self._step_tables: dict[int, list[_StepTable]] = {}
        self._last_dt: float | None = None
        #: the fast path for steps without a switch (see :class:`_StepTable`); off only in tests
        self.fast_path = True
        self._invalidate()
        self.reset()

    # ---- state ----
    def reset(self) -> None:
        """Back to the configuration's initial conditions at t = 0."""
        self._x = self.system.initial_state()
        self.t = 0.0
        self.switch_count = 0
        self.diverged = False
        self._diverged_speed = math.inf
        self.region = self._classify(self._x)

    @property
    def state(self) -> np.ndarray:
        """[ξ..., ξ'...]: for the paper's modes [α, β, α', β'] (rad, rad per unit ω0 t). A copy."""
        return self._x.copy()

    def set_state(self, x: np.ndarray, t: float | None = None) -> None:
        x = np.asarray(x, dtype=float)
        if x.shape != self._x.shape or not np.all(np.isfinite(x)):
            raise ValueError(f"state must be {self._x.shape} finite, got {x!r}")
        self._x = x.copy()
        if t is not None:
            self.t = float(t)
        self.region = self._classify(self._x)

    @property
    def speed(self) -> float:
        return self._speed

    @property
    def offset(self) -> float:
        return self._offset

    @property
    def half_width(self) -> float:
        return self._half_width

    def set_speed(self, speed: float) -> None:
        """New non-dimensional speed from the next step; a speed below the one that diverged clears divergence."""
        if not math.isfinite(speed) or speed < 0:
            raise ValueError(f"speed must be finite and >= 0, got {speed!r}")
        if speed != self._speed:
            self._speed = float(speed)
            self._invalidate()
            if self.diverged and speed < self._diverged_speed:
                self.diverged = False

    def set_offset(self, offset: float) -> None:
        """Actuator offset [rad] (centre of the band) from the next step."""
        if not math.isfinite(offset):
            raise ValueError(f"offset must be finite, got {offset!r}")
        if offset != self._offset:
            self._offset = float(offset)
            self._invalidate()
            self.region = self._classify(self._x)

    def set_half_width(self, half_width: float) -> None:
        """Freeplay half width δ [rad] from the next step."""
        if not math.isfinite(half_width) or half_width < 0:
            raise ValueError(f"half width must be finite and >= 0, got {half_width!r}")
        if half_width != self._half_width:
            self._half_width = float(half_width)
            self._invalidate()
            self.region = self._classify(self._x)

    @property
    def spring(self) -> PiecewiseLinearSpring:
        return self._spring

    def _invalidate(self) -> None:
        """Speed, offset or band changed: rebuild the spring, its guards and the region propagators."""
        self._cache.clear()
        self._step_tables.clear()
        self._spring = self.system.spring(self._offset, self._half_width)
        self._guards = {r: self._spring.guards(r) for r in self.system.regions() if r != LINEAR}

    # ---- region logic ----
    def propagator(self, region: int) -> RegionPropagator:
        prop = self._cache.get(region)
        if prop is None:
            a, b = self.system.state_space(self._speed, region, self.spring)
            prop = self._cache[region] = RegionPropagator(a, b)
        return prop

    def _classify(self, x: np.ndarray) -> int:
        """Region of x; exactly on an edge: where the velocity, else the acceleration, points (inside on a tie)."""
        if not self.config.freeplay.enabled:
            return LINEAR
        i, n = self._spring.dof, self.system.n_dof
        return self._spring.start_region(x[i], x[n + i], lambda region: self._acceleration(x, region)[i])

    def _acceleration(self, x: np.ndarray, region: int) -> np.ndarray:
        prop = self.propagator(region)
        return (prop.a @ x + prop.b)[self.system.n_dof:]

    # ---- stepping ----
    def step(self, dt: float) -> int:
        """Advance by dt (non-dimensional, ≥ 0) exactly; returns the number of switches in this step."""
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        t_end = self.t + dt
        if self.diverged or dt == 0:
            self.t = t_end
            return 0
        x = self._x
        remaining = dt
        switches = 0
        i = self.system.nonlinear_dof
        linear = not self.config.freeplay.enabled
        if self.fast_path:
            table = self._step_table(self.region, dt)
            x_fast = None if table is None else table.advance(x, dt)
            if x_fast is not None:
                x = x_fast
                remaining = 0.0
            self._last_dt = dt
        while remaining > 0:
            prop = self.propagator(self.region)
            seg = prop.segment(x, i)
            crossing = None if linear else _first_exit(seg, self._guards[self.region], remaining)
            if crossing is None:
                x = seg.state(remaining)
                break
            x = seg.state(crossing.tau)
            x[i] = crossing.guard.edge
            remaining -= crossing.tau
            self.region = self._after_switch(x, crossing.guard)
            switches += 1
            if switches > _MAX_SWITCHES_PER_STEP:
                raise StepperError(f"more than {_MAX_SWITCHES_PER_STEP} switches in one step at t = {self.t}: "
                                   "sliding on a band edge (preload?)")
        if self._out_of_bounds(x):
            # hold the last state inside the bound (the one this step started from), never inf/NaN
            self.diverged = True
            self._diverged_speed = self._speed
            self.region = self._classify(self._x)
        else:
            self._x = x
        self.t = t_end
        self.switch_count += switches
        return switches

    def _out_of_bounds(self, x: np.ndarray) -> bool:
        """A non-finite state, or |ξ| beyond the divergence bound (scalar code: this runs every step)."""
        vals = x.tolist()
        n, bound = self.system.n_dof, self.divergence_bound
        return (not all(abs(v) <= bound for v in vals[:n])) or not all(math.isfinite(v) for v in vals[n:])

    def _step_table(self, region: int, dt: float) -> _StepTable | None:
        """A table of the region that covers dt (within one piece of its own dt, so a real-time node's
        jittering ticks share one), or None for a one-off dt (an overrun tick): a new table is built
        only for the region's first step or a dt that the previous step had too, so that a late tick
        does not pay for a table it will not use again. At most three are kept per region."""
        tables = self._step_tables.setdefault(region, [])
        for table in tables:
            if table.covers(dt):
                return table
        last = self._last_dt
        if tables and not (last is not None and abs(dt - last) <= min(self.propagator(region).max_piece, dt)):
            return None
        guards = () if not self.config.freeplay.enabled else self._guards[region]
        table = _StepTable(self.propagator(region), guards, self.system.nonlinear_dof, dt)
        tables.insert(0, table)
        del tables[3:]
        return table

    def _after_switch(self, x: np.ndarray, guard: Guard) -> int:
        """Region after landing on ``guard``'s edge: the target, unless the flow points straight back."""
        return self._classify(x)

    # ---- outputs (non-dimensional, units m0 L^3 omega0^2) ----
    def support_moment(self, name: str) -> float:
        """Structural moment of DOF ``name``'s own support: the piecewise-linear spring (in the current
        region) on the freeplay DOF, the linear K̂_ii ξ_i on the others."""
        i = self.system.mode_names.index(name)
        if self.config.freeplay.enabled and i == self.system.nonlinear_dof:
            return float(self.spring.moment(self._x[i], self.region))
        return float(self.system.support[i, i] * self._x[i])

    def hinge_moment(self) -> float:
        """Structural moment through the actuator: the fin root spring's moment on β."""
        return self.support_moment("beta")

    def pitch_moment(self) -> float:
        """Structural pitch-support moment (K̂_α α, or the band's spring if the freeplay is on α)."""
        return self.support_moment("alpha")

    def acceleration(self) -> np.ndarray:
        return self._acceleration(self._x, self.region)

    def aero_hinge_moment(self) -> float:
        """Aerodynamic generalized force on the freeplay DOF, Q/(m0 L³ ω0²)."""
        q = self.system.aero_generalized_force(self._speed, self._x, self.acceleration())
        return float(q[self.system.nonlinear_dof])
