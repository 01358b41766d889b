"""Roll factor and walking style: the 2-DOF inverted pendulum with an arced foot (Xiang et al. 2023).

Paper: Xiang, Guo, Wang, Hashimoto, Liu, Liu 2023, "Modeling and Analysis of Foot Function in Human Gait Using a
Two-Degrees-of-Freedom Inverted Pendulum Model with an Arced Foot" (roll factor ρ), building on Gard's rocker foot.
Implemented equations and SPEC_NOTES §2 corrections:

* eq. 1  Gard's roll factor ``ρ_G = 1/(1 − r/L)`` and its inverse, the equivalent rocker radius ``r = L(1 − 1/ρ)``
  (for Xiang's ρ this is ``r = L f/S_l``).
* eq. 2  ``ρ = 1 + f/(S_l − f) = S_l/(S_l − f)``; eq. 3  ``S_l = ρ f/(ρ − 1)``.
* eq. 8  ``θ̈ = (g/L)(2 − ρ) θ`` ("printed" dynamics, the default because the paper's numbers rest on it) or the exact
  small-angle rocker result ``θ̈ = g/(ρL) θ`` (``dynamics="exact"``); (2 − ρ) is the first-order expansion of 1/ρ about
  ρ = 1 (SPEC_NOTES §2.1, §2.3 item 2).
* eq. 9  ``N_C = (1 − 2ξ) √(2 − ρ) / T_0`` with ``T_0 = √(L/g)``: **steps per second**, not per minute as printed
  (SPEC_NOTES §2.3 item 1); both units are returned. ξ is the gait-cycle fraction of ONE double-support phase
  (two per cycle), default 0.10 (SPEC_NOTES §2.3 item 3). The printed "period" T is 1/ω, a time constant.
* eq. 10 ``V = S_l N_C``; eq. 12 ``Δh = ρ f²/(8L(ρ − 1)²) = S_l²/(8ρL)`` (small-angle sagitta of the virtual-leg arc
  of radius ρL) and the exact arc ``ρL − √((ρL)² − S_l²/4)`` (SPEC_NOTES §2.3 item 5). Eqs. 6–7 and 11 are not
  implemented (undefined geometry, §2.3 item 7).
* §2.3 walking styles, classified from ``r_s = S_l/f`` (SPEC_NOTES §2.3 item 4): ``r_s ≤ 1`` small broken steps (the
  paper's "ρ < 1", unreachable as written), ``1 < r_s < 2`` inefficient (ρ > 2), ``r_s ≥ 2`` inverted-pendulum walking
  (1 < ρ ≤ 2; the boundary S_l = 2f is counted as inverted-pendulum walking, a choice — the paper is silent).
* Table 1: recognition accuracy (correct / steps truly of that style) and error rate (steps of other styles labelled
  as this style / steps truly of other styles); this reading reproduces every row of Table 1.
* §3.3 step measures (heel strike at the heel marker's lowest point is detected elsewhere) and Fig. 3 / Figs. 7–9
  joint-angle characteristic points and their linear regressions on ρ.

Domains and guards. The model needs ``S_l > f`` (``ρ > 1``); the printed dynamics also need ``ρ < 2``; the exact arc
needs ``S_l/2 ≤ ρL``. Quantities diverge as ρ → 1⁺ (S_l, V → ∞), which is the model's behaviour, not a guard. Outside
a domain every function raises :class:`~gaitmodels.errors.InvalidParameterError` (``invalid="raise"``, default) or
puts NaN in those elements (``invalid="nan"``, for per-step arrays). Configuration values (foot and leg length, ξ) are
always checked and raise."""

from gaitmodels.models.rocker.angles import (
    CHARACTERISTIC_POINTS,
    DEFAULT_WINDOWS,
    CharacteristicPoints,
    RollFactorRegression,
    SagittalAngles,
    characteristic_points,
    regress_characteristic_points,
    regress_on_roll_factor,
    sagittal_joint_angles,
)
from gaitmodels.models.rocker.equations import (
    DEFAULT_DOUBLE_SUPPORT_FRACTION,
    STYLES,
    Dynamics,
    ExcursionForm,
    FloatOrArray,
    OnInvalid,
    RollFactorPrediction,
    WalkingStyle,
    cadence_steps_per_s,
    com_excursion_m,
    equivalent_rocker_radius,
    gard_roll_factor,
    pendulum_time_constant,
    predict,
    roll_factor,
    roll_factor_from_cadence,
    roll_factor_from_com_excursion,
    roll_factor_from_speed,
    speed_m_s,
    step_length,
)
from gaitmodels.models.rocker.steps import (
    END_STEP_FRACTION,
    StepAnalysis,
    analyse_steps,
    end_steps,
    foot_length_from_markers,
)
from gaitmodels.models.rocker.styles import (
    RecognitionResult,
    classify_steps,
    recognition_accuracy,
    style_shares,
)

__all__ = [
    "CHARACTERISTIC_POINTS",
    "CharacteristicPoints",
    "DEFAULT_DOUBLE_SUPPORT_FRACTION",
    "DEFAULT_WINDOWS",
    "END_STEP_FRACTION",
    "Dynamics",
    "ExcursionForm",
    "FloatOrArray",
    "OnInvalid",
    "RecognitionResult",
    "RollFactorPrediction",
    "RollFactorRegression",
    "STYLES",
    "SagittalAngles",
    "StepAnalysis",
    "WalkingStyle",
    "analyse_steps",
    "cadence_steps_per_s",
    "characteristic_points",
    "classify_steps",
    "com_excursion_m",
    "end_steps",
    "equivalent_rocker_radius",
    "foot_length_from_markers",
    "gard_roll_factor",
    "pendulum_time_constant",
    "predict",
    "recognition_accuracy",
    "regress_characteristic_points",
    "regress_on_roll_factor",
    "roll_factor",
    "roll_factor_from_cadence",
    "roll_factor_from_com_excursion",
    "roll_factor_from_speed",
    "sagittal_joint_angles",
    "speed_m_s",
    "step_length",
    "style_shares",
]
