"""Plausibility checks that speak: the belt speed cross-checked between its sources, force-plate stances the foot
partly left, and the GRF-integrated CoM against the pelvis markers (docs/methods.md, "Centre of mass and belt
speed"). Each tolerance below was chosen by measurement on the shared recordings (numbers in the constants' notes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

BELT_SPEED_TOLERANCE = 0.10
"""Largest relative disagreement between two direct belt-speed sources (given or recorded, foot markers) before it
is flagged. Measured on opensim_gait2354: heel 1.125/1.132 m/s, toe 1.145/1.145 m/s (right/left): 1.8% apart."""

COP_BELT_RATIO = (0.69, 0.87)
"""Centre-of-pressure belt speed ÷ the true belt speed, per stance foot, measured: the COP rolls forward along the
foot in mid single support at 13–31% of the walking speed (bmc_walk walk1/walk2, addbio_subject4 walking4
overground; opensim_gait2354 on its treadmill 0.75 of the foot markers' 1.128 m/s), so the COP estimate is low by
13–31% (20–26% as the mean of both feet)."""

COP_BELT_RATIO_LIMITS = (0.6, 0.95)
"""COP estimate ÷ a direct source outside these limits (the measured range :data:`COP_BELT_RATIO` widened by
about 0.1) is a disagreement beyond the known bias: flagged."""

STANCE_IMPULSE_MIN = 0.85
"""A plate stance whose vertical impulse is below this fraction of what it should be is taken as partly off the
plate. Measured on the shared recordings: a whole stance's impulse ÷ (body weight × the foot's stride time / 2) is
0.95–1.11 over the 248 whole stances of camargo_treadmill and 0.98–1.09 on bmc_walk, opensim_gait2354 and
addbio_subject4; the issue's foot partly off a plate had 229 of 315 N·s (0.73)."""

COM_EXCURSION_RATIO_LIMITS = (0.67, 1.5)
"""GRF-integrated ÷ pelvis-marker vertical CoM excursion of one cycle outside these limits is implausible (the
cycle is left out of the GRF CoM). Measured: 1.09 on opensim_gait2354 (4.3 vs 3.9 cm); 2.1 on bmc_walk walk1's
second cycle (6.6 vs 3.2 cm), where the right forefoot is past plate 4's front edge at push-off."""


@dataclass(frozen=True)
class PartialStance:
    """A force-plate stance the foot partly left (its force on the plate is short of what the foot bore).

    Attributes
    ----------
    foot, plate : str
    touchdown_s, liftoff_s : float
        The stance on the plate (liftoff NaN: still under way at the end of the record).
    impulse_n_s, expected_n_s : float
        Vertical impulse over the part compared [N·s], and what it should be.
    compared : str
        What was compared (the whole stance against body weight × stride time / 2, or a part of it against the
        other stances over the same time since touchdown).
    """

    foot: str
    plate: str
    touchdown_s: float
    liftoff_s: float
    impulse_n_s: float
    expected_n_s: float
    compared: str

    @property
    def ratio(self) -> float:
        return self.impulse_n_s / self.expected_n_s

    def describe(self) -> str:
        end = "the record's end" if np.isnan(self.liftoff_s) else f"{self.liftoff_s:.3f} s"
        return (f"{self.plate}: the {self.foot} foot's stance {self.touchdown_s:.3f} s – {end} has a vertical impulse "
                f"of {self.impulse_n_s:.0f} N·s over {self.compared}, {self.ratio:.0%} of the "
                f"{self.expected_n_s:.0f} N·s expected (limit {STANCE_IMPULSE_MIN:.0%}): the foot partly left the "
                "plate; its force is left out of the force-based models (GRF CoM, GRF targets, per-foot force)")

    def to_dict(self) -> dict[str, Any]:
        return {"foot": self.foot, "plate": self.plate, "touchdown_s": self.touchdown_s,
                "liftoff_s": None if np.isnan(self.liftoff_s) else self.liftoff_s,
                "impulse_n_s": self.impulse_n_s, "expected_n_s": self.expected_n_s, "ratio": self.ratio,
                "compared": self.compared}


def _impulse(time: np.ndarray, vertical: np.ndarray, a: float, b: float) -> float:
    sel = (time >= a) & (time <= b)
    return float(np.trapezoid(vertical[sel], time[sel])) if sel.sum() > 1 else float("nan")


def partial_stances(plates: dict[str, Any], footfalls: list[Any], baselines: dict[str, float],
                    body_weight_n: float) -> list[PartialStance]:
    """The plate stances whose vertical impulse is short of what the foot bore (:data:`STANCE_IMPULSE_MIN`).

    A whole stance is compared with body weight × the foot's stride time / 2 (each foot bears half the body weight
    over a stride); a stance still under way at the record's end, over the second half of its recorded part, with
    the other whole stances over the same time since their touchdowns (a forefoot past the plate's edge shows at
    push-off).

    Parameters
    ----------
    plates : dict name → ForcePlate
    footfalls : list of Footfall
        All footfalls (plate and kinematic), for the stride times.
    baselines : dict plate name → unloaded reading [N]
    body_weight_n : float
    """
    on_plate = [f for f in footfalls if f.source in plates and np.isfinite(f.touchdown_s)]
    out = []
    for f in on_plate:
        p = plates[f.source]
        fz = p.vertical - baselines.get(f.source, 0.0)
        if np.isfinite(f.liftoff_s):
            later = [g.touchdown_s for g in footfalls if g.foot == f.foot and g.touchdown_s > f.touchdown_s]
            earlier = [g.touchdown_s for g in footfalls if g.foot == f.foot and g.touchdown_s < f.touchdown_s]
            stride = (min(later) - f.touchdown_s) if later else (f.touchdown_s - max(earlier)) if earlier else None
            if stride is None or not 0.5 < stride < 3.0:
                continue
            j = _impulse(p.time, fz, f.touchdown_s, f.liftoff_s)
            expected = body_weight_n * stride / 2
            compared = f"the whole stance (expected: body weight × its {stride:.3f} s stride / 2)"
        else:
            tau = p.time[-1] - f.touchdown_s
            refs = [g for g in on_plate if g is not f and np.isfinite(g.liftoff_s)
                    and g.liftoff_s - g.touchdown_s >= tau]
            if tau < 0.2 or not refs:
                continue
            j = _impulse(p.time, fz, f.touchdown_s + tau / 2, f.touchdown_s + tau)
            expected = float(np.median([_impulse(plates[g.source].time,
                                                 plates[g.source].vertical - baselines.get(g.source, 0.0),
                                                 g.touchdown_s + tau / 2, g.touchdown_s + tau) for g in refs]))
            compared = (f"{tau / 2:.3f}–{tau:.3f} s after touchdown (the record ends in the stance; expected: the "
                        f"median of the {len(refs)} whole stance(s) over the same time)")
        if np.isfinite(j) and expected > 0 and j < STANCE_IMPULSE_MIN * expected:
            out.append(PartialStance(f.foot, f.source, float(f.touchdown_s), float(f.liftoff_s), j, expected,
                                     compared))
    return out

