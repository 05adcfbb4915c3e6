"""Activation dynamics (eqs. 9-10), metabolic rate (D20) and the fibre-velocity solver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exogait.model.loader import load_model
from exogait.muscle.activation import activation_rate
from exogait.muscle.curves import curve_value
from exogait.muscle.hill import muscle_state, solve_fiber_velocity
from exogait.muscle.metabolics import metabolic_rate

TAU_ACT, TAU_DEACT, A_MIN = 0.01, 0.04, 0.01


@pytest.fixture(scope="module")
def model():
    return load_model()


# --- activation -------------------------------------------------------------------------------

def test_activation_rate_closed_form():
    # rising (u > a): tau = tau_act (0.5 + 1.5 a) = 0.01 * 0.8 = 0.008 s -> 0.6 / 0.008 = 75 /s
    assert activation_rate(0.8, 0.2, TAU_ACT, TAU_DEACT, A_MIN) == pytest.approx(75.0, rel=1e-14)
    # falling (u < a): tau = tau_deact / (0.5 + 1.5 a) = 0.04 / 1.4 -> -0.5 * 1.4 / 0.04 = -17.5
    assert activation_rate(0.1, 0.6, TAU_ACT, TAU_DEACT, A_MIN) == pytest.approx(-17.5, rel=1e-14)
    # u = a: at rest
    assert activation_rate(0.4, 0.4, TAU_ACT, TAU_DEACT, A_MIN) == 0.0
    # full excitation from a_min: tau = 0.01 * 0.515 -> 0.99 / 0.00515
    assert activation_rate(1.0, 0.01, TAU_ACT, TAU_DEACT, A_MIN) == pytest.approx(0.99 / 0.00515,
                                                                               rel=1e-14)


def test_activation_floor():
    # excitation below a_min is taken as a_min: no decay below the floor
    assert activation_rate(0.0, A_MIN, TAU_ACT, TAU_DEACT, A_MIN) == 0.0
    assert activation_rate(-0.5, A_MIN, TAU_ACT, TAU_DEACT, A_MIN) == 0.0
    # u = 0 from a = 0.3: (0.01 - 0.3) (0.5 + 0.45) / 0.04 = -6.8875
    assert activation_rate(0.0, 0.3, TAU_ACT, TAU_DEACT, A_MIN) == pytest.approx(-6.8875,
                                                                              rel=1e-14)
    # below the floor it rises back with the activation time constant
    assert activation_rate(0.0, 0.005, TAU_ACT, TAU_DEACT, A_MIN) == pytest.approx(
        0.005 / (0.01 * (0.5 + 0.0075)), rel=1e-14)


def _rk4_activation(u, a, h, n):
    out = [a]
    for _ in range(n):
        k1 = activation_rate(u, a, TAU_ACT, TAU_DEACT, A_MIN)
        k2 = activation_rate(u, a + 0.5 * h * k1, TAU_ACT, TAU_DEACT, A_MIN)
        k3 = activation_rate(u, a + 0.5 * h * k2, TAU_ACT, TAU_DEACT, A_MIN)
        k4 = activation_rate(u, a + h * k3, TAU_ACT, TAU_DEACT, A_MIN)
        a += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(a)
    return np.array(out)


def test_activation_rise_matches_analytical_solution():
    """da/dt = (u - a) / (tau_act (0.5 + 1.5 a)) integrates to
    t = tau_act [1.5 (a0 - a) + (0.5 + 1.5 u) ln((u - a0) / (u - a))]."""
    u, a0, h = 0.9, 0.05, 1e-5
    a = _rk4_activation(u, a0, h, 5000)  # 50 ms
    t = h * np.arange(a.size)
    t_exact = TAU_ACT * (1.5 * (a0 - a) + (0.5 + 1.5 * u) * np.log((u - a0) / (u - a)))
    assert np.max(np.abs(t_exact - t)) < 1e-9
    assert np.all(np.diff(a) > 0) and a[-1] < u


def test_activation_decay_matches_analytical_solution():
    """da/dt = (ue - a)(0.5 + 1.5 a) / tau_deact, ue = max(u, a_min): with
    R = (0.5 + 1.5 a) / (a - ue), R(t) = R0 exp((0.5 + 1.5 ue) t / tau_deact)."""
    a0, h = 0.8, 1e-5
    for u in (0.2, 0.0):  # the second decays toward the floor a_min
        ue = max(u, A_MIN)
        a = _rk4_activation(u, a0, h, 20000)  # 0.2 s
        t = h * np.arange(a.size)
        r = (0.5 + 1.5 * a0) / (a0 - ue) * np.exp((0.5 + 1.5 * ue) * t / TAU_DEACT)
        a_exact = (0.5 + r * ue) / (r - 1.5)
        assert np.max(np.abs(a - a_exact)) < 1e-9
        assert np.min(a) > ue and a[-1] - ue < 0.02


# --- metabolics (D20) --------------------------------------------------------------------

def test_muscle_mass(model):
    # rho F_opt l_opt / sigma: TA 1059.7 * 1759 * 0.098 / 250000 = 0.730692826 kg
    assert model.muscle_mass[0] == pytest.approx(1059.7 * 1759 * 0.098 / 250000.0, rel=1e-14)
    assert model.muscle_mass[0] == pytest.approx(0.73069282, rel=1e-8)
    assert np.allclose(model.muscle_mass[:7], model.muscle_mass[7:])


def test_metabolic_full_activation_shortening():
    # mass 1 kg, f_ST 0.5, u = a = 1 (sin(pi/2) = 1, cos = 0), l~ = 0.8 (g = 0.8),
    # v_M = -0.2 m/s, F_M = 1000 N, F_CE = 800 N:
    # A = 40*0.5 + 133*0.5 = 86.5; M = 0.8 * (74*0.5 + 111*0.5) = 74.0;
    # S = 0.25 * 1000 * 0.2 = 50; W = 800 * 0.2 = 160
    A, M, S, W = metabolic_rate(1.0, 0.5, 1.0, 1.0, 0.8, -0.2, 1000.0, 800.0)
    assert (A, M, S, W) == pytest.approx((86.5, 74.0, 50.0, 160.0), rel=1e-14)


def test_metabolic_partial_excitation():
    # mass 2 kg, f_ST 0.3, u = 1/3 (sin(pi/6) = 0.5, cos(pi/6) = sqrt(3)/2),
    # a = 0.5 (sin = cos = sqrt(2)/2), l~ = 1.2 (g = 3 - 2.4 = 0.6), lengthening v_M = +0.3:
    # A = 2 (40*0.3*0.5 + 133*0.7*(1 - sqrt(3)/2)) = 2 (6 + 93.1 * 0.1339746) = 36.946...
    # M = 2 * 0.6 (74*0.3*sqrt(2)/2 + 111*0.7*(1 - sqrt(2)/2)) = 1.2 (15.6978 + 22.7578) = 46.147
    # S = W = 0 (no shortening)
    r3, r2 = math.sqrt(3.0), math.sqrt(2.0)
    A_exp = 2.0 * (6.0 + 93.1 * (1.0 - r3 / 2.0))
    M_exp = 1.2 * (22.2 * r2 / 2.0 + 77.7 * (1.0 - r2 / 2.0))
    A, M, S, W = metabolic_rate(2.0, 0.3, 1.0 / 3.0, 0.5, 1.2, 0.3, 1500.0, 1200.0)
    assert A == pytest.approx(A_exp, rel=1e-14) and A == pytest.approx(36.9461, abs=1e-4)
    assert M == pytest.approx(M_exp, rel=1e-14) and M == pytest.approx(46.1467, abs=1e-4)
    assert S == 0.0 and W == 0.0


@pytest.mark.parametrize("l_norm,g", [(0.3, 0.5), (0.49, 0.5), (0.5, 0.5), (0.7, 0.7),
                                      (1.0, 1.0), (1.25, 0.5), (1.5, 0.0), (1.7, 0.0)])
def test_metabolic_length_dependence(l_norm, g):
    # f_ST = 1, a = 1: M = mass * g(l~) * 74
    _, M, _, _ = metabolic_rate(1.5, 1.0, 0.0, 1.0, l_norm, 0.0, 0.0, 0.0)
    assert M == pytest.approx(1.5 * g * 74.0, rel=1e-14, abs=1e-14)


def test_metabolic_zero_excitation():
    A, M, S, W = metabolic_rate(1.0, 0.5, 0.0, 0.0, 1.0, -0.1, 10.0, 0.0)
    assert A == 0.0 and M == 0.0
    assert S == pytest.approx(0.25 * 10.0 * 0.1) and W == 0.0


def test_recorded_metabolic_parts_are_the_models_terms(model):
    """The recorded heat and work columns are the terms of ``metabolic_rate`` at each row: they
    sum to the rate, the activation heat follows the excitation alone, the shortening heat the
    fibre force and speed, the work rate is zero whenever the fibre lengthens, and no part is
    negative (beyond round-off: the fibre force of a slack muscle is zero to 1e-15 N)."""
    import exogait
    from exogait.dynamics.system import make_params
    from exogait.model.loader import MUSCLES

    scen = exogait.load_scenario("flat-1.0")
    r = exogait.simulate(model, scen, duration=2.0)
    ts = r.timeseries
    P = make_params(model)
    for side_k, side in enumerate(("r", "l")):
        for k, m in enumerate(MUSCLES):
            mu = side_k * len(MUSCLES) + k
            col = {c: ts[f"{side}_{m}_{c}"] for c in (
                "activation_heat_W", "maintenance_heat_W", "shortening_heat_W", "work_rate_W",
                "metabolic_rate_W", "excitation", "fiber_velocity_m_s")}
            parts = (col["activation_heat_W"], col["maintenance_heat_W"],
                     col["shortening_heat_W"], col["work_rate_W"])
            np.testing.assert_allclose(sum(parts), col["metabolic_rate_W"], rtol=1e-12,
                                       atol=1e-12)
            assert all(np.all(p >= -1e-9) for p in parts)
            lengthening = col["fiber_velocity_m_s"] > 0.0
            assert np.all(col["work_rate_W"][lengthening] == 0.0)
            # the shortening heat is 0.25 x the force along the fibre x the shortening speed
            # (the tendon force over cos(pennation) of the recorded fibre length)
            l_m = ts[f"{side}_{m}_fiber_length_m"]
            sin_a = model.l_opt[mu] * np.sin(model.alpha_opt[mu]) / l_m
            f_m = ts[f"{side}_{m}_force_N"] / np.sqrt(1.0 - sin_a ** 2)
            short = np.clip(-col["fiber_velocity_m_s"], 0.0, None)
            np.testing.assert_allclose(col["shortening_heat_W"][1:], 0.25 * f_m[1:] * short[1:],
                                       rtol=1e-6, atol=1e-6)
            # the activation heat depends on the excitation only: recompute it at each row
            a_heat = [metabolic_rate(P.muscle_mass[mu], P.slow_twitch[mu], u, 0.0, 1.0, 0.0,
                                     0.0, 0.0)[0] for u in col["excitation"][1::50]]
            np.testing.assert_allclose(col["activation_heat_W"][1::50], a_heat, rtol=1e-12,
                                       atol=1e-12)


# --- fibre velocity (eq. 18) ------------------------------------------------------------------

def test_fiber_velocity_solver_residual_grid(model):
    """Residual of eq. (18) at the returned v~ < 1e-9 over a grid of (a, l_M, l_MT) for every
    muscle, including a = a_min = 0.01, f_L ~ 0 (l~ at the ends of its support and beyond) and
    slack to strongly stretched tendons."""
    from exogait.dynamics.system import make_params

    P = make_params(model)
    n_cases = 0
    worst = 0.0
    out = np.zeros(11)
    for m in range(7):
        lo, ls, al = model.l_opt[m], model.l_slack[m], model.alpha_opt[m]
        for a in (0.01, 0.05, 0.3, 0.7, 1.0):
            for ln in (0.2, 0.3, 0.4441, 0.45, 0.6, 1.0, 1.4, 1.8, 1.81, 2.0):
                l_m = max(ln * lo, P.l_min[m])
                ca = math.sqrt(1.0 - (lo * math.sin(al) / l_m) ** 2)
                for strain in (-0.02, 0.0, 0.01, 0.03, 0.05, 0.08):
                    l_mt = ls * (1.0 + strain) + l_m * ca
                    for guess in (0.0, -5.0, 50.0):
                        muscle_state(a, l_m, l_mt, model.f_opt[m], lo, ls, al,
                                     model.fiber_damping, model.table_afl, model.table_fv,
                                     model.table_pfl, model.table_tfl, P.fv_max, guess, out)
                        assert out[9] >= 0, (m, a, ln, strain, guess)
                        assert np.all(np.isfinite(out))
                        lnu = out[10] / lo
                        fl = max(curve_value(model.curve_afl, lnu), 0.0)
                        fpe = max(curve_value(model.curve_pfl, lnu), 0.0)
                        ft = max(curve_value(model.curve_tfl, out[3] / ls), 0.0)
                        fv = curve_value(model.curve_fv, out[1])
                        res = a * fl * fv + model.fiber_damping * out[1] + fpe - ft / out[2]
                        assert abs(res) < 1e-9, (m, a, ln, strain, guess, res)
                        assert out[0] == pytest.approx(model.f_opt[m] * ft, rel=1e-14)
                        worst = max(worst, abs(res))
                        n_cases += 1
    print(f"{n_cases} cases, worst residual {worst:.1e}")
    assert n_cases == 7 * 5 * 10 * 6 * 3


def test_fiber_velocity_solver_direct(model):
    """solve_fiber_velocity on its own: f_L = 0 exactly (pure damper), near-zero a f_L, far
    guesses, and its iteration count."""
    from exogait.dynamics.system import make_params

    fv_max = make_params(model).fv_max
    beta = model.fiber_damping
    # a f_L = 0: beta v = target exactly
    v, fv, it = solve_fiber_velocity(0.0, 0.2, 1.0, beta, model.table_fv, fv_max, 0.0)
    assert it >= 0 and v == pytest.approx(8.0, rel=1e-12)
    for act_fl in (1e-12, 1e-6, 1e-3, 0.01, 0.5, 1.0):
        for target in (0.0, 0.3, 1.0, 1.5, 5.0):
            for guess in (-100.0, 0.0, 100.0):
                v, fv, it = solve_fiber_velocity(act_fl, 0.0, target, beta, model.table_fv,
                                                 fv_max, guess)
                assert it >= 0
                # the solver evaluates the tabulated curve (within 1e-13 of the Bezier)
                assert fv == pytest.approx(curve_value(model.curve_fv, v), abs=1e-12)
                assert abs(act_fl * fv + beta * v - target) < 1e-9
    # isometric: a f_L f_V(0) = f_T / cos(alpha) -> v = 0 (f_V(0) = 1)
    v, fv, it = solve_fiber_velocity(0.6, 0.1, 0.7, beta, model.table_fv, fv_max, 0.3)
    assert abs(v) < 1e-10 and fv == pytest.approx(1.0, abs=1e-12)
