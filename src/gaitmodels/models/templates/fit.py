"""Fitting the B-SLIP and VPP templates to an averaged human gait cycle (Kelly & Wensing 2024, §2.4–2.5).

:func:`fit_template` solves the direct-collocation NLP of :mod:`.nlp` for one variant (:mod:`.variants`; one cached
IPOPT solver per configuration, the data of a :class:`~.target.FitTarget` as NLP parameters) and returns a
:class:`TemplateFit`: the optimised trajectories, k(t), model GRF, the metrics ε_C, ε_G, ε_tp of
:mod:`gaitmodels.metrics` (SPEC_NOTES §3.3 item 11), a forward re-simulation of the optimised controls (CVODES
over the collocated phases, or :func:`~.simulate.simulate`'s event-driven ``solve_ivp`` where that cannot decide or
``FitOptions.resimulation="full"``), physical checks and the active bounds (:mod:`.diagnostics`).
:func:`fit_variants` fits several variants and returns a :class:`TemplateFits`.

The formulation follows :class:`FitOptions`: its ``protocol`` ("gaitmodels", default, or "kelly2024", the authors'
published code) fixes the choices that differ (:data:`PROTOCOLS`: weighting, reference times, retries, the total
duration, the k̇-change regulariser, and before the fit the GRF smoothing of the events,
:data:`PROTOCOL_EVENT_SMOOTHING_S`); every bound is a field. docs/methods.md ("Fit protocols") compares paper,
authors' code and both protocols point by point. Details of this module:

- retries: while the objective exceeds ``retry_threshold`` (1e-4, paper) up to ``max_retries`` (4) further
  attempts; kelly2024 re-solves from the previous solution (the authors); gaitmodels re-seeds an attempt that
  converged above the threshold from the authors' guess, then from the data guess with other stiffness guesses
  (re-solving from a converged point returns it), one that did not converge from its own result, and stops once an
  attempt converges to the best objective so far (relative 1e-6); the best converged attempt is kept; with
  ``retry_rule="converged"`` (gaitmodels) an attempt IPOPT ends with ``Solve_Succeeded`` is not retried at all
  (docs/methods.md, "Study speed");
- the gaitmodels initial guess from the data: CoM position and velocity from the Fourier fits; ℓ0 from the no-slip
  stance geometry ``x(t_LO) − x(t_TD) = √(ℓ0² − z_h,TD²) + √(ℓ0² − z_h,LO²)`` of both legs (the pelvis CoM can sit
  above the measured leg length); θ_TD and the feet from the same geometry; k = m g / (vertical CoM range + 1 cm)
  (≈ 15 kN/m on the real cycles); k̇ = 0; VPP trunk 0.05 rad;
- the multi-start (``FitOptions.multistart``, opt-in): the guess with its retries, :data:`START_DESIGN` and the
  twin variant's solution, the best optimum kept (:func:`fit_template`); base fits are cached per (target, variant,
  options) so a twin's starts are solved once per process (:func:`clear_fit_cache`);
- status: "converged", "converged_at_bounds", "failed_checks" (a check failed, named in the reasons) or
  "solver_failed"; bound diagnostics (:func:`bound_diagnostics`), IPOPT's multipliers per active bound group
  (:func:`~.diagnostics.bound_sensitivity`), the parameters a bound sets (``bound_determined``) and, for
  ``FitOptions.relax``, a re-solve with the bound relaxed (:func:`_relaxations`);
- the objective is scaled internally by ``1e4/(T L²)`` (order one); the reported objective is unscaled.
"""

from __future__ import annotations

import hashlib
import pickle
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from functools import cache
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from gaitmodels._repr import short_repr
from gaitmodels._result import Plottable, jsonable
from gaitmodels.constants import G
from gaitmodels.errors import InvalidParameterError
from gaitmodels.metrics import (
    authors_reference_times,
    com_error,
    com_error_authors,
    grf_error,
    grf_error_authors,
    timing_error,
)
from gaitmodels.models.templates.diagnostics import (
    active_bounds,
    bound_diagnostics,
    bound_sensitivity,
    describe_bounds,
)
from gaitmodels.models.templates.dynamics import KN, TemplateParams, leg_function
from gaitmodels.models.templates.nlp import (
    PHASES,
    STANCE,
    SUPPORT,
    CollocationNlp,
    NlpConfig,
    build_solver,
    feet_of_phase,
)
from gaitmodels.models.templates.options import (
    PROTOCOL_EVENT_SMOOTHING_S,
    PROTOCOLS,
    FitOptions,
    protocol_cycle_options,
    relaxed,
)
from gaitmodels.models.templates.simulate import PiecewiseRate, simulate
from gaitmodels.models.templates.target import FitTarget
from gaitmodels.models.templates.variants import MODEL_NAMES, STIFFNESS_NAMES, TemplateBody, body, variant

TRUNK_GUESS_RAD = 0.05
AUTHORS_GUESS = {"trunk_deg": 10.0, "k_kn_per_m": 20.0, "theta_deg": 20.0}
"""The authors' initial guess (SPEC_NOTES §5), used by the kelly2024 protocol."""
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")

# re-exported: the fit's inputs live in .target and .options, its diagnostics in .diagnostics
__all__ = ["FitOptions", "FitTarget", "PROTOCOLS", "PROTOCOL_EVENT_SMOOTHING_S", "TemplateFit", "TemplateFits",
           "bound_diagnostics", "describe_bounds", "fit_template", "fit_variants", "protocol_cycle_options"]


