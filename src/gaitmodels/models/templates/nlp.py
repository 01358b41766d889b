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
- ``ż ≤ −zdot_start_min_m_s`` (5 mm/s, the authors' DS2 value) at the start of each DS (the paper's "CoM vertical
  velocity negative at the start of DS") and ``ż ≥ +5 mm/s`` at the start of each SS (the authors' code);
- the four durations sum to the measured cycle time and each lies within ±δ of the human value (bounds).

Variants: ``"varying"`` has k̇ (kN/m/s) piecewise constant per element for every stance leg (0 for a swing leg);
``"constant"`` has k̇ = 0 and each leg keeps one stiffness over the cycle (per-leg constant k; the authors'
code additionally ties the two legs, available through bounds in the caller).

The human data (Fourier coefficients, cycle time, mass, the VPP presets, weighting) are NLP *parameters* and every
data-dependent bound is a solve-time bound, so one solver serves every trial; :func:`build_solver` caches it per
:class:`NlpConfig`.

Speed and memory (exact Hessian, SX): the collocation residuals, stance-leg lengths and CoM cost are written once
per element (:func:`_collocation_element`, :func:`_length_element`, :func:`_cost_element`), each with its own exact
SX derivatives, and evaluated over the elements with ``casadi.Function.map``; an MX function sums them into the NLP's
sparse Jacobian and Lagrangian Hessian (:func:`_assemble`). The same derivatives as one SX graph of the whole NLP
(to rounding, tested), in a solver ~6× smaller (the four variants 313 MB → 47 MB) built ~6× faster
(0.7–1.7 s → 0.13–0.24 s), with evaluations as fast or faster.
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

    def __post_init__(self) -> None:
        variant(self.model, self.stiffness)  # a known body and stiffness law
        if not (1 <= self.n_elements <= 200 and 1 <= self.degree <= 9):
            raise InvalidParameterError(
                f"collocation grid needs 1–200 elements and 1–9 points, got {self.n_elements} × {self.degree}")
        if self.symbolic not in ("SX", "MX") or self.hessian not in ("exact", "limited-memory"):
            raise InvalidParameterError("symbolic must be 'SX' or 'MX', hessian 'exact' or 'limited-memory'")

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


def _fourier_series(coef_x: Any, coef_z: Any, t: Any, n: int, omega: Any) -> Any:
    """Two series ``c0 + c1·t + Σ a_i cos(iωt) + b_i sin(iωt)`` (rows x, z) at the times t (1, m), a (2, m) matrix.

    Direct trigonometric terms rather than the angle-addition recurrence: t depends on the duration variables, and
    the symbolic Hessian through a recurrence is larger.
    """
    coef = (coef_x, coef_z)
    y = [c[0] + c[1] * t for c in coef]
    for i in range(1, n + 1):
        c, s = ca.cos(i * omega * t), ca.sin(i * omega * t)
        for r, cf in enumerate(coef):
            y[r] = y[r] + cf[1 + i] * c + cf[1 + n + i] * s
    return ca.vertcat(*y)


FOOT_VARS: tuple[tuple[int, ...], ...] = ((1, 0), (1,), (1, 2), (2,))
"""Entries of the ``feet`` block (p_B trailing in DS1, p_A, p_B from DS2) under each phase's stance legs."""


def feet_of_phase(feet: Any, ph: int) -> tuple[Any, Any]:
    """(p_A, p_B) in phase ``ph`` from the ``feet`` block (:data:`FOOT_VARS`); 0 for a swing leg. Symbolic or
    numeric."""
    foot_a, foot_b = (feet[FOOT_VARS[ph][STANCE[ph].index(leg)]] if leg in STANCE[ph] else 0.0 for leg in (0, 1))
    return foot_a, foot_b


@dataclass(frozen=True)
class _Elements:
    """``n`` copies of one SX element function ``r = f(z, e, p)`` (r a column): ``z`` gathered from the decision
    vector by ``idx`` (n_z, n), ``e`` the element number, ``p`` the NLP parameters."""

    function: ca.Function
    idx: np.ndarray

    @property
    def n(self) -> int:
        return self.idx.shape[1]

    def inputs(self, w: Any) -> tuple[Any, ca.DM]:
        return w[ca.DM(self.idx)], ca.DM(np.arange(self.n, dtype=float)[None, :])

    def __call__(self, w: Any, p: Any) -> Any:
        """The outputs (n_r, n) of every copy."""
        return self.function.map(self.n)(*self.inputs(w), p)


def _nonzeros(matrix: ca.SX) -> tuple[ca.SX, np.ndarray, np.ndarray]:
    """Nonzeros of a sparse SX matrix as a column, with their row and column indices."""
    rows, cols = matrix.sparsity().get_triplet()
    values = ca.vertcat(*matrix.nonzeros()) if matrix.nnz() else ca.SX(0, 1)
    return values, np.asarray(rows, int), np.asarray(cols, int)


def _summed(values: list[Any], entries: list[tuple[np.ndarray, np.ndarray, np.ndarray]], shape: tuple[int, int]
            ) -> Any:
    """The sparse matrix whose (row, col) nonzero is the sum of the entries ``(position, row, col)`` pointing at it.

    ``values`` are columns whose concatenation the positions index; one sparse constant product adds the entries
    that share a nonzero (an element's end is the next element's start) and drops the unused ones.
    """
    column = ca.vertcat(*values)
    pos, rows, cols = (np.concatenate(parts) for parts in zip(*entries))
    key = cols.astype(np.int64) * shape[0] + rows
    unique, slot = np.unique(key, return_inverse=True)  # column-major order: CasADi's nonzero order
    pattern = ca.Sparsity.triplet(shape[0], shape[1], (unique % shape[0]).tolist(), (unique // shape[0]).tolist())
    gather = ca.DM(ca.Sparsity.triplet(len(unique), column.shape[0], slot.tolist(), pos.tolist()), 1.0)
    return ca.sparsity_cast(ca.mtimes(gather, column), pattern)


def _derivative_functions(elements: _Elements, objective: bool) -> tuple[ca.Function, np.ndarray, np.ndarray,
                                                                         ca.Function, np.ndarray, np.ndarray]:
    """Element functions ``(z, e, p) -> (r, nonzeros of ∂r/∂z)`` and ``(z, e, p, λ) -> nonzeros of ∇²(λ·r)``
    (``(z, e, p) -> ∇²r`` for an objective; both triangles), with the nonzeros' local rows and columns.
    Common subexpressions are shared (``casadi.cse``): a residual and its Jacobian come from one evaluation."""
    z, e, p = elements.function.sx_in()
    r = elements.function(z, e, p)
    jac, jr, jc = _nonzeros(ca.jacobian(r, z))
    lam = ca.SX.sym("lam", r.shape[0])
    hess, hr, hc = _nonzeros(ca.hessian(r if objective else ca.dot(lam, r), z)[0])
    name = elements.function.name()
    first = ca.Function(f"{name}_first", [z, e, p], ca.cse([r, jac]))
    second = ca.Function(f"{name}_second", [z, e, p] if objective else [z, e, p, lam], ca.cse([hess]))
    return first, jr, jc, second, hr, hc


def _collocation_element(config: NlpConfig, pl: _Layout, ph: int) -> ca.Function:
    """Collocation residuals ``X_e D − h f(x_m, k_m)`` of one element of phase ``ph`` (n_mech × d, column-major).

    ``z = (vec X_e (n_mech, d + 1), k_e, k̇_e (varying), T_ph, ℓ0, stance feet)``; ``k_m = k_e + h τ_m k̇_e`` at the
    element's points (module docstring), 0 for a swing leg.
    """
    model, d, stance = config.model, config.degree, STANCE[ph]
    n_mech, n_st = state_size(model) - 2, len(stance)
    scheme = radau_scheme(d)
    X = ca.SX.sym("X", n_mech, d + 1)
    k = ca.SX.sym("k", n_st)
    kdot = ca.SX.sym("kdot", n_st) if config.variant.law.rate_control else ca.SX(n_st, 1)
    duration, ell0, feet = ca.SX.sym("T"), ca.SX.sym("ell0"), ca.SX.sym("feet", n_st)
    e, p = ca.SX.sym("e"), ca.SX.sym("p", pl.size)
    h = duration / config.n_elements
    k_points = ca.mtimes(k, ca.DM.ones(1, d)) + h * ca.mtimes(kdot, ca.DM(scheme.nodes[None, 1:]))
    rows = [k_points[stance.index(leg), :] if leg in stance else ca.DM.zeros(1, d) for leg in (0, 1)]
    points = ca.vertcat(X[:, 1:], *rows)
    sdot = dynamics_function(model, SUPPORT[ph], config.psi)(
        points, ca.DM.zeros(2, d), _phase_feet(feet, ph), _dynamics_params(pl, p, ell0, SUPPORT[ph]))[:n_mech, :]
    residual = ca.mtimes(X, ca.DM(scheme.derivative[:, 1:])) - h * sdot
    z = ca.vertcat(ca.vec(X), k, kdot if config.variant.law.rate_control else ca.SX(0, 1), duration, ell0, feet)
    return ca.Function(f"collocation_{PHASES[ph]}", [z, e, p], [ca.vec(residual)])


def _length_element(config: NlpConfig, pl: _Layout, ph: int) -> ca.Function:
    """``ℓ_i − ℓ0`` of the stance legs at one column of phase ``ph``; ``z = (x (n_mech), ℓ0, stance feet)``."""
    n_mech, stance = state_size(config.model) - 2, STANCE[ph]
    s, ell0, feet = ca.SX.sym("s", n_mech), ca.SX.sym("ell0"), ca.SX.sym("feet", len(stance))
    e, p = ca.SX.sym("e"), ca.SX.sym("p", pl.size)
    lengths = leg_function(config.model, SUPPORT[ph], config.psi)(
        ca.vertcat(s, 0, 0), _phase_feet(feet, ph), _dynamics_params(pl, p, ell0, SUPPORT[ph]))[1]
    return ca.Function(f"length_{PHASES[ph]}", [ca.vertcat(s, ell0, feet), e, p],
                       [ca.vertcat(*[lengths[leg] for leg in stance]) - ell0])


def _cost_element(config: NlpConfig, pl: _Layout, ph: int) -> ca.Function:
    """CoM cost of element ``e`` of phase ``ph``, eq. 8: ``Σ_m w_m ‖(x, z)_m − y_hum(t_m)‖²``;
    ``z = (T_1..T_4, vec (x, z) at the d points)``, ``t_m = Σ_{q<ph} T_q + h (e + τ_m)`` (or the element's end)."""
    d, n_el, scheme = config.degree, config.n_elements, radau_scheme(config.degree)
    durations, position = ca.SX.sym("T", 4), ca.SX.sym("xz", 2, d)
    e, p = ca.SX.sym("e"), ca.SX.sym("p", pl.size)
    P = {name: pl.take(p, name) for name in pl.blocks}
    h = durations[ph] / n_el
    tau = ca.DM(scheme.nodes[None, 1:])
    t_ref = ca.sum1(durations[:ph]) + h * (e + tau + P["reference_shift"] * (1 - tau))
    y_ref = _fourier_series(P["fourier_x"], P["fourier_z"], t_ref, config.n_harmonics, 2 * np.pi / P["period_s"])
    alpha = P["absolute_weighting"]
    weight = ca.DM(scheme.weights[None, :]) * (alpha * h + (1 - alpha) / n_el)
    cost = ca.sum2(weight * ca.sum1((position - y_ref) ** 2))
    return ca.Function(f"cost_{PHASES[ph]}", [ca.vertcat(durations, ca.vec(position)), e, p], [cost])


def _phase_feet(feet: Any, ph: int) -> Any:
    """(p_A, p_B) of phase ``ph`` from its stance feet (0 for a swing leg)."""
    return ca.vertcat(*[feet[STANCE[ph].index(leg)] if leg in STANCE[ph] else 0 for leg in (0, 1)])


def _dynamics_params(pl: _Layout, p: Any, ell0: Any, support: str) -> Any:
    """The dynamics' parameter vector (:data:`~.dynamics.PARAM_NAMES`) from the NLP parameters and ℓ0."""
    vp = pl.take(p, "vp_ds_m" if support == "AB" else "vp_ss_m")
    return ca.vertcat(pl.take(p, "mass_kg"), ell0, pl.take(p, "hip_offset_m"), vp, pl.take(p, "inertia_kg_m2"),
                      pl.take(p, "g"))


def _assemble(config: NlpConfig, pl: _Layout, n_w: int, sources: list[_Elements], row_of: list[np.ndarray],
              pieces: list[tuple[int, np.ndarray]], costs: list[_Elements], regulariser: _Elements
              ) -> tuple[dict[str, Any], dict[str, ca.Function]]:
    """The NLP (MX over the element functions) and, with SX, its exact derivatives for ``nlpsol``.

    ``row_of[s]`` gives the g row of every output of source ``s`` (vec of its (n_r, n) outputs; −1 unused) and
    ``pieces`` lists ``(source, output positions)`` in row order. The objective is ``scale · Σ costs +
    regulariser``. Every derivative is a sum of element derivatives (:func:`_summed`), so the Jacobian and the
    upper-triangular Lagrangian Hessian equal those of one SX expression of the whole NLP.
    """
    w, p = ca.MX.sym("w", n_w), ca.MX.sym("p", pl.size)
    scale = pl.take(p, "objective_scale")

    def constraints(outputs: list[Any]) -> Any:
        return ca.vertcat(*[ca.vec(outputs[src])[pos.tolist()] for src, pos in pieces])

    def objective(cost_terms: list[Any], reg: Any) -> Any:
        return scale * sum(ca.sum2(c) for c in cost_terms) + reg

    g = constraints([s(w, p) for s in sources])
    nlp = {"x": w, "p": p, "f": objective([c(w, p) for c in costs], regulariser(w, p)), "g": g}
    if config.symbolic == "MX":  # the naive configuration: CasADi's own MX derivatives
        return nlp, {}
    n_g = g.shape[0]
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g)
    lam_ext = ca.vertcat(lam_g, 0)
    jac: tuple[list, list] = ([], [])
    grad: tuple[list, list] = ([], [])
    hess: tuple[list, list] = ([], [])

    def add(target: tuple[list, list], values: Any, rows: np.ndarray, cols: np.ndarray, keep: np.ndarray) -> None:
        start = sum(v.shape[0] for v in target[0])
        target[0].append(ca.vec(values))
        target[1].append((start + np.flatnonzero(keep), rows[keep], cols[keep]))

    def copies(s: _Elements, n_local: int) -> tuple[np.ndarray, np.ndarray]:
        """Element copy and local entry of every value of a mapped derivative (vec of (n_local, n))."""
        return np.repeat(np.arange(s.n), n_local), np.tile(np.arange(n_local), s.n)

    def add_hessian(s: _Elements, values: Any, hr: np.ndarray, hc: np.ndarray) -> None:
        b, k = copies(s, len(hr))
        gi, gj = s.idx[hr[k], b], s.idx[hc[k], b]
        add(hess, values, gi, gj, gi <= gj)

    outputs = []
    for s, rows in zip(sources, row_of):
        first, jr, jc, second, hr, hc = _derivative_functions(s, objective=False)
        z, e = s.inputs(w)
        r, values = first.map(s.n)(z, e, p)
        outputs.append(r)
        b, k = copies(s, len(jr))
        g_rows = rows[b * r.shape[0] + jr[k]]
        add(jac, values, g_rows, s.idx[jc[k], b], g_rows >= 0)
        if len(hr):
            lam = lam_ext[ca.DM(np.where(rows >= 0, rows, n_g).reshape(r.shape, order="F"))]
            add_hessian(s, second.map(s.n)(z, e, p, lam), hr, hc)
    terms = []
    for s in [*costs, regulariser]:
        weight = 1 if s is regulariser else scale
        first, _, gc, second, hr, hc = _derivative_functions(s, objective=True)  # gradient: one row, columns gc
        z, e = s.inputs(w)
        value, values = first.map(s.n)(z, e, p)
        terms.append(value)
        if len(gc):
            b, k = copies(s, len(gc))
            add(grad, weight * values, s.idx[gc[k], b], np.zeros(len(b), int), np.ones(len(b), bool))
        if len(hr):
            add_hessian(s, lam_f * weight * second.map(s.n)(z, e, p), hr, hc)
    derivatives = {
        "grad_f": ca.Function("grad_f", [w, p], [objective(terms[:-1], terms[-1]),
                                                 ca.densify(_summed(*grad, (n_w, 1)))]),
        "jac_g": ca.Function("jac_g", [w, p], [constraints(outputs), _summed(*jac, (n_g, n_w))]),
    }
    if config.hessian == "exact":
        derivatives["hess_lag"] = ca.Function("hess_lag", [w, p, lam_f, lam_g], [_summed(*hess, (n_w, n_w))])
    return nlp, derivatives


@lru_cache(maxsize=None)
def build_solver(config: NlpConfig) -> CollocationNlp:
    """Transcribe the fit NLP for one (model, stiffness variant, grid, solver settings) and create its IPOPT solver.

    Cached: the first call per configuration pays the build, later calls return it. Constraint vector ``g``:
    collocation residuals, continuity, touchdown/liftoff geometry (equalities, bounds 0), the rows a solve bounds
    (duration sum, stiffness tie, k̇ steps), then the no-tension inequalities ``ℓ_i − ℓ0 ≤ 0``.

    The collocation residuals, leg lengths and CoM cost are element functions (:class:`_Elements`), evaluated
    element by element with their own exact (SX) derivatives and summed into the NLP's sparse Jacobian and
    Hessian: a solver holds one element's expressions instead of every element's (~6× less memory than one SX
    graph of the whole NLP; the same derivatives). The coupling rows (continuity, touchdown, liftoff, the
    regulariser) stay one sparse SX function of the whole vector.
    """
    t_start = time.perf_counter()
    model, n_el, d = config.model, config.n_elements, config.degree
    n_mech = state_size(model) - 2  # every state but the two stiffnesses
    nodes = radau_scheme(d).nodes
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

    w = ca.SX.sym("w", xl.size)
    p = ca.SX.sym("p", pl.size)
    index = {name: np.arange(start, start + rows * cols).reshape((rows, cols), order="F")
             for name, (start, (rows, cols)) in xl.blocks.items()}
    durations, ell0 = xl.take(w, "durations"), xl.take(w, "rest_length")
    theta, feet = xl.take(w, "theta_td"), xl.take(w, "feet")
    # closed-form stiffness at the N·d + 1 columns: k = K @ k_start + h · U @ k_ramp (column 0 = element 0 start)
    col_elem = np.concatenate([[0], np.repeat(np.arange(n_el), d)])
    col_tau = np.concatenate([[0.0], np.tile(nodes[1:], n_el)])
    k_start = np.zeros((n_el + 1, n_el * d + 1))
    k_start[col_elem, np.arange(n_el * d + 1)] = 1.0
    k_ramp = np.zeros((n_el, n_el * d + 1))
    k_ramp[col_elem, np.arange(n_el * d + 1)] = col_tau
    k_start, k_ramp = ca.DM(ca.sparsify(ca.DM(k_start))), ca.DM(ca.sparsify(ca.DM(k_ramp)))

    coupling: list[Any] = []  # SX rows of the whole vector, one sparse function (source 0)
    sources: list[_Elements] = []  # element functions, sources 1, 2, ...
    objectives: list[_Elements] = []

    def rows(expr: Any) -> tuple[int, np.ndarray]:
        start = sum(c.shape[0] for c in coupling)
        coupling.append(expr)
        return 0, np.arange(start, start + expr.shape[0])

    def elements(function: ca.Function, idx: np.ndarray, select: np.ndarray | None = None) -> tuple[int, np.ndarray]:
        sources.append(_Elements(function, idx))
        n_out = function.size1_out(0) * idx.shape[1]
        return len(sources), np.arange(n_out) if select is None else select

    eq: list[tuple[int, np.ndarray]] = []
    ineq: list[tuple[int, np.ndarray]] = []
    kdot_steps: list[Any] = []
    penalty = 0
    change_penalty = 0
    times, full = [], []
    t0 = 0
    for ph in range(4):
        stance, support = STANCE[ph], SUPPORT[ph]
        n_st = len(stance)
        h = durations[ph] / n_el
        K = xl.take(w, f"K{ph}")
        k_stance = ca.mtimes(K, k_start)
        if varying:
            U = xl.take(w, f"U{ph}")
            k_stance = k_stance + h * ca.mtimes(U, k_ramp)
            eq.append(rows(ca.vec(K[:, 1:] - K[:, :-1] - h * U)))  # k continuity over the elements
            penalty = penalty + h * ca.sumsqr(U)
            steps = U[:, 1:] - U[:, :-1]  # k̇ change between neighbouring elements of the phase (authors' code)
            kdot_steps.append(ca.vec(steps))
            change_penalty = change_penalty + ca.sumsqr(steps) / n_el
        else:
            eq.append(rows(ca.vec(K[:, 1:] - K[:, :-1])))
        k_rows = [k_stance[stance.index(leg), :] if leg in stance else ca.DM.zeros(1, n_el * d + 1)
                  for leg in (0, 1)]
        X = ca.vertcat(xl.take(w, f"X{ph}"), *k_rows)
        full.append(X)
        # collocation of the mechanical states per element (the stiffness is exact in closed form)
        x_idx, k_idx = index[f"X{ph}"], index[f"K{ph}"]
        shared = np.concatenate([[index["durations"][ph, 0], index["rest_length"][0, 0]],
                                 index["feet"][list(FOOT_VARS[ph]), 0]])
        per_element = []
        for e in range(n_el):
            kdot_idx = index[f"U{ph}"][:, e] if varying else np.zeros(0, int)
            per_element.append(np.concatenate([x_idx[:, e * d : e * d + d + 1].ravel(order="F"), k_idx[:, e],
                                               kdot_idx, shared]))
        eq.append(elements(_collocation_element(config, pl, ph), np.stack(per_element, axis=1)))
        objectives.append(_Elements(_cost_element(config, pl, ph), np.stack(
            [np.concatenate([index["durations"][:, 0], x_idx[:2, e * d + 1 : e * d + d + 1].ravel(order="F")])
             for e in range(n_el)], axis=1)))
        times.append(t0 + h * ca.DM((np.arange(n_el)[:, None] + nodes[None, 1:]).ravel()[None, :]))
        # no tension at every column of the phase, except where an equality already puts the leg at ℓ0 (the
        # leading leg at heel strike, the trailing leg at liftoff): a duplicate active constraint breaks LICQ
        n_col = n_el * d + 1
        select = []
        for i, leg in enumerate(stance):
            cols = list(range(n_col))
            if support == "AB":
                cols = cols[1:] if leg == (0 if ph == 0 else 1) else cols[:-1]
            select.append(np.asarray(cols) * n_st + i)  # vec of the (n_st, n_col) outputs
        column_idx = np.concatenate([x_idx, np.broadcast_to(shared[1:, None], (len(shared) - 1, n_col))])
        ineq.append(elements(_length_element(config, pl, ph), column_idx, np.concatenate(select)))
        # phase-start conditions
        par = _dynamics_params(pl, p, ell0, support)
        start = X[:, 0]
        if support == "AB":  # heel strike of the leading leg at rest length
            lead = 0 if ph == 0 else 1
            x_h, z_h = hip_position(model, start, par)
            foot = feet[1] if lead == 0 else feet[2]
            eq.append(rows(ca.vertcat(z_h - ell0 * ca.cos(theta[lead]), foot - x_h - ell0 * ca.sin(theta[lead]))))
        else:  # trailing leg lifted off at rest length: its length at the end of the previous DS
            trail = 1 if ph == 1 else 0
            length = leg_function(model, "AB", config.psi)(full[ph - 1][:, -1], ca.vertcat(
                *feet_of_phase(feet, ph - 1)), _dynamics_params(pl, p, ell0, "AB"))[1]
            eq.append(rows(length[trail] - ell0))
        if ph > 0:  # continuity from the previous phase's end; k from the leg's previous stance phase
            links = [start[:n_mech] - full[ph - 1][:n_mech, -1]]
            for leg in stance:
                before = [q for q in range(ph) if leg in STANCE[q]]
                if before and not (varying and ph == 2 and leg == 1):  # varying: k_B is fresh at its touchdown
                    k_end = xl.take(w, f"K{before[-1]}")[STANCE[before[-1]].index(leg), -1]
                    links.append(K[stance.index(leg), 0] - k_end)
            eq.append(rows(ca.vertcat(*links)))
        t0 = t0 + durations[ph]

    # rows whose bounds each solve sets: the duration sum, the tie of the two legs' initial stiffness, k̇ steps
    k0 = xl.take(w, "K0")[:, 0]
    settable = {"duration_sum": ca.sum1(durations), "k_tie": k0[0] - k0[1]}
    if varying:
        # the stance leg that carries on across a phase boundary: A at DS1→SS1 and SS1→DS2, B at DS2→SS2
        for ph, leg in ((0, 0), (1, 0), (2, 1)):
            before, after = xl.take(w, f"U{ph}"), xl.take(w, f"U{ph + 1}")
            kdot_steps.append(after[STANCE[ph + 1].index(leg), 0] - before[STANCE[ph].index(leg), -1])
        settable["kdot_step"] = ca.vertcat(*kdot_steps)
    set_pieces = {name: rows(expr) for name, expr in settable.items()}
    regulariser = (pl.take(p, "kdot_penalty") * penalty + pl.take(p, "kdot_change_penalty") * change_penalty
                   if varying else ca.SX(0))
    whole = np.arange(xl.size)[:, None]
    sources.insert(0, _Elements(ca.Function("coupling", [w, ca.SX.sym("e"), p], [ca.vertcat(*coupling)]), whole))
    regulariser_fn = _Elements(ca.Function("regulariser", [w, ca.SX.sym("e"), p], [regulariser]), whole)
    pieces = eq + list(set_pieces.values()) + ineq
    row_of = [np.full(s.function.size1_out(0) * s.n, -1) for s in sources]
    n_g, n_eq = 0, sum(len(pos) for _, pos in eq)
    for src, pos in pieces:
        row_of[src][pos] = n_g + np.arange(len(pos))
        n_g += len(pos)
    g_blocks = {}
    for name, (src, pos) in set_pieces.items():
        g_blocks[name] = slice(int(row_of[src][pos[0]]), int(row_of[src][pos[-1]]) + 1)
    n_set = sum(len(pos) for _, pos in set_pieces.values())
    lbg = np.concatenate([np.zeros(n_eq), np.full(n_set, -np.inf), np.full(n_g - n_eq - n_set, -np.inf)])
    ubg = np.concatenate([np.zeros(n_eq), np.full(n_set, np.inf), np.zeros(n_g - n_eq - n_set)])

    nlp, derivatives = _assemble(config, pl, xl.size, sources, row_of, pieces, objectives, regulariser_fn)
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
        **derivatives,
    }
    opts.update({f"ipopt.{name}": value for name, value in config.ipopt_options})
    solver = ca.nlpsol(f"fit_{model}_{config.stiffness}", "ipopt", nlp, opts)
    w_mx, p_mx = nlp["x"], nlp["p"]
    cost = sum(ca.sum2(blk(w_mx, p_mx)) for blk in objectives)
    outputs = ca.Function("fit_outputs", [w_mx, p_mx], [ca.Function("times", [w], [ca.horzcat(*times)])(w_mx), cost])
    states = ca.Function("fit_states", [w], full)
    return CollocationNlp(
        config=config, solver=solver, x=xl, p=pl, g_bounds=(lbg, ubg), g_blocks=g_blocks,
        build_time_s=time.perf_counter() - t_start, outputs=outputs, states=states,
    )
