"""Xiang et al. 2023 equations: the roll factor and rocker radius (eqs. 1–3), the gait parameters the arced-foot
pendulum predicts (eqs. 8–12), and the inverse problem (ρ from a measured speed, cadence or CoM excursion)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt
from scipy import optimize

from gaitmodels._repr import short_repr
from gaitmodels._result import Plottable, jsonable
from gaitmodels.constants import G
from gaitmodels.errors import InvalidParameterError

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
