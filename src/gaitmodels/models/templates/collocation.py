"""Radau IIA collocation coefficients for the template-model trajectory optimisation.

Kelly & Wensing 2024 transcribe each gait phase with N = 25 finite elements of M = 4 Gauss–Radau points
(``casadi.collocation_points(4, 'radau')``, as in the authors' code, SPEC_NOTES §5). On [0, 1] the 4-point nodes are
0.088588, 0.409467, 0.787659, 1.0 and the quadrature weights 0.220462, 0.388193, 0.328844, 0.0625 (SPEC_NOTES §3.2);
the weights also give the objective weighting ``w_j = h·b_m`` of SPEC_NOTES §3.3 item 3.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.polynomial import polynomial as P

from gaitmodels.errors import InvalidParameterError


@dataclass(frozen=True)
class CollocationScheme:
    """Lagrange-polynomial collocation on one element, normalised time τ ∈ [0, 1].

    Attributes
    ----------
    nodes : (d + 1,) array
        τ_0 = 0 (element start) followed by the d collocation points.
    weights : (d,) array
        Quadrature weights b_j of the collocation points (Σ = 1): ∫₀¹ f dτ ≈ Σ_j b_j f(τ_j).
    derivative : (d + 1, d + 1) array
        ``derivative[r, j]`` = dℓ_r/dτ at τ_j: the slope at point j is Σ_r derivative[r, j]·x_r.
    continuity : (d + 1,) array
        ℓ_r(1): the state at the element end is Σ_r continuity[r]·x_r (1 at the last Radau point, 0 elsewhere).
    """

    nodes: np.ndarray
    weights: np.ndarray
    derivative: np.ndarray
    continuity: np.ndarray

    @property
    def degree(self) -> int:
        return len(self.weights)


def radau_scheme(degree: int = 4) -> CollocationScheme:
    """Radau IIA scheme of a given degree with CasADi's nodes (``casadi.collocation_points(degree, 'radau')``)."""
    if not 1 <= degree <= 9:
        raise InvalidParameterError(f"Radau collocation degree must be 1..9, got {degree}")
    tau = np.concatenate([[0.0], ca.collocation_points(degree, "radau")])
    n = degree + 1
    derivative = np.zeros((n, n))
    continuity = np.zeros(n)
    weights = np.zeros(n)
    for r in range(n):
        basis = np.array([1.0])
        for j in range(n):
            if j != r:
                basis = P.polymul(basis, np.array([-tau[j], 1.0]) / (tau[r] - tau[j]))
        continuity[r] = P.polyval(1.0, basis)
        derivative[r] = P.polyval(tau, P.polyder(basis))
        weights[r] = P.polyval(1.0, P.polyint(basis))
    return CollocationScheme(nodes=tau, weights=weights[1:], derivative=derivative, continuity=continuity)
