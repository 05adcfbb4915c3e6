"""Exoskeleton controllers: transparent, the built-in hip-extension profile, a user class."""

from __future__ import annotations

import sys
import textwrap

import numpy as np
import pytest

from exogait.errors import ExogaitError
from exogait.model.loader import load_model
from exogait.scenario import load_scenario
from exogait.simulation import simulate


def scenario_file(tmp_path, exo: str, name="s"):
    p = tmp_path / f"{name}.toml"
    p.write_text(textwrap.dedent(f"""
        name = "{name}"
        target_speed = 1.0
        duration = 4.0
        params = "flat-1.0"
        [controller]          # the shipped gait's settings
        delays = true
        variant = "gh2010_load_balance"
        [exoskeleton]
        {exo}
        """))
    return p


def test_transparent_has_zero_cable_force(tmp_path):
    r = simulate(load_model(), load_scenario(scenario_file(tmp_path,
                                                           'controller = "transparent"')))
    assert np.all(r.column("r_exo_cable_force_N") == 0.0)
    assert np.all(r.column("r_exo_assist_torque_Nm") == 0.0)


def test_hip_extension_profile_pulls_after_heel_strike(tmp_path):
    scen = load_scenario(scenario_file(tmp_path, 'controller = "hip_extension_profile"\n'
                                                 'peak_force = 80.0\nonset = 0.0\n'
                                                 'duration = 30.0'))
    r = simulate(load_model(), scen)
    f = r.column("r_exo_cable_force_N")
    tau = r.column("r_exo_assist_torque_Nm")
    phase = r.column("r_phase")
    assert f.max() == pytest.approx(80.0, rel=0.02)
    assert f.min() == 0.0
    on = f > 1.0
    # pull only during the first 30 % of the cycle, which begins in early/late stance
    assert set(np.unique(phase[on])) <= {0.0, 1.0, 2.0}
    # tension extends the hip: negative (flexion-positive) assist torque where the cable pulls
    assert np.all(tau[on] < 0.0)


def test_user_python_controller(tmp_path, monkeypatch):
    mod = tmp_path / "my_exo.py"
    mod.write_text(textwrap.dedent("""
        class Constant:
            def __init__(self, force_N=25.0):
                self.force = force_N
                self.calls = 0
            def reset(self):
                self.calls = 0
            def __call__(self, t, phases, sensors):
                self.calls += 1
                assert set(phases) <= {0, 1, 2, 3, 4} and "q_UB" in sensors
                return self.force, 0.0
        """))
    monkeypatch.syspath_prepend(str(tmp_path))
    scen = load_scenario(scenario_file(tmp_path, 'controller = "my_exo:Constant"\nforce_N = 25.0'))
    r = simulate(load_model(), scen, duration=0.5)
    assert np.all(r.column("r_exo_cable_force_N")[1:] == 25.0)
    assert np.all(r.column("l_exo_cable_force_N") == 0.0)
    assert scen.exo.python.calls == 100
    sys.modules.pop("my_exo", None)


def test_unknown_controller_and_bad_option(tmp_path):
    with pytest.raises(ExogaitError, match="unknown controller"):
        load_scenario(scenario_file(tmp_path, 'controller = "nope"', "a"))
    with pytest.raises(ExogaitError, match="peak_force"):
        load_scenario(scenario_file(tmp_path, 'controller = "hip_extension_profile"\n'
                                              'peak_force = -1.0', "b"))
