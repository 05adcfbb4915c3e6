"""The shipped human-like gaits (default scenarios: neural delays on, gh2010 laws with foot
placement added in swing, at flat-1.0 and flat-1.1 also the load-scaled trunk balance, chosen
under the objective "human_push", with the stance knee band since D63): each walks, holds its
speed, survives a slope change and a push without re-optimising, and keeps the human-likeness
it was shipped with (docs/validation.md has the full comparison with the targets, at 20 s as
here)."""

from __future__ import annotations

import math

import pytest

import exogait
from exogait.analysis.human import gait_measures

SCENARIOS = ["flat-0.9", "flat-1.0", "flat-1.1", "uphill-1.0"]
#: the reflex laws each shipped gait was optimised with (docs/decisions.md D52, D59)
VARIANT = {"flat-0.9": "gh2010_plus_placement", "flat-1.0": "gh2010_load_balance",
           "flat-1.1": "gh2010_load_balance", "uphill-1.0": "gh2010_plus_placement"}
DURATION = 20.0


@pytest.fixture(scope="module")
def model():
    return exogait.load_model()


@pytest.mark.parametrize("name", SCENARIOS)
def test_walks_with_delays_and_holds_speed(model, name):
    scen = exogait.load_scenario(name)
    assert scen.delays == (0.02, 0.01, 0.005)
    assert scen.reflex_variant == VARIANT[name]
    assert scen.params_source == name
    r = exogait.simulate(model, scen, duration=DURATION)
    assert not r.summary["fell"] and r.summary["simulated_time_s"] == DURATION
    g = gait_measures(r.timeseries, model.human_mass, model.total_mass * model.gravity)
    assert g.n_cycles >= 3
    assert abs(g.scalars["speed_m_s"] - scen.target_speed) <= 0.05


@pytest.mark.parametrize("name", SCENARIOS)
def test_survives_a_slope_change_and_a_push(model, name):
    base = exogait.load_scenario(name)
    grade = 100.0 * math.tan(base.slope)
    w, _ = exogait.load_params(None, base)
    for over in ({"slope_percent": grade + 3.0},
                 {"perturbation": [{"time": 5.0, "duration": 0.2, "force": -50.0}]}):
        s = exogait.load_scenario(name, over)
        r = exogait.simulate(model, s, w, duration=DURATION, record=False)
        assert not r.summary["fell"], (over, r.summary["stop_reason"])


#: the targets (exogait.analysis.human.TARGETS) each shipped gait met when it was shipped
#: (docs/validation.md, 20 s runs); a gait that loses one fails here
#: uphill the targets are for information (docs/validation.md); these six held when the gait
#: was shipped (the thirty-second session's human32-uphill-1.0-pushwindow2-from-s274-s277,
#: searched with its initial posture's offsets, D71, under pushes at a new instant each
#: generation, D72: its cadence, 118.6 steps/min, is above the band; the thirty-first,
#: thirtieth and twenty-third sessions' gaits met the same six; the earlier uphill gaits and
#: what each met: optimizations/README.md). Runs are deterministic, so a loss here is a changed
#: gait or step.
UPHILL_MET = ["trunk_lean_range_deg", "hip_min_in_stance_deg", "hip_max_in_swing_deg",
              "ankle_plantarflexion_at_toe_off_deg", "grf_min_before_first_peak_bw",
              "grf_trough_below_both_peaks"]
UPHILL_COT = 8.108
FLAT_MET = [
        "trunk_lean_mean_deg", "trunk_lean_range_deg", "hip_min_in_stance_deg",
        "hip_max_in_swing_deg", "grf_first_peak_bw", "grf_min_before_first_peak_bw",
        "saturated_percent_of_cycle", "grf_trough_below_both_peaks",
]
MET = {
    # flat-0.9 of the thirty-first session (human31-flat-0.9-pushwindow2-from-s264-s266, chosen
    # by its J2, D56) meets the stance knee (21.2 deg) but not the first GRF peak (0.98 BW) nor a
    # trough below both peaks (three humps of 0.97-0.98 BW, at about 9, 30 and 51 % of the
    # cycle, so the first-half and second-half peaks meet at mid-stance with no dip between), which
    # the gait it replaced met (1.05 BW, trough 0.83): optimizations/README.md
    "flat-0.9": [k for k in FLAT_MET if k not in ("grf_first_peak_bw",
                                                  "grf_trough_below_both_peaks")]
                + ["stance_knee_peak_deg"],
    # the flat-1.0 gait of the twenty-first session (human20-flat-1.0-sig015-s164, chosen under
    # the objective with the stance knee band, D63, and the knee limit of D8) meets the stance
    # knee (23.2 deg); its second GRF peak is 0.996 BW, just short of the target
    "flat-1.0": [*FLAT_MET, "stance_knee_peak_deg"],
    # flat-1.1 of the thirty-second session (human32-flat-1.1-offsets-pop24-from-s173-s279,
    # searched under the objective with the stance knee band, D63, with its initial posture's
    # offsets, D71) meets the stance knee (23.7 deg) and misses the second GRF peak (0.99 BW);
    # its cadence, 97.9 steps/min, is near its band's edge: runs are deterministic and its
    # variant's step is pinned by tests/test_golden.py, so a loss here is a changed gait or step
    "flat-1.1": [*FLAT_MET, "stance_knee_peak_deg", "cadence_steps_per_min"],
    "uphill-1.0": UPHILL_MET,
}
#: cost of transport (J/(kg m), summary.json) each gait had when shipped, +2 %: no silent
#: regression of the energy cost (the target, 3.5 at flat-1.0, is not reached: docs/validation.md);
#: every gait shipped under the knee limit of the seventeenth session (D8): flat-0.9 the
#: thirty-first session's, uphill-1.0 and flat-1.1 the thirty-second's, flat-1.0 the
#: twenty-first session's
COT_AT_MOST = {"flat-0.9": 3.939 * 1.02, "flat-1.0": 4.075 * 1.02, "flat-1.1": 4.474 * 1.02,
               "uphill-1.0": UPHILL_COT * 1.02}


@pytest.mark.parametrize("name", SCENARIOS)
def test_keeps_the_targets_it_was_shipped_with(model, name):
    from exogait.analysis.human import verdicts

    r = exogait.simulate(model, exogait.load_scenario(name), duration=DURATION)
    g = gait_measures(r.timeseries, model.human_mass, model.total_mass * model.gravity)
    v = verdicts(g)
    lost = {k: v[k][0] for k in MET[name] if not v[k][1]}
    assert not lost, lost
    assert r.summary["cost_of_transport_J_per_kg_m"] <= COT_AT_MOST[name]
