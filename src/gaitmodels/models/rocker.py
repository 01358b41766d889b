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
always checked and raise.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt
from scipy import optimize, stats

from gaitmodels._repr import short_repr
from gaitmodels._result import Plottable, jsonable
from gaitmodels.constants import G
from gaitmodels.errors import InsufficientDataError, InvalidParameterError, MissingDataError

if TYPE_CHECKING:
    import pandas as pd

Dynamics = Literal["printed", "exact"]
ExcursionForm = Literal["eq12", "exact_arc"]
OnInvalid = Literal["raise", "nan"]
WalkingStyle = Literal["small_broken_steps", "inefficient", "inverted_pendulum"]
FloatOrArray = float | np.ndarray

STYLES: tuple[WalkingStyle, ...] = ("small_broken_steps", "inefficient", "inverted_pendulum")
"""The three walking styles of Xiang et al. 2023 §2.3 / Table 1, in the order of increasing S_l/f."""

DEFAULT_DOUBLE_SUPPORT_FRACTION = 0.10
"""ξ of eq. 9: fraction of the gait cycle taken by ONE double-support phase (≈10 % in normal walking, paper §2.2)."""


# --- helpers ----------------------------------------------------------------------------------------------------


def _out(a: np.ndarray) -> FloatOrArray:
    """Return a Python float for 0-d results, the array otherwise."""
    return float(a) if np.ndim(a) == 0 else a


def _positive(value: npt.ArrayLike, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(a) & (a > 0)):
        raise InvalidParameterError(f"{name} must be a positive finite length in metres, got {value!r}")
    return a


def _xi(double_support_fraction: float) -> float:
    xi = float(double_support_fraction)
    if not 0.0 <= xi < 0.5:
        raise InvalidParameterError(
            f"double_support_fraction ξ = {xi} must lie in [0, 0.5): it is the gait-cycle fraction of ONE "
            "double-support phase (two per cycle, ≈0.10 in normal walking), not the total double support"
        )
    return xi


def _domain(ok: np.ndarray, values: np.ndarray, bad: np.ndarray, invalid: OnInvalid, message: str) -> np.ndarray:
    """Apply a domain guard: raise naming the first offending value, or NaN the offending elements."""
    ok = np.broadcast_to(ok, np.shape(values))
    if np.all(ok):
        return values
    if invalid == "raise":
        first = np.broadcast_to(bad, np.shape(values))[~ok].flat[0]
        raise InvalidParameterError(message.format(bad=first))
    if invalid != "nan":
        raise InvalidParameterError(f"invalid must be 'raise' or 'nan', got {invalid!r}")
    return np.where(ok, values, np.nan)


# --- eqs. 1–3: roll factor, step length, rocker radius ------------------------------------------------------------


def roll_factor(
    step_length_m: npt.ArrayLike, foot_length_m: npt.ArrayLike, *, invalid: OnInvalid = "raise"
) -> FloatOrArray:
    """Roll factor ``ρ = 1 + f/(S_l − f) = S_l/(S_l − f)`` (Xiang eq. 2).

    Parameters
    ----------
    step_length_m : float or array
        Step length S_l [m] (one step, half a stride).
    foot_length_m : float or array
        Foot length f [m].
    invalid : {"raise", "nan"}
        What to do where ``S_l ≤ f`` (ρ ≤ 0 or infinite; outside the model, "small broken steps").

    Returns
    -------
    float or array
        ρ (> 1 inside the domain; ρ < 2 ⇔ S_l > 2f).
    """
    s = np.asarray(step_length_m, dtype=float)
    f = _positive(foot_length_m, "foot_length_m")
    ok = s > f
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = s / (s - f)
    return _out(
        _domain(
            ok, rho, s, invalid,
            "step length {bad:g} m is not longer than the foot length" + (f" {float(f):g} m" if f.ndim == 0 else "")
            + ": the roll-factor model (Xiang et al. 2023 eq. 2, ρ = S_l/(S_l − f)) needs S_l > f; a step no longer "
            "than the foot is classified as 'small broken steps' and has no model prediction. Check that both "
            "lengths are in metres and that the step length is one step "
            "(half a stride).",
        )
    )


def step_length(
    roll_factor: npt.ArrayLike, foot_length_m: npt.ArrayLike, *, invalid: OnInvalid = "raise"
) -> FloatOrArray:
    """Step length ``S_l = ρ f/(ρ − 1)`` [m] (Xiang eq. 3, the inverse of eq. 2); needs ρ > 1."""
    rho = np.asarray(roll_factor, dtype=float)
    f = _positive(foot_length_m, "foot_length_m")
    with np.errstate(divide="ignore", invalid="ignore"):
        s = rho * f / (rho - 1.0)
    return _out(
        _domain(rho > 1.0, s, rho, invalid,
                "roll factor ρ = {bad} must be > 1 for a step longer than the foot (Xiang eq. 3, S_l = ρf/(ρ − 1)); "
                "ρ in [0, 1] is unreachable and ρ → 1 means an infinitely long step")
    )


def gard_roll_factor(
    rocker_radius_m: npt.ArrayLike, leg_length_m: npt.ArrayLike, *, invalid: OnInvalid = "raise"
) -> FloatOrArray:
    """Gard's rocker roll factor ``ρ_G = L_V/L = 1/(1 − r/L)`` (Xiang eq. 1); needs 0 ≤ r < L."""
    r = np.asarray(rocker_radius_m, dtype=float)
    L = _positive(leg_length_m, "leg_length_m")
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = 1.0 / (1.0 - r / L)
    return _out(_domain((r >= 0) & (r < L), rho, r, invalid,
                        "rocker radius {bad} m must satisfy 0 ≤ r < leg length (Gard roll factor, Xiang eq. 1)"))


