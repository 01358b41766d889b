"""Multi-mass-spring model of vertical knee and hip stiffness over the whole gait cycle (Zhao, Cao & Liao 2023).

Modules: :mod:`.equations` (the paper's equations), :mod:`.profile` (stiffness profiles, universal and from a
subject's signals), :mod:`.cohort` (harmonic coefficients, the cohort table), :mod:`.validation` (the pelvis check),
:mod:`.table1` (Table 1), :mod:`.recording` (a subject's recording as model signals, the error budget).

Five vertical masses (pelvis/HAT ``m``, thighs ``m_t``, shanks+feet ``m_s``; de Leva 1996) joined by zero-rest-length
springs on displacements (hip ``k_h``: pelvis–thigh, knee ``k_k``: thigh–shank), the vertical GRF acting on the shank
masses (eq. 1). Implemented:

* segment masses (SPEC_NOTES §1.2), the universal equations from Table 1 (eq. 8; VGRF eq. 10 with the explicit
  A₀ = 0.5 Mg offset per foot, SPEC_NOTES §1.3), the contralateral limb by the half-cycle shift (eqs. 9/11 corrected:
  harmonic n × (−1)ⁿ; the printed ``+(i−1)π`` returns the same limb);
* knee stiffness (eq. 3 corrected: shank, not knee, series), hip stiffness (eq. 5), and the pelvis from the
  whole-body Newton law (eq. 4 corrected, periodic zero-mean solution harmonic by harmonic). The printed quadratic of
  eq. 4 (with the C-coefficient typo kept) is :func:`paper_eq4_literal`, for reproduction only: it returns (nearly)
  a thigh displacement, x_lt or x_rt (SPEC_NOTES §1.1);
* validation metrics (eq. 13 literal with a guard, and the recommended E_pp, SPEC_NOTES §1.4 item 4);
* per-subject harmonic coefficients (eq. 7 with atan2) and the cohort mean table (the step that produced Table 1).

Coordinates. Inputs are z-up displacements [m] (Table 1 comes from Vicon). Internally the equations are written in the
paper's down-positive model coordinate ``x``: by default x = −z (physically consistent, SPEC_NOTES §1.4 item 1);
with ``paper_literal=True`` the z-up series are used as x unchanged, which is what printed eq. 12 does. Stiffness is a
ratio and needs no conversion; the pelvis is returned in the frame of the inputs.

Stiffness values change sign and pass through poles where the spring length (thigh–shank or pelvis–thigh
displacement difference) vanishes; the paper calls them "discontinuities of the first kind". They are masked, not
hidden: masks and pole locations (cycle fractions) are part of :class:`StiffnessProfile`. All core functions
broadcast over leading batch dimensions (time/cycle on the last axis)."""

from gaitmodels.models.mass_spring.cohort import (
    cohort_coefficients,
    cohort_table,
    harmonic_coefficients,
)
from gaitmodels.models.mass_spring.equations import (
    CADENCE_RANGE_STEPS_PER_MIN,
    DE_LEVA_1996,
    LEG_LENGTH_RANGE_M,
    SEGMENT_FRACTIONS,
    STANCE_THRESHOLD_BW,
    SYMMETRIES,
    ArrayLike,
    PelvisMethod,
    SegmentMasses,
    Signal,
    Symmetry,
    VgrfNegative,
    contralateral,
    cycle_grid,
    hip_stiffness,
    knee_spring_force,
    knee_stiffness,
    paper_eq4_literal,
    pelvis_newton,
    pole_locations,
    pole_mask,
    segment_masses,
    stride_frequency_from_cadence,
    universal_displacement,
    universal_vgrf,
    validate_universal_inputs,
)
from gaitmodels.models.mass_spring.profile import (
    PERRY_PHASES,
    SUMMARY_WINDOWS,
    StiffnessOptions,
    StiffnessProfile,
    StiffnessSummary,
    check_symmetry,
    fill_vgrf_half_cycle,
    r_squared,
    subject_stiffness_profile,
    summarize_stiffness,
    universal_stiffness_profile,
)
from gaitmodels.models.mass_spring.validation import (
    PelvisErrors,
    pelvis_errors,
    pelvis_validation,
)

__all__ = [
    "ArrayLike",
    "CADENCE_RANGE_STEPS_PER_MIN",
    "DE_LEVA_1996",
    "LEG_LENGTH_RANGE_M",
    "PERRY_PHASES",
    "PelvisErrors",
    "PelvisMethod",
    "SEGMENT_FRACTIONS",
    "STANCE_THRESHOLD_BW",
    "SUMMARY_WINDOWS",
    "SYMMETRIES",
    "SegmentMasses",
    "Signal",
    "StiffnessOptions",
    "StiffnessProfile",
    "StiffnessSummary",
    "Symmetry",
    "VgrfNegative",
    "check_symmetry",
    "cohort_coefficients",
    "cohort_table",
    "contralateral",
    "cycle_grid",
    "fill_vgrf_half_cycle",
    "harmonic_coefficients",
    "hip_stiffness",
    "knee_spring_force",
    "knee_stiffness",
    "paper_eq4_literal",
    "pelvis_errors",
    "pelvis_newton",
    "pelvis_validation",
    "pole_locations",
    "pole_mask",
    "r_squared",
    "segment_masses",
    "stride_frequency_from_cadence",
    "subject_stiffness_profile",
    "summarize_stiffness",
    "universal_displacement",
    "universal_stiffness_profile",
    "universal_vgrf",
    "validate_universal_inputs",
]
