"""Settings of a template fit: the two fit protocols and every bound of the NLP (Kelly & Wensing 2024 §2.4,
the authors' code, SPEC_NOTES §5).

:class:`FitOptions` is the one place a user changes a bound, a constraint or a solver setting; its ``protocol``
("gaitmodels", default, or "kelly2024", the authors' published code) fixes the choices that differ
(:data:`PROTOCOLS`; docs/methods.md, "Fit protocols"), including the GRF smoothing of the events before the cycle is
averaged (:data:`PROTOCOL_EVENT_SMOOTHING_S`, :func:`protocol_cycle_options`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from gaitmodels.errors import InvalidParameterError
from gaitmodels.gait.cycles import CycleOptions
from gaitmodels.gait.events import EventOptions
from gaitmodels.models.templates.nlp import NlpConfig

PROTOCOLS: dict[str, dict[str, Any]] = {
    "gaitmodels": {"weighting": "absolute", "reference_times": "own", "retry_seed": "reseed",
                   "initial_guess": "data", "stop_on_repeated_optimum": True, "kdot_change_penalty": 1e-5,
                   "total_duration_tolerance_s": 0.0, "retry_rule": "converged", "resimulation": "fast",
                   "constant_trailing_floor": False},
    "kelly2024": {"weighting": "normalised", "reference_times": "element_end", "retry_seed": "previous",
                  "initial_guess": "authors",
                  "stop_on_repeated_optimum": False, "kdot_change_penalty": 0.0, "total_duration_tolerance_s": 0.005,
                  "retry_rule": "paper", "resimulation": "full", "constant_trailing_floor": True},
}
"""The choices that differ between the two fit protocols (docs/methods.md, "Fit protocols"); every other option
(bounds, constraints) is the authors' in both. A :class:`FitOptions` field left at None takes its protocol's value."""

RELAXATIONS: dict[str, dict[str, float]] = {
    "k_floor": {"k_min_kn_per_m": 0.5},
    "k_ceiling": {"k_max_kn_per_m": 200.0},
    "trailing_k_floor": {"trailing_k_min_kn_per_m": 0.0},  # down to the k floor
    "kdot": {"kdot_max_ds_kn_per_m_s": 5000.0, "kdot_max_ss_kn_per_m_s": 5000.0},
    "kdot_step": {"kdot_step_limit_kn_per_m_s": float("inf")},
    "timing": {"duration_tolerance_s": 0.1},  # never below half the human value (``_duration_bounds``)
    "total_duration": {"total_duration_tolerance_s": 0.05},
    "zdot": {"zdot_max_m_s": 2.0},
    "zdot_start": {"zdot_start_min_m_s": 0.0},
    "xdot": {"xdot_window_m_s": 2.0, "xdot_start_window_m_s": 2.0},
    "trunk": {"trunk_min_deg": -45.0, "trunk_max_deg": 45.0, "trunk_rate_max_deg_s": 500.0},
    "rest_length": {"rest_length_window_m": 0.8},
    "touchdown_angle": {"theta_min_deg": 1.0, "theta_max_deg": 80.0},
}
"""The bounds ``FitOptions(relax=...)`` / ``gaitmodels fit --relax-bound NAME`` can relax, and the option values of
the relaxed re-solve (:func:`relaxed`). The same names key ``TemplateFit.bound_sensitivity`` (docs/methods.md,
"Bound diagnostics")."""

#: Moving-mean window [s] applied to the vertical GRF before the 1% BW events: the authors' ``movmean(F, 20)`` on
#: the 300 Hz WBDS force is 20/300 s; the gaitmodels protocol detects events on the raw force with hysteresis
#: (:mod:`gaitmodels.gait.events`). The study and the CLI build the averaged cycle with it.
PROTOCOL_EVENT_SMOOTHING_S = {"gaitmodels": 0.0, "kelly2024": 20 / 300}


def protocol_cycle_options(protocol: str) -> CycleOptions:
    """The cycle options a fit protocol averages with (its GRF smoothing before the events); for the CLI, the API
    and the benchmarks, so a cycle is averaged the same way wherever a fit is asked for."""
    if protocol not in PROTOCOLS:
        raise InvalidParameterError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
    return CycleOptions(events=EventOptions(smoothing_window_s=PROTOCOL_EVENT_SMOOTHING_S[protocol]))


@dataclass(frozen=True)
class FitOptions:
    """Settings of a template fit: the protocol, the NLP bounds and constraints, the solver.

    Defaults are the authors' published formulation (Kelly & Wensing 2024 and their code, SPEC_NOTES §5) with the
    ``"gaitmodels"`` protocol's corrected choices; ``FitOptions(protocol="kelly2024")`` reproduces the authors'
    choices (see :data:`PROTOCOLS`). Angles in degrees, stiffness in kN/m, its rate in kN/m/s, else SI.

    Attributes
    ----------
    protocol : {"gaitmodels", "kelly2024"}
    n_elements, degree : Radau grid per phase (25 × 4).
    timing_window : "phase_type" (authors: both double supports within [min(DS1, DS2) − δ, max(DS1, DS2) + δ],
        likewise both single supports) or "phase" (each phase within its own duration ± δ).
    duration_tolerance_s : δ (0.02 s); total_duration_tolerance_s : the four durations sum to the measured cycle
        time within this (kelly2024: 0.005 s, the authors'; gaitmodels: 0, exactly the measured cycle time).
    tie_constant_stiffness : constant variant: one stiffness for both legs (|k_A − k_B| ≤ tie_tolerance, authors
        and paper); False gives each leg its own constant k (an extra option, not the paper).
    tie_tolerance_kn_per_m : 0.001 kN/m (authors).
    k_min_kn_per_m, k_max_kn_per_m : stiffness bounds [5, 50]; trailing_k_min_kn_per_m : the trailing leg's
        stiffness at t = 0 (≥ 10, authors).
    kdot_max_ds_kn_per_m_s, kdot_max_ss_kn_per_m_s : |k̇| bounds in double / single support (500 / 100, authors).
    kdot_step_limit_kn_per_m_s : largest change of k̇ between neighbouring elements of a phase (10, authors;
        ``inf`` removes it).
    zdot_max_m_s : |ż| bound (0.5); zdot_start_min_m_s : ż ≤ −this at each double-support start and ≥ +this at
        each single-support start (0.005, authors; the paper states the first sign only).
    xdot_window_m_s, xdot_start_window_m_s : ẋ within the mean speed ± 0.5 everywhere and ± 0.2 at t = 0.
    start_at_origin : x(0) = 0 (the human fore-aft CoM starts at 0 at heel strike).
    theta_min_deg, theta_max_deg : touchdown angle bounds [5, 45]; rest_length_window_m : ℓ0 = leg length ± 0.4.
    trunk_min_deg, trunk_max_deg, trunk_rate_max_deg_s : VPP trunk angle [−5, 10]° and rate ± 100°/s.
    weighting : "absolute" (w_j = h·b_m, SPEC_NOTES §3.3 item 3) or "normalised" (b_m/N per phase, authors).
    reference_times : "own" (each collocation point against the human CoM at its own time) or "element_end"
        (every point of an element against the human CoM at the element's end, authors' code).
    retry_threshold, max_retries : further attempts while the objective exceeds the threshold (1e-4, 4).
    retry_rule : "paper" (retry while the objective exceeds ``retry_threshold``, Kelly & Wensing §2.5; kelly2024)
        or "converged" (gaitmodels: no retry after an attempt IPOPT reports ``Solve_Succeeded``, a local optimum
        confirmed by its own KKT criteria at ``tol``; retries only after a failed or merely acceptable attempt;
        docs/methods.md, "Study speed").
    resimulation : "full" (the event-driven ``solve_ivp`` simulation of :func:`~.simulate.simulate`, kelly2024)
        or "fast" (gaitmodels: CasADi's CVODES integrator over the collocated phases and controls, the full one
        only where the fast check finds an event guard near zero or a deviation near ``resim_tolerance_m``).
    initial_guess : "data" (ℓ0, θ_TD and k from the measured cycle's geometry, module docstring) or "authors"
        (ℓ0 = leg length, θ_TD = 20°, k = 20 kN/m, trunk 10°).
    retry_seed : "reseed" (a converged attempt is re-seeded from the data with another stiffness guess) or
        "previous" (every retry starts from the previous solution, authors).
    stop_on_repeated_optimum : end the retries when an attempt converges to the best objective so far.
    max_iter, tol : IPOPT settings per attempt.
    max_solve_s : CPU-time limit of one IPOPT solve [s] (IPOPT ``max_cpu_time``, checked between iterations; 10 s).
        Converged solves on every shared recording take 0.1–8 s of CPU (median 0.6 s; ``python docs/fit_survey.py
        solves``); from some starts MUMPS spends up to half a second per factorisation and a solve would run for
        minutes. CPU time rather than wall time, so that a loaded machine stops at the same point. A solve stopped
        there did not converge (``solver_failed`` when no other attempt did) and is named in the fit's notes.
    constant_trailing_floor : the trailing leg's t = 0 floor also bounds the constant variant (kelly2024, the
        authors: tied, it floors the one k at 10 kN/m); gaitmodels: the constant k takes the whole k range and the
        floor belongs to the varying fits' initial stiffness.
    multistart : fit from the protocol's guess, a small design of other guesses and the twin variant's solution and
        keep the best optimum (:data:`~.fit.START_DESIGN`, docs/methods.md "Multi-start"; ``gaitmodels fit
        --multistart``); False (default until it is affordable: 4–9× the solves): the one guess with the protocol's
        retries, still reporting ``n_starts`` = 1.
    relax : bounds (:data:`RELAXATIONS`) to relax in a diagnostic re-solve from the optimum; the fit reports
        what each costs (``TemplateFit.relaxations``), its own numbers stay those of the bounded problem.
    kdot_penalty : weight of ∫k̇² dt (varying only, scaled objective); 0 = the paper.
    kdot_change_penalty : weight of Σ(Δk̇)²/N over neighbouring elements (varying only, scaled objective;
        gaitmodels 1e-5, kelly2024 0).
    hip_offset_m, vp_ds_m, vp_ss_m, inertia_kg_m2 : VPP presets (Table 1).
    resim_tolerance_m : largest CoM deviation of the forward re-simulation accepted as agreement.
    symbolic, hessian : "SX"/"exact" (fast); "MX"/"limited-memory" reproduce a naive configuration.
    mu_strategy, mu_oracle : IPOPT barrier update ("adaptive"/"probing"; "monotone" is IPOPT's default).
    ipopt_options : extra IPOPT options ``(("name", value), ...)``.
    """

    protocol: str = "gaitmodels"
    n_elements: int = 25
    degree: int = 4
    timing_window: str = "phase_type"
    duration_tolerance_s: float = 0.02
    total_duration_tolerance_s: float | None = None
    tie_constant_stiffness: bool = True
    tie_tolerance_kn_per_m: float = 0.001
    k_min_kn_per_m: float = 5.0
    k_max_kn_per_m: float = 50.0
    trailing_k_min_kn_per_m: float = 10.0
    kdot_max_ds_kn_per_m_s: float = 500.0
    kdot_max_ss_kn_per_m_s: float = 100.0
    kdot_step_limit_kn_per_m_s: float = 10.0
    zdot_max_m_s: float = 0.5
    zdot_start_min_m_s: float = 0.005
    xdot_window_m_s: float = 0.5
    xdot_start_window_m_s: float = 0.2
    start_at_origin: bool = True
    theta_min_deg: float = 5.0
    theta_max_deg: float = 45.0
    rest_length_window_m: float = 0.4
    trunk_min_deg: float = -5.0
    trunk_max_deg: float = 10.0
    trunk_rate_max_deg_s: float = 100.0
    weighting: str | None = None
    reference_times: str | None = None
    retry_threshold: float = 1e-4
    max_retries: int = 4
    retry_seed: str | None = None
    retry_rule: str | None = None
    resimulation: str | None = None
    initial_guess: str | None = None
    stop_on_repeated_optimum: bool | None = None
    max_iter: int = 500
    max_solve_s: float = 10.0
    tol: float = 1e-8
    kdot_penalty: float = 0.0
    kdot_change_penalty: float | None = None
    constant_trailing_floor: bool | None = None
    multistart: bool = False
    relax: tuple[str, ...] = ()
    hip_offset_m: float = 0.1
    vp_ds_m: float = 0.0
    vp_ss_m: float = 0.25
    inertia_kg_m2: float = 4.58
    resim_tolerance_m: float = 0.005
    symbolic: str = "SX"
    hessian: str = "exact"
    mu_strategy: str = "adaptive"
    mu_oracle: str = "probing"
    ipopt_options: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        if self.protocol not in PROTOCOLS:
            raise InvalidParameterError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {self.protocol!r}")
        for name, value in PROTOCOLS[self.protocol].items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        choices = {"weighting": ("absolute", "normalised"), "reference_times": ("own", "element_end"),
                   "retry_seed": ("reseed", "previous"), "timing_window": ("phase_type", "phase"),
                   "initial_guess": ("data", "authors"), "retry_rule": ("paper", "converged"),
                   "resimulation": ("fast", "full")}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise InvalidParameterError(
                    f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        if not 0 < self.duration_tolerance_s < 0.5 or not 0 <= self.total_duration_tolerance_s < 0.5:
            raise InvalidParameterError("need 0 < duration_tolerance_s < 0.5 s and 0 ≤ total_duration_tolerance_s "
                                        "< 0.5 s")
        unknown = [name for name in self.relax if name not in RELAXATIONS]
        if unknown or isinstance(self.relax, str):
            raise InvalidParameterError(f"relax names bounds among {', '.join(RELAXATIONS)}; got "
                                        f"{self.relax!r} (a tuple of names, e.g. relax=('k_floor',))")
        if not self.max_solve_s > 0:
            raise InvalidParameterError(f"max_solve_s must be positive, got {self.max_solve_s!r}")
        if self.max_retries < 0 or self.kdot_penalty < 0 or self.kdot_change_penalty < 0:
            raise InvalidParameterError("need max_retries ≥ 0, kdot_penalty ≥ 0 and kdot_change_penalty ≥ 0")
        if not 0 < self.k_min_kn_per_m < self.k_max_kn_per_m:
            raise InvalidParameterError(f"need 0 < k_min_kn_per_m < k_max_kn_per_m, got {self.k_min_kn_per_m}, "
                                        f"{self.k_max_kn_per_m}")
        positive = ("kdot_max_ds_kn_per_m_s", "kdot_max_ss_kn_per_m_s", "kdot_step_limit_kn_per_m_s",
                    "zdot_max_m_s", "xdot_window_m_s", "xdot_start_window_m_s", "rest_length_window_m",
                    "trunk_rate_max_deg_s", "tie_tolerance_kn_per_m")
        for name in positive:
            if not getattr(self, name) > 0:
                raise InvalidParameterError(f"{name} must be positive, got {getattr(self, name)!r}")
        if not 0 <= self.zdot_start_min_m_s < self.zdot_max_m_s:
            raise InvalidParameterError("need 0 ≤ zdot_start_min_m_s < zdot_max_m_s")
        if not 0 < self.theta_min_deg < self.theta_max_deg < 90 or not self.trunk_min_deg < self.trunk_max_deg:
            raise InvalidParameterError(
                "need 0 < theta_min_deg < theta_max_deg < 90 and trunk_min_deg < trunk_max_deg")

    def nlp_config(self, model: str, stiffness: str) -> NlpConfig:
        return NlpConfig(model=model, stiffness=stiffness, n_elements=self.n_elements, degree=self.degree,
                         symbolic=self.symbolic, hessian=self.hessian, max_iter=self.max_iter, tol=self.tol,
                         mu_strategy=self.mu_strategy, mu_oracle=self.mu_oracle,
                         ipopt_options=(("max_cpu_time", float(self.max_solve_s)), *self.ipopt_options))


def relaxed(options: FitOptions, name: str) -> FitOptions:
    """``options`` with the bound ``name`` of :data:`RELAXATIONS` relaxed (and nothing to relax further)."""
    if name not in RELAXATIONS:
        raise InvalidParameterError(f"no bound {name!r} to relax; bounds: {', '.join(RELAXATIONS)}")
    return replace(options, relax=(), **RELAXATIONS[name])