def equivalent_rocker_radius(roll_factor: npt.ArrayLike, leg_length_m: npt.ArrayLike, *,
                             invalid: OnInvalid = "raise") -> FloatOrArray:
    """Rocker radius with the same roll factor, ``r = L(1 − 1/ρ)`` [m] (eq. 1 inverted; = L f/S_l for Xiang's ρ)."""
    rho = np.asarray(roll_factor, dtype=float)
    L = _positive(leg_length_m, "leg_length_m")
    with np.errstate(divide="ignore", invalid="ignore"):
        r = L * (1.0 - 1.0 / rho)
    return _out(_domain(rho >= 1.0, r, rho, invalid, "roll factor ρ = {bad} must be ≥ 1 for a rocker radius ≥ 0"))


# --- eqs. 8–12: predicted gait parameters --------------------------------------------------------------------------


def pendulum_time_constant(leg_length_m: npt.ArrayLike) -> FloatOrArray:
    """``T_0 = √(L/g)`` [s], the paper's "inherent period" (a time constant; 0.30289 s for L = 0.9 m)."""
    return _out(np.sqrt(_positive(leg_length_m, "leg_length_m") / G))


def _dynamics_factor(rho: np.ndarray, dynamics: Dynamics, invalid: OnInvalid) -> np.ndarray:
    """``ω T_0``: √(2 − ρ) (printed eq. 8) or 1/√ρ (exact), with the domain guard."""
    with np.errstate(invalid="ignore", divide="ignore"):
        if dynamics == "printed":
            return _domain((rho > 1.0) & (rho < 2.0), np.sqrt(2.0 - rho), rho, invalid,
                           "roll factor ρ = {bad} is outside 1 < ρ < 2, where the printed (2 − ρ) dynamics of Xiang "
                           "eq. 8 have a real frequency (ρ ≥ 2 is 'inefficient walking', S_l ≤ 2f). Use "
                           "dynamics='exact' (1/ρ, valid for every ρ > 1) or invalid='nan'.")
        if dynamics == "exact":
            return _domain(rho > 1.0, 1.0 / np.sqrt(rho), rho, invalid,
                           "roll factor ρ = {bad} must be > 1 (a step longer than the foot)")
    raise InvalidParameterError(f"dynamics must be 'printed' (2 − ρ, Xiang eq. 8) or 'exact' (1/ρ), got {dynamics!r}")


def cadence_steps_per_s(
    roll_factor: npt.ArrayLike,
    leg_length_m: npt.ArrayLike,
    *,
    double_support_fraction: float = DEFAULT_DOUBLE_SUPPORT_FRACTION,
    dynamics: Dynamics = "printed",
    invalid: OnInvalid = "raise",
) -> FloatOrArray:
    """Predicted cadence ``N_C = (1 − 2ξ) ω T_0 / T_0`` [steps/s] (Xiang eq. 9, SPEC_NOTES §2.3 item 1: steps per
    SECOND; multiply by 60 for steps/min).

    ``ω T_0`` is √(2 − ρ) (printed, needs 1 < ρ < 2) or 1/√ρ (exact, ρ > 1). Single support lasts 1/ω, and the step
    time is that divided by (1 − 2ξ), ξ being ONE double-support phase as a fraction of the gait cycle.
    """
    rho = np.asarray(roll_factor, dtype=float)
    xi = _xi(double_support_fraction)
    t0 = pendulum_time_constant(leg_length_m)
    return _out((1.0 - 2.0 * xi) * _dynamics_factor(rho, dynamics, invalid) / t0)


def speed_m_s(
    roll_factor: npt.ArrayLike,
    foot_length_m: npt.ArrayLike,
    leg_length_m: npt.ArrayLike,
    *,
    double_support_fraction: float = DEFAULT_DOUBLE_SUPPORT_FRACTION,
    dynamics: Dynamics = "printed",
    invalid: OnInvalid = "raise",
) -> FloatOrArray:
    """Predicted speed ``V = S_l N_C = (1 − 2ξ)(f/T_0) ρ √(2 − ρ)/(ρ − 1)`` [m/s] (Xiang eq. 10 = eq. 3 × eq. 9,
    N_C in steps/s). Diverges as ρ → 1⁺."""
    s = step_length(roll_factor, foot_length_m, invalid=invalid)
    n = cadence_steps_per_s(roll_factor, leg_length_m, double_support_fraction=double_support_fraction,
                            dynamics=dynamics, invalid=invalid)
    return _out(np.asarray(s) * np.asarray(n))


def com_excursion_m(
    roll_factor: npt.ArrayLike,
    foot_length_m: npt.ArrayLike,
    leg_length_m: npt.ArrayLike,
    *,
    form: ExcursionForm = "eq12",
    invalid: OnInvalid = "raise",
) -> FloatOrArray:
    """Predicted vertical CoM excursion Δh [m].

    ``form="eq12"``: ``Δh = ρ f²/(8L(ρ − 1)²) = S_l²/(8ρL)`` (Xiang eq. 12, small-angle sagitta of the virtual-leg
    arc);
    ``form="exact_arc"``: ``ρL − √((ρL)² − S_l²/4)``, the exact sagitta (2–3 % larger; needs S_l/2 ≤ ρL).
    """
    rho = np.asarray(roll_factor, dtype=float)
    L = _positive(leg_length_m, "leg_length_m")
    s = np.asarray(step_length(rho, foot_length_m, invalid=invalid))
    radius = rho * L
    if form == "eq12":
        return _out(s**2 / (8.0 * radius))
    if form == "exact_arc":
        with np.errstate(invalid="ignore"):
            dh = radius - np.sqrt(radius**2 - s**2 / 4.0)
        return _out(_domain(~(s / 2.0 > radius), dh, rho, invalid,
                            "roll factor ρ = {bad}: the step is longer than the diameter of the virtual-leg arc "
                            "(S_l/2 > ρL), so the exact arc has no sagitta; use form='eq12'"))
    raise InvalidParameterError(f"form must be 'eq12' or 'exact_arc', got {form!r}")


