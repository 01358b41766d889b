"""B-SLIP and VPP walking templates of Kelly & Wensing 2024 (PLOS ONE 19:e0313156).

- :mod:`.dynamics`: eqs. 1–7 as CasADi SX functions (corrected ψ = θ − φ and eq. 6 F_z sign, SPEC_NOTES §3.1),
  legs labelled A/B, stiffness a state in kN/m whose rate is the control; Table 1 presets in :class:`TemplateParams`.
- :mod:`.collocation`: Radau IIA coefficients (4 points per element, as the paper and the authors' code).
- :mod:`.simulate`: forward simulation of the hybrid gait DS1 → SS1 → DS2 → SS2 with ``solve_ivp`` and events.
- :mod:`.periodic`: periodic B-SLIP walking (Geyer, Seyfarth & Blickhan 2006) from a VLO return map.
- :mod:`.synthetic`: multi-cycle sampled recordings (CoM, per-foot GRF) of a periodic gait, optionally noisy.
"""

from gaitmodels.models.templates.collocation import CollocationScheme, radau_scheme
from gaitmodels.models.templates.dynamics import (
    LEG_OUTPUTS,
    PARAM_NAMES,
    STATE_NAMES,
    TemplateParams,
    dynamics_expression,
    dynamics_function,
    energy_expression,
    energy_function,
    hip_position,
    leg_expressions,
    leg_function,
    single_leg,
    state_size,
)
from gaitmodels.models.templates.periodic import PeriodicGait, find_periodic_gait
from gaitmodels.models.templates.simulate import (
    GaitEvent,
    Phase,
    PhaseDurations,
    PiecewiseRate,
    Simulation,
    Trajectory,
    phase_name,
    simulate,
)
from gaitmodels.models.templates.synthetic import SyntheticRecording, synthesize_recording

__all__ = [
    "LEG_OUTPUTS",
    "PARAM_NAMES",
    "STATE_NAMES",
    "CollocationScheme",
    "GaitEvent",
    "PeriodicGait",
    "Phase",
    "PhaseDurations",
    "PiecewiseRate",
    "Simulation",
    "SyntheticRecording",
    "TemplateParams",
    "Trajectory",
    "dynamics_expression",
    "dynamics_function",
    "energy_expression",
    "energy_function",
    "find_periodic_gait",
    "hip_position",
    "leg_expressions",
    "leg_function",
    "phase_name",
    "radau_scheme",
    "simulate",
    "single_leg",
    "state_size",
    "synthesize_recording",
]