@dataclass(frozen=True)
class TemplateFit(Plottable):
    """A template fit and its whole story. Leg arrays are (n, 2) with columns (A, B); n = 4·N·d + 1 points
    (t = 0, then every collocation point; a phase's last point is its end).

    Attributes
    ----------
    model, stiffness : the variant ("bslip"/"vpp", "constant"/"varying"); protocol : the fit protocol.
    status : "converged"; "converged_at_bounds" (converged, with a bound or limit active: see ``bounds_active``);
        "failed_checks" (IPOPT converged, but a re-simulation, tension, bound or timing check failed: named in
        ``reasons``); "solver_failed" (IPOPT did not converge). solver_status : IPOPT's return status of the kept
        attempt.
    success : True exactly for "converged" and "converged_at_bounds".
    reasons : why it is not a success (empty when it is); notes : what the reader must know about the numbers
        (an active bound, ε_G over part of the cycle, why a metric is missing).
    iterations : IPOPT iterations summed over attempts; attempts : number of solves.
    build_time_s : solver construction time (0 when a cached solver was reused); solve_time_s : all attempts.
    objective : Σ w_j ‖y_j − y_hum‖² of the kept attempt (m²·s with absolute weighting).
    time_s, phase_index : (n,) absolute time since heel strike and phase (0..3 = DS1, SS1, DS2, SS2).
    state : (n, n_state) model state (:data:`~.dynamics.STATE_NAMES`; k NaN for a leg in swing); com : (n, 2) CoM;
    human_com : (n, 2) human Fourier CoM at the same times.
    stiffness_kn_per_m, stiffness_rate_kn_per_m_s : (n, 2), NaN for a leg in swing.
    grf_x, grf_z, leg_length : (n, 2) model forces [N] (0 in swing) and leg lengths (NaN in swing).
    trunk_angle_rad : (n,) VPP trunk angle φ, None for the B-SLIP.
    phase_durations_s, human_phase_durations_s : (4,).
    touchdown_angles_rad : (θ_A at t = 0, θ_B at DS2), from the vertical.
    feet_m : (p_B in DS1, p_A, p_B from DS2); rest_length_m : ℓ0.
    eps_com, eps_grf, eps_timing_s : the metrics; ε_C with each point at its own time.
    eps_com_authors : ε_C as the authors' code computes it (element-start states against the human CoM one element
        later, :func:`gaitmodels.metrics.com_error_authors`), comparable with the paper's Table 3.
    eps_grf_authors : ε_G as the authors' code computes it (:func:`gaitmodels.metrics.grf_error_authors`).
    eps_grf_coverage : share of the model's points where a measured force exists for both feet (ε_G is computed
        over those; NaN with a note when there is none).
    bounds_active : which bounds and limits the optimum sits on (:func:`bound_diagnostics`).
    resim_status, resim_max_deviation_m : forward re-simulation result and its largest CoM deviation
        from the collocation solution over their common span; resim_phase_durations_s.
    checks : name → bool.
    bound_sensitivity : per active bound group (:data:`~.options.RELAXATIONS` names) the objective's sensitivity to
        the bound, ∂J/∂b from IPOPT's multipliers, in objective units per bound unit
        (:func:`~.diagnostics.bound_sensitivity`).
    bound_determined : the fitted parameters a bound sets ("k", "k_min", "k_max", "rest_length",
        "touchdown_angle") → "floor" / "ceiling": printed "k = 10.0 kN/m, on its floor", never as a plain value.
    n_starts, n_distinct_optima : starts of the multi-start (the guess, the design, the twin, a given seed) and the
        distinct optima they reached (objectives more than 1% apart); guess_gap : (J_guess − J_best)/J_best of what
        IPOPT minimised, the protocol guess's optimum against the kept one (0: the guess found the best; NaN: it did
        not converge); start_objectives : start → that objective (None: no convergence).
    relaxations : per bound of ``FitOptions.relax``: the re-solve with that bound relaxed (:func:`_relaxations`).
    timings_s : where the fit's wall time went [s]: ``guess`` (bounds, parameters, initial guess), ``attempts``
        (IPOPT wall time, one entry per solve), ``result`` (trajectories, metrics, checks, bound diagnostics) and
        ``resimulation`` (the forward check); ``resimulation_path`` says which check ran ("fast" or "full");
        ``attempt_cpu`` (CPU seconds), ``attempt_iterations``, ``attempt_peak_inf_du`` (IPOPT's largest scaled
        dual infeasibility), ``attempt_starts``, ``attempt_objectives`` and
        ``attempt_status`` per solve.
    """

    __repr__ = short_repr

    model: str
    stiffness: str
    protocol: str
    status: str
    solver_status: str
    success: bool
    reasons: tuple[str, ...]
    notes: tuple[str, ...]
    iterations: int
    attempts: int
    build_time_s: float
    solve_time_s: float
    objective: float
    time_s: np.ndarray
    phase_index: np.ndarray
    state: np.ndarray
    com: np.ndarray
    human_com: np.ndarray
    stiffness_kn_per_m: np.ndarray
    stiffness_rate_kn_per_m_s: np.ndarray
    grf_x: np.ndarray
    grf_z: np.ndarray
    leg_length: np.ndarray
    trunk_angle_rad: np.ndarray | None
    phase_durations_s: np.ndarray
    human_phase_durations_s: np.ndarray
    touchdown_angles_rad: np.ndarray
    feet_m: np.ndarray
    rest_length_m: float
    leg_length_m: float
    mass_kg: float
    eps_com: float
    eps_com_authors: float
    eps_grf: float
    eps_grf_authors: float
    eps_grf_coverage: float
    eps_timing_s: float
    bounds_active: dict[str, Any]
    resim_status: str
    resim_max_deviation_m: float
    resim_phase_durations_s: np.ndarray
    checks: dict[str, bool]
    bound_sensitivity: dict[str, float] = field(default_factory=dict)
    bound_determined: dict[str, str] = field(default_factory=dict)
    n_starts: int = 1
    n_distinct_optima: int = 1
    guess_gap: float = 0.0
    start_objectives: dict[str, float | None] = field(default_factory=dict, repr=False)
    relaxations: dict[str, dict[str, Any]] = field(default_factory=dict)
    solution: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    timings_s: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def label(self) -> str:
        return variant(self.model, self.stiffness).label

    def stiffness_range_kn_per_m(self) -> tuple[float, float]:
        return float(np.nanmin(self.stiffness_kn_per_m)), float(np.nanmax(self.stiffness_kn_per_m))

    def to_dict(self) -> dict[str, Any]:
        """Scalars and short vectors (the ``gaitmodels fit --json`` payload)."""
        k_min, k_max = self.stiffness_range_kn_per_m()
        return {
            "model": self.model, "stiffness": self.stiffness, "protocol": self.protocol, "status": self.status,
            "solver_status": self.solver_status, "success": self.success, "reasons": list(self.reasons),
            "notes": list(self.notes), "iterations": self.iterations, "attempts": self.attempts,
            "solve_time_s": self.solve_time_s, "build_time_s": self.build_time_s, "objective": self.objective,
            "eps_com": self.eps_com, "eps_com_authors": self.eps_com_authors,
            "eps_grf": _finite_or_none(self.eps_grf), "eps_grf_authors": _finite_or_none(self.eps_grf_authors),
            "eps_grf_coverage": self.eps_grf_coverage,
            "eps_timing_s": self.eps_timing_s, "bounds_active": dict(self.bounds_active),
            "stiffness_kn_per_m": {"min": k_min, "max": k_max}, "rest_length_m": self.rest_length_m,
            "touchdown_angles_deg": np.rad2deg(self.touchdown_angles_rad).tolist(),
            "phase_durations_s": self.phase_durations_s.tolist(),
            "human_phase_durations_s": self.human_phase_durations_s.tolist(),
            "feet_m": self.feet_m.tolist(),
            "trunk_angle_deg": None if self.trunk_angle_rad is None else
            {"min": float(np.rad2deg(self.trunk_angle_rad.min())),
             "max": float(np.rad2deg(self.trunk_angle_rad.max()))},
            "resim_status": self.resim_status, "resim_max_deviation_m": self.resim_max_deviation_m,
            "checks": dict(self.checks),
            "bound_determined": list(self.bound_determined), "bound_determined_side": dict(self.bound_determined),
            "bound_sensitivity": dict(self.bound_sensitivity),
            "n_starts": self.n_starts, "n_distinct_optima": self.n_distinct_optima,
            "guess_gap": _finite_or_none(self.guess_gap),
            "start_objectives": dict(self.start_objectives), "relaxations": jsonable(self.relaxations),
        }

    @property
    def at_bounds(self) -> bool:
        return self.status == "converged_at_bounds"

    def parameter_text(self, name: str) -> str:
        """A fitted parameter as text, with ", on its floor/ceiling" when a bound sets it (``bound_determined``),
        e.g. "k = 10.0 kN/m, on its floor"; ``name`` one of "k", "k_min", "k_max", "rest_length",
        "touchdown_angle"."""
        return parameter_text(name, self.bound_determined.get(name), self.stiffness_kn_per_m, self.rest_length_m,
                              self.touchdown_angles_rad)

    def rest_length_text(self) -> str:
        """ℓ0 [m] for a table cell, with "on its floor/ceiling" where a bound sets it."""
        return self.parameter_text("rest_length").removeprefix("ℓ0 = ").replace(" m", "", 1)

    def stiffness_text(self) -> str:
        """k [kN/m] for a table cell: the constant k, or "min – max" of k(t), each with "on its floor/ceiling" where
        a bound sets it."""
        if not variant(self.model, self.stiffness).law.rate_control:
            return self.parameter_text("k").removeprefix("k = ").replace(" kN/m", "")
        low, high = (self.parameter_text(n).split(" = ")[1] for n in ("k_min", "k_max"))
        return f"{low.replace(' kN/m', '')} – {high.replace(' kN/m', '')}"

    def to_dataframe(self) -> pd.DataFrame:
        """One row per point: time, phase, CoM (model, human), per-leg k, k̇, GRF, leg length (SI, k in kN/m)."""
        cols: dict[str, Any] = {"time_s": self.time_s, "phase": np.array(PHASES)[self.phase_index],
                                "com_x_m": self.com[:, 0], "com_z_m": self.com[:, 1],
                                "human_com_x_m": self.human_com[:, 0], "human_com_z_m": self.human_com[:, 1]}
        for i, leg in enumerate("AB"):
            cols[f"stiffness_{leg}_kn_per_m"] = self.stiffness_kn_per_m[:, i]
            cols[f"stiffness_rate_{leg}_kn_per_m_s"] = self.stiffness_rate_kn_per_m_s[:, i]
            cols[f"grf_{leg}_x_n"] = self.grf_x[:, i]
            cols[f"grf_{leg}_z_n"] = self.grf_z[:, i]
            cols[f"leg_length_{leg}_m"] = self.leg_length[:, i]
        if self.trunk_angle_rad is not None:
            cols["trunk_angle_rad"] = self.trunk_angle_rad
        return pd.DataFrame(cols)


@dataclass(frozen=True)
class TemplateFits(Plottable):
    """The fits of several variants to one target (:func:`fit_variants`, ``gaitmodels.fit_templates``): a sequence
    of :class:`TemplateFit`, also indexed by label (``fits["VPP (V)"]``).

    ``to_dict()`` is the ``gaitmodels fit --model all --json`` list with the target; ``to_dataframe()`` stacks the
    fits' point tables with ``model``, ``stiffness`` and ``variant`` columns; ``plot()`` draws them over the human
    cycle.
    """

    __repr__ = short_repr

    fits: tuple[TemplateFit, ...]
    target: FitTarget = field(repr=False)

    def __len__(self) -> int:
        return len(self.fits)

    def __iter__(self) -> Iterator[TemplateFit]:
        return iter(self.fits)

    def __getitem__(self, key: int | str) -> TemplateFit:
        if isinstance(key, str):
            for fit in self.fits:
                if key in (fit.label, variant(fit.model, fit.stiffness).key):
                    return fit
            raise KeyError(f"no fit {key!r}; fits: {', '.join(f.label for f in self.fits)}")
        return self.fits[key]

    def to_dict(self) -> dict[str, Any]:
        t = self.target
        return {"target": {"label": t.label, "mass_kg": t.mass_kg, "leg_length_m": t.leg_length_m,
                           "speed_m_s": t.speed_m_s, "cycle_time_s": t.cycle_time_s,
                           "phase_durations_s": t.phase_durations_s.tolist(), "notes": list(t.notes)},
                "fits": [f.to_dict() for f in self.fits]}

    def to_dataframe(self) -> pd.DataFrame:
        frames = [f.to_dataframe().assign(model=f.model, stiffness=f.stiffness, variant=f.label) for f in self.fits]
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