@dataclass(frozen=True)
class RollFactorPrediction(Plottable):
    """Gait parameters the roll-factor model predicts (floats, or arrays of the shape of ``roll_factor``).

    Attributes
    ----------
    roll_factor : ρ (eq. 2).
    step_length_m : S_l (eq. 3).
    cadence_steps_per_s, cadence_steps_per_min : N_C (eq. 9, corrected unit) and 60·N_C.
    speed_m_s : V (eq. 10).
    com_excursion_m : Δh, eq. 12; com_excursion_exact_arc_m : the exact-arc Δh.
    equivalent_rocker_radius_m : r = L(1 − 1/ρ) (eq. 1 inverted).
    foot_length_m, leg_length_m, double_support_fraction, dynamics : the model parameters used.
    """

    __repr__ = short_repr

    roll_factor: FloatOrArray
    step_length_m: FloatOrArray
    cadence_steps_per_s: FloatOrArray
    cadence_steps_per_min: FloatOrArray
    speed_m_s: FloatOrArray
    com_excursion_m: FloatOrArray
    com_excursion_exact_arc_m: FloatOrArray
    equivalent_rocker_radius_m: FloatOrArray
    foot_length_m: float
    leg_length_m: float
    double_support_fraction: float
    dynamics: Dynamics

    def to_dict(self) -> dict[str, object]:
        """Plain dict (arrays as lists, NaN as None) for JSON."""
        return jsonable(asdict(self))

    def to_dataframe(self) -> pd.DataFrame:
        """One row per ρ: the predicted parameters (units in the column names) and the model parameters."""
        import pandas as pd

        cols = {k: np.atleast_1d(getattr(self, k)) for k in (
            "roll_factor", "step_length_m", "cadence_steps_per_s", "cadence_steps_per_min", "speed_m_s",
            "com_excursion_m", "com_excursion_exact_arc_m", "equivalent_rocker_radius_m")}
        n = len(cols["roll_factor"])
        return pd.DataFrame({k: np.broadcast_to(v, (n,)) for k, v in cols.items()}).assign(
            foot_length_m=self.foot_length_m, leg_length_m=self.leg_length_m,
            double_support_fraction=self.double_support_fraction, dynamics=self.dynamics)


def predict(
    roll_factor: npt.ArrayLike,
    foot_length_m: float,
    leg_length_m: float,
    *,
    double_support_fraction: float = DEFAULT_DOUBLE_SUPPORT_FRACTION,
    dynamics: Dynamics = "printed",
    invalid: OnInvalid = "raise",
) -> RollFactorPrediction:
    """All model predictions (eqs. 1, 3, 9, 10, 12 and the exact arc) for roll factor(s) ρ.

    With ``invalid="nan"`` every quantity is NaN where its own domain is left (e.g. cadence and speed for ρ ≥ 2 in the
    printed dynamics, while step length and Δh stay defined).
    """
    kw = dict(double_support_fraction=double_support_fraction, dynamics=dynamics, invalid=invalid)
    n = cadence_steps_per_s(roll_factor, leg_length_m, **kw)
    return RollFactorPrediction(
        roll_factor=_out(np.asarray(roll_factor, dtype=float)),
        step_length_m=step_length(roll_factor, foot_length_m, invalid=invalid),
        cadence_steps_per_s=n,
        cadence_steps_per_min=_out(60.0 * np.asarray(n)),
        speed_m_s=speed_m_s(roll_factor, foot_length_m, leg_length_m, **kw),
        com_excursion_m=com_excursion_m(roll_factor, foot_length_m, leg_length_m, invalid=invalid),
        com_excursion_exact_arc_m=com_excursion_m(roll_factor, foot_length_m, leg_length_m, form="exact_arc",
                                                  invalid=invalid),
        equivalent_rocker_radius_m=equivalent_rocker_radius(roll_factor, leg_length_m, invalid=invalid),
        foot_length_m=float(foot_length_m),
        leg_length_m=float(leg_length_m),
        double_support_fraction=_xi(double_support_fraction),
        dynamics=dynamics,
    )


# the inverse functions take parameters named like these functions
_speed, _excursion = speed_m_s, com_excursion_m


# --- inverse problem ----------------------------------------------------------------------------------------------


