"""Foot-ground contact (exogait.dynamics.contact): eqs. (31)-(32) and the sloped plane."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exogait.dynamics.contact import (
    friction_force,
    normal_force,
    sphere_ground,
    static_penetration,
)
from exogait.dynamics.skeleton import body_point
from exogait.dynamics.system import IQ, NY, forces, make_params, make_work
from exogait.model.loader import load_model

K = 160000.0  # N/m^1.5, Table S2
C = 1.0  # s/m
MU_S, MU_D, MU_V, V_T = 0.9, 0.6, 0.6, 0.15  # Table S2


def test_hunt_crossley_closed_form():
    # k delta^1.5 (1 + 1.5 c delta'): 160000 * 0.004^1.5 * (1 + 1.5 * 0.2) = 40.477... N
    assert normal_force(K, C, 0.004, 0.2) == pytest.approx(160000.0 * 2.5298221281347e-4 * 1.3,
                                                           rel=1e-12)
    assert normal_force(K, C, 0.004, 0.0) == pytest.approx(40.47715405015526, rel=1e-10)
    # separating (delta' < 0) lowers the force
    assert normal_force(K, C, 0.004, -0.3) == pytest.approx(40.47715405015526 * 0.55, rel=1e-10)
    # other k, c
    assert normal_force(2.0e5, 0.5, 0.01, 0.4) == pytest.approx(2.0e5 * 1e-3 * 1.3, rel=1e-12)


def test_hunt_crossley_clipping():
    # separating fast: 1 + 1.5 c delta' < 0 -> no pull, exactly 0
    assert normal_force(K, C, 0.004, -1.0 / 1.5) == 0.0
    assert normal_force(K, C, 0.004, -0.7) == 0.0
    assert normal_force(K, C, 0.004, -5.0) == 0.0
    # out of contact, whatever the rate
    assert normal_force(K, C, 0.0, 1.0) == 0.0
    assert normal_force(K, C, -0.01, 1.0) == 0.0
    # continuous at the clipping rate
    assert normal_force(K, C, 0.004, -1.0 / 1.5 + 1e-9) == pytest.approx(0.0, abs=1e-6)


def _linear(fn, v):
    # the |v| < v_t branch of eq. (32) with the sign opposing slip
    x = v / V_T
    return -fn * (x * (MU_D + 2 * (MU_S - MU_D) / (1 + x * x)) + MU_V * v)


def test_friction_opposes_slip():
    fn = 500.0
    for v in np.concatenate([np.linspace(-3, -1e-6, 50), np.linspace(1e-6, 3, 50)]):
        f = friction_force(fn, v, MU_S, MU_D, MU_V, V_T)
        assert np.sign(f) == -np.sign(v)
        assert f == pytest.approx(-friction_force(fn, -v, MU_S, MU_D, MU_V, V_T), rel=1e-14)
    assert friction_force(fn, 0.0, MU_S, MU_D, MU_V, V_T) == 0.0
    assert friction_force(0.0, 1.0, MU_S, MU_D, MU_V, V_T) == 0.0


def test_friction_continuous_through_zero():
    fn = 1.0  # per newton of normal force
    for v in (1e-13, 1e-12, 1e-11, 5e-11):
        fp = friction_force(fn, v, MU_S, MU_D, MU_V, V_T)
        fm = friction_force(fn, -v, MU_S, MU_D, MU_V, V_T)
        assert abs(fp - fm) < 1e-9
        assert fp == pytest.approx(_linear(fn, v), rel=1e-12)
        assert fm == pytest.approx(_linear(fn, -v), rel=1e-12)
    fn = 700.0
    for v in np.linspace(-V_T, V_T, 41):
        assert friction_force(fn, v, MU_S, MU_D, MU_V, V_T) == pytest.approx(_linear(fn, v),
                                                                             rel=1e-12, abs=1e-12)
    # slope at 0: -fn (mu_d + 2 (mu_s - mu_d)) / v_t - fn mu_v
    eps = 1e-8
    slope = (friction_force(fn, eps, MU_S, MU_D, MU_V, V_T)
             - friction_force(fn, -eps, MU_S, MU_D, MU_V, V_T)) / (2 * eps)
    assert slope == pytest.approx(-fn * ((2 * MU_S - MU_D) / V_T + MU_V), rel=1e-6)


def test_friction_peak_at_transition_velocity():
    fn = 1.0
    # Coulomb part (mu_v = 0): the maximum over v is exactly mu_s F_N, at v = v_t
    v = np.linspace(0.0, 5.0, 50001)
    f = np.array([-friction_force(fn, x, MU_S, MU_D, 0.0, V_T) for x in v])
    assert v[np.argmax(f)] == pytest.approx(V_T, abs=1e-9)
    assert f.max() == pytest.approx(MU_S, rel=1e-14)
    assert -friction_force(fn, V_T, MU_S, MU_D, 0.0, V_T) == pytest.approx(MU_S, rel=1e-14)
    # with the viscous term (Table S2): v_t is a local maximum, value mu_s + mu_v v_t
    fv = np.array([-friction_force(fn, x, MU_S, MU_D, MU_V, V_T) for x in v[v < 0.5]])
    assert v[np.argmax(fv)] == pytest.approx(V_T, abs=1e-9)
    assert fv.max() == pytest.approx(MU_S + MU_V * V_T, rel=1e-14)
    # continuous at v_t (both branches of the saturation agree)
    assert (-friction_force(fn, V_T * (1 + 1e-12), MU_S, MU_D, MU_V, V_T)
            == pytest.approx(MU_S + MU_V * V_T, rel=1e-10))


def test_friction_fast_slip_limit():
    fn = 300.0
    for v in (15.0, 50.0, 150.0):  # 100, 333, 1000 v_t
        mu = -friction_force(fn, v, MU_S, MU_D, MU_V, V_T) / fn
        x = v / V_T
        assert mu - (MU_D + MU_V * v) == pytest.approx(2 * (MU_S - MU_D) / (1 + x * x), rel=1e-9)
        assert abs(mu / (MU_D + MU_V * v) - 1) < 1e-4
        assert (friction_force(fn, -v, MU_S, MU_D, MU_V, V_T) / fn
                == pytest.approx(MU_D + MU_V * v, rel=1e-4))


@pytest.mark.parametrize("mass", [1.0, 40.0])
def test_point_mass_on_sphere_settles_at_static_penetration(mass):
    """1-DOF drop of a point mass on one contact sphere: m z'' = -m g + F_N(r - z, -z')."""
    g = 9.794
    r = 0.03
    depth_static = (mass * g / K) ** (2.0 / 3.0)
    assert depth_static == pytest.approx(static_penetration(mass * g, K), rel=1e-14)
    assert depth_static < r

    def acc(z, zd):
        return -g + normal_force(K, C, r - z, -zd) / mass

    z, zd = r + 0.002, 0.0  # released 2 mm above the ground
    h = 2e-5
    for _ in range(int(4.0 / h)):  # decay rate 0.75 c g = 7.3 /s: 4 s is plenty
        a1 = acc(z, zd)
        v2 = zd + 0.5 * h * a1
        a2 = acc(z + 0.5 * h * zd, v2)
        v3 = zd + 0.5 * h * a2
        a3 = acc(z + 0.5 * h * v2, v3)
        v4 = zd + h * a3
        a4 = acc(z + h * v3, v4)
        z += h / 6 * (zd + 2 * v2 + 2 * v3 + v4)
        zd += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    depth = r - z
    print(f"m = {mass} kg: settled depth {depth * 1e3:.6f} mm, "
          f"analytical {depth_static * 1e3:.6f} mm, rel {depth / depth_static - 1:.1e}")
    assert depth == pytest.approx(depth_static, rel=1e-6)
    assert abs(zd) < 1e-8


def test_sphere_ground_on_slope_geometry():
    slope = math.atan(0.1)
    n = np.array([-math.sin(slope), math.cos(slope)])
    t = np.array([math.cos(slope), math.sin(slope)])
    r = 0.03
    for s_along, dist in ((0.0, 0.02), (1.5, 0.029), (-2.0, 0.031), (10.0, 0.0)):
        c = s_along * t + dist * n
        depth, px, py = sphere_ground(c[0], c[1], r, slope)
        assert depth == pytest.approx(r - dist, abs=1e-15)
        # contact point: middle of the overlap, on the normal through the centre
        p = c - (r - 0.5 * (r - dist)) * n
        assert px == pytest.approx(p[0], abs=1e-15) and py == pytest.approx(p[1], abs=1e-15)


@pytest.fixture(scope="module")
def full():
    m = load_model()
    return m, make_params(m), make_work(m)


def _standing_state():
    y = np.zeros(NY)
    y[IQ + 1] = 0.95
    y[IQ + 4] = y[IQ + 8] = -0.05  # knees slightly flexed
    y[22:36] = 0.1  # fibre lengths, irrelevant for contact
    y[36:] = 0.01
    return y


def test_full_model_sphere_depth_on_slope(full):
    """Full model on the 10 % slope: place the right heel sphere's centre at a known distance
    from the plane; forces() reports that depth, F_N = k delta^1.5 at rest, along the normal."""
    model, P, W = full
    slope = math.atan(0.1)
    n = np.array([-math.sin(slope), math.cos(slope)])
    y = _standing_state()
    cable = np.zeros(2)
    for i_sph, delta in ((0, 0.003), (1, 0.0015), (2, 0.005), (3, -0.002)):
        forces(P, W, y, cable, slope)
        s = P.sphere_seg[i_sph]
        c = np.array(body_point(s, P.sphere_center[i_sph, 0], P.sphere_center[i_sph, 1],
                                W.theta, W.origin))
        # move the whole body along the plane normal so that n . c = r - delta
        shift = (P.sphere_radius[i_sph] - delta) - n @ c
        y2 = y.copy()
        y2[IQ + 0] += shift * n[0]
        y2[IQ + 1] += shift * n[1]
        forces(P, W, y2, cable, slope)
        assert W.grf[i_sph, 5] == pytest.approx(delta, abs=1e-14)
        if delta > 0:
            assert W.grf[i_sph, 0] == pytest.approx(K * delta ** 1.5, rel=1e-12)
            assert W.grf[i_sph, 1] == 0.0  # no slip at rest
            fx, fy = W.grf[i_sph, 2], W.grf[i_sph, 3]
            assert fx / fy == pytest.approx(n[0] / n[1], rel=1e-12)
            assert fy > 0
        else:
            assert W.grf[i_sph, 0] == 0.0 and W.grf[i_sph, 2] == 0.0
        # the other spheres, at their own analytical distances
        for j in range(4):
            cj = np.array(body_point(P.sphere_seg[j], P.sphere_center[j, 0],
                                     P.sphere_center[j, 1], W.theta, W.origin))
            assert W.grf[j, 5] == pytest.approx(P.sphere_radius[j] - n @ cj, abs=1e-14)


def test_full_model_sliding_foot_friction_direction(full):
    """A loaded foot sliding forward along the slope gets friction backward along the plane."""
    model, P, W = full
    slope = math.atan(0.1)
    n = np.array([-math.sin(slope), math.cos(slope)])
    t = np.array([math.cos(slope), math.sin(slope)])
    y = _standing_state()
    forces(P, W, y, np.zeros(2), slope)
    c = np.array(body_point(P.sphere_seg[0], P.sphere_center[0, 0], P.sphere_center[0, 1],
                            W.theta, W.origin))
    shift = (P.sphere_radius[0] - 0.002) - n @ c
    y[IQ + 0] += shift * n[0]
    y[IQ + 1] += shift * n[1]
    y[11:13] = 0.5 * t  # translate along the plane at 0.5 m/s (> v_t)
    forces(P, W, y, np.zeros(2), slope)
    fn, ff = W.grf[0, 0], W.grf[0, 1]
    assert fn == pytest.approx(K * 0.002 ** 1.5, rel=1e-12)
    assert ff == pytest.approx(friction_force(fn, 0.5, MU_S, MU_D, MU_V, V_T), rel=1e-12)
    f = np.array([W.grf[0, 2], W.grf[0, 3]])
    assert f @ t == pytest.approx(ff, rel=1e-12) and f @ t < 0
    assert f @ n == pytest.approx(fn, rel=1e-12)