# ---------------------------------------------------------------------------------------------------------------
def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def _parameters(nlp: CollocationNlp, target: FitTarget, options: FitOptions) -> np.ndarray:
    p = np.zeros(nlp.p.size)
    for name, series in (("fourier_x", target.com_fourier_x), ("fourier_z", target.com_fourier_z)):
        n = nlp.config.n_harmonics
        if series.n_harmonics != n:
            raise InvalidParameterError(
                f"{target.label}: CoM Fourier fits need {n} harmonics, got {series.n_harmonics}")
        if abs(series.period_s - target.cycle_time_s) > 1e-9 * max(1.0, target.cycle_time_s):
            raise InvalidParameterError(f"{target.label}: Fourier period {series.period_s} s ≠ cycle time")
        nlp.p.put(p, name, np.concatenate([[series.a0, series.slope], series.a, series.b]))
    values = {"period_s": target.cycle_time_s, "mass_kg": target.mass_kg, "hip_offset_m": options.hip_offset_m,
              "vp_ds_m": options.vp_ds_m, "vp_ss_m": options.vp_ss_m, "inertia_kg_m2": options.inertia_kg_m2,
              "g": G, "absolute_weighting": 1.0 if options.weighting == "absolute" else 0.0,
              "reference_shift": 1.0 if options.reference_times == "element_end" else 0.0,
              "objective_scale": _objective_scale(target), "kdot_penalty": options.kdot_penalty,
              "kdot_change_penalty": options.kdot_change_penalty}
    for name, value in values.items():
        nlp.p.put(p, name, value)
    return p


def _objective_scale(target: FitTarget) -> float:
    return 1e4 / (target.cycle_time_s * target.leg_length_m**2)


def _node_times(durations: np.ndarray, n_el: int, nodes: np.ndarray) -> list[np.ndarray]:
    """Absolute times of each phase's columns (start, then the collocation points)."""
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    tau = np.concatenate([[0.0], (np.arange(n_el)[:, None] + nodes[None, 1:]).ravel()]) / n_el
    return [starts[i] + durations[i] * tau for i in range(4)]


def _rest_length_guess(target: FitTarget, model: TemplateBody, options: FitOptions, phi: float) -> float:
    """ℓ0 from the no-slip stance geometry of both legs (see the module docstring)."""
    d = target.phase_durations_s
    fx, fz = target.com_fourier_x, target.com_fourier_z
    spans = ((0.0, d[:3].sum()), (d[:2].sum(), target.cycle_time_s + d[0]))  # (TD, LO) of A and B
    guesses = []
    for t_td, t_lo in spans:
        (x0, x1), (z0, z1) = model.hip(fx(np.array([t_td, t_lo])), fz(np.array([t_td, t_lo])), phi,
                                       options.hip_offset_m)
        reach = x1 - x0
        top = max(z0, z1)

        def gap(ell: float) -> float:
            return np.sqrt(max(ell**2 - z0**2, 0.0)) + np.sqrt(max(ell**2 - z1**2, 0.0)) - reach

        if reach > 0 and gap(top + 1.0) > 0:
            guesses.append(brentq(gap, top, top + 1.0))
    window = options.rest_length_window_m
    ell0 = float(np.mean(guesses)) if guesses else target.leg_length_m
    return float(np.clip(ell0, target.leg_length_m - window + 1e-3, target.leg_length_m + window - 1e-3))


def _initial_guess(nlp: CollocationNlp, target: FitTarget, options: FitOptions,
                   start: Start | None = None) -> np.ndarray:
    """The guess of ``start`` (default: ``options.initial_guess`` as it is): "data" (module docstring) or "authors"
    (ℓ0 = leg length, θ_TD = 20°, k = 20 kN/m, trunk 10°), with the start's changes (:class:`Start`); CoM position
    and velocity from the Fourier fits in every guess."""
    start = start or Start("guess")
    cfg = nlp.config
    model = body(cfg.model)
    names = model.states
    w = np.zeros(nlp.x.size)
    d = target.phase_durations_s
    k_lo, k_hi = options.k_min_kn_per_m, options.k_max_kn_per_m
    theta_lo, theta_hi = np.deg2rad(options.theta_min_deg), np.deg2rad(options.theta_max_deg)
    style = start.style or options.initial_guess
    if style == "other":
        style = "authors" if options.initial_guess == "data" else "data"
    authors = style == "authors"
    if authors:
        phi = np.deg2rad(AUTHORS_GUESS["trunk_deg"])
        ell0 = target.leg_length_m
        k0 = AUTHORS_GUESS["k_kn_per_m"]
    else:
        phi = TRUNK_GUESS_RAD
        ell0 = _rest_length_guess(target, model, options, phi if model.trunk else 0.0)
        z_range = float(np.ptp(target.com_fourier_z(np.linspace(0, target.cycle_time_s, 201))))
        k0 = target.mass_kg * G / (z_range + 0.01) / KN
    k0 = float(np.clip(start.k_scale * k0 if start.k_kn_per_m is None else start.k_kn_per_m, k_lo, k_hi))
    window = options.rest_length_window_m - 1e-3
    ell0 = float(np.clip(ell0 + start.rest_length_shift_m, target.leg_length_m - window, target.leg_length_m + window))
    if start.trunk_deg is not None:
        phi = np.deg2rad(start.trunk_deg)
    floor = options.trailing_k_min_kn_per_m if (cfg.variant.law.rate_control or options.constant_trailing_floor) \
        else k_lo
    k0_trailing = max(k0, floor)
    fx, fz = target.com_fourier_x, target.com_fourier_z
    scheme_nodes = np.concatenate([[0.0], _radau_nodes(cfg.degree)])
    times = _node_times(d, cfg.n_elements, scheme_nodes)
    for ph, t in enumerate(times):
        X = np.zeros((len(names), len(t)))
        X[names.index("x")], X[names.index("z")] = fx(t) - (fx(0.0) if options.start_at_origin else 0.0), fz(t)
        X[names.index("xdot")], X[names.index("zdot")] = fx(t, 1), fz(t, 1)
        if model.trunk:
            X[names.index("phi")] = phi
        sign = -1.0 if ph in (0, 2) else 1.0  # ż < 0 at each double-support start, > 0 at each single-support start
        zd0 = X[names.index("zdot"), 0]
        X[names.index("zdot"), 0] = sign * max(sign * zd0, options.zdot_start_min_m_s + 0.005)
        nlp.x.put(w, f"X{ph}", X[:-2])
        k = np.full((len(STANCE[ph]), cfg.n_elements + 1), k0)
        if ph == 0:
            k[1] = k0_trailing
        nlp.x.put(w, f"K{ph}", k)
    p_phi = phi if model.trunk else 0.0
    tt = np.array([0.0, d[:2].sum(), d[0]])  # TD of A, TD of B, LO of B
    xh, zh = model.hip(fx(tt) - (fx(0.0) if options.start_at_origin else 0.0), fz(tt), p_phi, options.hip_offset_m)
    if start.theta_deg is not None or authors:
        theta = np.full(2, np.deg2rad(start.theta_deg if start.theta_deg is not None else AUTHORS_GUESS["theta_deg"]))
    else:
        zh = np.minimum(zh, ell0 * np.cos(theta_lo))
        theta = np.clip(np.arccos(zh[:2] / ell0), theta_lo + 1e-3, theta_hi - 1e-3)
    p_a = xh[0] + ell0 * np.sin(theta[0])
    p_b2 = xh[1] + ell0 * np.sin(theta[1])
    p_b1 = xh[2] - np.sqrt(max(ell0**2 - min(zh[2], ell0) ** 2, 0.0))
    nlp.x.put(w, "durations", d)
    nlp.x.put(w, "rest_length", ell0)
    nlp.x.put(w, "theta_td", theta)
    nlp.x.put(w, "feet", [p_b1, p_a, p_b2])
    return w


def _radau_nodes(degree: int) -> np.ndarray:
    from gaitmodels.models.templates.collocation import radau_scheme

    return radau_scheme(degree).nodes[1:]


def _duration_bounds(target: FitTarget, options: FitOptions) -> tuple[np.ndarray, np.ndarray]:
    """Phase-duration windows: per phase type (authors: [min − δ, max + δ] of the two DS, likewise SS) or each
    phase its own ± δ; never below half the human value."""
    d, delta = target.phase_durations_s, options.duration_tolerance_s
    if options.timing_window == "phase_type":
        low = np.array([min(d[0], d[2]), min(d[1], d[3])])[[0, 1, 0, 1]] - delta
        high = np.array([max(d[0], d[2]), max(d[1], d[3])])[[0, 1, 0, 1]] + delta
    else:
        low, high = d - delta, d + delta
    return np.maximum(low, 0.5 * d), high


