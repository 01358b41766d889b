"""Which bounds and limits a fit's optimum sits on (docs/methods.md, "Bound diagnostics"): a converged fit with any
of them is reported as ``converged_at_bounds``, with the bounds named, in its table row, JSON and report."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from gaitmodels.models.templates.nlp import PHASES, CollocationNlp
from gaitmodels.models.templates.variants import body


def _at_bound(value: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Entries on their lower or upper bound, within 1e-5 of the bound range (IPOPT's interior-point optimum sits
    within ~1e-8 of an active bound; an inactive one is far from it at this scale)."""
    value, low, high = (np.broadcast_to(np.asarray(a, float), np.shape(value)) for a in (value, low, high))
    span = np.where(np.isfinite(high - low), high - low, 1.0)
    tol = 1e-5 * np.maximum(span, 1e-3)
    on = (np.isfinite(low) & (value <= low + tol)) | (np.isfinite(high) & (value >= high - tol))
    return on & ~(low == high)  # a fixed value (an equality) is not a bound the optimum chose


def bound_diagnostics(nlp: CollocationNlp, w: np.ndarray, g: np.ndarray,
                      bounds: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]) -> dict[str, Any]:
    """Which bounds and limits a solution sits on.

    Returns
    -------
    dict
        ``k_floor_fraction``, ``k_ceiling_fraction``: share of the stance legs' element-boundary stiffness values
        at the lower / upper stiffness bound; ``trailing_k_at_floor``: the trailing leg's stiffness at t = 0 on its
        own floor (10 kN/m, authors; for the tied constant variant, the one stiffness);
        ``kdot_bound_fraction``: share of elements whose k̇ is at its bound;
        ``kdot_step_limit_fraction``: share of neighbouring-element pairs whose k̇ change is at its limit (0 for
        the constant variant); ``timing_at_bound``: the phases (``"DS1"`` …) whose duration, or ``"total"`` when
        the duration sum, is on a bound; ``zdot_at_bound``, ``xdot_at_bound``, ``trunk_at_bound`` (angle or rate,
        VPP), ``rest_length_at_bound``, ``touchdown_angle_at_bound``: booleans; ``any``: any of these.
    """
    lb, ub, lbg, ubg = bounds
    cfg = nlp.config
    trunk = body(cfg.model).trunk
    names = body(cfg.model).states[:-2]

    def block(name: str) -> np.ndarray:
        return _at_bound(nlp.x.get(w, name), nlp.x.get(lb, name), nlp.x.get(ub, name))

    k_vals = np.concatenate([nlp.x.get(w, f"K{ph}").ravel() for ph in range(4)])
    k_low = np.concatenate([nlp.x.get(lb, f"K{ph}").ravel() for ph in range(4)])
    k_high = np.concatenate([nlp.x.get(ub, f"K{ph}").ravel() for ph in range(4)])
    floor, ceiling = k_low.min(), k_high.max()  # the stiffness bounds (the trailing leg's t = 0 floor is above)
    k_floor = _at_bound(k_vals, floor, np.inf)
    k_ceiling = _at_bound(k_vals, -np.inf, ceiling)
    trailing_lb = nlp.x.get(lb, "K0")[1, 0]
    trailing = bool(trailing_lb > floor and _at_bound(nlp.x.get(w, "K0")[1, 0], trailing_lb, np.inf))
    states = [block(f"X{ph}") for ph in range(4)]
    out: dict[str, Any] = {
        "k_floor_fraction": float(k_floor.mean()) if k_vals.size else 0.0,
        "k_ceiling_fraction": float(k_ceiling.mean()) if k_vals.size else 0.0,
        "trailing_k_at_floor": trailing,
        "kdot_bound_fraction": 0.0,
        "kdot_step_limit_fraction": 0.0,
    }
    if "kdot_step" in nlp.g_blocks:
        out["kdot_bound_fraction"] = float(np.concatenate([block(f"U{ph}").ravel() for ph in range(4)]).mean())
        rows = nlp.g_blocks["kdot_step"]
        out["kdot_step_limit_fraction"] = float(_at_bound(g[rows], lbg[rows], ubg[rows]).mean())
    timing = [PHASES[i] for i in np.flatnonzero(block("durations").ravel())]
    rows = nlp.g_blocks["duration_sum"]
    if _at_bound(g[rows], lbg[rows], ubg[rows]).any():
        timing.append("total")
    out["timing_at_bound"] = timing
    out["zdot_at_bound"] = bool(any(s[names.index("zdot")].any() for s in states))
    out["xdot_at_bound"] = bool(any(s[names.index("xdot")].any() for s in states))
    out["trunk_at_bound"] = bool(trunk and any(
        s[names.index("phi")].any() or s[names.index("phidot")].any() for s in states))
    out["rest_length_at_bound"] = bool(block("rest_length").any())
    out["touchdown_angle_at_bound"] = bool(block("theta_td").any())
    flags = ("trailing_k_at_floor", "zdot_at_bound", "xdot_at_bound", "trunk_at_bound", "rest_length_at_bound",
             "touchdown_angle_at_bound")
    out["any"] = bool(out["k_floor_fraction"] or out["k_ceiling_fraction"] or out["kdot_bound_fraction"]
                      or out["kdot_step_limit_fraction"] or timing or any(out[k] for k in flags))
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
    for key, text in (("zdot_at_bound", "ż"), ("xdot_at_bound", "ẋ"), ("trunk_at_bound", "trunk angle/rate"),
                      ("rest_length_at_bound", "ℓ0"), ("touchdown_angle_at_bound", "touchdown angle")):
        if active.get(key):
            parts.append(f"{text} on its bound")
    return "; ".join(parts)
