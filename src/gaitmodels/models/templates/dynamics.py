"""B-SLIP and VPP template dynamics of Kelly & Wensing 2024, written once as CasADi SX functions.

Implements eqs. 1–7 of Kelly & Wensing (2024), PLOS ONE 19:e0313156, with the corrections of SPEC_NOTES §3.1:

- eq. 1: ``F_s,i = 1000·k_i (ℓ0 − ℓ_i)`` [N], k_i a state in kN/m (SPEC_NOTES §5: the authors' scaling).
- eq. 2: hip ``x_h = x − r_h sin φ``, ``z_h = z − r_h cos φ`` (VPP); the hip is the CoM for the B-SLIP.
- eq. 3: ``sin θ_i = (x_h − p_i)/ℓ_i``, ``cos θ_i = z_h/ℓ_i``; θ from the vertical, positive when the foot→hip vector
  tilts from +z toward +x (a leading leg at touchdown has θ < 0).
- eq. 4: B-SLIP state ``[x, z, ẋ, ż, k_A, k_B]``; the stiffness rates ``k̇`` [kN/m/s] are the control.
- eq. 5: ``τ_i = F_s,i ℓ_i tan β_i``, ``tan β_i = R sin ψ_i/(ℓ_i + R cos ψ_i)``, ``R = r_h + r_VP``, with the
  **corrected** ``ψ_i = θ_i − φ`` (the printed ``θ_i + φ`` is kept as the option ``psi="theta+phi"``).
- eq. 6: ``F_x = F_s sin θ − (τ/ℓ) cos θ``, ``F_z = F_s cos θ + (τ/ℓ) sin θ`` (the middle form; its right-most printed
  F_z has a sign typo, corrected to ``+τ(x_h − p)/ℓ²``, which is what this is).
- eq. 7: VPP state ``[x, z, φ, ẋ, ż, φ̇, k_A, k_B]`` (the printed state omits ẋ, ż) and
  ``φ̈ = Σ_i (τ_i − F_x,i r_h cos φ + F_z,i r_h sin φ)/J``.

No atan2 enters the forces: sin/cos ψ follow from sin/cos θ = (dx, z_h)/ℓ and φ by angle addition, and eq. 6 is
evaluated as ``F = F_s/ℓ · (dx − z_h tan β, z_h + dx tan β)`` — the same values with fewer operations, so the fit's
Hessian is ~25% smaller (θ itself is still reported by :func:`leg_function`). The per-node functions get a CSE pass.

Legs are labelled physically, A and B (not rear/front), so every state is continuous over the four phases
DS1 → SS1 → DS2 → SS2. A *support* names the legs in stance: ``"AB"`` (double support), ``"A"`` or ``"B"``.

Every function here takes the same four kinds of input, so a trajectory optimiser can pass SX/MX symbols and the
forward simulator plain numbers: the state ``s``, the stiffness rates ``kdot`` (2,) [kN/m/s], the foot positions
``feet = (p_A, p_B)`` (2,) [m] and the parameter vector ``par`` (6,) in the order :data:`PARAM_NAMES` (built by
:meth:`TemplateParams.vector`, which picks r_VP for the support). Swing legs contribute no force.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Literal

import casadi as ca
import numpy as np

from gaitmodels.constants import G
from gaitmodels.errors import InvalidParameterError
from gaitmodels.models.templates.variants import BODIES, MODEL_NAMES

ModelName = Literal["bslip", "vpp"]
Support = Literal["A", "B", "AB"]
PsiConvention = Literal["theta-phi", "theta+phi"]

MODELS: tuple[str, ...] = MODEL_NAMES
SUPPORTS: tuple[str, ...] = ("AB", "A", "B")
LEGS: tuple[str, ...] = ("A", "B")

STATE_NAMES: dict[str, tuple[str, ...]] = {b.name: b.states for b in BODIES}
"""State layout per model (:data:`.variants.BODIES`); stiffness entries in kN/m, everything else SI."""

PARAM_NAMES: tuple[str, ...] = ("mass_kg", "rest_length_m", "hip_offset_m", "vp_radius_m", "inertia_kg_m2", "g")
"""Order of the parameter vector ``par`` every CasADi function takes."""

LEG_OUTPUTS: tuple[str, ...] = ("hip", "leg_length", "leg_angle", "spring_force", "hip_torque", "grf_x", "grf_z")
"""Outputs of :func:`leg_function`: hip (x_h, z_h), then per leg (A, B) ℓ, θ, F_s, τ, F_x, F_z (SI units)."""

KN = 1000.0  # N/m per kN/m


@dataclass(frozen=True)
class TemplateParams:
    """Physical parameters of the B-SLIP/VPP templates; defaults are Kelly & Wensing 2024 Table 1.

    Attributes
    ----------
    mass_kg : float
        Body mass m (the subject's; no default).
    rest_length_m : float
        Leg rest length ℓ0 (a decision variable in the fit; fixed here for simulation).
    hip_offset_m : float
        r_h, CoM-to-hip distance along the trunk (VPP only); Table 1: 0.1 m.
    vp_ds_m, vp_ss_m : float
        r_VP, CoM-to-virtual-pivot distance in double and single support (VPP only); Table 1: 0 and 0.25 m.
    inertia_kg_m2 : float
        Trunk moment of inertia J about the CoM (VPP only); Table 1: 4.58 kg m².
    g : float
        Gravitational acceleration [m/s²]; Table 1: 9.81.
    """

    mass_kg: float
    rest_length_m: float
    hip_offset_m: float = 0.1
    vp_ds_m: float = 0.0
    vp_ss_m: float = 0.25
    inertia_kg_m2: float = 4.58
    g: float = G

    def __post_init__(self) -> None:
        for name in ("mass_kg", "rest_length_m", "inertia_kg_m2", "g"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise InvalidParameterError(f"TemplateParams.{name} must be a positive number, got {value!r}")
        for name in ("hip_offset_m", "vp_ds_m", "vp_ss_m"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise InvalidParameterError(f"TemplateParams.{name} must be a non-negative number, got {value!r}")

    def vp_radius_m(self, support: Support) -> float:
        """r_VP for a support: ``vp_ds_m`` in double support, ``vp_ss_m`` in single support."""
        return self.vp_ds_m if _check_support(support) == "AB" else self.vp_ss_m

    def vector(self, support: Support) -> np.ndarray:
        """Parameter vector ``par`` (order :data:`PARAM_NAMES`) for a support."""
        return np.array(
            [self.mass_kg, self.rest_length_m, self.hip_offset_m, self.vp_radius_m(support), self.inertia_kg_m2,
             self.g]
        )


def _check_model(model: str) -> str:
    if model not in MODELS:
        raise InvalidParameterError(f"template model must be one of {MODELS}, got {model!r}")
    return model


def _check_support(support: str) -> str:
    if support not in SUPPORTS:
        raise InvalidParameterError(f"support must be one of {SUPPORTS} (legs in stance), got {support!r}")
    return support


def _check_psi(psi: str) -> str:
    if psi not in ("theta-phi", "theta+phi"):
        raise InvalidParameterError(
            f"psi convention must be 'theta-phi' (corrected) or 'theta+phi' (printed), got {psi!r}")
    return psi


def state_size(model: ModelName) -> int:
    """Number of states of a model (6 for the B-SLIP, 8 for the VPP)."""
    return len(STATE_NAMES[_check_model(model)])


def hip_position(model: ModelName, s: Any, par: Any) -> tuple[Any, Any]:
    """Hip position (x_h, z_h), eq. 2; the CoM itself for the B-SLIP. Works on SX, MX, DM and numpy."""
    if _check_model(model) == "bslip":
        return s[0], s[1]
    r_h = par[2]
    return s[0] - r_h * ca.sin(s[2]), s[1] - r_h * ca.cos(s[2])


def single_leg(
    x_h: Any, z_h: Any, phi: Any, foot_x: Any, k_kn_per_m: Any, par: Any, *, vpp: bool,
    psi: PsiConvention = "theta-phi",
) -> dict[str, Any]:
    """Force of one stance leg, eqs. 1, 3, 5, 6 (symbolic-safe: only CasADi operations).

    Parameters
    ----------
    x_h, z_h : hip position [m]; phi : trunk angle [rad] (ignored for the B-SLIP); foot_x : foot position p [m];
    k_kn_per_m : leg stiffness [kN/m]; par : parameter vector (:data:`PARAM_NAMES`).
    vpp : bool
        Add the VPP hip torque (eq. 5) and its normal force (eq. 6); False gives the B-SLIP force (eq. 3).
    psi : {"theta-phi", "theta+phi"}
        ψ of eq. 5: corrected θ − φ (SPEC_NOTES §3.1, default) or the paper's printed θ + φ.

    Returns
    -------
    dict with ``leg_length`` ℓ, ``leg_angle`` θ, ``spring_force`` F_s (compression positive), ``hip_torque`` τ,
    ``grf_x`` F_x and ``grf_z`` F_z (force of the ground on the leg, N).
    """
    dx = x_h - foot_x
    ell_sq = dx**2 + z_h**2
    ell = ca.sqrt(ell_sq)
    f_s = KN * k_kn_per_m * (par[1] - ell)
    f_per_ell = f_s / ell  # F_s/ℓ: (F_s sin θ, F_s cos θ) = F_s/ℓ · (dx, z_h), sin θ = dx/ℓ, cos θ = z_h/ℓ (eq. 3)
    if vpp:
        # eq. 5 without atan2: ℓ sin ψ, ℓ cos ψ by angle addition from sin θ, cos θ, so
        # tan β = R sin ψ/(ℓ + R cos ψ) = R (ℓ sin ψ)/(ℓ² + R ℓ cos ψ), τ = F_s ℓ tan β, and eq. 6 becomes
        # F = F_s/ℓ · (dx − z_h tan β, z_h + dx tan β): the same values with fewer operations (smaller derivatives)
        sin_p, cos_p = ca.sin(phi), ca.cos(phi)
        if _check_psi(psi) == "theta-phi":
            ell_sin, ell_cos = dx * cos_p - z_h * sin_p, z_h * cos_p + dx * sin_p
        else:
            ell_sin, ell_cos = dx * cos_p + z_h * sin_p, z_h * cos_p - dx * sin_p
        radius = par[2] + par[3]
        tan_b = radius * ell_sin / (ell_sq + radius * ell_cos)
        tau = f_s * ell * tan_b
        grf_x, grf_z = f_per_ell * (dx - z_h * tan_b), f_per_ell * (z_h + dx * tan_b)
    else:  # B-SLIP: the original F_s sin θ, F_s cos θ (bit-identical to the periodic-gait solutions built on it)
        tau = 0 * f_s
        grf_x, grf_z = f_s * (dx / ell), f_s * (z_h / ell)
    return {
        "leg_length": ell,
        "leg_angle": ca.atan2(dx, z_h),  # reported only; the forces above do not use it
        "spring_force": f_s,
        "hip_torque": tau,
        "grf_x": grf_x,
        "grf_z": grf_z,
    }


def leg_expressions(model: ModelName, support: Support, s: Any, feet: Any, par: Any,
                    psi: PsiConvention = "theta-phi") -> dict[str, Any]:
    """Hip position and per-leg (A, B) geometry and forces for a support, as CasADi column vectors.

    Swing legs get their geometric length and angle but zero forces. Keys are :data:`LEG_OUTPUTS`.
    """
    vpp = _check_model(model) == "vpp"
    stance = _check_support(support)
    x_h, z_h = hip_position(model, s, par)
    phi = s[2] if vpp else 0
    k_index = state_size(model) - 2
    out: dict[str, list[Any]] = {key: [] for key in LEG_OUTPUTS[1:]}
    for i, leg in enumerate(LEGS):
        legs = single_leg(x_h, z_h, phi, feet[i], s[k_index + i], par, vpp=vpp, psi=psi)
        on = 1.0 if leg in stance else 0.0
        for key in out:
            out[key].append(legs[key] if key in ("leg_length", "leg_angle") else on * legs[key])
    result = {key: ca.vertcat(*values) for key, values in out.items()}
    result["hip"] = ca.vertcat(x_h, z_h)
    return result


def dynamics_expression(model: ModelName, support: Support, s: Any, kdot: Any, feet: Any, par: Any,
                        psi: PsiConvention = "theta-phi") -> Any:
    """State derivative ``ṡ``, eq. 4 (B-SLIP) or eq. 7 (VPP), for a support; symbolic-safe."""
    legs = leg_expressions(model, support, s, feet, par, psi)
    m, g = par[0], par[5]
    acc_x = ca.sum1(legs["grf_x"]) / m
    acc_z = ca.sum1(legs["grf_z"]) / m - g
    if model == "bslip":
        return ca.vertcat(s[2], s[3], acc_x, acc_z, kdot[0], kdot[1])
    phi, r_h = s[2], par[2]
    moment = ca.sum1(legs["hip_torque"] - legs["grf_x"] * r_h * ca.cos(phi) + legs["grf_z"] * r_h * ca.sin(phi))
    return ca.vertcat(s[3], s[4], s[5], acc_x, acc_z, moment / par[4], kdot[0], kdot[1])


def energy_expression(model: ModelName, support: Support, s: Any, feet: Any, par: Any) -> Any:
    """Mechanical energy [J]: kinetic (incl. ½Jφ̇² for the VPP) + m g z + Σ_stance ½ k (ℓ0 − ℓ)².

    Conserved by the constant-stiffness B-SLIP; the VPP hip torque does work, so not for the VPP.
    """
    legs = leg_expressions(model, support, s, feet, par)
    m, g = par[0], par[5]
    n = state_size(model)
    vx, vz = (s[2], s[3]) if model == "bslip" else (s[3], s[4])
    energy = 0.5 * m * (vx**2 + vz**2) + m * g * s[1]
    if model == "vpp":
        energy = energy + 0.5 * par[4] * s[5] ** 2
    for i, leg in enumerate(LEGS):
        if leg in support:
            energy = energy + 0.5 * KN * s[n - 2 + i] * (par[1] - legs["leg_length"][i]) ** 2
    return energy


def _symbols(model: str) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    return (ca.SX.sym("s", state_size(model)), ca.SX.sym("kdot", 2), ca.SX.sym("feet", 2),
            ca.SX.sym("par", len(PARAM_NAMES)))


@lru_cache(maxsize=None)
def dynamics_function(model: ModelName, support: Support, psi: PsiConvention = "theta-phi") -> ca.Function:
    """``ṡ = f(s, kdot, feet, par)`` as a ``casadi.Function`` (eq. 4 or 7); cached per (model, support, psi).

    Call it with SX/MX symbols inside an NLP or with numbers in the simulator; it evaluates column-wise when given
    ``(n, N)`` inputs.
    """
    s, kdot, feet, par = _symbols(_check_model(model))
    rhs = ca.cse(dynamics_expression(model, _check_support(support), s, kdot, feet, par, _check_psi(psi)))
    return ca.Function(f"{model}_{support}_dynamics", [s, kdot, feet, par], [rhs],
                       ["s", "kdot", "feet", "par"], ["sdot"])


@lru_cache(maxsize=None)
def leg_function(model: ModelName, support: Support, psi: PsiConvention = "theta-phi") -> ca.Function:
    """Per-leg outputs ``f(s, feet, par) -> (hip, leg_length, leg_angle, spring_force, hip_torque, grf_x, grf_z)``.

    ``hip`` is (2,) [m]; every other output is (2,) for legs (A, B). See :data:`LEG_OUTPUTS`.
    """
    s, _, feet, par = _symbols(_check_model(model))
    out = leg_expressions(model, _check_support(support), s, feet, par, _check_psi(psi))
    return ca.Function(f"{model}_{support}_legs", [s, feet, par], [out[key] for key in LEG_OUTPUTS],
                       ["s", "feet", "par"], list(LEG_OUTPUTS))


@lru_cache(maxsize=None)
def energy_function(model: ModelName, support: Support) -> ca.Function:
    """Mechanical energy ``E = f(s, feet, par)`` [J] (see :func:`energy_expression`)."""
    s, _, feet, par = _symbols(_check_model(model))
    energy = energy_expression(model, _check_support(support), s, feet, par)
    return ca.Function(f"{model}_{support}_energy", [s, feet, par], [energy], ["s", "feet", "par"], ["energy"])