def _bounds(nlp: CollocationNlp, target: FitTarget, options: FitOptions) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds of one solve (FitOptions; SPEC_NOTES §5)."""
    cfg = nlp.config
    model = body(cfg.model)
    names = model.states
    lb, ub = np.full(nlp.x.size, -np.inf), np.full(nlp.x.size, np.inf)
    low_d, high_d = _duration_bounds(target, options)
    nlp.x.put(lb, "durations", low_d)
    nlp.x.put(ub, "durations", high_d)
    nlp.x.put(lb, "rest_length", target.leg_length_m - options.rest_length_window_m)
    nlp.x.put(ub, "rest_length", target.leg_length_m + options.rest_length_window_m)
    nlp.x.put(lb, "theta_td", np.deg2rad(options.theta_min_deg))
    nlp.x.put(ub, "theta_td", np.deg2rad(options.theta_max_deg))
    x_ref = target.com_fourier_x(np.linspace(0.0, target.cycle_time_s, 201))
    x_ref = x_ref - (x_ref[0] if options.start_at_origin else 0.0)
    nlp.x.put(lb, "feet", x_ref.min() - 2.0)
    nlp.x.put(ub, "feet", x_ref.max() + 2.0)
    v = target.speed_m_s  # belt speed on a treadmill, mean speed overground (the authors: the belt speed)
    trunk, rate = np.deg2rad([options.trunk_min_deg, options.trunk_max_deg]), np.deg2rad(options.trunk_rate_max_deg_s)
    zmax = options.zdot_max_m_s
    leg = target.leg_length_m  # CoM height within [L cos 30°, 2 L] (B-SLIP), [L cos 30°, 1.5 (L + r_h)] (VPP)
    z_top = model.z_max_m(leg, options.hip_offset_m)
    low = {"x": x_ref.min() - 0.5, "z": leg * np.cos(np.pi / 6), "xdot": v - options.xdot_window_m_s, "zdot": -zmax,
           "phi": trunk[0], "phidot": -rate}
    high = {"x": x_ref.max() + 0.5, "z": z_top, "xdot": v + options.xdot_window_m_s, "zdot": zmax, "phi": trunk[1],
            "phidot": rate}
    n_col = cfg.n_points + 1
    mech = names[:-2]  # the stiffness is bounded through K (element boundaries; linear in between)
    iz, ix = mech.index("zdot"), mech.index("xdot")
    for ph in range(4):
        nlp.x.put(lb, f"K{ph}", options.k_min_kn_per_m)
        nlp.x.put(ub, f"K{ph}", options.k_max_kn_per_m)
        lo = np.tile(np.array([low[n] for n in mech])[:, None], (1, n_col))
        hi = np.tile(np.array([high[n] for n in mech])[:, None], (1, n_col))
        if ph in (0, 2):  # CoM falling at the start of double support (paper §2.4), rising at single support's
            hi[iz, 0] = -options.zdot_start_min_m_s
        else:
            lo[iz, 0] = options.zdot_start_min_m_s
        if ph == 0:
            lo[ix, 0], hi[ix, 0] = v - options.xdot_start_window_m_s, v + options.xdot_start_window_m_s
            if options.start_at_origin:
                lo[mech.index("x"), 0] = hi[mech.index("x"), 0] = 0.0
        nlp.x.put(lb, f"X{ph}", lo)
        nlp.x.put(ub, f"X{ph}", hi)
        if cfg.variant.law.rate_control:
            bound = options.kdot_max_ds_kn_per_m_s if SUPPORT[ph] == "AB" else options.kdot_max_ss_kn_per_m_s
            nlp.x.put(lb, f"U{ph}", -bound)
            nlp.x.put(ub, f"U{ph}", bound)
    if cfg.variant.law.rate_control or options.constant_trailing_floor:
        k0_lb = nlp.x.get(lb, "K0")
        k0_lb[1, 0] = max(options.trailing_k_min_kn_per_m, options.k_min_kn_per_m)  # trailing leg B at t = 0
        nlp.x.put(lb, "K0", k0_lb)
    return lb, ub


def _constraint_bounds(nlp: CollocationNlp, target: FitTarget, options: FitOptions) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the rows set per solve: duration sum, the constant variant's tie, the k̇ neighbour limit."""
    lbg, ubg = nlp.g_bounds[0].copy(), nlp.g_bounds[1].copy()
    rows = nlp.g_blocks
    lbg[rows["duration_sum"]] = target.cycle_time_s - options.total_duration_tolerance_s
    ubg[rows["duration_sum"]] = target.cycle_time_s + options.total_duration_tolerance_s
    if not nlp.config.variant.law.rate_control and options.tie_constant_stiffness:
        lbg[rows["k_tie"]], ubg[rows["k_tie"]] = -options.tie_tolerance_kn_per_m, options.tie_tolerance_kn_per_m
    if "kdot_step" in rows:
        lbg[rows["kdot_step"]] = -options.kdot_step_limit_kn_per_m_s
        ubg[rows["kdot_step"]] = options.kdot_step_limit_kn_per_m_s
    return lbg, ubg


@dataclass(frozen=True)
class Start:
    """One initial guess of a fit: the guess of ``style`` ("data", "authors", "other": the one the protocol does not
    use; None: the protocol's ``FitOptions.initial_guess``) with its stiffness guess scaled by ``k_scale`` (or set to ``k_kn_per_m``), ℓ0
    shifted by ``rest_length_shift_m`` and, when given, θ_TD of both legs and the VPP trunk angle set [deg]."""

    label: str
    style: str | None = None
    k_scale: float = 1.0
    k_kn_per_m: float | None = None
    rest_length_shift_m: float = 0.0
    theta_deg: float | None = None
    trunk_deg: float | None = None


START_DESIGN: tuple[Start, ...] = (
    Start("k 35, ℓ0, θ from hip", "data", k_kn_per_m=35.0, trunk_deg=0.0),
    Start("k 25, ℓ0+4cm, θ from hip", "data", k_kn_per_m=25.0, rest_length_shift_m=0.04, trunk_deg=4.0),
    Start("other protocol's guess", "other"),
)
"""The multi-start design beside the protocol's own guess and the twin variant's solution (docs/methods.md,
"Multi-start"): two stiff starts whose touchdown angle follows from ℓ0 and the hip height (θ_TD = arccos(z_hip/ℓ0),
``theta_deg=None``, so each leg starts at ℓ0 at touchdown), both from the data guess under either protocol: k 35
kN/m at the data guess's ℓ0 (VPP trunk 0°) and k 25 kN/m at ℓ0 + 4 cm (trunk 4°); and the other protocol's guess
(gaitmodels: the authors' k 20 kN/m, ℓ0 = L, θ 20°, trunk 10°; kelly2024: the data guess); the data guess covers the
soft corner (k = m g / (Δz + 1 cm), 8–20 kN/m on the shared cycles). The stiff starts are for camargo 1.52 m/s VPP
(C), whose data guess stops at J 357 against 55. Measured per fit against the previous design (stiff starts at fixed
θ_TD 12° / 28°, ℓ0 ± 8 cm) on the gaitmodels protocol, 10 targets × 4 variants, ``FitOptions(max_solve_s=10)``
(``python docs/fit_survey.py designs``): both new starts converged in all 40 fits (at most 5.1 s of CPU a solve) and
the design reaches the best known optimum (1%) in all 40, as the previous one did; the previous stiff starts did not
converge in 11 of 80 solves (θ 28° at ℓ0 − 8 cm: a leg in tension at touchdown; 198 s of CPU of the 260 the two
used). kelly2024, 24 fits (6 targets): the new starts from the data guess converged in all 48 solves and reach the
best in all 24; from the authors' guess (θ_TD 20°, ℓ0 = L) 6 of 48 did not converge; the previous stiff starts 11 of
48."""
RESEEDS = (Start("authors' guess", "authors"), Start("k×1.5", "data", 1.5), Start("k×0.67", "data", 0.67),
           Start("k×2", "data", 2.0))
"""The gaitmodels retries' re-seeds of a converged attempt above the retry threshold, in this order."""


def random_starts(n: int, options: FitOptions, seed: int = 0) -> tuple[Start, ...]:
    """``n`` seeded random starts over the whole box: k uniform in the k bounds, ℓ0 the data guess ± 0.15 m,
    θ_TD uniform in its bounds, the VPP trunk uniform in its bounds (the reference the multi-start design is
    measured against, ``docs/fit_survey.py starts``)."""
    rng = np.random.default_rng(seed)
    return tuple(Start(f"random {i}", "data", k_kn_per_m=float(rng.uniform(options.k_min_kn_per_m,
                                                                            options.k_max_kn_per_m)),
                       rest_length_shift_m=float(rng.uniform(-0.15, 0.15)),
                       theta_deg=float(rng.uniform(options.theta_min_deg, options.theta_max_deg)),
                       trunk_deg=float(rng.uniform(options.trunk_min_deg, options.trunk_max_deg)))
                 for i in range(n))
DISTINCT_OPTIMA_RTOL = 0.01
"""Two optima whose objectives differ by more than this share are distinct (``TemplateFit.n_distinct_optima``)."""


@dataclass(frozen=True)
class _Attempt:
    """One IPOPT solve: from which start, its solution, status, cost and multipliers."""

    start: str
    w: np.ndarray
    status: str
    iterations: int
    time_s: float  # wall time of the solve [s]
    cpu_s: float  # this process's CPU time in the solve [s]
    peak_dual_infeasibility: float  # IPOPT's largest inf_du over the iterations (scaled)
    objective: float  # the unscaled CoM cost Σ w_j ‖y_j − y_hum‖²
    nlp_objective: float  # what IPOPT minimised: the scaled cost plus the varying fits' regulariser
    g: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray

    @property
    def converged(self) -> bool:
        return self.status in CONVERGED


@dataclass(frozen=True)
class _Problem:
    """One fit's solver, parameters and bounds."""

    nlp: CollocationNlp
    p: np.ndarray
    bounds: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    build_time_s: float

    def solve(self, w0: np.ndarray, start: str) -> _Attempt:
        nlp = self.nlp
        lb, ub, lbg, ubg = self.bounds
        t0, c0 = time.perf_counter(), time.process_time()
        sol = nlp.solver(x0=w0, p=self.p, lbx=lb, ubx=ub, lbg=lbg, ubg=ubg)
        elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
        stats = nlp.solver.stats()
        w = np.asarray(sol["x"]).ravel()
        inf_du = stats["iterations"]["inf_du"] if "iterations" in stats else []
        return _Attempt(start, w, str(stats["return_status"]), int(stats["iter_count"]), elapsed, cpu,
                        float(max(inf_du, default=np.nan)),
                        float(nlp.outputs(w, self.p)[1]), float(sol["f"]), np.asarray(sol["g"]).ravel(),
                        np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel())


