"""Gait metrics on synthetic signals with known events and known answers."""

from __future__ import annotations

import numpy as np
import pytest

from exogait.analysis.gait import analyse, leg_events, normalise_cycle
from exogait.model.loader import MUSCLES

DT = 0.005


def synthetic_table(stride=1.2, stance=0.6, speed=1.1, duration=12.0, offset_l=0.6):
    """Both legs loaded (800 N) during stance, 0 in swing; known activations and torques."""
    t = np.arange(0.0, duration, DT)
    tab = {"time_s": t, "com_x_m": speed * t}
    for s, off in (("r", 0.0), ("l", offset_l)):
        phase = ((t - off) / stride) % 1.0
        on = (phase < stance) & (t >= off)
        tab[f"{s}_heel_grf_normal_N"] = np.where(on, 500.0, 0.0)
        tab[f"{s}_toe_grf_normal_N"] = np.where(on, 300.0, 0.0)
        for k, m in enumerate(MUSCLES):
            # peak (0.1 + 0.1 k) once per cycle, at 30 % of the cycle
            tab[f"{s}_{m}_activation"] = (0.1 + 0.1 * k) * np.exp(-((phase - 0.3) / 0.05) ** 2)
            tab[f"{s}_{m}_metabolic_rate_W"] = np.full_like(t, 10.0)
        tab[f"{s}_exo_interaction_torque_Nm"] = 2.0 * np.sin(2 * np.pi * phase)
    return tab


def test_leg_events_find_strikes_and_toe_offs():
    f = np.zeros(400)
    f[50:150] = 600.0
    f[250:260] = 600.0   # 50 ms: a stance
    f[300:303] = 600.0   # 15 ms: a touch, ignored
    ev = leg_events(f, DT)
    assert list(ev.heel_strikes) == [50, 250]
    assert list(ev.toe_offs) == [150, 260]


def test_leg_events_keep_a_bounce_in_its_stance():
    f = np.zeros(600)
    f[50:150] = 600.0
    f[154:250] = 600.0   # back down 20 ms after lifting: a bounce of the same stance
    f[300:400] = 600.0   # after a 250-ms swing: a new step
    ev = leg_events(f, DT)
    assert list(ev.heel_strikes) == [50, 300] and list(ev.toe_offs) == [250, 400]
    ev = leg_events(f, DT, min_swing_s=0.0)   # every contact of 30 ms or more
    assert list(ev.heel_strikes) == [50, 154, 300] and list(ev.toe_offs) == [150, 250, 400]


def test_normalise_cycle_is_101_points_end_to_end():
    x = np.linspace(0.0, 10.0, 11)
    y = normalise_cycle(x, 2, 8)
    assert y.shape == (101,)
    assert y[0] == 2.0 and y[-1] == 8.0 and y[50] == pytest.approx(5.0)


def test_analyse_recovers_the_known_gait():
    tab = synthetic_table(stride=1.2, stance=0.6, speed=1.1)
    g = analyse(tab, total_mass=75.0, n_cycles=7)
    assert g.n_cycles == {"r": 7, "l": 7}
    for s in ("r", "l"):
        assert g.stride_time_s[s] == pytest.approx(1.2, abs=DT)
        assert g.stride_length_m[s] == pytest.approx(1.1 * 1.2, abs=1.1 * DT)
        assert g.stance_fraction[s] == pytest.approx(0.6, abs=DT / 1.2)
        assert g.swing_fraction[s] == pytest.approx(0.4, abs=DT / 1.2)
        assert g.peak_interaction_torque_Nm[s] == pytest.approx(2.0, abs=1e-3)
        for k, m in enumerate(MUSCLES):
            mean, std = g.peak_activation[f"{s}_{m}"]
            assert mean == pytest.approx(0.1 + 0.1 * k, rel=1e-3)
            assert std < 1e-3
    # two steps per stride: cadence = 120 / stride time
    assert g.cadence_steps_per_min == pytest.approx(100.0, rel=0.01)
    assert g.speed_m_s == pytest.approx(1.1, rel=1e-6)
    # 14 muscles x 10 W over 12 s, per kg and metre walked
    assert g.cost_of_transport_J_per_kg_m == pytest.approx(
        14 * 10.0 * 12.0 / (75.0 * 1.1 * (12.0 - DT)), rel=1e-3)


def test_analyse_without_cycles_gives_nan_not_an_error():
    tab = synthetic_table(duration=1.0)
    g = analyse(tab, total_mass=75.0)
    assert g.n_cycles["r"] == 0
    assert np.isnan(g.stride_time_s["r"])
