"""Pushes on the pelvis from [[perturbation]] tables: input, impulse, and a walking response."""

from __future__ import annotations

import numpy as np
import pytest

import exogait
from exogait.core.layout import Com
from exogait.errors import ExogaitError
from exogait.simulation import Simulation


def scenario_file(tmp_path, body: str, slope: float = 0.0):
    """A scenario file with the shipped flat-1.0 gait and its own reflex-law variant (read from
    the shipped scenario, so that a newly shipped gait is run with the laws it was made with)."""
    variant = exogait.load_scenario("flat-1.0").reflex_variant
    p = tmp_path / "push.toml"
    p.write_text(f'target_speed = 1.0\nparams = "flat-1.0"\nslope_percent = {slope}\n{body}'
                 f'\n[exoskeleton]\ncontroller = "transparent"\n'
                 f'[controller]\ndelays = true\nvariant = "{variant}"\n')
    return exogait.load_scenario(p)


def test_parsed_and_validated(tmp_path):
    s = scenario_file(tmp_path, "[[perturbation]]\ntime = 5.0\nduration = 0.2\nforce = -50\n")
    assert s.perturbations == ((5.0, 0.2, -50.0),)
    for bad, match in [("time = -1.0\nduration = 0.2\nforce = 5", "time: must be in \\[0, "),
                       ("time = 1.0\nforce = 5", "duration: missing value \\(s\\)"),
                       ("time = 1.0\nduration = 1\nforce = 5\nforse = 1", "forse: unknown key")]:
        with pytest.raises(ExogaitError, match=match):
            scenario_file(tmp_path, f"[[perturbation]]\n{bad}\n")


def test_generalised_force_of_the_push_is_exact(tmp_path):
    model = exogait.load_model()
    scen = scenario_file(tmp_path, "[[perturbation]]\ntime = 0.0\nduration = 1.0\n"
                                   "force = 100.0\n", slope=10.0)
    a = Simulation(model, scen)
    b = Simulation(model, scenario_file(tmp_path, "", slope=10.0))
    from exogait.core.step import _apply_controls, exo_controller, perturbation, step1
    for sim in (a, b):
        step1(sim.model, sim.data)
        exo_controller(sim.model, sim.data)
        perturbation(sim.model, sim.data)
        _apply_controls(sim.model, sim.data)
    diff = a.data.work.rhs - b.data.work.rhs
    ang = np.arctan(0.1)
    assert diff[0] == pytest.approx(100.0 * np.cos(ang), rel=1e-12)
    assert diff[1] == pytest.approx(100.0 * np.sin(ang), rel=1e-12)
    assert np.all(diff[2:] == 0.0)


def velocity_change(tmp_path, slope, substeps, f=80.0, dur=0.1):
    model = exogait.load_model()
    pushed = scenario_file(tmp_path, f"[[perturbation]]\ntime = 0.0\nduration = {dur}\n"
                                     f"force = {f}\n", slope)
    free = scenario_file(tmp_path, "", slope)
    v = []
    for scen in (pushed, free):
        sim = Simulation(model, scen, record=40, substeps=substeps)
        sim.data.y[1] += 0.6  # 0.6 m up: no contact during the push
        sim.step(30)
        c = sim.data.com
        a = np.arctan(slope / 100.0)
        v.append(np.cos(a) * c[Com.VX] + np.sin(a) * c[Com.VY])
        if scen is pushed:
            col = sim.data.rec[:30, sim.columns.index("perturbation_force_N")]
            assert np.allclose(col[:20], f) and np.all(col[21:] == 0.0)
    return v[0] - v[1], f * dur / model.total_mass


@pytest.mark.parametrize("slope", [0.0, 10.0])
def test_the_push_adds_its_impulse_in_the_air(tmp_path, slope):
    """Off the ground the only external forces are gravity and the push: the COM velocity along
    the walking direction changes by F T / m. The discrete momentum D(q) v of the first-order
    step differs from it by O(h): the error shrinks with the step (here 1 ms and 0.2 ms)."""
    dv5, exact = velocity_change(tmp_path, slope, 5)
    dv25, _ = velocity_change(tmp_path, slope, 25)
    assert abs(dv5 - exact) < 2e-3 * exact
    assert abs(dv25 - exact) < abs(dv5 - exact) / 3.0


def test_walker_survives_a_small_push_and_falls_with_a_huge_one(tmp_path):
    model = exogait.load_model()
    small = scenario_file(tmp_path, "[[perturbation]]\ntime = 1.0\nduration = 0.2\n"
                                    "force = 20.0\n")
    huge = scenario_file(tmp_path, "[[perturbation]]\ntime = 1.0\nduration = 0.5\n"
                                   "force = -2000.0\n")
    assert not exogait.simulate(model, small, duration=3.0, record=False).summary["fell"]
    assert exogait.simulate(model, huge, duration=3.0, record=False).summary["fell"]


def test_robustness_cases_of_a_walker_and_of_a_faller():
    """``analysis.human.robustness`` runs the four cases of the issue: the shipped flat-1.0 gait
    walks through each (6 s: a second past the pushes); the initial values fall in each."""
    from exogait.analysis.human import robustness

    model = exogait.load_model()
    scen = exogait.load_scenario("flat-1.0")
    shipped, _ = exogait.load_params(None, scen)
    out = robustness(model, "flat-1.0", shipped, 6.0)
    assert out == {"slope -3 %": "walks", "slope +3 %": "walks", "push +50 N at 5 s": "walks",
                   "push -50 N at 5 s": "walks"}
    initial, _ = exogait.load_params("initial", scen)
    fell = robustness(model, "flat-1.0", initial, 6.0, {"slope_percent": 1.0})
    assert list(fell) == ["slope -2 %", "slope +4 %", "push +50 N at 5 s", "push -50 N at 5 s"]
    assert all(v.startswith("falls at ") for v in fell.values())
