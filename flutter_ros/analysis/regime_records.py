"""The records of the regime classification (:mod:`flutter_ros.analysis.regime`): its thresholds
(:class:`RegimeCriteria`), the envelope fit and the result."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np

from flutter_ros.analysis._util import json_number
from flutter_ros.analysis.amplitude import Amplitude
from flutter_ros.analysis.chaos import ZeroOneResult
from flutter_ros.analysis.resample import TransientRule
from flutter_ros.analysis.sections import PoincareSection
from flutter_ros.analysis.spectral import CharacteristicFrequencies

__all__ = ["EnvelopeFit", "Regime", "RegimeCriteria", "RegimeResult"]

Regime = Literal["damped", "limit_cycle", "chaotic", "divergent"]


@dataclass(frozen=True)
class RegimeCriteria:
    """Thresholds of :func:`classify_response` (defaults in brackets).

    Attributes
    ----------
    growth_ratio : float
        [2] The fitted envelope must grow (decay) by at least this factor across the analysed
        span for "divergent" ("damped").
    significance : float
        [3] ... and the fitted log-envelope slope must exceed this many standard errors.
    settled_ratio : float
        [1e-3] "damped" also when the last envelope window is below this fraction of the first
        window of the whole record.
    divergence_bound : float
        [inf] "divergent" when |x| exceeds this [x units] anywhere (non-finite values always are).
    n_windows : int
        [10] Envelope windows over the analysed span (at least 6 are used).
    min_window_periods : float
        [2] Each envelope window spans at least this many dominant periods when the span allows.
    k_threshold : float
        [0.5] 0-1 test K above which an aperiodic response is "chaotic".
    cluster_tolerance : float
        [0.01] Poincaré clustering tolerance as a fraction of the steady peak-to-peak range.
    max_period : int
        [16] Largest period multiple recognised; beyond it the response counts as aperiodic.
    samples_per_oscillation : float
        [8] Target samples per oscillation for the 0-1 test (see :func:`~flutter_ros.analysis.chaos.zero_one_stride`).
    zero_one_min_samples : int
        [500] Minimum 0-1 test length kept when subsampling; below 100 samples the test is skipped.
    zero_one_n_c : int
        [100] Random frequencies of the 0-1 test.
    zero_one : {"always", "aperiodic", "never"}
        ["always"] When the 0-1 test runs: on every oscillating response; only where the Poincaré
        clusters find no period-m cycle (where K decides; elsewhere ``k_01`` is NaN); or never (an
        aperiodic response is then "chaotic"). The test is the largest cost of a classified point:
        sweeps and maps, which carry a Lyapunov exponent, use "aperiodic".
    """

    growth_ratio: float = 2.0
    significance: float = 3.0
    settled_ratio: float = 1e-3
    divergence_bound: float = math.inf
    n_windows: int = 10
    min_window_periods: float = 2.0
    k_threshold: float = 0.5
    cluster_tolerance: float = 0.01
    max_period: int = 16
    samples_per_oscillation: float = 8.0
    zero_one_min_samples: int = 500
    zero_one_n_c: int = 100
    zero_one: str = "always"


@dataclass(frozen=True, eq=False)
class EnvelopeFit:
    """Envelope of the analysed span: half peak-to-peak per window and log-linear fits.

    Attributes
    ----------
    t : ndarray, shape (w,)
        Window centres [time units].
    amplitude : ndarray, shape (w,)
        Half peak-to-peak of x in each window [x units].
    growth_rate, growth_rate_stderr : float
        Slope of log(amplitude) against t over all windows and its standard error [1/time unit]
        (negative: decay; ζω for a linear oscillator with damping ratio ζ).
    final_growth_rate, final_growth_rate_stderr : float
        The same over the last half of the windows (at least 3).
    initial_amplitude : float
        Half peak-to-peak of the first window-length of the whole record, transient included [x units].
    """

    t: np.ndarray
    amplitude: np.ndarray
    growth_rate: float
    growth_rate_stderr: float
    final_growth_rate: float
    final_growth_rate_stderr: float
    initial_amplitude: float

    @property
    def span(self) -> float:
        """Time between the first and last window centres [time units]."""
        return float(self.t[-1] - self.t[0])


@dataclass(frozen=True, eq=False)
class RegimeResult:
    """What :func:`classify_response` decided, and the evidence.

    Attributes
    ----------
    regime : {"damped", "limit_cycle", "chaotic", "divergent"}
    reason : str
        One sentence explaining the decision.
    period_multiple : int or None
        m of a period-m limit cycle: the number of clusters of ẋ in the Poincaré section
        {x = mean, ẋ > 0} (:attr:`poincare`), which a simple loop crosses once per period. None
        when the response is not a limit cycle or the points form no finite set of clusters
        (quasi-periodic or period above ``max_period``).
    maxima_clusters : int or None
        Number of distinct values of the maxima of x (:attr:`maxima`): the branches a
        bifurcation diagram of maxima would show (a period-1 orbit with two local maxima per
        period has 2). None when not a finite set.
    dominant_frequency : float
        Strongest spectral peak [cycles per time unit]: of the steady part for sustained
        responses, of the whole record for damped and divergent ones (NaN if non-finite).
    characteristic : CharacteristicFrequencies or None
        Peaks of the same spectrum (None if the record is non-finite).
    amplitude : Amplitude or None
        Steady-part amplitude (None if the record is non-finite).
    k_01 : float
        0-1 test K of the steady part (NaN when not computed: damped, divergent, or too short).
    zero_one : ZeroOneResult or None
        Full 0-1 test output.
    zero_one_stride : int
        Subsampling stride used for the 0-1 test (0 when not run).
    envelope : EnvelopeFit or None
        Envelope fits (None if the record is non-finite).
    poincare : PoincareSection or None
        Upward crossings of the steady mean (sustained responses only).
    maxima : PoincareSection or None
        ẋ = 0 section (maxima) of the steady part (sustained responses only).
    transient_time : float
        Start of the analysed (steady) part [time units].
    criteria : RegimeCriteria
    transient : TransientRule
    """

    regime: Regime
    reason: str
    period_multiple: int | None
    dominant_frequency: float
    characteristic: CharacteristicFrequencies | None
    amplitude: Amplitude | None
    k_01: float
    zero_one: ZeroOneResult | None
    zero_one_stride: int
    envelope: EnvelopeFit | None
    poincare: PoincareSection | None
    maxima: PoincareSection | None
    maxima_clusters: int | None
    transient_time: float
    criteria: RegimeCriteria = field(default_factory=RegimeCriteria)
    transient: TransientRule = field(default_factory=TransientRule)

    @property
    def label(self) -> str:
        """Short text such as ``"limit cycle (period-2)"`` or ``"chaotic"``."""
        if self.regime == "limit_cycle":
            return "limit cycle" + (f" (period-{self.period_multiple})" if self.period_multiple else "")
        return self.regime

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (NaN as None)."""
        amp = None if self.amplitude is None else {k: json_number(v) for k, v in asdict(self.amplitude).items()}
        env = self.envelope
        return {
            "regime": self.regime,
            "reason": self.reason,
            "period_multiple": self.period_multiple,
            "maxima_clusters": self.maxima_clusters,
            "dominant_frequency": json_number(self.dominant_frequency),
            "characteristic_frequencies": None if self.characteristic is None else self.characteristic.as_dict(),
            "amplitude": amp,
            "k_01": json_number(self.k_01),
            "growth_rate": None if env is None else json_number(env.growth_rate),
            "growth_rate_stderr": None if env is None else json_number(env.growth_rate_stderr),
            "transient_time": json_number(self.transient_time),
        }
