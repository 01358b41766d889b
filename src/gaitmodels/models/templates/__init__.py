"""B-SLIP and VPP walking templates of Kelly & Wensing 2024 (PLOS ONE 19:e0313156).

- :mod:`.dynamics`: eqs. 1–7 as CasADi SX functions (corrected ψ = θ − φ and eq. 6 F_z sign, SPEC_NOTES §3.1),
  legs labelled A/B, stiffness a state in kN/m whose rate is the control; Table 1 presets in :class:`TemplateParams`.
- :mod:`.collocation`: Radau IIA coefficients (4 points per element, as the paper and the authors" code).
- :mod:`.simulate`: forward simulation of the hybrid gait DS1 → SS1 → DS2 → SS2 with ``solve_ivp`` and events.
- :mod:`.periodic`: periodic B-SLIP walking (Geyer, Seyfarth & Blickhan 2006) from a VLO return map.
- :mod:`.synthetic`: multi-cycle sampled recordings (CoM, per-foot GRF) of a periodic gait, optionally noisy.
- :mod:`.variants`: the four variants, each defined once; :mod:`.target`, :mod:`.options`: a fit"s inputs;
  :mod:`.nlp`: the transcription; :mod:`.fit`: the fit; :mod:`.diagnostics`: its active bounds.

The names below are imported on first use (CasADi loads only when a model is built); the forward simulator is
``gaitmodels.models.templates.simulate.simulate`` (its module has the same name).
"""

from importlib import import_module
from typing import Any

_WHERE = {
    "CollocationScheme": "collocation",
    "GaitEvent": "simulate",
    "LEG_OUTPUTS": "dynamics",
    "PARAM_NAMES": "dynamics",
    "PeriodicGait": "periodic",
    "Phase": "simulate",
    "PhaseDurations": "simulate",
    "PiecewiseRate": "simulate",
    "STATE_NAMES": "dynamics",
    "Simulation": "simulate",
    "SyntheticRecording": "synthetic",
    "TemplateParams": "dynamics",
    "Trajectory": "simulate",
    "dynamics_expression": "dynamics",
    "dynamics_function": "dynamics",
    "energy_expression": "dynamics",
    "energy_function": "dynamics",
    "find_periodic_gait": "periodic",
    "hip_position": "dynamics",
    "leg_expressions": "dynamics",
    "leg_function": "dynamics",
    "phase_name": "simulate",
    "radau_scheme": "collocation",
    "single_leg": "dynamics",
    "state_size": "dynamics",
    "synthesize_recording": "synthetic",
}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{_WHERE[name]}"), name)
