"""Bootstrap intervals of the template fits over the recorded cycles.

Each resample (:func:`gaitmodels.gait.bootstrap.resample_cycle`) is fitted per variant from the same starts as the
full fit (its multi-start: the protocol's guess, the design, the twin), plus the full fit's own solution; the best
optimum is kept, so a resample is never held in the full fit's basin when another is better. A resample whose best
optimum is not the one reached from the full fit's solution (more than 1% lower) lies in another basin: their
number is reported (``n_other_basin``), so an interval that mixes basins says so. The percentile interval of each
parameter over the converged resamples is reported with the number of resamples that converged. The spread is that
of the cycle-to-cycle variation of the recording, not of the model's structural error. Without the multi-start
(``FitOptions.multistart`` False, the default) each resample is solved from the full fit's solution alone (one
solve, no retries: the full fit chose the basin) and ``n_other_basin`` is unknown (None).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from gaitmodels._result import jsonable
from gaitmodels.gait.averaging import AverageCycle
from gaitmodels.gait.bootstrap import percentile_interval, resample_cycle, resample_rows
from gaitmodels.models.templates.fit import DISTINCT_OPTIMA_RTOL, TemplateFit, fit_template
from gaitmodels.models.templates.options import FitOptions
from gaitmodels.models.templates.target import FitTarget

#: The parameters a bootstrap collects per fit [units in the names].
PARAMETERS = ("k_min_kn_per_m", "k_max_kn_per_m", "rest_length_m", "eps_com", "eps_grf")


def _parameters(fit: TemplateFit) -> dict[str, float]:
    k_lo, k_hi = fit.stiffness_range_kn_per_m()
    return {"k_min_kn_per_m": k_lo, "k_max_kn_per_m": k_hi, "rest_length_m": fit.rest_length_m,
            "eps_com": fit.eps_com, "eps_grf": fit.eps_grf}


@dataclass(frozen=True)
class FitBootstrap:
    """The resampled values of one variant's parameters and their 95% percentile intervals."""

    label: str
    n_resamples: int
    n_converged: int
    values: dict[str, np.ndarray]
    ci95: dict[str, tuple[float, float]]
    n_other_basin: int = 0
    multistart: bool = False

    def to_dict(self) -> dict[str, Any]:
        """``<parameter>_ci95: [low, high]`` and the counts (JSON-safe)."""
        return jsonable({f"{k}_ci95": list(v) for k, v in self.ci95.items()}
                        | {"n_resamples": self.n_resamples, "n_converged": self.n_converged,
                           "n_other_basin": self.n_other_basin if self.multistart else None,
                           "multistart": self.multistart})


def bootstrap_fits(cycle: AverageCycle, fits: Any, *, n_resamples: int = 20, seed: int = 0,
                   options: FitOptions | None = None) -> dict[str, FitBootstrap]:
    """Bootstrap each fit of ``fits`` (fitted to ``cycle``) over the cycles of the window (module docstring).

    Parameters
    ----------
    cycle : AverageCycle
        The average the fits were made to (its ``per_cycle`` rows are resampled).
    fits : TemplateFits or sequence of TemplateFit
    n_resamples, seed : the number of resamples and the seed of their draw (reproducible).
    options : FitOptions, optional
        Default: the fits' protocol with ``max_retries=0``, with the multi-start when the fits had one (without it,
        each resample is solved from the full fit's solution alone and ``n_other_basin`` cannot be known).

    Returns
    -------
    dict label → FitBootstrap
    """
    fits = list(fits)
    rows = resample_rows(cycle.n_cycles, n_resamples, seed)
    opts = options or FitOptions(protocol=fits[0].protocol if fits else "gaitmodels", max_retries=0,
                                 multistart=any(f.n_starts > 1 for f in fits))
    values: dict[str, dict[str, list[float]]] = {f.label: {p: [] for p in PARAMETERS} for f in fits}
    other = {f.label: 0 for f in fits}
    for r in rows:
        target = FitTarget.from_average_cycle(resample_cycle(cycle, r))
        for full in fits:
            f = fit_template(target, full.model, full.stiffness, replace(opts, protocol=full.protocol),
                             initial=full)
            if f.checks["converged"]:
                for p, v in _parameters(f).items():
                    values[full.label][p].append(v)
                own = f.start_objectives.get("given")
                best = min(v for v in f.start_objectives.values() if v is not None)
                other[full.label] += int(own is None or own > best * (1 + DISTINCT_OPTIMA_RTOL))
    out = {}
    for label, per in values.items():
        arrays = {p: np.array(v, dtype=float) for p, v in per.items()}
        out[label] = FitBootstrap(label, n_resamples, len(arrays["eps_com"]), arrays,
                                  {p: percentile_interval(a) for p, a in arrays.items()}, other[label], opts.multistart)
    return out
