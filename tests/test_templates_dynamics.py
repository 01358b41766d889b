"""B-SLIP/VPP dynamics (Kelly & Wensing 2024 eqs. 1–7) against the golden values of SPEC_NOTES §3.2."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from gaitmodels.errors import InvalidParameterError
from gaitmodels.models.templates import (
    PARAM_NAMES,
    STATE_NAMES,
    TemplateParams,
    dynamics_expression,
    dynamics_function,
    energy_function,
    leg_function,
    radau_scheme,
)

RTOL = 2e-5  # golden values are printed to ~6 significant digits

GOLDEN_PARAMS = TemplateParams(mass_kg=70.0, rest_length_m=1.0)
GOLDEN_STATE = np.array([0.15, 1.03, 0.05, 0.0, 0.0, 0.0, 15.0, 30.0])  # k_A = 15 kN/m; leg B is in swing
FEET = np.array([0.0, 0.4])


def _legs(model: str, support: str, state: np.ndarray, params: TemplateParams, psi: str = "theta-phi") -> dict:
    out = leg_function(model, support, psi)(state, FEET, params.vector(support))
    names = ("hip", "ell", "theta", "fs", "tau", "fx", "fz")
    return {name: np.asarray(value).ravel() for name, value in zip(names, out)}


def _accel(model: str, support: str, state: np.ndarray, params: TemplateParams, psi: str = "theta-phi") -> np.ndarray:
    return np.asarray(dynamics_function(model, support, psi)(state, [0, 0], FEET, params.vector(support))).ravel()


@pytest.mark.parametrize(
    ("vp", "psi", "tan_beta", "tau", "fx", "fz", "xdd", "zdd", "phidd", "miss"),
    [
        (0.25, "theta-phi", 0.0283539, 23.4777, 110.847, 872.949, 1.58353, 2.66069, 3.66153, 0.0),
        (0.25, "theta+phi", 0.0553938, 45.8674, 87.3465, 876.612, 1.24781, 2.71303, 9.06657, 0.0348),
        (0.0, "theta-phi", 0.0100363, 8.31034, 126.767, 870.467, 1.81096, 2.62524, 0.0, 0.0),
    ],
)
def test_vpp_single_leg_golden(vp, psi, tan_beta, tau, fx, fz, xdd, zdd, phidd, miss):
    params = replace(GOLDEN_PARAMS, vp_ss_m=vp)
    legs = _legs("vpp", "A", GOLDEN_STATE, params, psi)
    assert legs["hip"] == pytest.approx([0.145002, 0.930125], rel=RTOL)
    assert legs["ell"][0] == pytest.approx(0.94136, rel=RTOL)
    assert legs["theta"][0] == pytest.approx(0.15465, rel=RTOL)
    assert legs["fs"][0] == pytest.approx(879.605, rel=RTOL)
    assert legs["tau"][0] / (legs["fs"][0] * legs["ell"][0]) == pytest.approx(tan_beta, rel=RTOL)
    assert [legs["tau"][0], legs["fx"][0], legs["fz"][0]] == pytest.approx([tau, fx, fz], rel=RTOL)
    assert legs["fs"][1] == legs["fx"][1] == legs["fz"][1] == legs["tau"][1] == 0.0  # swing leg B
    acc = _accel("vpp", "A", GOLDEN_STATE, params, psi)
    assert acc[3:6] == pytest.approx([xdd, zdd, phidd], rel=RTOL, abs=1e-12)
    # perpendicular distance of the virtual pivot from the GRF line of action
    vp_x, vp_z = 0.15 + vp * np.sin(0.05), 1.03 + vp * np.cos(0.05)
    distance = ((vp_x - FEET[0]) * legs["fz"][0] - vp_z * legs["fx"][0]) / np.hypot(legs["fx"][0], legs["fz"][0])
    assert distance == pytest.approx(miss, abs=1e-4)
    if psi == "theta-phi":  # the paper's "<5%" normal-force share (2.8% here, SPEC_NOTES §3.2)
        assert legs["tau"][0] / legs["ell"][0] / legs["fs"][0] < 0.05


def test_bslip_single_leg_golden():
    state = np.array([0.15, 0.93, 0.0, 0.0, 15.0, 15.0])
    legs = _legs("bslip", "A", state, GOLDEN_PARAMS)
    assert [legs["ell"][0], legs["fs"][0], legs["fx"][0], legs["fz"][0]] == pytest.approx(
        [0.942019, 869.713, 138.487, 858.617], rel=RTOL)
    assert _accel("bslip", "A", state, GOLDEN_PARAMS)[2:4] == pytest.approx([1.97838, 2.45595], rel=RTOL)


@pytest.mark.parametrize(("k", "height"), [(20.0, 0.965665), (10.0, 0.931330)])
def test_static_stance_height(k, height):
    exact = 1.0 - 70.0 * 9.81 / (k * 1000)  # ℓ0 − m g/k
    assert exact == pytest.approx(height, abs=1e-6)
    bslip = np.array([0.0, exact, 0.0, 0.0, k, k])
    assert _accel("bslip", "A", bslip, GOLDEN_PARAMS)[2:4] == pytest.approx([0, 0], abs=1e-9)
    # VPP, upright trunk, hip (r_h below the CoM) above the foot: at rest, no trunk moment
    vpp = np.array([0.0, exact + 0.1, 0.0, 0.0, 0.0, 0.0, k, k])
    assert _accel("vpp", "A", vpp, GOLDEN_PARAMS)[3:6] == pytest.approx([0, 0, 0], abs=1e-9)
    assert np.sqrt(k * 1000 / 70.0) == pytest.approx(16.903 if k == 20.0 else 11.952, abs=1e-3)
    # and in double support with both feet under the hip each leg carries half the weight
    both = leg_function("bslip", "AB")(bslip, [0.0, 0.0], GOLDEN_PARAMS.vector("AB"))
    assert float(ca.sum1(both[6])) == pytest.approx(2 * 70.0 * 9.81, rel=1e-9)


def _random_states(n: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([
        rng.uniform(-0.3, 0.3, n), rng.uniform(0.95, 1.05, n), rng.uniform(-0.2, 0.2, n), rng.normal(1.2, 0.2, n),
        rng.normal(0, 0.2, n), rng.normal(0, 1, n), rng.uniform(5, 50, n), rng.uniform(5, 50, n),
    ])


@pytest.mark.parametrize("support", ["A", "B", "AB"])
def test_grf_passes_through_virtual_pivot_and_eq7_is_grf_moment(support):
    params = TemplateParams(mass_kg=75.0, rest_length_m=1.0, vp_ds_m=0.15)
    feet = np.array([-0.25, 0.3])
    for s in _random_states(25):
        legs = leg_function("vpp", support, "theta-phi")(s, feet, params.vector(support))
        fx, fz = np.asarray(legs[5]).ravel(), np.asarray(legs[6]).ravel()
        r_vp = params.vp_radius_m(support)
        vp = s[0] + r_vp * np.sin(s[2]), s[1] + r_vp * np.cos(s[2])
        cross = (vp[0] - feet) * fz - vp[1] * fx  # (VP − foot) × F, zero iff the line of action hits the VP
        assert cross == pytest.approx([0, 0], abs=1e-9)
        # eq. 7: J φ̈ equals the clockwise moment of the GRF (applied at the foot) about the CoM
        moment = np.sum(-((feet - s[0]) * fz - (0.0 - s[1]) * fx))
        phidd = np.asarray(dynamics_function("vpp", support)(s, [0, 0], feet, params.vector(support))).ravel()[5]
        assert phidd * params.inertia_kg_m2 == pytest.approx(moment, rel=1e-9, abs=1e-9)


def test_printed_psi_misses_the_virtual_pivot_when_trunk_pitched():
    params = GOLDEN_PARAMS
    legs = leg_function("vpp", "A", "theta+phi")(GOLDEN_STATE, FEET, params.vector("A"))
    fx, fz = float(legs[5][0]), float(legs[6][0])
    vp = 0.15 + 0.25 * np.sin(0.05), 1.03 + 0.25 * np.cos(0.05)
    assert abs(vp[0] * fz - vp[1] * fx) > 1.0


def test_trunk_coasts_in_double_support_with_vp_at_com():
    params = TemplateParams(mass_kg=70.0, rest_length_m=1.0)  # Table 1: r_VP = 0 in DS
    for s in _random_states(20, seed=7):
        sdot = np.asarray(dynamics_function("vpp", "AB")(s, [1.0, -2.0], [-0.3, 0.3], params.vector("AB"))).ravel()
        assert sdot[5] == pytest.approx(0.0, abs=1e-9)
        assert sdot[[0, 1, 2]] == pytest.approx(s[[3, 4, 5]])  # kinematics
        assert sdot[6:] == pytest.approx([1.0, -2.0])  # stiffness rate = control, kN/m/s


def test_double_support_is_sum_of_single_legs():
    params = TemplateParams(mass_kg=70.0, rest_length_m=1.0, vp_ds_m=0.25)  # same r_VP in all supports
    s = np.array([0.02, 0.99, 0.03, 1.1, -0.1, 0.2, 12.0, 18.0])
    feet = [-0.3, 0.32]
    acc = {sup: np.asarray(dynamics_function("vpp", sup)(s, [0, 0], feet, params.vector(sup))).ravel()
           for sup in ("A", "B", "AB")}
    gravity = np.array([0, -params.g, 0])
    assert acc["AB"][3:6] == pytest.approx(acc["A"][3:6] + acc["B"][3:6] - gravity, rel=1e-12)


def test_functions_are_symbolic_sx_for_the_optimiser():
    f = dynamics_function("vpp", "A")
    assert f.is_a("SXFunction")
    assert f.name_in() == ["s", "kdot", "feet", "par"]
    assert f.size1_in(0) == len(STATE_NAMES["vpp"]) and f.size1_in(3) == len(PARAM_NAMES)
    # call with symbols (as inside an NLP) and differentiate
    s, u, p, par = ca.SX.sym("s", 8), ca.SX.sym("u", 2), ca.SX.sym("p", 2), ca.SX.sym("par", 6)
    expr = f(s, u, p, par)
    assert isinstance(expr, ca.SX) and ca.jacobian(expr, s).shape == (8, 8)
    # the expression builder also works directly on MX
    mx_args = (ca.MX.sym("s", 6), ca.MX.sym("u", 2), ca.MX.sym("p", 2), ca.MX.sym("q", 6))
    mx = dynamics_expression("bslip", "AB", *mx_args)
    assert isinstance(mx, ca.MX) and mx.shape == (6, 1)
    # column-wise evaluation of many states at once
    states = np.tile(GOLDEN_STATE, (5, 1)).T
    par = np.tile(GOLDEN_PARAMS.vector("A"), (5, 1)).T
    many = np.asarray(f(states, np.zeros((2, 5)), np.tile(FEET, (5, 1)).T, par))
    assert many.shape == (8, 5) and np.allclose(many, many[:, :1])


def test_energy_function_includes_spring_energy_of_stance_legs_only():
    s = np.array([0.0, 0.95, 1.2, -0.1, 20.0, 10.0])
    par = GOLDEN_PARAMS.vector("A")
    kinetic_potential = 0.5 * 70 * (1.2**2 + 0.1**2) + 70 * 9.81 * 0.95
    assert float(energy_function("bslip", "A")(s, [0.0, 5.0], par)) == pytest.approx(
        kinetic_potential + 0.5 * 20000 * 0.05**2)
    assert float(energy_function("bslip", "AB")(s, [0.0, 0.0], par)) == pytest.approx(
        kinetic_potential + 0.5 * 30000 * 0.05**2)


def test_params_defaults_and_validation():
    p = TemplateParams(mass_kg=70.0, rest_length_m=0.95)
    assert (p.hip_offset_m, p.vp_ds_m, p.vp_ss_m, p.inertia_kg_m2, p.g) == (0.1, 0.0, 0.25, 4.58, 9.81)
    assert p.vector("AB")[3] == 0.0 and p.vector("B")[3] == 0.25
    with pytest.raises(InvalidParameterError, match="mass_kg"):
        TemplateParams(mass_kg=-1.0, rest_length_m=1.0)
    with pytest.raises(InvalidParameterError, match="support"):
        p.vector("C")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="model"):
        dynamics_function("slip", "A")  # type: ignore[arg-type]


def test_radau_nodes_weights_and_differentiation():
    scheme = radau_scheme(4)
    assert scheme.nodes[1:] == pytest.approx(ca.collocation_points(4, "radau"), abs=1e-15)
    assert scheme.nodes[1:] == pytest.approx([0.088588, 0.409467, 0.787659, 1.0], abs=1e-6)
    assert scheme.weights == pytest.approx([0.220462, 0.388193, 0.328844, 0.0625], abs=1e-6)
    assert scheme.weights.sum() == pytest.approx(1.0, abs=1e-14)
    # Radau IIA with 4 points integrates polynomials up to degree 2·4 − 2 = 6 exactly
    tau = scheme.nodes[1:]
    for n in range(7):
        assert scheme.weights @ tau**n == pytest.approx(1 / (n + 1), abs=1e-13)
    # derivative matrix and continuity are exact on the degree-4 interpolant
    poly = np.array([0.3, -1.0, 2.0, 0.5, -0.7])  # coefficients of τ^0..τ^4
    values = np.polynomial.polynomial.polyval(scheme.nodes, poly)
    slopes = np.polynomial.polynomial.polyval(scheme.nodes, np.polynomial.polynomial.polyder(poly))
    assert values @ scheme.derivative == pytest.approx(slopes, abs=1e-11)
    assert values @ scheme.continuity == pytest.approx(poly.sum(), abs=1e-12)


@pytest.mark.parametrize("psi", ["theta-phi", "theta+phi"])
def test_atan2_free_forces_equal_the_angle_form_of_eqs_5_6(psi):
    # eqs. 3, 5, 6 written with θ = atan2(dx, z_h) and ψ = θ ∓ φ, against the angle-addition form the code uses
    params = TemplateParams(mass_kg=70.0, rest_length_m=1.0)
    par = params.vector("A")
    radius = params.hip_offset_m + params.vp_ss_m
    for s in _random_states(20, seed=11):
        legs = _legs("vpp", "A", s, params, psi)
        x_h, z_h = s[0] - 0.1 * np.sin(s[2]), s[1] - 0.1 * np.cos(s[2])
        dx = x_h - FEET[0]
        ell, theta = np.hypot(dx, z_h), np.arctan2(dx, z_h)
        f_s = 1000 * s[6] * (par[1] - ell)
        psi_angle = theta - s[2] if psi == "theta-phi" else theta + s[2]
        tau = f_s * ell * radius * np.sin(psi_angle) / (ell + radius * np.cos(psi_angle))
        fx = f_s * np.sin(theta) - tau / ell * np.cos(theta)
        fz = f_s * np.cos(theta) + tau / ell * np.sin(theta)
        assert legs["theta"][0] == pytest.approx(theta, rel=1e-12)
        assert [legs["tau"][0], legs["fx"][0], legs["fz"][0]] == pytest.approx([tau, fx, fz], rel=1e-10, abs=1e-9)