def _problem(target: FitTarget, model: str, stiffness: str, opts: FitOptions) -> _Problem:
    cfg = opts.nlp_config(model, stiffness)
    fresh = cfg not in _built
    nlp = build_solver(cfg)
    _built.add(cfg)
    lb, ub = _bounds(nlp, target, opts)
    lbg, ubg = _constraint_bounds(nlp, target, opts)
    return _Problem(nlp, _parameters(nlp, target, opts), (lb, ub, lbg, ubg), nlp.build_time_s if fresh else 0.0)


def _retried(problem: _Problem, target: FitTarget, opts: FitOptions, w0: np.ndarray, label: str) -> list[_Attempt]:
    """The protocol's retries from one start (``FitOptions`` retry_rule, retry_seed, max_retries)."""
    attempts: list[_Attempt] = []
    for attempt in range(1 + opts.max_retries):
        a = problem.solve(w0, label if attempt == 0 else f"{label}, retry {attempt}")
        attempts.append(a)
        if a.converged and (a.objective <= opts.retry_threshold
                            or (opts.retry_rule == "converged" and a.status == CONVERGED[0])):
            break
        earlier = [e.objective for e in attempts[:-1] if e.converged]
        if attempt == opts.max_retries or (opts.stop_on_repeated_optimum and a.converged and earlier
                                           and abs(min(earlier) - a.objective) <= 1e-6 * abs(min(earlier))):
            break
        if opts.retry_seed == "previous" or not a.converged:
            w0 = a.w
        else:
            w0 = _initial_guess(problem.nlp, target, opts, RESEEDS[attempt % len(RESEEDS)])
    return attempts


def objectives_from(target: FitTarget, model: str, stiffness: str, starts: tuple[Start, ...],
                    options: FitOptions | None = None) -> dict[str, float | None]:
    """What IPOPT minimised at the optimum reached from each start (one solve each; None: no convergence), in the
    units of ``TemplateFit.start_objectives``: to check a fit against other starts (e.g. :func:`random_starts`)."""
    opts = options or FitOptions()
    problem = _problem(target, model, stiffness, opts)
    out = {}
    for s in starts:
        a = problem.solve(_initial_guess(problem.nlp, target, opts, s), s.label)
        out[s.label] = a.nlp_objective if a.converged else None
    return out


def _base_attempts(problem: _Problem, target: FitTarget, opts: FitOptions, initial: Any) -> list[_Attempt]:
    """With ``opts.multistart``: the given seed (if any), the protocol's guess with its retries and one solve from
    each start of :data:`START_DESIGN`; without: the given seed, else the protocol's guess, with its retries."""
    nlp = problem.nlp
    if initial is not None and not opts.multistart:  # the given seed alone, with the protocol's retries
        return _retried(problem, target, opts, _seed(nlp, target, opts, initial), "given")
    attempts = [] if initial is None else [problem.solve(_seed(nlp, target, opts, initial), "given")]
    attempts += _retried(problem, target, opts, _initial_guess(nlp, target, opts), "guess")
    if opts.multistart:
        attempts += [problem.solve(_initial_guess(nlp, target, opts, s), s.label) for s in START_DESIGN]
    return attempts


def fit_template(
    target: FitTarget,
    model: str = "bslip",
    stiffness: str = "varying",
    options: FitOptions | None = None,
    *,
    initial: np.ndarray | TemplateFit | None = None,
) -> TemplateFit:
    """Fit one template variant to a human gait cycle (Kelly & Wensing 2024 eq. 8 with the constraints of §2.4).

    With ``options.multistart`` (default) the fit is the best optimum over the protocol's guess (with its retries),
    the starts of :data:`START_DESIGN` and the twin variant's solution (C → V, V → C: the twin's own multi-start
    without a twin start, so a variant's numbers are the same whichever others are fitted); the result says how
    many starts ran, how many distinct optima they found and how far the guess's optimum is from the best.

    Parameters
    ----------
    target : FitTarget
    model : {"bslip", "vpp"}
    stiffness : {"constant", "varying"}
    options : FitOptions
        The protocol, bounds and solver settings (default ``FitOptions()``, the gaitmodels protocol).
    initial : a previous fit (e.g. the full average's fit, for a bootstrap resample) or a raw solution vector of
        the same configuration: one more start, solved first.

    Returns
    -------
    TemplateFit
        ``status`` "converged", "converged_at_bounds" (``bounds_active``), "failed_checks" (IPOPT converged, a
        check in ``reasons`` failed) or "solver_failed"; ``success`` is True exactly for the first two.
    """
    opts = options or FitOptions()
    problem, attempts, fit = _base_fit(target, model, stiffness, opts, initial)
    if opts.multistart:
        twin = _base_fit(target, model, next(law for law in STIFFNESS_NAMES if law != stiffness), opts, None)[2]
        if twin.checks["converged"]:
            extra = problem.solve(_convert_solution(twin, problem.nlp), "twin")
            best = min((a.nlp_objective for a in attempts if a.converged), default=np.inf)
            attempts = [*attempts, extra]
            fit = (_fit_from(problem, target, opts, attempts) if extra.converged and extra.nlp_objective < best
                   else _with_starts(fit, attempts, opts))
    if opts.relax:
        fit = replace(fit, relaxations=_relaxations(fit, target, opts))
    return fit


_BASE_CACHE: dict[tuple, tuple[_Problem, list[_Attempt], TemplateFit]] = {}
_BASE_CACHE_SIZE = 16


def _base_fit(target: FitTarget, model: str, stiffness: str, opts: FitOptions,
              initial: Any) -> tuple[_Problem, list[_Attempt], TemplateFit]:
    """The problem, attempts and fit of the base starts (:func:`_base_attempts`); cached per (target, variant,
    options) without a given seed, so a variant's twin start costs one solve when the twin was fitted in the same
    process."""
    key = None
    if initial is None:
        key = (hashlib.sha1(pickle.dumps(target)).hexdigest(), model, stiffness, replace(opts, relax=()))
        if key in _BASE_CACHE:  # nothing is built or solved again
            problem, attempts, fit = _BASE_CACHE[key]
            return problem, attempts, replace(fit, build_time_s=0.0)
    build_solver(opts.nlp_config(model, stiffness))  # (cached) outside the guess time
    t_guess = time.perf_counter()
    problem = _problem(target, model, stiffness, opts)
    t_guess = time.perf_counter() - t_guess
    attempts = _base_attempts(problem, target, opts, initial)
    out = problem, attempts, _fit_from(problem, target, opts, attempts, guess_s=t_guess)
    if key is not None:
        if len(_BASE_CACHE) >= _BASE_CACHE_SIZE:
            _BASE_CACHE.pop(next(iter(_BASE_CACHE)))
        _BASE_CACHE[key] = out
    return out


def clear_fit_cache() -> None:
    """Forget the cached base fits (the solvers stay built): the next fit solves from its starts again."""
    _BASE_CACHE.clear()


def _fit_from(problem: _Problem, target: FitTarget, opts: FitOptions, attempts: list[_Attempt],
              guess_s: float = 0.0) -> TemplateFit:
    """The result of the best converged attempt (least NLP objective; the last attempt when none converged)."""
    converged = [a for a in attempts if a.converged]
    best = min(converged, key=lambda a: a.nlp_objective) if converged else attempts[-1]
    timings: dict[str, Any] = {"guess": guess_s, "attempts": [a.time_s for a in attempts],
                               "attempt_cpu": [a.cpu_s for a in attempts],
                               "attempt_iterations": [a.iterations for a in attempts],
                               "attempt_peak_inf_du": [a.peak_dual_infeasibility for a in attempts],
                               "attempt_starts": [a.start for a in attempts],
                               "attempt_objectives": [a.objective for a in attempts],
                               "attempt_status": [a.status for a in attempts]}
    fit = _result(problem.nlp, target, opts, best, attempts, problem.build_time_s, problem.p, problem.bounds,
                  timings)
    return _with_starts(fit, attempts, opts)


def _with_starts(fit: TemplateFit, attempts: list[_Attempt], opts: FitOptions) -> TemplateFit:
    """``fit`` with the multi-start fields of ``attempts`` and the notes a reader needs about them: starts that
    reached other optima, starts stopped at the solve time limit."""
    fields = _multistart_fields(attempts)
    notes = [n for n in fit.notes if not n.startswith(("multi-start:", "stopped at the"))]
    if fields["n_distinct_optima"] > 1 or (np.isfinite(fields["guess_gap"]) and fields["guess_gap"] > 0.01):
        gap = fields["guess_gap"]
        notes.append(f"multi-start: {fields['n_distinct_optima']} distinct optima over {fields['n_starts']} starts"
                     + (f"; the protocol's guess alone reached an objective {100 * gap:.0f}% above the best"
                        if np.isfinite(gap) and gap > 0.01 else "; the protocol's guess reached the best"))
    slow = sorted({a.start for a in attempts if a.status == "Maximum_CpuTime_Exceeded"})
    if slow:
        notes.append(f"stopped at the {opts.max_solve_s:g} s CPU limit of a solve (not converged): " + ", ".join(slow))
    return replace(fit, notes=tuple(notes), **fields)