def _solve_branch(
    forward: Callable[[float], float],
    targets: npt.ArrayLike,
    rho_lo: float,
    rho_hi: float,
    what: str,
    invalid: OnInvalid,
) -> FloatOrArray:
    """Solve ``forward(ρ) = target`` for ρ in (rho_lo, rho_hi), where ``forward`` decreases strictly.

    Root finding (scipy ``brentq``) runs on q = 1/ρ ∈ (1/rho_hi, 1/rho_lo), a bounded bracket even for rho_hi = ∞.
    Targets outside the range of ``forward`` on the branch have no solution (raise or NaN).
    """
    eps = 1e-9
    q_lo = (1.0 / rho_hi) * (1.0 + eps) if np.isfinite(rho_hi) else 1e-9
    q_hi = (1.0 / rho_lo) * (1.0 - eps)
    f_min, f_max = forward(1.0 / q_lo), forward(1.0 / q_hi)
    t = np.asarray(targets, dtype=float)
    out = np.full(t.shape, np.nan)
    for idx, target in np.ndenumerate(t):
        if f_min < target < f_max:
            out[idx] = 1.0 / optimize.brentq(lambda q: forward(1.0 / q) - target, q_lo, q_hi, xtol=1e-15, rtol=1e-14)
    ok = np.isfinite(out)
    hi = "∞" if not np.isfinite(rho_hi) else f"{rho_hi:g}"
    return _out(_domain(ok, out, t, invalid,
                        f"no roll factor on the branch {rho_lo:.6g} < ρ < {hi} gives {what} = {{bad:.6g}}: on that "
                        f"branch the model covers ({f_min:.4g}, {f_max:.4g}) for these leg/foot lengths and options"))


def roll_factor_from_speed(
    speed_m_s: npt.ArrayLike,
    foot_length_m: float,
    leg_length_m: float,
    *,
    double_support_fraction: float = DEFAULT_DOUBLE_SUPPORT_FRACTION,
    dynamics: Dynamics = "printed",
    invalid: OnInvalid = "raise",
) -> FloatOrArray:
    """ρ whose eq.-10 speed equals ``speed_m_s`` (inverse problem, root finding).

    V(ρ) decreases strictly from ∞ (ρ → 1⁺) to 0 on the branch 1 < ρ < 2 (printed) or 1 < ρ < ∞ (exact), so every
    speed > 0 has exactly one solution; the solution is on the S_l > f branch (never the unreachable ρ < 1).
    """
    kw = dict(double_support_fraction=double_support_fraction, dynamics=dynamics)
    _positive(foot_length_m, "foot_length_m")

    def fwd(rho: float) -> float:
        return _speed(rho, foot_length_m, leg_length_m, **kw)

    hi = 2.0 if dynamics == "printed" else np.inf
    return _solve_branch(fwd, speed_m_s, 1.0, hi, "speed [m/s] (eq. 10)", invalid)


def roll_factor_from_cadence(
    cadence_steps_per_min: npt.ArrayLike,
    leg_length_m: float,
    *,
    double_support_fraction: float = DEFAULT_DOUBLE_SUPPORT_FRACTION,
    dynamics: Dynamics = "printed",
    invalid: OnInvalid = "raise",
) -> FloatOrArray:
    """ρ whose eq.-9 cadence equals ``cadence_steps_per_min`` (inverse problem, root finding).

    N_C(ρ) decreases strictly from (1 − 2ξ)/T_0 (ρ → 1⁺; 158.5 steps/min for L = 0.9 m, ξ = 0.1) to 0 on 1 < ρ < 2
    (printed) or 1 < ρ < ∞ (exact). Cadences at or above that ceiling have no solution. The cadence does not depend
    on the foot length.
    """
    kw = dict(double_support_fraction=double_support_fraction, dynamics=dynamics)

    def fwd(rho: float) -> float:
        return 60.0 * cadence_steps_per_s(rho, leg_length_m, **kw)

    hi = 2.0 if dynamics == "printed" else np.inf
    return _solve_branch(fwd, cadence_steps_per_min, 1.0, hi, "cadence [steps/min] (eq. 9 × 60)", invalid)


def roll_factor_from_com_excursion(
    com_excursion_m: npt.ArrayLike,
    foot_length_m: float,
    leg_length_m: float,
    *,
    form: ExcursionForm = "eq12",
    invalid: OnInvalid = "raise",
) -> FloatOrArray:
    """ρ whose CoM excursion (eq. 12 or exact arc) equals ``com_excursion_m`` (inverse problem, root finding).

    Δh is geometry (independent of the dynamics option) and decreases strictly in ρ: eq. 12 from ∞ (ρ → 1⁺) to 0
    (ρ → ∞), so every Δh > 0 has one solution with ρ > 1 (it may exceed 2, i.e. inefficient walking); the exact arc is
    defined for ρ ≥ 1 + f/(2L) and covers 0 < Δh < (1 + f/(2L))·L.
    """
    f = float(_positive(foot_length_m, "foot_length_m"))
    L = float(_positive(leg_length_m, "leg_length_m"))
    lo = 1.0 if form == "eq12" else 1.0 + f / (2.0 * L)

    def fwd(rho: float) -> float:
        return _excursion(rho, f, L, form=form)

    return _solve_branch(fwd, com_excursion_m, lo, np.inf, f"CoM excursion [m] ({form})", invalid)


# --- §2.3 walking styles and Table 1 ------------------------------------------------------------------------------


def classify_steps(step_length_m: npt.ArrayLike, foot_length_m: npt.ArrayLike) -> np.ndarray:
    """Walking style per step from ``r_s = S_l/f`` (Xiang §2.3 via SPEC_NOTES §2.3 item 4).

    ``r_s ≤ 1`` → "small_broken_steps" (the paper's ρ < 1); ``1 < r_s < 2`` → "inefficient" (ρ > 2);
    ``r_s ≥ 2`` → "inverted_pendulum" (1 < ρ ≤ 2; S_l = 2f exactly counts as inverted-pendulum walking).

    Returns
    -------
    array of str, the shape of the broadcast inputs. Raises InvalidParameterError for non-finite step lengths.
    """
    s = np.asarray(step_length_m, dtype=float)
    f = _positive(foot_length_m, "foot_length_m")
    if not np.all(np.isfinite(s)):
        raise InvalidParameterError("step lengths contain NaN or inf; drop the steps that could not be measured")
    r = s / f
    return np.select([r <= 1.0, r < 2.0], [STYLES[0], STYLES[1]], default=STYLES[2]).astype(str)


