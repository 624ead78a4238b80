"""Response analysis (numpy/scipy only): the trajectory record, resampling, PSD and characteristic frequencies,
phase portraits and Poincaré sections, the 0-1 test for chaos, regime classification, frequency against speed.

See ``docs/analysis.md`` for the methods, windows, thresholds and the transient rule.
"""

from flutter_ros.analysis.amplitude import Amplitude, lco_amplitude
from flutter_ros.analysis.chaos import (
    LogSeparationFit,
    ZeroOneResult,
    lyapunov_from_separation,
    zero_one_stride,
    zero_one_test,
)
from flutter_ros.analysis.conditions import ConditionHistory, StepFunction
from flutter_ros.analysis.peaks import characteristic_frequencies, slowest_period
from flutter_ros.analysis.portrait import PhasePortrait, phase_portrait
from flutter_ros.analysis.regime import EnvelopeFit, RegimeCriteria, RegimeResult, classify_response, envelope_fit
from flutter_ros.analysis.resample import (
    ResampledSeries,
    SampleSpacing,
    TransientRule,
    discard_transient,
    interpolation_error_bound,
    resample_uniform,
)
from flutter_ros.analysis.response import ResponseAnalysis
from flutter_ros.analysis.sections import (
    PoincareSection,
    level_crossing_section,
    period_multiple,
    poincare_section,
    stroboscopic_section,
)
from flutter_ros.analysis.spectral import (
    CharacteristicFrequencies,
    PowerSpectrum,
    dominant_frequency,
    power_spectral_density,
)
from flutter_ros.analysis.speed_curve import FrequencySpeedCurve, frequency_vs_speed
from flutter_ros.analysis.trajectory import Trajectory

__all__ = [
    "Amplitude",
    "CharacteristicFrequencies",
    "ConditionHistory",
    "EnvelopeFit",
    "FrequencySpeedCurve",
    "LogSeparationFit",
    "PhasePortrait",
    "PoincareSection",
    "PowerSpectrum",
    "RegimeCriteria",
    "RegimeResult",
    "ResampledSeries",
    "SampleSpacing",
    "ResponseAnalysis",
    "StepFunction",
    "Trajectory",
    "TransientRule",
    "ZeroOneResult",
    "characteristic_frequencies",
    "classify_response",
    "discard_transient",
    "dominant_frequency",
    "envelope_fit",
    "frequency_vs_speed",
    "interpolation_error_bound",
    "lco_amplitude",
    "level_crossing_section",
    "lyapunov_from_separation",
    "period_multiple",
    "phase_portrait",
    "poincare_section",
    "power_spectral_density",
    "resample_uniform",
    "slowest_period",
    "stroboscopic_section",
    "zero_one_stride",
    "zero_one_test",
]
