"""Which bounds and limits a fit's optimum sits on, and what each costs (docs/methods.md, "Bound diagnostics").

A converged fit with any active bound is reported as ``converged_at_bounds``, with the bounds named, in its table
row, JSON and report. The bounds are grouped under the names of :data:`~.options.RELAXATIONS` (the ones
``FitOptions(relax=...)`` can relax); :func:`active_bounds` gives each group's entries on their bound,
:func:`bound_diagnostics` the shares and flags, :func:`bound_sensitivity` IPOPT's multipliers summed per group.

One tolerance for every "on its bound" count: a value within ``BOUND_TOLERANCE`` (1e-4) of its bound range (upper
minus lower bound) of the bound (IPOPT's interior-point optimum sits within ~1e-8 of an active bound; an inactive one
is far from it at this scale).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from gaitmodels.models.templates.nlp import PHASES, CollocationNlp
from gaitmodels.models.templates.variants import body

BOUND_TOLERANCE = 1e-4
"""A value within this share of its bound range of a bound is on it (every count and flag of this module)."""
PAPER_KDOT_MAX_KN_PER_M_S = 100.0
"""The paper's printed |k̇| bound (Kelly & Wensing 2024 §2.4); the authors' code allows 500 in double support."""

Bounds = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _at_bound(value: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Entries on their lower or upper bound within ``BOUND_TOLERANCE`` of the bound range; a fixed value (an
    equality) is not a bound the optimum chose."""
    value, low, high = (np.broadcast_to(np.asarray(a, float), np.shape(value)) for a in (value, low, high))
    span = np.where(np.isfinite(high - low), high - low, 1.0)
    tol = BOUND_TOLERANCE * np.maximum(span, 1e-3)
    on = (np.isfinite(low) & (value <= low + tol)) | (np.isfinite(high) & (value >= high - tol))
    return on & ~(low == high)


def active_bounds(nlp: CollocationNlp, w: np.ndarray, g: np.ndarray, bounds: Bounds) -> dict[str, tuple]:
    """Per bound group (the names of :data:`~.options.RELAXATIONS`): ``(x_mask, g_mask)``, the decision variables
    and constraint rows on that bound."""
    lb, ub, lbg, ubg = bounds
    cfg = nlp.config
    mech = body(cfg.model).states[:-2]
    x_on = _at_bound(w, lb, ub)
    g_on = _at_bound(g, lbg, ubg)

    def rows_of(name: str) -> np.ndarray:
        return _indices(nlp, name)

    def mask(idx: np.ndarray, where: np.ndarray | None = None) -> np.ndarray:
        m = np.zeros(w.size, bool)
        idx = idx.ravel() if where is None else idx[where]
        m[idx] = x_on[idx]
        return m

    k_idx = np.concatenate([rows_of(f"K{ph}").ravel() for ph in range(4)])
    floor, ceiling = lb[k_idx].min(), ub[k_idx].max()
    trailing = rows_of("K0")[1, 0]
    at_floor = k_idx[np.isclose(lb[k_idx], floor) & (w[k_idx] < 0.5 * (floor + ceiling))]
    out: dict[str, tuple] = {
        "k_floor": (mask(at_floor), None),
        "k_ceiling": (mask(k_idx[w[k_idx] >= 0.5 * (floor + ceiling)]), None),
        "trailing_k_floor": (mask(np.array([trailing])) if lb[trailing] > floor else mask(np.array([], int)), None),
    }
    if cfg.variant.law.rate_control:
        out["kdot"] = (mask(np.concatenate([rows_of(f"U{ph}").ravel() for ph in range(4)])), None)
        rows = nlp.g_blocks["kdot_step"]
        out["kdot_step"] = (None, _rows_mask(g.size, rows, g_on))
    out["timing"] = (mask(rows_of("durations")), None)
    out["total_duration"] = (None, _rows_mask(g.size, nlp.g_blocks["duration_sum"], g_on))
    states = [rows_of(f"X{ph}") for ph in range(4)]
    iz = mech.index("zdot")
    out["zdot"] = (mask(np.concatenate([s[iz, 1:] for s in states])), None)
    out["zdot_start"] = (mask(np.array([s[iz, 0] for s in states])), None)
    out["xdot"] = (mask(np.concatenate([s[mech.index("xdot")] for s in states])), None)
    if body(cfg.model).trunk:
        out["trunk"] = (mask(np.concatenate([s[[mech.index("phi"), mech.index("phidot")]].ravel()
                                             for s in states])), None)
    out["rest_length"] = (mask(rows_of("rest_length")), None)
    out["touchdown_angle"] = (mask(rows_of("theta_td")), None)
    return out


def _indices(nlp: CollocationNlp, name: str) -> np.ndarray:
    """Positions of block ``name`` in the decision vector (its shape)."""
    return nlp.x.get(np.arange(nlp.x.size, dtype=float), name).astype(int)


def _rows_mask(n: int, rows: slice, on: np.ndarray) -> np.ndarray:
    m = np.zeros(n, bool)
    m[rows] = on[rows]
    return m


def _count(entry: tuple) -> int:
    return int(sum(int(np.sum(m)) for m in entry if m is not None))