def style_shares(styles: Sequence[str] | np.ndarray) -> dict[WalkingStyle, float]:
    """Share (0–1) of each of the three styles among the given per-step labels (per trial)."""
    labels = np.asarray(styles, dtype=str)
    if labels.size == 0:
        raise InsufficientDataError("no steps to compute walking-style shares from")
    _check_labels(labels, "styles")
    return {s: float(np.mean(labels == s)) for s in STYLES}


def _check_labels(labels: np.ndarray, name: str) -> None:
    unknown = sorted(set(labels.tolist()) - set(STYLES))
    if unknown:
        raise InvalidParameterError(f"{name} contains unknown walking styles {unknown}; expected one of {STYLES}")


@dataclass(frozen=True)
class RecognitionResult:
    """Recognition accuracy and error rate per walking style (Xiang Table 1).

    Attributes
    ----------
    accuracy : style → share of the steps truly of that style that were labelled that style (NaN if none).
    error_rate : style → share of the steps truly of another style that were labelled this style (NaN if none).
    confusion : (3, 3) int array, rows = true style, columns = predicted style, in the order of ``STYLES``.
    n_true : style → number of steps truly of that style.
    """

    accuracy: Mapping[str, float]
    error_rate: Mapping[str, float]
    confusion: np.ndarray
    n_true: Mapping[str, int]

    def to_dict(self) -> dict[str, object]:
        return {"accuracy": dict(self.accuracy), "error_rate": dict(self.error_rate),
                "confusion": self.confusion.tolist(), "n_true": dict(self.n_true), "styles": list(STYLES)}


def recognition_accuracy(
    true_styles: Sequence[str] | np.ndarray, predicted_styles: Sequence[str] | np.ndarray
) -> RecognitionResult:
    """Per-style recognition accuracy and error rate over labelled steps (Xiang §3.3 and Table 1).

    Accuracy = correct / steps truly of the style; error rate = steps of other styles mistaken for this style / steps
    truly of other styles. With 100 steps per style this reading reproduces every row of Table 1 (e.g. subject 4: 99 %
    / 100 % / 96 % accuracy and an inefficient-walking error rate of 2.5 % = 5/200).
    """
    t = np.asarray(true_styles, dtype=str)
    p = np.asarray(predicted_styles, dtype=str)
    if t.shape != p.shape or t.ndim != 1:
        raise InvalidParameterError(
            f"true and predicted labels must be 1-D and equally long, got {t.shape} and {p.shape}"
        )
    _check_labels(t, "true_styles")
    _check_labels(p, "predicted_styles")
    confusion = np.array([[np.sum((t == a) & (p == b)) for b in STYLES] for a in STYLES], dtype=int)
    n_true = confusion.sum(axis=1)
    false_pos = confusion.sum(axis=0) - np.diag(confusion)
    n_other = n_true.sum() - n_true
    with np.errstate(invalid="ignore", divide="ignore"):
        acc = np.diag(confusion) / n_true
        err = false_pos / n_other
    return RecognitionResult(
        accuracy=dict(zip(STYLES, acc.tolist())),
        error_rate=dict(zip(STYLES, err.tolist())),
        confusion=confusion,
        n_true=dict(zip(STYLES, n_true.tolist())),
    )


# --- array-level step analysis ------------------------------------------------------------------------------------


def foot_length_from_markers(
    heel: npt.ArrayLike, toe: npt.ArrayLike, *, distance: Literal["horizontal", "3d"] = "horizontal"
) -> float:
    """Foot length [m]: median over frames of the heel-to-toe marker distance.

    ``distance="horizontal"`` (default; standing trials, foot flat): the x–y distance. ``distance="3d"`` (walking
    trials): the 3-D distance, which does not change as the foot tilts in swing (heel and toe markers sit on one rigid
    segment) and exceeds the flat-foot horizontal length only by Δz²/(2f) (< 1 mm for a 2 cm marker height
    difference). Frames where either marker is NaN are ignored. The foot length is only as good as the markers: a toe
    marker on the 2nd metatarsal head (plug-in gait TOE) gives the heel-to-forefoot length, shorter than the foot;
    give the measured foot length when it is known (the paper measured it directly).
    """
    h = np.asarray(heel, dtype=float)
    t = np.asarray(toe, dtype=float)
    if h.shape != t.shape or h.ndim != 2 or h.shape[1] != 3:
        raise InvalidParameterError(f"heel and toe must be (n, 3) arrays of equal shape, got {h.shape} and {t.shape}")
    if distance not in ("horizontal", "3d"):
        raise InvalidParameterError(f"distance must be 'horizontal' or '3d', got {distance!r}")
    d = np.hypot(t[:, 0] - h[:, 0], t[:, 1] - h[:, 1]) if distance == "horizontal" else np.linalg.norm(t - h, axis=1)
    d = d[np.isfinite(d)]
    if d.size == 0:
        raise MissingDataError("heel and toe markers have no frame in common; foot length cannot be derived — "
                               "give it explicitly (foot_length_m)")
    return float(np.median(d))


