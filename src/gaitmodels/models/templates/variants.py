"""The template variants of Kelly & Wensing 2024, each defined once.

A variant is a *body* (the B-SLIP point mass, eq. 4, or the VPP point mass with a trunk, eqs. 2, 5–7) with a
*stiffness law* (one constant k per cycle, or k(t) with its rate k̇ the control, §2.3). Everything that differs
between variants — the states, the hip, the height bound, whether k̇ is a control, the names and labels used in
tables, the study's analysis names and the paper's comparisons — is read from these objects; nothing else switches
on a variant's name.

Adding a body takes one :class:`TemplateBody` in :data:`BODIES` here (its states, hip and bounds) and its equations
in :mod:`.dynamics` (the forces in :func:`~.dynamics.leg_expressions`, the derivative in
:func:`~.dynamics.dynamics_expression`); the fit, the study, its statistics, the report and the CLI pick it up.
This module imports neither CasADi nor the rest of the package, so the CLI and the study can list variants cheaply.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np

from gaitmodels.errors import InvalidParameterError


@dataclass(frozen=True)
class TemplateBody:
    """A template's mechanics.

    Attributes
    ----------
    name : str
        Its name in options and files (``"bslip"``).
    label : str
        Its name in tables and figures (``"B-SLIP"``).
    states : tuple of str
        The state layout; the last two are the leg stiffnesses k_A, k_B [kN/m], everything else SI (m, rad, m/s,
        rad/s).
    trunk : bool
        Whether it has a trunk (states φ, φ̇; hip offset r_h from the CoM, eq. 2; virtual-pivot torque, eq. 5).
    equations : str
        Where the paper gives it.
    height_bound : str
        The rule for the CoM-height upper bound (see :meth:`z_max_m`): ``"2L"`` or ``"1.5(L+r_h)"``.
    """

    name: str
    label: str
    states: tuple[str, ...]
    trunk: bool
    equations: str
    height_bound: str

    def hip(self, x: Any, z: Any, phi: Any, hip_offset_m: float) -> tuple[Any, Any]:
        """Hip position (x_h, z_h) from the CoM (eq. 2); the CoM itself without a trunk."""
        if not self.trunk:
            return x, z
        return x - hip_offset_m * np.sin(phi), z - hip_offset_m * np.cos(phi)

    def z_max_m(self, leg_length_m: float, hip_offset_m: float) -> float:
        """Upper bound of the CoM height: 2 L (B-SLIP), 1.5 (L + r_h) (VPP; the CoM sits r_h above the hip)."""
        return 2.0 * leg_length_m if self.height_bound == "2L" else 1.5 * (leg_length_m + hip_offset_m)


@dataclass(frozen=True)
class StiffnessLaw:
    """How the leg stiffness may change over the cycle.

    Attributes
    ----------
    name : str
        ``"constant"`` or ``"varying"``.
    code : str
        The paper's letter, ``"C"`` or ``"V"``.
    rate_control : bool
        True when k̇ [kN/m/s] is a control (piecewise constant per element, bounded per phase); False when each
        leg keeps one k over the cycle (k̇ = 0).
    """

    name: str
    code: str
    rate_control: bool


@dataclass(frozen=True)
class TemplateVariant:
    """One body with one stiffness law (the paper's "B-SLIP (C)" …)."""

    body: TemplateBody
    law: StiffnessLaw

    @property
    def model(self) -> str:
        return self.body.name

    @property
    def stiffness(self) -> str:
        return self.law.name

    @property
    def label(self) -> str:
        """The paper's label, e.g. ``"VPP (V)"``."""
        return f"{self.body.label} ({self.law.code})"

    @property
    def key(self) -> str:
        """File-name form, e.g. ``"vpp-v"``."""
        return f"{self.body.name}-{self.law.code.lower()}"

    @property
    def analysis(self) -> str:
        """The study's analysis name, e.g. ``"fit-vpp-v"``."""
        return f"fit-{self.key}"


BODIES: tuple[TemplateBody, ...] = (
    TemplateBody("bslip", "B-SLIP", ("x", "z", "xdot", "zdot", "k_A", "k_B"), trunk=False,
                 equations="Kelly & Wensing 2024 eqs. 1, 3, 4, 6", height_bound="2L"),
    TemplateBody("vpp", "VPP", ("x", "z", "phi", "xdot", "zdot", "phidot", "k_A", "k_B"), trunk=True,
                 equations="Kelly & Wensing 2024 eqs. 1–3, 5–7 (ψ = θ − φ)", height_bound="1.5(L+r_h)"),
)
LAWS: tuple[StiffnessLaw, ...] = (
    StiffnessLaw("constant", "C", rate_control=False),
    StiffnessLaw("varying", "V", rate_control=True),
)
VARIANTS: tuple[TemplateVariant, ...] = tuple(TemplateVariant(b, law) for b in BODIES for law in LAWS)
MODEL_NAMES: tuple[str, ...] = tuple(b.name for b in BODIES)
STIFFNESS_NAMES: tuple[str, ...] = tuple(law.name for law in LAWS)


def body(name: str) -> TemplateBody:
    """The body called ``name``."""
    for b in BODIES:
        if b.name == name:
            return b
    raise InvalidParameterError(f"template model must be one of {', '.join(MODEL_NAMES)}, got {name!r}")


def variant(model: str, stiffness: str) -> TemplateVariant:
    """The variant of body ``model`` with stiffness law ``stiffness``."""
    b = body(model)
    for law in LAWS:
        if law.name == stiffness:
            return TemplateVariant(b, law)
    raise InvalidParameterError(f"stiffness must be one of {', '.join(STIFFNESS_NAMES)}, got {stiffness!r}")


def comparisons() -> tuple[tuple[str, str], ...]:
    """The paper's pairwise comparisons (labels): each body's constant vs varying stiffness, then each pair of bodies
    under each stiffness law (Kelly & Wensing 2024 §2.6: B-SLIP C vs V, VPP C vs V, B-SLIP vs VPP for C and V)."""
    by_law = [(f"{b.label} ({a.code})", f"{b.label} ({c.code})") for b in BODIES for a, c in combinations(LAWS, 2)]
    by_body = [(f"{a.label} ({law.code})", f"{c.label} ({law.code})") for law in LAWS
               for a, c in combinations(BODIES, 2)]
    return tuple(by_law + by_body)
