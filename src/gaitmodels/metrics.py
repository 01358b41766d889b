"""Fit-quality metrics of Kelly & Wensing 2024 (§2.5): ε_C, ε_G and ε_tp, as defined in SPEC_NOTES §3.3 item 11.

- ``ε_C = √(mean_j ‖y_j − y_hum(t_j)‖²) / L_leg`` — Euclidean per-point CoM error (x, z) over the model's points,
  at absolute time since heel strike, divided by the leg length (the alternative RMSE over the 2n scalars is √2
  smaller; this library uses the per-point Euclidean form).
- ``ε_G = √(mean_j (F_z,model − F_z,hum)²) / (M g)`` — vertical GRF per leg, both legs pooled, the human force
  evaluated at the model's absolute times (wrapping periodically when the model time exceeds the human cycle);
  over the points where the plates measured both feet when a stance was off the plates.
- ``ε_tp = √((1/4) Σ_k (t_k,model − t_k,hum)²)`` — RMSE of the four phase durations [s].

:func:`com_error_authors` and :func:`grf_error_authors` reproduce the authors' code (``quantOptim.m``,
``postOptAnalysis2.m``), so a fit can be compared with the paper's tables.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gaitmodels.constants import G
from gaitmodels.errors import InvalidParameterError


def _com_difference(model_xz: npt.ArrayLike, human_xz: npt.ArrayLike, leg_length_m: float) -> np.ndarray:
    model, human = np.asarray(model_xz, float), np.asarray(human_xz, float)
    if model.shape != human.shape or model.ndim != 2 or model.shape[1] != 2 or len(model) == 0:
        raise InvalidParameterError(
            f"ε_C needs two (n, 2) CoM arrays of equal shape, got {model.shape}, {human.shape}"
        )
    if not leg_length_m > 0:
        raise InvalidParameterError(f"ε_C needs a positive leg length, got {leg_length_m!r}")
    return model - human


def com_error(model_xz: npt.ArrayLike, human_xz: npt.ArrayLike, leg_length_m: float) -> float:
    """ε_C: CoM RMSE (Euclidean per point) divided by the leg length; inputs (n, 2) arrays of (x, z) [m]."""
    diff = _com_difference(model_xz, human_xz, leg_length_m)
    return float(np.sqrt(np.mean(np.sum(diff**2, axis=1))) / leg_length_m)


def com_error_authors(model_xz: npt.ArrayLike, human_xz: npt.ArrayLike, leg_length_m: float) -> float:
    """ε_C as the authors' code computes it (``quantOptim.m``): ``√(mean_j (|Δx_j| + |Δz_j|)²) / L_leg``.

    The per-point error is the L1 norm ``vecnorm([Δx; Δz], 1)`` (probably meant as a dimension argument; it is what
    produced the paper's Table 3) over the element-start states; the caller pairs them with the human samples
    (:func:`authors_reference_times`). Up to √2 larger than the Euclidean form of :func:`com_error`.
    """
    diff = _com_difference(model_xz, human_xz, leg_length_m)
    return float(np.sqrt(np.mean(np.sum(np.abs(diff), axis=1) ** 2)) / leg_length_m)


def authors_reference_times(durations_s: npt.ArrayLike, n_elements: int) -> np.ndarray:
    """Human sample times the authors' ε_C pairs with the element-start states (``nlpSolver.m`` ``timeElem``).

    Phase 1: ``linspace(0, T_1, N)``; phases 2–4: ``T_prev + n·T_p/N`` for n = 1…N. Against the element starts
    ``T_prev + (n − 1)·T_p/N`` that is one element late in phases 2–4 and 0 … 1 element late in phase 1.
    """
    d = np.asarray(durations_s, float)
    starts = np.concatenate([[0.0], np.cumsum(d)[:-1]])
    first = np.linspace(0.0, d[0], n_elements)
    rest = [starts[p] + d[p] * np.arange(1, n_elements + 1) / n_elements for p in range(1, len(d))]
    return np.concatenate([first, *rest])


def grf_error(
    model_time_s: npt.ArrayLike,
    model_force_z_n: npt.ArrayLike,
    human_time_s: npt.ArrayLike,
    human_force_z_n: npt.ArrayLike,
    mass_kg: float,
    *,
    period_s: float | None = None,
    g: float = G,
    return_coverage: bool = False,
) -> float | tuple[float, float]:
    """ε_G: vertical-GRF RMSE over both legs pooled, divided by body weight.

    Where the human force is unknown (NaN: a stance no plate saw) the model point is left out; ε_G is then the
    error over the measured part of the cycle, and NaN when nothing was measured.

    Parameters
    ----------
    model_time_s : (n,) absolute model times since heel strike [s].
    model_force_z_n : (n, L) model vertical force per leg [N] (L legs, columns matching the human ones).
    human_time_s : (m,) increasing times of the human force, from 0 (heel strike) [s].
    human_force_z_n : (m, L) measured vertical force per foot [N].
    mass_kg : body mass [kg].
    period_s : human cycle time used to wrap model times (default the last human time).
    return_coverage : also return the share of model points where every leg's human force is known.
    """
    t = np.asarray(model_time_s, float)
    fm = np.asarray(model_force_z_n, float).reshape(len(t), -1)
    th = np.asarray(human_time_s, float)
    fh = np.asarray(human_force_z_n, float).reshape(len(th), -1)
    if fm.shape[1] != fh.shape[1] or len(th) < 2 or np.any(np.diff(th) <= 0):
        raise InvalidParameterError("ε_G needs matching leg columns and increasing human times")
    if not mass_kg > 0:
        raise InvalidParameterError(f"ε_G needs a positive body mass, got {mass_kg!r}")
    period = float(th[-1] if period_s is None else period_s)
    rel = t - th[0]
    # wrap times past the cycle into it, except a rounding's worth past either end (the model's last point ends the
    # cycle at the measured cycle time ± 1e-14: it takes the cycle's end, not its start)
    slack = 1e-9 * period
    local = th[0] + np.where((rel >= -slack) & (rel <= period + slack), np.clip(rel, 0, period), np.mod(rel, period))
    human = np.column_stack([np.interp(local, th, fh[:, k]) for k in range(fh.shape[1])])
    known = np.isfinite(human).all(axis=1)
    value = float(np.sqrt(np.mean((fm[known] - human[known]) ** 2)) / (mass_kg * g)) if known.any() else float("nan")
    return (value, float(known.mean())) if return_coverage else value


def grf_error_authors(model_time_s: npt.ArrayLike, model_force_z_n: npt.ArrayLike, human_time_s: npt.ArrayLike,
                      human_force_z_n: npt.ArrayLike, mass_kg: float, *, g: float = 9.81) -> float:
    """ε_G as the authors' code computes it: the mean over the legs of each leg's RMSE / (m·9.81), the human force
    taken at the *normalised* model time (t / t_end × the human cycle) and clipped at 0 (``calcGRF.m``,
    ``quantOptim.m``, ``postOptAnalysis2.m``). NaN human samples (a stance off the plates) are left out."""
    t = np.asarray(model_time_s, float)
    fm = np.asarray(model_force_z_n, float).reshape(len(t), -1)
    th = np.asarray(human_time_s, float)
    fh = np.asarray(human_force_z_n, float).reshape(len(th), -1)
    if fm.shape[1] != fh.shape[1] or len(th) < 2 or np.any(np.diff(th) <= 0) or not t.max() > 0:
        raise InvalidParameterError("ε_G needs matching leg columns, increasing human times and a positive span")
    local = th[0] + (t / t.max()) * (th[-1] - th[0])
    human = np.column_stack([np.maximum(np.interp(local, th, fh[:, k]), 0.0) for k in range(fh.shape[1])])
    per_leg = []
    for k in range(fh.shape[1]):
        known = np.isfinite(human[:, k])
        per_leg.append(np.sqrt(np.mean((fm[known, k] - human[known, k]) ** 2)) if known.any() else np.nan)
    return float(np.mean(per_leg) / (mass_kg * g))


def timing_error(model_durations_s: npt.ArrayLike, human_durations_s: npt.ArrayLike) -> float:
    """ε_tp: RMSE of the four phase durations (DS1, SS1, DS2, SS2) [s]."""
    m, h = np.asarray(model_durations_s, float), np.asarray(human_durations_s, float)
    if m.shape != (4,) or h.shape != (4,):
        raise InvalidParameterError(f"ε_tp needs four phase durations each, got {m.shape}, {h.shape}")
    return float(np.sqrt(np.mean((m - h) ** 2)))