@dataclass(frozen=True)
class StepAnalysis:
    """Per-step measures of one trial (Xiang §3.3), one entry per step ending at a heel strike.

    Attributes
    ----------
    strike_time_s : time of the heel strike that ends the step [s].
    leading_foot : "left"/"right", the foot striking at ``strike_time_s``.
    step_length_m : heel-to-heel distance along x between consecutive strikes of opposite feet, plus
        belt speed × step time on a treadmill.
    step_time_s, cadence_steps_per_min (= 60/step time), speed_m_s (= step length/step time).
    roll_factor : eq. 2 per step, NaN where S_l ≤ f.
    style : walking style per step (:func:`classify_steps`).
    foot_length_m, belt_speed_m_s : inputs used.
    n_skipped : intervals between two strikes of the same foot (a missed strike) and steps of zero or negative
        length (standing, turning), not counted as steps.
    notes : hints for the user (e.g. steps shorter than the foot with no belt speed given).
    """

    __repr__ = short_repr

    strike_time_s: np.ndarray
    leading_foot: np.ndarray
    step_length_m: np.ndarray
    step_time_s: np.ndarray
    cadence_steps_per_min: np.ndarray
    speed_m_s: np.ndarray
    roll_factor: np.ndarray
    style: np.ndarray
    foot_length_m: float
    belt_speed_m_s: float
    n_skipped: int = 0
    notes: tuple[str, ...] = field(default=())

    @property
    def n_steps(self) -> int:
        return int(self.step_length_m.size)

    @property
    def median_roll_factor(self) -> float:
        """Median per-step ρ over steps inside the model domain (NaN if none)."""
        rho = self.roll_factor[np.isfinite(self.roll_factor)]
        return float(np.median(rho)) if rho.size else float("nan")

    @property
    def mean_cadence_steps_per_min(self) -> float:
        """Steps counted over the time they took, ×60 (the paper's counting definition)."""
        return float(60.0 * self.n_steps / np.sum(self.step_time_s))

    @property
    def mean_speed_m_s(self) -> float:
        """Total step length over total step time."""
        return float(np.sum(self.step_length_m) / np.sum(self.step_time_s))

    def style_shares(self) -> dict[WalkingStyle, float]:
        return style_shares(self.style)

    def to_dataframe(self) -> pd.DataFrame:
        """One row per step."""
        import pandas as pd

        cols = ("strike_time_s", "leading_foot", "step_length_m", "step_time_s", "cadence_steps_per_min",
                "speed_m_s", "roll_factor", "style")
        return pd.DataFrame({c: getattr(self, c) for c in cols})

    def to_dict(self) -> dict[str, object]:
        d = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in asdict(self).items()}
        d.update(median_roll_factor=self.median_roll_factor, style_shares=self.style_shares(),
                 mean_cadence_steps_per_min=self.mean_cadence_steps_per_min, mean_speed_m_s=self.mean_speed_m_s)
        return d


def analyse_steps(
    left_strike_times_s: npt.ArrayLike,
    left_heel_x_m: npt.ArrayLike,
    right_strike_times_s: npt.ArrayLike,
    right_heel_x_m: npt.ArrayLike,
    *,
    foot_length_m: float,
    belt_speed_m_s: float = 0.0,
) -> StepAnalysis:
    """Per-step step length, step time, cadence, speed, ρ and style from the heel strikes of both feet.

    Parameters
    ----------
    left_strike_times_s, right_strike_times_s : (k,) arrays
        Heel-strike times of each foot [s] (e.g. the heel marker's lowest point, Xiang §3.3).
    left_heel_x_m, right_heel_x_m : (k,) arrays
        Fore-aft (lab x, walking direction) heel-marker position at each of those strikes [m].
    foot_length_m : float
        f [m], given or from :func:`foot_length_from_markers`.
    belt_speed_m_s : float
        Treadmill belt speed [m/s] (belt moving in −x); 0 overground. Step length = Δx_heel + belt speed × step time,
        i.e. the heel-to-heel distance in the belt's frame.

    Notes
    -----
    All strikes are merged in time order; each interval between strikes of opposite feet is one step, ending at the
    later strike. Intervals between two strikes of the same foot (a missed strike) are skipped and counted, and so
    are steps of zero or negative length (standing, turning; they are not a walking style); strikes with a NaN time
    or heel position are dropped first (so they show up as skipped intervals).
    """
    f = float(_positive(foot_length_m, "foot_length_m"))
    v = float(belt_speed_m_s)
    if not np.isfinite(v) or v < 0:
        raise InvalidParameterError(f"belt_speed_m_s must be ≥ 0 (belt moving backwards, −x), got {belt_speed_m_s!r}")
    parts = []
    feet = (("left", left_strike_times_s, left_heel_x_m), ("right", right_strike_times_s, right_heel_x_m))
    for side, times, xs in feet:
        t = np.asarray(times, dtype=float).ravel()
        x = np.asarray(xs, dtype=float).ravel()
        if t.shape != x.shape:
            raise InvalidParameterError(f"{side}: {t.size} strike times but {x.size} heel positions")
        parts.append((t, x, np.full(t.size, side)))
    t = np.concatenate([p[0] for p in parts])
    x = np.concatenate([p[1] for p in parts])
    foot = np.concatenate([p[2] for p in parts])
    keep = np.isfinite(t) & np.isfinite(x)
    order = np.argsort(t[keep], kind="stable")
    t, x, foot = t[keep][order], x[keep][order], foot[keep][order]
    alternate = foot[1:] != foot[:-1]
    if not np.any(alternate):
        raise InsufficientDataError("need heel strikes of both feet in alternation to form at least one step; "
                                    f"got {np.sum(foot == 'left')} left and {np.sum(foot == 'right')} right strikes")
    dt = np.diff(t)[alternate]
    length = np.diff(x)[alternate] + v * dt
    ends, leading = t[1:][alternate], foot[1:][alternate]
    if np.median(length) <= 0:
        raise InvalidParameterError(
            f"median step length {np.median(length):.3f} m is not positive: the heel positions must be along the "
            "walking direction (+x); on a treadmill give belt_speed_m_s"
        )
    notes = []
    moving = length > 0  # a step of zero or negative length (standing, turning, stepping back) is not walking
    if not np.all(moving):
        notes.append(f"{int(np.sum(~moving))} step(s) of zero or negative length (standing, turning) skipped")
        dt, length, ends, leading = dt[moving], length[moving], ends[moving], leading[moving]
    if v == 0.0 and np.median(length) <= f:
        notes.append(f"median step length {np.median(length):.3f} m is not longer than the foot ({f:.3f} m): small "
                     "broken steps, or a treadmill recording analysed without belt_speed_m_s")
    return StepAnalysis(
        strike_time_s=ends,
        leading_foot=leading,
        step_length_m=length,
        step_time_s=dt,
        cadence_steps_per_min=60.0 / dt,
        speed_m_s=length / dt,
        roll_factor=np.asarray(roll_factor(length, f, invalid="nan"), dtype=float),
        style=classify_steps(length, f),
        foot_length_m=f,
        belt_speed_m_s=v,
        n_skipped=int(np.sum(~alternate)) + int(np.sum(~moving)),
        notes=tuple(notes),
    )