def bound_diagnostics(nlp: CollocationNlp, w: np.ndarray, g: np.ndarray, bounds: Bounds,
                      groups: dict[str, tuple] | None = None) -> dict[str, Any]:
    """Which bounds and limits a solution sits on.

    Returns
    -------
    dict
        ``k_floor_fraction``, ``k_ceiling_fraction``: share of the stance legs' element-boundary stiffness values
        at the lower / upper stiffness bound; ``trailing_k_at_floor``: the trailing leg's stiffness at t = 0 on its
        own floor (10 kN/m, authors; kelly2024's tied constant variant: the one stiffness);
        ``kdot_bound_fraction``: share of elements whose k̇ is at its bound; ``kdot_beyond_paper_fraction``: share
        of elements with |k̇| above the paper's printed 100 kN/m/s (:data:`PAPER_KDOT_MAX_KN_PER_M_S`);
        ``kdot_step_limit_fraction``: share of neighbouring-element pairs whose k̇ change is at its limit (all three
        0 for the constant variant); ``timing_at_bound``: the phases (``"DS1"`` …) whose duration, or ``"total"``
        when the duration sum, is on a bound; ``zdot_at_bound`` (|ż| ≤ ``zdot_max_m_s``), ``zdot_start_at_bound``
        (the ż sign at a phase start), ``xdot_at_bound``, ``trunk_at_bound`` (angle or rate, VPP),
        ``rest_length_at_bound``, ``touchdown_angle_at_bound``: booleans; ``groups``: the active group names of
        :func:`active_bounds`; ``any``: any of these.
    """
    cfg = nlp.config
    groups = active_bounds(nlp, w, g, bounds) if groups is None else groups
    n_k = sum(nlp.x.get(w, f"K{ph}").size for ph in range(4))
    out: dict[str, Any] = {
        "k_floor_fraction": _count(groups["k_floor"]) / n_k,
        "k_ceiling_fraction": _count(groups["k_ceiling"]) / n_k,
        "trailing_k_at_floor": bool(_count(groups["trailing_k_floor"])),
        "kdot_bound_fraction": 0.0,
        "kdot_beyond_paper_fraction": 0.0,
        "kdot_step_limit_fraction": 0.0,
    }
    if cfg.variant.law.rate_control:
        u = np.concatenate([nlp.x.get(w, f"U{ph}").ravel() for ph in range(4)])
        out["kdot_bound_fraction"] = _count(groups["kdot"]) / u.size
        out["kdot_beyond_paper_fraction"] = float(np.mean(np.abs(u) > PAPER_KDOT_MAX_KN_PER_M_S))
        rows = nlp.g_blocks["kdot_step"]
        out["kdot_step_limit_fraction"] = _count(groups["kdot_step"]) / (rows.stop - rows.start)
    on_d = groups["timing"][0][_indices(nlp, "durations").ravel()]
    out["timing_at_bound"] = [PHASES[i] for i in np.flatnonzero(on_d)] + (
        ["total"] if _count(groups["total_duration"]) else [])
    for name in ("zdot", "zdot_start", "xdot", "trunk", "rest_length", "touchdown_angle"):
        out[f"{name}_at_bound"] = bool(name in groups and _count(groups[name]))
    out["groups"] = [name for name, entry in groups.items() if _count(entry)]
    out["any"] = bool(out["groups"])
    return out


def bound_sensitivity(groups: dict[str, tuple], lam_x: np.ndarray, lam_g: np.ndarray,
                      objective_scale: float) -> dict[str, float]:
    """The objective's sensitivity to each active bound group: IPOPT's multipliers at the optimum summed over the
    group's active entries, ``∂J/∂b = −Σ λ`` (CasADi's sign: λ > 0 on an upper bound, < 0 on a lower one), divided
    by the internal objective scale — in the reported objective's units (m²·s with absolute weighting) per unit of
    the bound (kN/m, kN/m/s, s, m/s, rad, m), for moving every bound of the group together. Positive: raising the
    bound raises the objective (an active floor); negative: raising it lowers the objective (an active ceiling)."""
    out = {}
    for name, (x_mask, g_mask) in groups.items():  # the groups of :func:`active_bounds`
        total = (0.0 if x_mask is None else float(np.sum(lam_x[x_mask]))) + (
            0.0 if g_mask is None else float(np.sum(lam_g[g_mask])))
        if (x_mask is not None and x_mask.any()) or (g_mask is not None and g_mask.any()):
            out[name] = -total / objective_scale
    return out


def describe_bounds(active: Mapping[str, Any]) -> str:
    """One line naming the active bounds of :func:`bound_diagnostics` (empty when none)."""
    parts = []
    for key, text in (("k_floor_fraction", "k at its floor"), ("k_ceiling_fraction", "k at its ceiling"),
                      ("kdot_bound_fraction", "k̇ at its bound"),
                      ("kdot_step_limit_fraction", "k̇ change at its limit")):
        if active.get(key):
            parts.append(f"{text} ({100 * active[key]:.0f}%)")
    if active.get("trailing_k_at_floor"):
        parts.append("trailing leg's initial k at its floor")
    if active.get("timing_at_bound"):
        parts.append("duration of " + ", ".join(active["timing_at_bound"]) + " on its bound")
    for key, text in (("zdot_at_bound", "|ż|"), ("zdot_start_at_bound", "ż sign at a phase start"),
                      ("xdot_at_bound", "ẋ"), ("trunk_at_bound", "trunk angle/rate"),
                      ("rest_length_at_bound", "ℓ0"), ("touchdown_angle_at_bound", "touchdown angle")):
        if active.get(key):
            parts.append(f"{text} on its bound")
    return "; ".join(parts)
