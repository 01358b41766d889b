"""Direct-collocation transcription of the Kelly & Wensing 2024 template fit (§2.4, the optimisation problem).

One gait cycle from heel strike of leg A, four phases DS1 (A leading) → SS1 (on A) → DS2 (B leading) → SS2 (on B),
each on normalised time τ ∈ [0, 1] scaled by its duration variable t_f,p, with N Radau elements of d points
(25 × 4 by default, as the paper and the authors' code). The dynamics are :func:`~.dynamics.dynamics_function`
(eqs. 1–7 with the SPEC_NOTES §3.1 corrections). Objective (paper eq. 8): ``Σ_j w_j ‖y_j − y_hum(t_j)‖²`` with
``y = (x, z)`` of the CoM and the human Fourier fits evaluated at the absolute time t_j since heel strike;
``w_j = α·h_p b_m + (1 − α)·b_m/N`` — α = 1 the SPEC_NOTES §3.3 item 3 quadrature weights in absolute time
(∫‖e‖² dt, m²·s, default), α = 0 the authors' normalised-time weighting (SPEC_NOTES §5).

Constraints (paper §2.4, SPEC_NOTES §3.3 items 7, 8, 10 and §5 where the paper is silent):

- collocation of the dynamics and continuity of every state across elements and phases, except the stiffness of
  leg B at its touchdown (start of DS2), a fresh decision variable in the varying variant (§3.3 item 8);
- the stiffness states are not collocated: with k̇ constant per element, k is linear in time inside an element, which
  the Radau polynomial reproduces exactly, so k is written in closed form, ``k(τ_m) = k_e + h τ_m k̇_e`` from its
  value ``k_e`` at the element start (a decision variable, continuity ``k_{e+1} = k_e + h k̇_e``), and k is bounded
  at the element boundaries (equivalent, k being linear in between). A swing leg carries no stiffness variable; the
  constant variant keeps k_e with ``k_{e+1} = k_e`` (one stiffness per leg). Same NLP and optimum, ~18–23% fewer
  variables and equations, ~25% fewer IPOPT iterations on the real cycles (VPP varying 36 → 28);
- touchdown at rest length: ``z_h = ℓ0 cos θ_TD``, ``p = x_h + ℓ0 sin θ_TD`` (θ_TD > 0 is the angle of the
  leading leg behind the vertical, in [5°, 45°] as the authors' code), for A at t = 0 and B at the start of DS2;
- liftoff at rest length (Geyer 2006 / the authors' code: the trailing leg is back at ℓ0 at the start of SS);
- no tension: ``ℓ_i ≤ ℓ0`` for every stance leg at every collocation point; no foot slip (one foot position per
  stance);
- ``ż ≤ −1 mm/s`` at the start of each DS (the paper's "CoM vertical velocity negative at the start of DS");
- the four durations sum to the measured cycle time and each lies within ±δ of the human value (bounds).

Variants: ``"varying"`` has k̇ (kN/m/s) piecewise constant per element for every stance leg (0 for a swing leg);
``"constant"`` has k̇ = 0 and each leg keeps one stiffness over the cycle (per-leg constant k; the authors'
code additionally ties the two legs, available through bounds in the caller).

The human data (Fourier coefficients, cycle time, mass, the VPP presets, weighting) are NLP *parameters* and every
data-dependent bound is a solve-time bound, so one solver serves every trial; :func:`build_solver` caches it per
:class:`NlpConfig`.

Speed (exact Hessian, SX): the gradient and Hessian of the CoM objective are written out by hand
(:func:`_objective_derivatives`; AD of the Fourier reference at duration-dependent times re-derives every cos/sin per
point: VPP varying Lagrangian Hessian 0.93 M → 0.73 M SX instructions, B-SLIP constant 0.47 M → 0.27 M); the
constraints' second derivatives stay automatic.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from gaitmodels.errors import InvalidParameterError
from gaitmodels.models.templates.collocation import radau_scheme
from gaitmodels.models.templates.dynamics import (
    dynamics_function,
    hip_position,
    leg_function,
    state_size,
)
from gaitmodels.models.templates.variants import TemplateVariant, variant

PHASES: tuple[str, ...] = ("DS1", "SS1", "DS2", "SS2")
SUPPORT: tuple[str, ...] = ("AB", "A", "AB", "B")
STANCE: tuple[tuple[int, ...], ...] = ((0, 1), (0,), (0, 1), (1,))
"""Indices of the stance legs (0 = A, 1 = B) per phase."""

@dataclass(frozen=True)
class NlpConfig:
    """Everything that changes the NLP's structure (one cached solver per value).

    Attributes
    ----------
    model : {"bslip", "vpp"}; stiffness : {"constant", "varying"}
    n_elements, degree : Radau grid per phase (25 × 4 in the paper).
    n_harmonics : harmonics of the human Fourier fits (8 in the paper).
    psi : ψ convention of eq. 5 (VPP), "theta-phi" = SPEC_NOTES §3.1 correction.
    symbolic : "SX" (default, fast) or "MX" (the naive benchmark configuration, no expansion).
    hessian : "exact" (default) or "limited-memory" (naive benchmark configuration).
    max_iter : IPOPT iteration cap per attempt (500 as the paper).
    tol : IPOPT convergence tolerance.
    mu_strategy, mu_oracle : IPOPT barrier-parameter update ("adaptive" with the "probing" oracle by default: 30–40%
        fewer iterations than IPOPT's "monotone" default on the real cycles, same optima and tolerances).
    ipopt_options : further IPOPT options as ``(("name", value), ...)`` (hashable), e.g. for experiments.
    objective_derivatives : "explicit" (default with SX + exact Hessian: the hand-written gradient and Hessian of
        the CoM objective, :func:`_objective_derivatives`) or "automatic" (CasADi's AD of the same objective).
    """

    model: str = "bslip"
    stiffness: str = "varying"
    n_elements: int = 25
    degree: int = 4
    n_harmonics: int = 8
    psi: str = "theta-phi"
    symbolic: str = "SX"
    hessian: str = "exact"
    max_iter: int = 500
    tol: float = 1e-8
    mu_strategy: str = "adaptive"
    mu_oracle: str = "probing"
    ipopt_options: tuple[tuple[str, Any], ...] = ()
    objective_derivatives: str = "explicit"

    def __post_init__(self) -> None:
        variant(self.model, self.stiffness)  # a known body and stiffness law
        if not (1 <= self.n_elements <= 200 and 1 <= self.degree <= 9):
            raise InvalidParameterError(
                f"collocation grid needs 1–200 elements and 1–9 points, got {self.n_elements} × {self.degree}")
        if self.symbolic not in ("SX", "MX") or self.hessian not in ("exact", "limited-memory"):
            raise InvalidParameterError("symbolic must be 'SX' or 'MX', hessian 'exact' or 'limited-memory'")
        if self.objective_derivatives not in ("explicit", "automatic"):
            raise InvalidParameterError(
                f"objective_derivatives must be 'explicit' or 'automatic', got {self.objective_derivatives!r}")

    @property
    def n_points(self) -> int:
        return self.n_elements * self.degree

    @property
    def variant(self) -> TemplateVariant:
        return variant(self.model, self.stiffness)


def param_layout(n_harmonics: int) -> tuple[tuple[str, int], ...]:
    """Order and sizes of the NLP parameter vector."""
    n_fourier = 2 + 2 * n_harmonics  # a0, slope, a_1..a_N, b_1..b_N
    return (("fourier_x", n_fourier), ("fourier_z", n_fourier), ("period_s", 1), ("mass_kg", 1),
            ("hip_offset_m", 1), ("vp_ds_m", 1), ("vp_ss_m", 1), ("inertia_kg_m2", 1), ("g", 1),
            ("absolute_weighting", 1), ("reference_shift", 1), ("objective_scale", 1), ("kdot_penalty", 1),
            ("kdot_change_penalty", 1))


class _Layout:
    """Named blocks of a flat symbolic vector (decision variables or parameters)."""

    def __init__(self) -> None:
        self.blocks: dict[str, tuple[int, tuple[int, int]]] = {}
        self.size = 0

    def add(self, name: str, rows: int, cols: int = 1) -> None:
        self.blocks[name] = (self.size, (rows, cols))
        self.size += rows * cols

    def take(self, vector: Any, name: str) -> Any:
        start, (rows, cols) = self.blocks[name]
        return ca.reshape(vector[start : start + rows * cols], rows, cols)

    def put(self, vector: np.ndarray, name: str, value: Any) -> None:
        start, (rows, cols) = self.blocks[name]
        value = np.asarray(value, float)
        if value.ndim == 1 and cols == 1:
            value = value[:, None]
        vector[start : start + rows * cols] = np.broadcast_to(value, (rows, cols)).ravel(order="F")

    def get(self, vector: np.ndarray, name: str) -> np.ndarray:
        start, (rows, cols) = self.blocks[name]
        return np.asarray(vector[start : start + rows * cols]).reshape((rows, cols), order="F")


@dataclass(frozen=True)
class CollocationNlp:
    """A built solver and the maps to fill and read its vectors.

    ``x`` blocks: ``durations`` (4,), ``rest_length`` (1,), ``theta_td`` (2,) (A at t = 0, B at DS2),
    ``feet`` (3,) = (p_B trailing in DS1, p_A, p_B from DS2), ``X0..X3`` (n_state − 2, N·d + 1) mechanical states
    (all but k_A, k_B) per phase (column 0 = phase start, then the collocation points); ``K0..K3`` (n_stance, N + 1)
    the stance legs' stiffness at the element boundaries and, for the varying variant, ``U0..U3`` (n_stance, N)
    stiffness rates per element. ``states`` maps ``w`` to the full (n_state, N·d + 1) state per phase (stiffness in
    closed form, 0 for a swing leg). ``g`` blocks are documented in :func:`build_solver`; ``g_blocks`` names the
    rows whose bounds a solve sets (``"duration_sum"``, ``"k_tie"``, ``"kdot_step"``).
    """

    config: NlpConfig
    solver: ca.Function
    x: _Layout
    p: _Layout
    g_bounds: tuple[np.ndarray, np.ndarray]
    g_blocks: dict[str, slice]
    build_time_s: float
    outputs: ca.Function  # (x, p) -> absolute times of the collocation points, unscaled CoM cost
    states: ca.Function  # x -> full state (n_state, N·d + 1) of each phase, stiffness in closed form


def _fourier_pair(coef_x: Any, coef_z: Any, t: Any, n: int, omega: Any) -> tuple[Any, Any, Any]:
    """Two series ``c0 + c1·t + Σ a_i cos(iωt) + b_i sin(iωt)`` (rows x, z) and their first and second time
    derivatives at the same times t (1, m), as three (2, m) matrices sharing each cos/sin.

    Direct trigonometric terms rather than the angle-addition recurrence: t depends on the duration variables, and
    the symbolic Hessian through a recurrence is ~3× larger (objective Hessian 0.93 M → 0.34 M SX instructions).
    """
    coef = (coef_x, coef_z)
    y = [c[0] + c[1] * t for c in coef]
    dy = [c[1] + 0 * t for c in coef]
    d2y = [0 * t for _ in coef]
    for i in range(1, n + 1):
        w_i = i * omega
        c, s = ca.cos(w_i * t), ca.sin(w_i * t)
        for r, cf in enumerate(coef):
            a, b = cf[1 + i], cf[1 + n + i]
            y[r] = y[r] + a * c + b * s
            dy[r] = dy[r] + w_i * (b * c - a * s)
            d2y[r] = d2y[r] - w_i**2 * (a * c + b * s)
    return ca.vertcat(*y), ca.vertcat(*dy), ca.vertcat(*d2y)


def _objective_derivatives(blocks: list[dict[str, Any]], n_w: int, dur_index: int) -> tuple[Any, Any]:
    """Gradient and upper-triangular Hessian of ``cost = Σ_j W_j ‖p_j − Y(t_j)‖²`` (eq. 8), written out by hand.

    Per phase ``ph``: ``t_j = Σ_{q<ph} T_q + T_ph s_j`` (s_j = τ_j/N), ``W_j = b_j(α T_ph/N + (1 − α)/N)``, so
    ``∂t/∂T_q = g_q`` (1 before the phase, s_j in it) and ``∂W/∂T_ph = W1 = b_j α/N``; with ``e = p − Y``:
    ``∇_p = 2We``, ``∂_q = W1 δ_q e·e − 2W g_q e·Y'``, ``∇²_pp = 2W I``, ``∂_q ∇_p = 2W1 δ_q e − 2W g_q Y'``,
    ``∂_q ∂_r = −2W1(δ_q g_r + δ_r g_q) e·Y' + 2W g_q g_r (Y'·Y' − e·Y'')``. The same values as automatic
    differentiation of the cost (tested), with ~2.5× fewer operations, since AD re-derives every cos/sin per point.
    """
    grad_rows: list[int] = []
    grad_vals: list[Any] = []
    h_rows: list[int] = []
    h_cols: list[int] = []
    h_vals: list[Any] = []
    dd: dict[tuple[int, int], Any] = {}
    for ph, blk in enumerate(blocks):
        e, dy, d2y, weight, w1, s_rel, idx = (blk[k] for k in ("e", "dy", "d2y", "w", "w1", "s", "idx"))
        e_dy, e_e = ca.sum1(e * dy), ca.sum1(e * e)
        curv = ca.sum1(dy * dy) - ca.sum1(e * d2y)
        g = [1.0] * ph + [s_rel]
        for r in range(2):
            grad_rows += idx[r]
            grad_vals.append(ca.vec(2 * weight * e[r, :]))
            h_rows += idx[r]
            h_cols += idx[r]
            h_vals.append(ca.vec(2 * weight + 0 * e[r, :]))
            for q in range(ph + 1):
                val = -2 * weight * g[q] * dy[r, :] + (2 * w1 * e[r, :] if q == ph else 0)
                h_rows += [dur_index + q] * len(idx[r])
                h_cols += idx[r]
                h_vals.append(ca.vec(val))
        for q in range(ph + 1):
            grad_q = -2 * weight * g[q] * e_dy + (w1 * e_e if q == ph else 0)
            grad_rows.append(dur_index + q)
            grad_vals.append(ca.sum2(grad_q))
            for r in range(q, ph + 1):
                mixed = (g[r] if q == ph else 0) + (g[q] if r == ph else 0)
                val = ca.sum2(-2 * w1 * mixed * e_dy + 2 * weight * g[q] * g[r] * curv)
                dd[(q, r)] = dd.get((q, r), 0) + val
    grad = ca.SX.zeros(n_w, 1)
    values = ca.vertcat(*grad_vals)
    for k, row in enumerate(grad_rows):  # duration entries repeat over phases: accumulate
        grad[row] = grad[row] + values[k]
    for (q, r), val in dd.items():
        h_rows.append(dur_index + q)
        h_cols.append(dur_index + r)
        h_vals.append(val)
    hess = ca.SX.triplet(h_rows, h_cols, ca.vertcat(*h_vals), n_w, n_w)
    return grad, hess


@lru_cache(maxsize=None)
def build_solver(config: NlpConfig) -> CollocationNlp:
    """Transcribe the fit NLP for one (model, stiffness variant, grid, solver settings) and create its IPOPT solver.

    Cached: the first call per configuration pays the build (symbolic derivatives), later calls return it.
    Constraint vector ``g``: collocation residuals, continuity, touchdown/liftoff geometry and the duration sum
    (equalities, bounds 0 except the sum, whose bound is the human cycle time set per solve), then the
    no-tension inequalities ``ℓ_i − ℓ0 ≤ 0``.
    """
    t_start = time.perf_counter()
    sym = ca.SX if config.symbolic == "SX" else ca.MX
    model, n_el, d = config.model, config.n_elements, config.degree
    nx = state_size(model)
    n_mech = nx - 2  # every state but the two stiffnesses
    scheme = radau_scheme(d)
    D, b = scheme.derivative, scheme.weights
    varying = config.variant.law.rate_control

    xl = _Layout()
    xl.add("durations", 4)
    xl.add("rest_length", 1)
    xl.add("theta_td", 2)
    xl.add("feet", 3)
    for ph in range(4):
        xl.add(f"X{ph}", n_mech, n_el * d + 1)
    for ph in range(4):
        xl.add(f"K{ph}", len(STANCE[ph]), n_el + 1)
    if varying:
        for ph in range(4):
            xl.add(f"U{ph}", len(STANCE[ph]), n_el)
    pl = _Layout()
    for name, size in param_layout(config.n_harmonics):
        pl.add(name, size)

    w = sym.sym("w", xl.size)
    p = sym.sym("p", pl.size)
    P = {name: pl.take(p, name) for name in pl.blocks}
    durations, ell0 = xl.take(w, "durations"), xl.take(w, "rest_length")
    theta, feet = xl.take(w, "theta_td"), xl.take(w, "feet")
    p_b1, p_a, p_b2 = feet[0], feet[1], feet[2]
    phase_feet = [ca.vertcat(p_a, p_b1), ca.vertcat(p_a, 0), ca.vertcat(p_a, p_b2), ca.vertcat(0, p_b2)]
    omega = 2 * np.pi / P["period_s"]
    # one phase's collocation operator: slopes at the N·d points = X @ d_phase (X = start + points)
    d_phase = np.zeros((n_el * d + 1, n_el * d))
    for e in range(n_el):
        d_phase[e * d : e * d + d + 1, e * d : e * d + d] = D[:, 1:]
    d_phase = ca.DM(ca.sparsify(ca.DM(d_phase)))
    tau_phase = ca.DM((np.arange(n_el)[:, None] + scheme.nodes[None, 1:]).ravel()[None, :])
    # reference times of the objective: each point's own time (shift 0) or its element's end (shift 1, the authors')
    elem_end = ca.DM(np.repeat(np.arange(1, n_el + 1), d)[None, :].astype(float))
    tau_ref = tau_phase + P["reference_shift"] * (elem_end - tau_phase)
    b_phase = ca.DM(np.tile(b, n_el)[None, :])
    # closed-form stiffness at the N·d + 1 columns: k = K @ k_start + h · U @ k_ramp (column 0 = element 0 start)
    col_elem = np.concatenate([[0], np.repeat(np.arange(n_el), d)])
    col_tau = np.concatenate([[0.0], np.tile(scheme.nodes[1:], n_el)])
    k_start = np.zeros((n_el + 1, n_el * d + 1))
    k_start[col_elem, np.arange(n_el * d + 1)] = 1.0
    k_ramp = np.zeros((n_el, n_el * d + 1))
    k_ramp[col_elem, np.arange(n_el * d + 1)] = col_tau
    k_start, k_ramp = ca.DM(ca.sparsify(ca.DM(k_start))), ca.DM(ca.sparsify(ca.DM(k_ramp)))
    alpha = P["absolute_weighting"]

    eq: list[Any] = []
    ineq: list[Any] = []
    kdot_steps: list[Any] = []
    cost = 0
    penalty = 0
    change_penalty = 0
    times, full = [], []
    obj_blocks: list[dict[str, Any]] = []
    t0 = 0
    for ph in range(4):
        X_mech = xl.take(w, f"X{ph}")
        support = SUPPORT[ph]
        vp = P["vp_ds_m"] if support == "AB" else P["vp_ss_m"]
        par = ca.vertcat(P["mass_kg"], ell0, P["hip_offset_m"], vp, P["inertia_kg_m2"], P["g"])
        f_dyn = dynamics_function(model, support, config.psi)
        f_leg = leg_function(model, support, config.psi)
        h = durations[ph] / n_el
        # k in closed form from its element-start values K and the rates U (none: constant); 0 for a swing leg
        K = xl.take(w, f"K{ph}")
        k_stance = ca.mtimes(K, k_start)
        if varying:
            U = xl.take(w, f"U{ph}")
            k_stance = k_stance + h * ca.mtimes(U, k_ramp)
            eq.append(ca.vec(K[:, 1:] - K[:, :-1] - h * U))  # k continuity over the elements
            penalty = penalty + h * ca.sumsqr(U)
            steps = U[:, 1:] - U[:, :-1]  # k̇ change between neighbouring elements of the phase (authors' code)
            kdot_steps.append(ca.vec(steps))
            change_penalty = change_penalty + ca.sumsqr(steps) / n_el
        else:
            eq.append(ca.vec(K[:, 1:] - K[:, :-1]))
        rows = [k_stance[STANCE[ph].index(leg), :] if leg in STANCE[ph] else ca.DM.zeros(1, n_el * d + 1)
                for leg in (0, 1)]
        X = ca.vertcat(X_mech, *rows)
        full.append(X)
        points = X[:, 1:]
        # collocation of the mechanical states only (the stiffness is exact in closed form; its rate is unused)
        sdot = f_dyn(points, ca.DM.zeros(2, n_el * d), phase_feet[ph], par)[:n_mech, :]
        eq.append(ca.vec(ca.mtimes(X_mech, d_phase) - h * sdot))
        t = t0 + h * tau_phase
        t_ref = t0 + h * tau_ref
        y_ref, dy_ref, d2y_ref = _fourier_pair(P["fourier_x"], P["fourier_z"], t_ref, config.n_harmonics, omega)
        weight = b_phase * (alpha * h + (1 - alpha) / n_el)
        cost = cost + ca.sum2(weight * ca.sum1((points[:2, :] - y_ref) ** 2))
        x_start = xl.blocks[f"X{ph}"][0]
        obj_blocks.append({"e": points[:2, :] - y_ref, "dy": dy_ref, "d2y": d2y_ref, "w": weight,
                           "w1": b_phase * alpha / n_el, "s": tau_ref / n_el,
                           "idx": [[x_start + c * n_mech + r for c in range(1, n_el * d + 1)] for r in range(2)]})
        times.append(t)
        # no tension at every point of the phase, except where an equality already puts the leg at ℓ0 (the
        # leading leg at heel strike, the trailing leg at liftoff): a duplicate active constraint breaks LICQ
        lengths = f_leg(X, phase_feet[ph], par)[1]
        for leg in STANCE[ph]:
            cols = list(range(n_el * d + 1))
            if support == "AB":
                cols = cols[1:] if leg == (0 if ph == 0 else 1) else cols[:-1]
            ineq.append(ca.vec(lengths[leg, cols]) - ell0)
        # phase-start conditions
        start = X[:, 0]
        if support == "AB":  # heel strike of the leading leg at rest length
            lead = 0 if ph == 0 else 1
            x_h, z_h = hip_position(model, start, par)
            foot = p_a if lead == 0 else p_b2
            eq.append(ca.vertcat(z_h - ell0 * ca.cos(theta[lead]), foot - x_h - ell0 * ca.sin(theta[lead])))
        else:  # trailing leg lifted off at rest length: its length at the end of the previous DS
            trail = 1 if ph == 1 else 0
            prev = full[ph - 1][:, -1]
            par_ds = ca.vertcat(P["mass_kg"], ell0, P["hip_offset_m"], P["vp_ds_m"], P["inertia_kg_m2"], P["g"])
            length = leg_function(model, "AB", config.psi)(prev, phase_feet[ph - 1], par_ds)[1]
            eq.append(length[trail] - ell0)
        if ph > 0:  # continuity from the previous phase's end; k from the leg's previous stance phase
            eq.append(start[:n_mech] - full[ph - 1][:n_mech, -1])
            for leg in STANCE[ph]:
                before = [q for q in range(ph) if leg in STANCE[q]]
                if before and not (varying and ph == 2 and leg == 1):  # varying: k_B is fresh at its touchdown
                    k_end = xl.take(w, f"K{before[-1]}")[STANCE[before[-1]].index(leg), -1]
                    eq.append(K[STANCE[ph].index(leg), 0] - k_end)
        t0 = t0 + durations[ph]

    g_eq = ca.vertcat(*eq)
    n_eq = g_eq.shape[0]
    # rows whose bounds each solve sets: the duration sum, the tie of the two legs' initial stiffness, k̇ steps
    k0 = xl.take(w, "K0")[:, 0]
    settable = {"duration_sum": ca.sum1(durations), "k_tie": k0[0] - k0[1]}
    if varying:
        # the stance leg that carries on across a phase boundary: A at DS1→SS1 and SS1→DS2, B at DS2→SS2
        for ph, leg in ((0, 0), (1, 0), (2, 1)):
            before, after = xl.take(w, f"U{ph}"), xl.take(w, f"U{ph + 1}")
            kdot_steps.append(after[STANCE[ph + 1].index(leg), 0] - before[STANCE[ph].index(leg), -1])
        settable["kdot_step"] = ca.vertcat(*kdot_steps)
    g_blocks, row = {}, n_eq
    for name, expr in settable.items():
        g_blocks[name] = slice(row, row + expr.shape[0])
        row += expr.shape[0]
    g_ineq = ca.vertcat(*ineq)
    g = ca.vertcat(g_eq, *settable.values(), g_ineq)
    n_set = row - n_eq
    lbg = np.concatenate([np.zeros(n_eq), np.full(n_set, -np.inf), np.full(g_ineq.shape[0], -np.inf)])
    ubg = np.concatenate([np.zeros(n_eq), np.full(n_set, np.inf), np.zeros(g_ineq.shape[0])])
    regulariser = (P["kdot_penalty"] * penalty + P["kdot_change_penalty"] * change_penalty) if varying else 0
    objective = P["objective_scale"] * cost + regulariser

    opts: dict[str, Any] = {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": config.max_iter,
        "ipopt.tol": config.tol,
        "ipopt.linear_solver": "mumps",
        "ipopt.hessian_approximation": config.hessian,
        "ipopt.mu_strategy": config.mu_strategy,
        "ipopt.mu_oracle": config.mu_oracle,
        # no forced iterative-refinement step: MUMPS' first solve already meets IPOPT's residual test
        # (residual_ratio_max, unchanged), so this only skips a redundant back-solve (~4% faster, identical iterates)
        "ipopt.min_refinement_steps": 0,
    }
    opts.update({f"ipopt.{name}": value for name, value in config.ipopt_options})
    explicit = config.symbolic == "SX" and config.hessian == "exact" and config.objective_derivatives == "explicit"
    if explicit:  # hand-written objective derivatives (module docstring), automatic ones for the constraints
        grad_cost, hess_cost = _objective_derivatives(obj_blocks, xl.size, xl.blocks["durations"][0])
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
        rest = regulariser if varying else ca.SX(0)
        grad_f = P["objective_scale"] * grad_cost + ca.gradient(rest, w)
        hess = ca.triu(ca.hessian(lam_f * rest + ca.dot(lam_g, g), w)[0]) + lam_f * P["objective_scale"] * hess_cost
        opts["grad_f"] = ca.Function("grad_f", [w, p], [objective, grad_f])
        opts["hess_lag"] = ca.Function("hess_lag", [w, p, lam_f, lam_g], [hess])
    solver = ca.nlpsol(f"fit_{model}_{config.stiffness}", "ipopt", {"x": w, "p": p, "f": objective, "g": g}, opts)
    outputs = ca.Function("fit_outputs", [w, p], [ca.horzcat(*times), cost])
    states = ca.Function("fit_states", [w], full)
    return CollocationNlp(
        config=config, solver=solver, x=xl, p=pl, g_bounds=(lbg, ubg), g_blocks=g_blocks,
        build_time_s=time.perf_counter() - t_start, outputs=outputs, states=states,
    )