# --- sagittal joint angles and characteristic points (Fig. 3, Figs. 7–9) -------------------------------------------


@dataclass(frozen=True)
class SagittalAngles:
    """Sagittal joint angles [deg] per frame; see :func:`sagittal_joint_angles` for the definitions."""

    hip_deg: np.ndarray
    knee_deg: np.ndarray
    ankle_deg: np.ndarray


def _inclination(proximal: np.ndarray, distal: np.ndarray) -> np.ndarray:
    """Angle [rad] in the x–z plane of a segment from the downward vertical; positive when the distal end is ahead."""
    return np.arctan2(distal[:, 0] - proximal[:, 0], proximal[:, 2] - distal[:, 2])


def sagittal_joint_angles(
    hip: npt.ArrayLike,
    knee: npt.ArrayLike,
    ankle: npt.ArrayLike,
    heel: npt.ArrayLike,
    toe: npt.ArrayLike,
    *,
    asis: npt.ArrayLike | None = None,
    psis: npt.ArrayLike | None = None,
) -> SagittalAngles:
    """Sagittal hip, knee and ankle angles of one leg from (n, 3) joint-centre/marker arrays (lab frame, x forward).

    Segments are projected on the sagittal (x–z) plane; lateral (y) offsets are ignored.

    * thigh: hip joint centre → knee joint centre; shank: knee → ankle joint centre; foot: heel marker → toe marker;
      pelvis (optional): mid-PSIS → mid-ASIS (pass the midpoints of the left/right markers).
    * hip flexion = thigh inclination (knee ahead of hip > 0) + anterior pelvic tilt (PSIS above ASIS > 0); without
      pelvis markers the pelvis is taken as level, i.e. the hip angle is the thigh angle from the vertical.
    * knee flexion = thigh inclination − shank inclination (0 for a straight leg, > 0 flexed).
    * ankle dorsiflexion = foot (heel→toe) elevation above horizontal − shank inclination: 0 when the shank is
      perpendicular to the heel–toe line, > 0 dorsiflexion. The heel–toe line need not be parallel to the sole;
      subtract a standing-trial value for an anatomical zero.

    These are planar angles, close to but not identical with plug-in gait's YXZ Cardan angles used by the paper.
    """
    given = dict(hip=hip, knee=knee, ankle=ankle, heel=heel, toe=toe)
    arrs = {n: np.asarray(a, dtype=float) for n, a in given.items()}
    shape = arrs["hip"].shape
    for name, a in arrs.items():
        if a.ndim != 2 or a.shape[1] != 3 or a.shape != shape:
            raise InvalidParameterError(f"{name} must be an (n, 3) array like hip {shape}, got {a.shape}")
    thigh = _inclination(arrs["hip"], arrs["knee"])
    shank = _inclination(arrs["knee"], arrs["ankle"])
    foot_vec = arrs["toe"] - arrs["heel"]
    foot = np.arctan2(foot_vec[:, 2], foot_vec[:, 0])
    tilt = np.zeros_like(thigh)
    if (asis is None) != (psis is None):
        raise InvalidParameterError("give both asis and psis (mid-points) for the pelvis, or neither")
    if asis is not None:
        a, p = np.asarray(asis, dtype=float), np.asarray(psis, dtype=float)
        tilt = np.arctan2(p[:, 2] - a[:, 2], a[:, 0] - p[:, 0])
    return SagittalAngles(hip_deg=np.degrees(thigh + tilt), knee_deg=np.degrees(thigh - shank),
                          ankle_deg=np.degrees(foot - shank))


CHARACTERISTIC_POINTS: tuple[str, ...] = (
    "Hmax", "Hmin", "Hspan", "Kmax1", "Kmax2", "Amax1", "Amin1", "Amax2", "Amin2"
)