def _multistart_fields(attempts: list[_Attempt]) -> dict[str, Any]:
    """``n_starts``, ``n_distinct_optima``, ``guess_gap``, ``start_objectives`` and the attempt totals of a fit's
    attempts (objectives: what IPOPT minimised, by start; None where it did not converge)."""
    firsts = [a for a in attempts if ", retry" not in a.start]
    by_start: dict[str, float | None] = {}
    for a in attempts:
        label = a.start.split(", retry")[0]
        if a.converged and (by_start.get(label) is None or a.nlp_objective < by_start[label]):
            by_start[label] = a.nlp_objective
        by_start.setdefault(label, None)
    values = sorted(v for v in by_start.values() if v is not None)
    distinct = sum(1 for i, v in enumerate(values) if i == 0 or v > values[i - 1] * (1 + DISTINCT_OPTIMA_RTOL))
    best = values[0] if values else float("nan")
    guess = by_start.get("guess", by_start.get("given"))
    gap = float((guess - best) / abs(best)) if guess is not None and values and best != 0 else float("nan")
    return {"n_starts": len(firsts), "n_distinct_optima": distinct, "guess_gap": gap,
            "start_objectives": by_start, **_attempt_totals(attempts)}


_built: set[NlpConfig] = set()


def _seed(nlp: CollocationNlp, target: FitTarget, opts: FitOptions, initial: Any) -> np.ndarray:
    if initial is None:
        return _initial_guess(nlp, target, opts)
    if isinstance(initial, TemplateFit):
        if initial.model != nlp.config.model:
            raise InvalidParameterError(f"cannot seed a {nlp.config.model} fit from a {initial.model} fit")
        return _convert_solution(initial, nlp)
    w = np.asarray(initial, float).ravel()
    if w.shape != (nlp.x.size,):
        raise InvalidParameterError(f"initial solution has {w.size} entries, the NLP has {nlp.x.size}")
    return w


def _convert_solution(fit: TemplateFit, nlp: CollocationNlp) -> np.ndarray:
    """Reuse a fit's durations, ℓ0, angles, feet and states (controls 0) as the seed of another configuration."""
    w = np.zeros(nlp.x.size)
    n_col = nlp.config.n_points + 1
    if len(fit.time_s) != 4 * (n_col - 1) + 1:
        raise InvalidParameterError("seed fit uses another collocation grid")
    nlp.x.put(w, "durations", fit.phase_durations_s)
    nlp.x.put(w, "rest_length", fit.rest_length_m)
    nlp.x.put(w, "theta_td", fit.touchdown_angles_rad)
    nlp.x.put(w, "feet", fit.feet_m)
    cfg = nlp.config
    for ph in range(4):
        cols = np.concatenate([[_phase_start(fit, ph)], np.flatnonzero(fit.phase_index == ph)[-(n_col - 1):]])
        nlp.x.put(w, f"X{ph}", fit.state[cols, :-2].T)
        k = fit.state[cols][:, [-2 + leg for leg in STANCE[ph]]].T
        k[:, 0] = np.where(np.isfinite(k[:, 0]), k[:, 0], k[:, 1])  # a touching-down leg: NaN at the phase start
        k = k[:, ::cfg.degree]  # at the element boundaries
        nlp.x.put(w, f"K{ph}", k if cfg.variant.law.rate_control else np.nanmean(k, axis=1, keepdims=True))
    return w


def _phase_start(fit: TemplateFit, ph: int) -> int:
    return 0 if ph == 0 else int(np.flatnonzero(fit.phase_index == ph - 1)[-1])


def _result(nlp: CollocationNlp, target: FitTarget, opts: FitOptions, best: _Attempt, attempts: list[_Attempt],
            build_s: float,
            p: np.ndarray, bounds: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
            timings: dict[str, Any] | None = None) -> TemplateFit:
    t_result = time.perf_counter()
    cfg = nlp.config
    model, names = cfg.model, body(cfg.model).states
    nx, n_col = len(names), cfg.n_points + 1
    w, solver_status, cost, g = best.w, best.status, best.objective, best.g
    X = [np.asarray(v) for v in nlp.states(w)]
    U = [nlp.x.get(w, f"U{ph}") if cfg.variant.law.rate_control else
         np.zeros((len(STANCE[ph]), cfg.n_elements)) for ph in range(4)]
    durations = nlp.x.get(w, "durations").ravel()
    ell0 = float(nlp.x.get(w, "rest_length")[0, 0])
    theta = nlp.x.get(w, "theta_td").ravel()
    feet = nlp.x.get(w, "feet").ravel()
    times = np.concatenate([[0.0], np.asarray(nlp.outputs(w, p)[0]).ravel()])
    params = TemplateParams(mass_kg=target.mass_kg, rest_length_m=ell0, hip_offset_m=opts.hip_offset_m,
                            vp_ds_m=opts.vp_ds_m, vp_ss_m=opts.vp_ss_m, inertia_kg_m2=opts.inertia_kg_m2)
    phase_feet = [feet_of_phase(feet, ph) for ph in range(4)]

    state = np.vstack([X[0][:, :1].T] + [X[ph][:, 1:].T for ph in range(4)])
    phase_index = np.concatenate([[0]] + [np.full(n_col - 1, ph) for ph in range(4)])
    n = len(times)
    k = state[:, nx - 2:].copy()
    kdot = np.zeros((n, 2))
    grf_x, grf_z, lengths = np.zeros((n, 2)), np.zeros((n, 2)), np.full((n, 2), np.nan)
    for ph in range(4):
        rows = np.flatnonzero(phase_index == ph)
        legs = leg_function(model, SUPPORT[ph], cfg.psi).call(
            [state[rows].T, np.array(phase_feet[ph]), params.vector(SUPPORT[ph])])
        legs = [np.asarray(v).T for v in legs]
        grf_x[rows], grf_z[rows] = legs[5], legs[6]
        local = np.concatenate([[0], np.repeat(np.arange(cfg.n_elements), cfg.degree)]) if ph == 0 else \
            np.repeat(np.arange(cfg.n_elements), cfg.degree)
        for row, leg in enumerate(STANCE[ph]):
            lengths[rows, leg] = legs[1][:, leg]
            kdot[rows, leg] = U[ph][row, local]
        for leg in (0, 1):
            if leg not in STANCE[ph]:
                k[rows, leg] = np.nan
                kdot[rows, leg] = np.nan
    com = state[:, :2]
    x0 = target.com_fourier_x(0.0) if opts.start_at_origin else 0.0
    human = np.column_stack([target.com_fourier_x(times) - x0, target.com_fourier_z(times)])
    pts = slice(1, None)  # the 4·N·d collocation points (the metrics' points)
    eps_c = com_error(com[pts], human[pts], target.leg_length_m)
    # the authors' pairing: each element's start state against the human CoM at the element's end
    starts = np.arange(4 * cfg.n_elements) * cfg.degree  # rows of the element-start states
    t_auth = authors_reference_times(durations, cfg.n_elements)
    eps_c_authors = com_error_authors(com[starts], np.column_stack(
        [target.com_fourier_x(t_auth) - x0, target.com_fourier_z(t_auth)]), target.leg_length_m)
    notes: list[str] = []
    eps_g, eps_g_authors, coverage = float("nan"), float("nan"), 0.0
    if target.force_z_n is None:
        notes.append("ε_G not computed: no measured per-foot vertical force for this cycle")
    else:
        eps_g, coverage = grf_error(times[pts], grf_z[pts], target.force_time_s, target.force_z_n, target.mass_kg,
                                    period_s=target.cycle_time_s, return_coverage=True)
        eps_g_authors = grf_error_authors(times[pts], grf_z[pts], target.force_time_s, target.force_z_n,
                                          target.mass_kg)
        if coverage == 0:
            notes.append("ε_G not computed: the plates measured no part of the cycle for both feet")
        elif coverage < 1:
            notes.append(f"ε_G over the {100 * coverage:.0f}% of the cycle where the plates measured both feet "
                         "(a stance off the force plates)")
    eps_t = timing_error(durations, target.phase_durations_s)

    t_resim = time.perf_counter()
    resim_status, deviation, resim_durations, resim_path = _resimulate(model, cfg, opts, params, X, U, durations,
                                                                       theta, feet, times, com)
    resim_s = time.perf_counter() - t_resim
    tol_len = 1e-6
    stance_over = np.nanmax(lengths - ell0)
    state[:, nx - 2:] = k
    lb, ub, lbg, ubg = bounds
    low_d, high_d = nlp.x.get(lb, "durations").ravel(), nlp.x.get(ub, "durations").ravel()
    checks = {
        "converged": solver_status in CONVERGED,
        "no_tension": bool(stance_over <= tol_len),
        "within_bounds": bool(np.all(w >= lb - 1e-6 * (1 + np.abs(lb))) and np.all(w <= ub + 1e-6 * (1 + np.abs(ub)))
                              and np.all(g >= lbg - 1e-6) and np.all(g <= ubg + 1e-6)),
        "durations": bool(abs(durations.sum() - target.cycle_time_s) <= opts.total_duration_tolerance_s + 1e-6
                          and np.all(durations >= low_d - 1e-6) and np.all(durations <= high_d + 1e-6)),
        "resimulation": bool(resim_status == "completed" and deviation <= opts.resim_tolerance_m),
    }
    reasons = []
    if not checks["converged"]:
        reasons.append(f"IPOPT did not converge: {solver_status}" + (
            f" (stopped at FitOptions.max_solve_s = {opts.max_solve_s:g} s of CPU: the data or the start leads the "
            "solver into a diverging, ever slower factorisation)" if solver_status == "Maximum_CpuTime_Exceeded"
            else ""))
    if not checks["no_tension"]:
        reasons.append(f"a stance leg is longer than ℓ0 by {1000 * stance_over:.3f} mm (tension)")
    if not checks["within_bounds"]:
        reasons.append("a variable or constraint is outside its bounds")
    if not checks["durations"]:
        reasons.append("phase durations violate the timing constraints")
    if not checks["resimulation"]:
        early = np.flatnonzero(np.abs(resim_durations - durations) > 1e-3)
        why = (f"; its {PHASES[early[0]]} lasts {resim_durations[early[0]]:.3f} s against the fit's "
               f"{durations[early[0]]:.3f} s (an event the collocation does not forbid, e.g. the swing leg reaching "
               "its touchdown height early, ends the phase)") if len(early) else ""
        reasons.append(f"forward re-simulation {resim_status!r} deviates {1000 * deviation:.2f} mm from the "
                       f"collocation solution (tolerance {1000 * opts.resim_tolerance_m:.1f} mm){why}")
    groups = active_bounds(nlp, w, g, bounds)  # once, for the shares and flags and for the multipliers
    active = bound_diagnostics(nlp, w, g, bounds, groups)
    sensitivity = bound_sensitivity(groups, best.lam_x, best.lam_g, float(nlp.p.get(p, "objective_scale")[0, 0]))
    determined = _bound_determined(nlp, w, bounds, active)
    if not checks["converged"]:
        status = "solver_failed"
    elif reasons:
        status = "failed_checks"
    elif active["any"]:
        status = "converged_at_bounds"
    else:
        status = "converged"
    if checks["converged"] and active["any"]:
        notes.insert(0, "converged at bounds: " + describe_bounds(active))
    if determined:
        notes.insert(0, "set by a bound, not by the data: " + "; ".join(
            parameter_text(name, side, k, ell0, theta) for name, side in determined.items()))
    return TemplateFit(
        model=model, stiffness=cfg.stiffness, protocol=opts.protocol, status=status, solver_status=solver_status,
        success=status in SUCCESS_STATUSES, reasons=tuple(reasons), notes=tuple(notes),
        **_attempt_totals(attempts), build_time_s=build_s, objective=cost, time_s=times, phase_index=phase_index,
        state=state, com=com, human_com=human, stiffness_kn_per_m=k, stiffness_rate_kn_per_m_s=kdot,
        grf_x=grf_x, grf_z=grf_z, leg_length=lengths,
        trunk_angle_rad=state[:, names.index("phi")] if body(model).trunk else None,
        phase_durations_s=durations, human_phase_durations_s=target.phase_durations_s.copy(),
        touchdown_angles_rad=theta, feet_m=feet, rest_length_m=ell0, leg_length_m=target.leg_length_m,
        mass_kg=target.mass_kg, eps_com=eps_c, eps_com_authors=eps_c_authors, eps_grf=eps_g,
        eps_grf_authors=eps_g_authors,
        eps_grf_coverage=coverage, eps_timing_s=eps_t, bounds_active=active, resim_status=resim_status,
        resim_max_deviation_m=deviation, resim_phase_durations_s=resim_durations, checks=checks,
        bound_sensitivity=sensitivity, bound_determined=determined, solution=w,
        timings_s=dict(timings or {}) | {"result": time.perf_counter() - t_result - resim_s,
                                         "resimulation": resim_s, "resimulation_path": resim_path},
    )


RELAX_CHANGE_RTOL = 0.01
"""A relaxed re-solve changes the fit when k_min, k_max, ℓ0 or a touchdown angle moves by more than this share."""


def _relaxations(fit: TemplateFit, target: FitTarget, opts: FitOptions) -> dict[str, dict[str, Any]]:
    """Per bound of ``opts.relax``: one re-solve from the fit's optimum with that bound relaxed
    (:func:`~.options.relaxed`), with its objective, ε_C, parameters and whether they moved (``changed``: by more
    than ``RELAX_CHANGE_RTOL``); the multiplier-based sensitivity of the bound beside it."""
    out = {}
    before = _summary(fit)
    for name in opts.relax:
        loose = relaxed(opts, name)
        problem = _problem(target, fit.model, fit.stiffness, loose)
        after = _fit_from(problem, target, loose,
                          [problem.solve(_seed(problem.nlp, target, opts, fit.solution), "relaxed")])
        now = _summary(after)
        moved = {key: now[key] - before[key] for key in before
                 if abs(now[key] - before[key]) > RELAX_CHANGE_RTOL * max(abs(before[key]), 1e-9)}
        out[name] = {"status": after.status, "objective": after.objective,
                     "objective_change": after.objective - fit.objective, "eps_com": after.eps_com,
                     "eps_grf": after.eps_grf, **now, "changed": bool(moved) and after.checks["converged"],
                     "moved": moved, "sensitivity": fit.bound_sensitivity.get(name)}
    return out


def _summary(fit: TemplateFit) -> dict[str, float]:
    k_min, k_max = fit.stiffness_range_kn_per_m()
    theta = np.rad2deg(fit.touchdown_angles_rad)
    return {"k_min_kn_per_m": k_min, "k_max_kn_per_m": k_max, "rest_length_m": fit.rest_length_m,
            "touchdown_angle_a_deg": float(theta[0]), "touchdown_angle_b_deg": float(theta[1])}


SUCCESS_STATUSES = ("converged", "converged_at_bounds")
"""The statuses of a fit whose numbers can be used (``TemplateFit.success``)."""


def _attempt_totals(attempts: list[_Attempt]) -> dict[str, Any]:
    return {"iterations": sum(a.iterations for a in attempts), "attempts": len(attempts),
            "solve_time_s": sum(a.time_s for a in attempts)}


def _bound_determined(nlp: CollocationNlp, w: np.ndarray, bounds: tuple, active: dict[str, Any]) -> dict[str, str]:
    """The fitted parameters an active bound sets, each with "floor" or "ceiling": the constant variant's ``k``
    (also on the kelly2024 trailing-leg floor), the varying variant's ``k_min`` / ``k_max``, ``rest_length``,
    ``touchdown_angle``."""
    lb, ub = bounds[0], bounds[1]
    varying = nlp.config.variant.law.rate_control
    out: dict[str, str] = {}
    if active["k_floor_fraction"] or (active["trailing_k_at_floor"] and not varying):
        out["k_min" if varying else "k"] = "floor"
    if active["k_ceiling_fraction"]:
        out["k_max" if varying else "k"] = "ceiling"
    for name, block in (("rest_length", "rest_length"), ("touchdown_angle", "theta_td")):
        if active[f"{name}_at_bound"]:
            value, low, high = (nlp.x.get(v, block).ravel() for v in (w, lb, ub))
            out[name] = "floor" if np.any(value - low < high - value) else "ceiling"
    return out


def parameter_text(name: str, side: str | None, k: np.ndarray, rest_length_m: float, theta_rad: np.ndarray) -> str:
    """A parameter as a reader must see it: "k = 10.0 kN/m", with ", on its floor" when ``side`` names the bound
    that sets it."""
    value = {"k": f"k = {np.nanmin(k):.1f} kN/m", "k_min": f"min k = {np.nanmin(k):.1f} kN/m",
             "k_max": f"max k = {np.nanmax(k):.1f} kN/m", "rest_length": f"ℓ0 = {rest_length_m:.3f} m",
             "touchdown_angle": "θ_TD = " + "/".join(f"{a:.1f}" for a in np.rad2deg(theta_rad)) + "°"}[name]
    return value if side is None else f"{value}, on its {side}"