DEFAULT_WINDOWS: Mapping[str, tuple[str, str, float, float]] = {
    # name: (joint, "max"|"min", window start %, window end %); 0 % = heel strike, 100 % = next heel strike
    "Hmax": ("hip", "max", 0.0, 100.0),     # peak flexion of the thigh (terminal swing)
    "Hmin": ("hip", "min", 0.0, 100.0),     # peak extension of the thigh (terminal stance)
    "Kmax1": ("knee", "max", 0.0, 35.0),    # stance (loading-response) flexion peak, shock absorption
    "Kmax2": ("knee", "max", 50.0, 90.0),   # swing flexion peak, foot clearance
    "Amax1": ("ankle", "max", 0.0, 5.0),    # dorsiflexion at heel strike
    "Amin1": ("ankle", "min", 0.0, 20.0),   # plantar flexion at flat foot
    "Amax2": ("ankle", "max", 20.0, 55.0),  # dorsiflexion at heel-off
    "Amin2": ("ankle", "min", 50.0, 75.0),  # plantar flexion at toe-off
}
"""Search windows for the Fig. 3 characteristic points (a library choice; the paper only names the points)."""


@dataclass(frozen=True)
class CharacteristicPoints:
    """Fig. 3 characteristic points of one time-normalised gait cycle.

    Attributes
    ----------
    values_deg : name → angle [deg] (names in ``CHARACTERISTIC_POINTS``; Hspan = Hmax − Hmin, Fig. 7D).
    phase_percent : name → where in the cycle (0–100 %) the point lies (Hspan omitted).
    """

    values_deg: Mapping[str, float]
    phase_percent: Mapping[str, float]

    def to_dict(self) -> dict[str, object]:
        return {"values_deg": dict(self.values_deg), "phase_percent": dict(self.phase_percent)}


def characteristic_points(
    hip_deg: npt.ArrayLike,
    knee_deg: npt.ArrayLike,
    ankle_deg: npt.ArrayLike,
    *,
    windows: Mapping[str, tuple[str, str, float, float]] = DEFAULT_WINDOWS,
) -> CharacteristicPoints:
    """Hmax, Hmin, Kmax1, Kmax2, Amax1, Amin1, Amax2, Amin2 (Xiang Fig. 3) and Hspan of one cycle.

    Each input is one cycle sampled evenly from heel strike (first sample, 0 %) to the next heel strike of the same
    foot (last sample, 100 %). Each point is the max or min of its joint angle within its window of ``windows``
    (defaults in ``DEFAULT_WINDOWS``).
    """
    curves = {"hip": np.asarray(hip_deg, dtype=float), "knee": np.asarray(knee_deg, dtype=float),
              "ankle": np.asarray(ankle_deg, dtype=float)}
    n = curves["hip"].size
    for name, c in curves.items():
        if c.ndim != 1 or c.size != n or n < 21:
            raise InvalidParameterError(f"{name}_deg must be one time-normalised cycle (≥ 21 samples, all joints the "
                                        f"same length); got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            raise MissingDataError(
                f"{name}_deg contains NaN; fill or drop the cycle before taking characteristic points"
            )
    phase = np.linspace(0.0, 100.0, n)
    values: dict[str, float] = {}
    where: dict[str, float] = {}
    for name, (joint, kind, start, end) in windows.items():
        idx = np.flatnonzero((phase >= start) & (phase <= end))
        seg = curves[joint][idx]
        i = idx[np.argmax(seg) if kind == "max" else np.argmin(seg)]
        values[name], where[name] = float(curves[joint][i]), float(phase[i])
    if "Hmax" in values and "Hmin" in values:
        values["Hspan"] = values["Hmax"] - values["Hmin"]
    return CharacteristicPoints(values_deg=values, phase_percent=where)


@dataclass(frozen=True)
class RollFactorRegression:
    """Least-squares line ``value = slope·ρ + intercept`` with R² (Xiang Figs. 7–9; scipy.stats.linregress)."""

    slope: float
    intercept: float
    r_squared: float
    p_value: float
    slope_stderr: float
    n: int

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def regress_on_roll_factor(roll_factors: npt.ArrayLike, values: npt.ArrayLike) -> RollFactorRegression:
    """Linear regression of ``values`` on ρ with R² = 1 − RSS/TSS (Xiang §3.4); NaN pairs are dropped."""
    x = np.asarray(roll_factors, dtype=float).ravel()
    y = np.asarray(values, dtype=float).ravel()
    if x.shape != y.shape:
        raise InvalidParameterError(f"{x.size} roll factors but {y.size} values")
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.ptp(x[ok]) == 0:
        raise InsufficientDataError(f"need ≥ 3 trials with distinct roll factors for a regression, got {ok.sum()}")
    res = stats.linregress(x[ok], y[ok])
    return RollFactorRegression(
        slope=float(res.slope), intercept=float(res.intercept), r_squared=float(res.rvalue**2),
        p_value=float(res.pvalue), slope_stderr=float(res.stderr), n=int(ok.sum()),
    )


def regress_characteristic_points(
    roll_factors: npt.ArrayLike, points: Sequence[CharacteristicPoints]
) -> dict[str, RollFactorRegression]:
    """Regress every characteristic point on ρ over a set of trials (one ρ and one CharacteristicPoints each)."""
    rho = np.asarray(roll_factors, dtype=float).ravel()
    if rho.size != len(points):
        raise InvalidParameterError(f"{rho.size} roll factors but {len(points)} sets of characteristic points")
    names = [n for n in CHARACTERISTIC_POINTS if all(n in p.values_deg for p in points)]
    return {n: regress_on_roll_factor(rho, [p.values_deg[n] for p in points]) for n in names}