def _resimulate(model: str, cfg: NlpConfig, opts: FitOptions, params: TemplateParams, X: list, U: list,
                durations: np.ndarray, theta: np.ndarray, feet: np.ndarray, times: np.ndarray,
                com: np.ndarray) -> tuple[str, float, np.ndarray, str]:
    """Integrate the optimised controls forward from the optimised start and compare the CoM with the collocation
    solution: ``opts.resimulation`` "fast" (:func:`_resimulate_fast`, the full simulation where it cannot decide)
    or "full" (:func:`~.simulate.simulate`, event-driven ``solve_ivp``). Returns status, largest CoM deviation,
    the re-simulated phase durations and which path decided."""
    model_body = body(model)
    names = model_body.states
    end = X[3][:, -1]
    ell0 = params.rest_length_m
    z_end = float(model_body.hip(end[0], end[1], end[names.index("phi")] if model_body.trunk else 0.0,
                                 opts.hip_offset_m)[1])
    theta_end = float(np.arccos(min(z_end / ell0, np.cos(1e-3)))) if z_end < ell0 else float(theta[0])
    start = X[0][:, 0]
    # the touching-down leg sits at ℓ0 to solver precision: give the simulator ℓ0 ≥ the start lengths
    legs0 = leg_function(model, "AB", cfg.psi)(start, np.array([feet[1], feet[0]]), params.vector("AB"))
    sim_params = replace(params, rest_length_m=max(ell0, float(np.max(np.asarray(legs0[1])))))
    angles = (float(theta[1]), theta_end)
    if opts.resimulation == "fast":
        fast = _resimulate_fast(model, cfg, sim_params, X, U, durations, feet, angles)
        if fast is not None and fast[1] <= 0.5 * opts.resim_tolerance_m:
            return (*fast, "fast")
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    breaks = np.concatenate([starts[ph] + durations[ph] * np.arange(cfg.n_elements) / cfg.n_elements
                             for ph in range(4)] + [[starts[-1]]])
    rates = np.zeros((4 * cfg.n_elements, 2))
    for ph in range(4):
        for row, leg in enumerate(STANCE[ph]):
            rates[ph * cfg.n_elements:(ph + 1) * cfg.n_elements, leg] = U[ph][row]
    try:
        sim = simulate(model, start, [feet[1], feet[0]], sim_params, touchdown_angle_rad=list(angles),
                       stiffness_rate=PiecewiseRate(breaks, rates) if cfg.variant.law.rate_control else None,
                       touchdown_stiffness_kn_per_m=[float(X[2][names.index("k_B"), 0]), float(start[-2])],
                       n_phases=4, samples_per_phase=2, method="LSODA", rtol=1e-8, atol=1e-10)
    except Exception as exc:  # noqa: BLE001 - report any integration failure as a failed check
        return f"error: {exc}", float("inf"), np.full(4, np.nan), "full"
    inside = times <= sim.t_end_s
    deviation = float(np.max(np.linalg.norm(sim.evaluate(times[inside]).state[:, :2] - com[inside], axis=1)))
    resim = sim.durations_s
    return (sim.status, deviation, np.pad(resim, (0, max(0, 4 - len(resim))), constant_values=np.nan)[:4],
            "full")


GUARD_MARGIN_M = 1e-3
"""A gait-event guard of the fast re-simulation that comes within this of firing inside a phase (a near miss
between the checked points) sends the fit to the full event-driven simulation."""
GUARD_END_TOLERANCE_M = 1e-4
"""The guard that ends a phase must be within this of zero at the collocated phase end (else: the full one)."""


@cache
def _phase_integrator(model: str, support: str, psi: str, n_elements: int, degree: int) -> Any:
    """CVODES over one phase on normalised time, outputs at the phase's collocation points; controls (k̇_A, k̇_B)
    piecewise constant per output interval; parameters (duration, feet (2), the dynamics' ``par``)."""
    import casadi as ca

    from gaitmodels.models.templates.dynamics import dynamics_function

    f = dynamics_function(model, support, psi)
    y = ca.SX.sym("y", f.size1_in(0))
    u = ca.SX.sym("u", 2)
    q = ca.SX.sym("q", 3 + f.size1_in(3))
    tau = (np.arange(n_elements)[:, None] + _radau_nodes(degree)[None, :]).ravel() / n_elements
    return ca.integrator("resimulation", "cvodes", {"x": y, "u": u, "p": q, "ode": q[0] * f(y, u, q[1:3], q[3:])},
                         0.0, tau, {"abstol": 1e-10, "reltol": 1e-8})


def _guard_fires_early(h: np.ndarray, ends_phase: bool) -> bool:
    """A guard ``h`` (the event fires when h rises through 0, :func:`~.simulate.simulate`'s rule) sampled at a
    phase's start and collocation points: True when it fires before the phase end or nearly does between the
    points (an interior local maximum within ``GUARD_MARGIN_M`` below 0), or, for the guard ending the phase,
    when it is not at 0 at the end (within ``GUARD_END_TOLERANCE_M``)."""
    last = len(h) - 2 if ends_phase else len(h) - 1  # the ending guard may fire in the final interval
    crossing = np.any((h[:last] <= 0) & (h[1:last + 1] >= 0))
    inner = h[1:-1]
    peak = (inner >= h[:-2]) & (inner >= h[2:]) & (inner > -GUARD_MARGIN_M)
    return bool(crossing or np.any(peak) or (ends_phase and abs(h[-1]) > GUARD_END_TOLERANCE_M))


def _resimulate_fast(model: str, cfg: NlpConfig, params: TemplateParams, X: list, U: list, durations: np.ndarray,
                     feet: np.ndarray, angles: tuple[float, float]) -> tuple[str, float, np.ndarray] | None:
    """The forward check with CasADi's CVODES over the collocated phase durations (no event location): each phase
    integrated from the previous one's integrated end with the collocated k̇ per element, touchdown of B at ℓ0 ahead
    of the integrated hip with the fit's touchdown stiffness, as :func:`~.simulate.simulate` does. The gait-event
    guards (liftoff: a stance leg back at ℓ0; touchdown: the hip through ℓ0 cos θ_TD; fall: the hip below ℓ0/2) are
    checked at every collocation point; None when one fires early or nearly does, or the phase-ending one is not at
    0 at the phase end — the event-driven simulation then decides. The phase durations returned are the collocated
    ones corrected to where the ending guard crosses 0 (its value and slope at the end)."""
    names = body(model).states
    n_el, d = cfg.n_elements, cfg.degree
    ell0 = params.rest_length_m
    y = np.asarray(X[0][:, 0], float).copy()
    foot = np.array([feet[1], feet[0]], float)  # (p_A, p_B) in DS1
    deviation, resim = 0.0, np.empty(4)
    for ph in range(4):
        support = SUPPORT[ph]
        rates = np.zeros((2, n_el))
        for row, leg in enumerate(STANCE[ph]):
            rates[leg] = U[ph][row]
        par = params.vector(support)
        fe = np.where([leg in STANCE[ph] for leg in (0, 1)], foot, 0.0)
        try:
            out = _phase_integrator(model, support, cfg.psi, n_el, d)(
                x0=y, u=np.repeat(rates, d, axis=1), p=np.concatenate([[durations[ph]], fe, par]))
        except RuntimeError:  # CVODES failed: let the full simulation report it
            return None
        traj = np.column_stack([y, np.asarray(out["xf"])])
        deviation = max(deviation, float(np.max(np.linalg.norm(traj[:2, 1:] - X[ph][:2, 1:], axis=0))))
        legs = leg_function(model, support, cfg.psi).call([traj, fe, par])
        hip_z, length = np.asarray(legs[0])[1], np.asarray(legs[1])
        trailing = {0: 1, 2: 0}.get(ph)
        guards = [(length[leg] - ell0, leg == trailing) for leg in STANCE[ph]] + [(0.5 * ell0 - hip_z, False)]
        if support != "AB":
            guards.append((ell0 * np.cos(angles[ph // 2]) - hip_z, True))
        if any(_guard_fires_early(h, ends) for h, ends in guards):
            return None
        h = next(h for h, ends in guards if ends)
        slope = (h[-1] - h[-2]) / (durations[ph] * (1.0 - _radau_nodes(d)[-2]) / n_el)
        if not slope > 0:
            return None
        resim[ph] = durations[ph] - h[-1] / slope
        y = traj[:, -1].copy()
        if ph == 1:  # touchdown of B: foot at ℓ0 ahead of the hip, the fit's touchdown stiffness
            hip = np.asarray(legs[0])[:, -1]
            foot[1] = hip[0] + ell0 * np.sin(angles[0])
            y[names.index("k_B")] = float(X[2][names.index("k_B"), 0])
    return "completed", deviation, resim


def fit_variants(
    target: FitTarget,
    models: tuple[str, ...] = MODEL_NAMES,
    stiffness: tuple[str, ...] = STIFFNESS_NAMES,
    options: FitOptions | None = None,
    *,
    progress: Callable[[str], None] | None = None,
) -> TemplateFits:
    """Fit several variants (every model × stiffness law asked for), each as :func:`fit_template` fits it alone — as
    a study and a single-variant ``gaitmodels fit`` do, so a variant's numbers do not depend on which others were
    asked for (with ``options.multistart`` the twin's solution is one of the starts). A varying fit whose ε_G is
    above its constant twin's says so in its notes (:func:`_grf_versus_twin`). ``progress`` is called with each
    variant's label before its fit."""
    out: list[TemplateFit] = []
    for model in models:
        for law in stiffness:
            if progress is not None:
                progress(variant(model, law).label)
            out.append(fit_template(target, model, law, options))
    return TemplateFits(tuple(_grf_versus_twin(f, out) for f in out), target)


def _grf_versus_twin(fit: TemplateFit, fits: list[TemplateFit]) -> TemplateFit:
    """``fit`` with a note when it is a varying fit whose ε_G exceeds its constant twin's (both successful): the
    objective is the CoM error alone, and a k(t) that follows the CoM closer can do it with forces further from the
    measured ones (docs/methods.md, "Reproduction on the shared recordings")."""
    def rate(f: TemplateFit) -> bool:
        return variant(f.model, f.stiffness).law.rate_control

    twin = next((f for f in fits if f.model == fit.model and not rate(f)), None)
    if not rate(fit) or twin is None or not (fit.success and twin.success) or not fit.eps_grf > twin.eps_grf:
        return fit
    note = (f"ε_G {fit.eps_grf:.3f} is above the constant twin's {twin.eps_grf:.3f} although ε_C is "
            f"{fit.eps_com:.4f} against {twin.eps_com:.4f}: the fit minimises the CoM error, which constrains only the "
            "legs' summed force; this k(t) shares it between the legs differently from the measured forces (on the "
            "shared recordings: in double support; docs/methods.md)")
    return replace(fit, notes=(*fit.notes, note))
