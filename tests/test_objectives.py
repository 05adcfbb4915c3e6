"""Objectives as data: files, each measure against a recomputation from the time series."""

from __future__ import annotations

import math

import numpy as np
import pytest

import exogait
from exogait.core import step as core_step
from exogait.core.layout import (
    MID_SWING_WINDOW_M,
    QUANTITY_NAMES,
    Grf,
    Penalty,
    Quantity,
    Status,
)
from exogait.dynamics.skeleton import body_point
from exogait.errors import ExogaitError
from exogait.optimize.objective import evaluate_summary
from exogait.optimize.objectives import (
    RangeMeasure,
    combine_conditions,
    evaluate_terms,
    list_objectives,
    load_objective,
)
from exogait.simulation import Simulation


def test_shipped_objectives_load():
    assert {"paper", "human"} <= set(list_objectives())
    human = load_objective("human")
    assert [c.name for c in human.conditions] == ["nominal", "up3", "down3"]
    assert len(human.range_measures) == sum(t.type == "range" for t in human.terms)


def test_human_push_is_human_with_two_pushes():
    """The two shipped human objectives differ only in the push conditions (D63: the stance
    knee band is in both), so a gait searched under one is judged under the other fairly."""
    human, push = load_objective("human"), load_objective("human_push")
    assert push.terms == human.terms and push.combine == human.combine
    assert push.conditions[:len(human.conditions)] == human.conditions
    assert [c.name for c in push.conditions[len(human.conditions):]] == [
        "push_forward", "push_backward"]
    band = next(t for t in human.terms if t.name == "stance_knee")
    assert band.measure.quantity == Quantity.STANCE_KNEE_FLEXION
    assert band.weight == next(t for t in human.terms if t.name == "hip").weight


def test_paper_objective_file_equals_the_paper_formula(model, scenario):
    r = exogait.simulate(model, scenario, duration=2.0, record=False)
    ev = evaluate_summary(r.summary, r.objective_sums, scenario.slope, scenario.target_speed,
                          model.total_mass)
    terms = evaluate_terms(load_objective("paper"), r.summary, r.objective_sums,
                           scenario.target_speed, model.total_mass, model.human_mass)
    assert terms["J2"] == pytest.approx(ev.J2, rel=1e-14)
    assert terms["J1"] == ev.J1
    for a, b in [("J_vel", ev.J_vel), ("J_angle", ev.J_angle), ("J_grf", ev.J_grf),
                 ("J_effort", ev.J_effort), ("J_knee", ev.J_knee)]:
        assert terms[a] == b


def _excess(x, lo, hi, squared):
    e = np.where(x > hi, x - hi, np.where(x < lo, lo - x, 0.0))
    return e * e if squared else e


DEG = math.pi / 180.0


@pytest.mark.parametrize("quantity,lo,hi,squared", [
    ("trunk_lean", -2 * DEG, 6 * DEG, True),
    ("trunk_lean_velocity", -20 * DEG, 20 * DEG, False),
    ("hip_flexion", -10 * DEG, 30 * DEG, True),
    ("knee_flexion", 0.0, 40 * DEG, False),
    ("ankle_angle", -10 * DEG, 10 * DEG, True),
    ("speed_error", -0.05, 0.05, True),
    ("grf_normal", 0.0, 1.0, True),
    ("grf_rate", 0.0, 10.0, True),
    ("knee_limit_torque", 0.0, 2.0, False),
    ("max_activation", 0.0, 0.3, True),
    ("activation_squared", 0.0, 0.0, False),
])
def test_each_range_measure_against_the_time_series(model, scenario, quantity, lo, hi, squared):
    start = 0.5
    rm = RangeMeasure(Quantity[quantity.upper()], lo, hi,
                      Penalty.SQUARED if squared else Penalty.ABSOLUTE, start)
    n = 300
    sim = Simulation(model, scenario, record=n + 1, range_measures=(rm,))
    sim.step(n)
    ts = {c: sim.data.rec[:n, i] for i, c in enumerate(sim.columns)}
    t = ts["time_s"]
    keep = t >= start - 1e-12
    legs = ("r", "l")
    if quantity == "trunk_lean":
        per = _excess(ts["upper_body_lean_deg"] * DEG, lo, hi, squared)
    elif quantity == "trunk_lean_velocity":
        per = _excess(ts["upper_body_lean_velocity_deg_s"] * DEG, lo, hi, squared)
    elif quantity == "speed_error":
        per = _excess(ts["com_vx_m_s"] - scenario.target_speed, lo, hi, squared)
    elif quantity == "max_activation":
        acts = np.array([ts[c] for c in sim.columns if c.endswith("_activation")])
        per = _excess(acts.max(axis=0), lo, hi, squared)
    elif quantity == "activation_squared":
        acts = np.array([ts[c] for c in sim.columns if c.endswith("_activation")])
        assert acts.shape[0] == sim.model.phys.f_opt.shape[0]  # every muscle, once
        per = _excess(np.mean(acts**2, axis=0), lo, hi, squared)
    else:
        col = {"hip_flexion": "hip_angle_deg", "knee_flexion": "knee_angle_deg",
               "ankle_angle": "ankle_angle_deg"}
        per = 0.0
        for s in legs:
            if quantity in col:
                x = ts[f"{s}_{col[quantity]}"] * DEG
            elif quantity == "grf_normal":
                x = (ts[f"{s}_heel_grf_normal_N"] + ts[f"{s}_toe_grf_normal_N"]) \
                    / sim.model.body_weight
            elif quantity == "grf_rate":  # BW/s between control steps; none at step 0
                f = (ts[f"{s}_heel_grf_normal_N"] + ts[f"{s}_toe_grf_normal_N"]) \
                    / sim.model.body_weight
                x = np.abs(np.diff(f, prepend=f[0])) / sim.model.dt_control
            else:
                x = np.abs(ts[f"{s}_knee_limit_torque_Nm"])
            per = per + _excess(x, lo, hi, squared)
    expected = float(np.mean(per[keep]))
    got = sim.data.range_sums[0] / sim.data.range_steps[0]
    assert sim.data.range_steps[0] == keep.sum()
    # the columns are recorded in degrees: the round trip costs a few ulps
    assert got == pytest.approx(expected, rel=1e-9, abs=1e-15)


def test_stride_time_measure(model, scenario):
    # a stride is heel strike to heel strike: a leg entering early stance from swing (phases
    # 3/4 -> 0 in the recorded phase column); no stride counts before a leg's second strike
    lo, hi = 1.0, 1.05
    rm = RangeMeasure(Quantity.STRIDE_TIME, lo, hi, Penalty.SQUARED, 0.0)
    n = 800
    sim = Simulation(model, scenario, record=n + 1, range_measures=(rm,))
    sim.step(n)
    ts = {c: sim.data.rec[:n, i] for i, c in enumerate(sim.columns)}
    t = ts["time_s"]
    total, strides = 0.0, 0
    for s in ("r", "l"):
        ph = ts[f"{s}_phase"]
        strike = np.flatnonzero((ph[1:] == 0) & (ph[:-1] >= 3)) + 1
        last = np.zeros(n)
        for a, b in zip(strike[:-1], strike[1:], strict=True):
            last[b:] = t[b] - t[a]
        total += float(np.sum(_excess(last[last > 0], lo, hi, True)))
        strides += len(strike) - 1
    assert strides >= 2  # the check has strides to count
    assert sim.data.range_steps[0] == n
    assert sim.data.range_sums[0] / n == pytest.approx(total / n, rel=1e-9)


def test_stance_knee_flexion_measure(model, scenario):
    # the knee counts only while its leg is in early or late stance (phases 0, 1 in the
    # recorded phase column): not in liftoff, whose knee flexes towards swing, nor in swing
    lo, hi = -5 * DEG, 12 * DEG
    rm = RangeMeasure(Quantity.STANCE_KNEE_FLEXION, lo, hi, Penalty.SQUARED, 0.5)
    n = 600
    sim = Simulation(model, scenario, record=n + 1, range_measures=(rm,))
    sim.step(n)
    ts = {c: sim.data.rec[:n, i] for i, c in enumerate(sim.columns)}
    keep = ts["time_s"] >= 0.5 - 1e-12
    per, past_in_liftoff, past_in_swing = 0.0, False, False
    for s in ("r", "l"):
        phase = ts[f"{s}_phase"]
        weight_bearing = phase <= 1
        x = ts[f"{s}_knee_angle_deg"] * DEG
        per = per + np.where(weight_bearing, _excess(x, lo, hi, True), 0.0)
        # the check can fail: in liftoff (2) and in swing (3, 4) this knee passes the band
        past_in_liftoff |= bool(np.any(keep & (phase == 2) & (x > hi)))
        past_in_swing |= bool(np.any(keep & (phase >= 3) & (x > hi)))
    assert past_in_liftoff and past_in_swing
    assert sim.data.range_steps[0] == keep.sum()
    got = sim.data.range_sums[0] / sim.data.range_steps[0]
    assert got > 0.0
    assert got == pytest.approx(float(np.mean(per[keep])), rel=1e-9, abs=1e-15)


def test_swing_clearance_measure(model, scenario):
    # the lowest sphere of a swinging foot counts only while that foot passes the other one
    # (swing phases, feet within MID_SWING_WINDOW_M fore-aft), read as the step reads it:
    # between stages 1-3 (sensors, phases, forces) and 4-7 (measures, integration)
    lo, hi = 0.02, 1.0  # m: a floor above the shipped gait's clearance, so the sum is not 0
    rm = RangeMeasure(Quantity.SWING_CLEARANCE, lo, hi, Penalty.ABSOLUTE, 0.0)
    sim = Simulation(model, scenario, range_measures=(rm,))
    m, d = sim.model, sim.data
    n_sph = d.work.grf.shape[0] // 2
    n, total, counted, low_outside = 600, 0.0, 0, False
    for _ in range(n):
        assert core_step.step1(m, d) == Status.RUNNING
        for side in (0, 1):
            clear = -float(np.max(d.work.grf[side * n_sph:(side + 1) * n_sph, Grf.DEPTH]))
            passing = d.phases[side] >= 3 and abs(
                d.foot_offset[side] - d.foot_offset[1 - side]) <= MID_SWING_WINDOW_M
            if passing:
                total += max(lo - clear, 0.0)
                counted += 1
            # the check can fail: a foot on the ground or just lifted is below the floor
            low_outside |= clear < lo
        assert core_step.step2(m, d) == Status.RUNNING
    assert counted >= 20 and low_outside  # several passes seen; feet low outside them too
    assert d.range_steps[0] == n
    assert d.range_sums[0] > 0.0
    assert d.range_sums[0] / n == pytest.approx(total / n, rel=1e-12)


def test_recorded_clearance_is_each_spheres_height_above_the_plane(model):
    # each sphere's centre from its segment's pose (body_point, not the contact code's own
    # trig_point), its distance along the sloped plane's normal, less its radius; on a slope,
    # so that the height is the plane's normal distance, not the world's y
    scen = exogait.load_scenario("flat-1.0", {"slope_percent": 3.0})
    nx, ny = -math.sin(scen.slope), math.cos(scen.slope)
    n = 300
    sim = Simulation(model, scen, record=n + 1)
    m, d = sim.model, sim.data
    P, W = m.phys, d.work
    heights = []
    for _ in range(n):
        assert core_step.step1(m, d) == Status.RUNNING
        row = []
        for i in range(P.sphere_seg.shape[0]):  # right heel, right toe, left heel, left toe
            cx, cy = body_point(P.sphere_seg[i], P.sphere_center[i, 0], P.sphere_center[i, 1],
                                W.theta, W.origin)
            row.append(nx * cx + ny * cy - P.sphere_radius[i])
        heights.append(row)
        assert core_step.step2(m, d) == Status.RUNNING
    heights = np.array(heights)
    cols = [f"{s}_{sph}_clearance_m" for s in ("r", "l") for sph in ("heel", "toe")]
    rec = np.column_stack([d.rec[:n, sim.columns.index(c)] for c in cols])
    np.testing.assert_allclose(rec, heights, rtol=0.0, atol=1e-12)
    assert rec.min() < 0.0 < rec.max()  # pressed into the ground and in the air both seen


def test_pelvis_acceleration_measure(model, scenario):
    rm = RangeMeasure(Quantity.PELVIS_ACCELERATION, 0.0, 1.0, Penalty.SQUARED, 0.0)
    sim = Simulation(model, scenario, range_measures=(rm,))
    iv = model.mass.shape[0] + 2  # first velocity index (11 coordinates)
    v = []
    for _ in range(200):
        v.append(sim.data.y[iv:iv + 2].copy())
        sim.step(1)
    v = np.array(v)
    a = np.linalg.norm(np.diff(v, axis=0), axis=1) / 0.005
    expected = np.sum(_excess(a, 0.0, 1.0, True)) / 200
    assert sim.data.range_sums[0] / sim.data.range_steps[0] == pytest.approx(expected, rel=1e-9)


def test_quantity_table_is_complete():
    assert list(QUANTITY_NAMES) == [q.name.lower() for q in Quantity]


def test_conditions_combine():
    obj = load_objective("human")
    evals = [{"J1": 1.0, "J2": float(k), "fell": k == 2, "failed": False, "distance_m": 5.0,
              "simulated_time_s": 10.0, **{c: 1.0 for c in obj.term_columns}}
             for k in range(3)]
    out = combine_conditions(obj, evals)
    assert out["J2"] == 1.0 and out["fell"] and out["J2_up3"] == 1.0


EFFORT = '[[term]]\nname = "a"\ntype = "effort"\nweight = 1\n'


@pytest.mark.parametrize("text,match", [
    ('name = "x"\n', "term: expected one or more"),
    ('[[term]]\nname = "a"\ntype = "rnage"\nweight = 1\n', "did you mean 'range'"),
    ('[[term]]\nname = "a"\ntype = "range"\nquantity = "trunk_lena"\nrange = [0, 1]\n'
     'weight = 1\n', "did you mean 'trunk_lean'"),
    ('[[term]]\nname = "a"\ntype = "effort"\nweight = 1\nwieght = 2\n', "did you mean 'weight'"),
    ('[[term]]\nname = "a"\ntype = "range"\nquantity = "hip_flexion"\nrange = [5, 1]\n'
     'weight = 1\n', "lower <= upper"),
    ('combine = "best"\n[[term]]\nname = "a"\ntype = "effort"\nweight = 1\n', "combine"),
    (EFFORT + '[[condition]]\nname = "n"\nreseed = 1\n'
     'set = { noise = { excitation_sd = 0.01 } }\n', "reseed: expected true or false"),
    (EFFORT + '[[condition]]\nname = "n"\nreseed = true\n', "reseed: needs motor noise"),
    (EFFORT + '[[condition]]\nname = "n"\nreseed = true\nset = { noise = { seed = 4 } }\n',
     "reseed: needs motor noise"),
    (EFFORT + '[[condition]]\nname = "p"\npush_window = [4.4, 5.6]\n',
     "push_window: needs a push"),
    (EFFORT + '[[condition]]\nname = "p"\npush_window = [5.6, 4.4]\n'
     'set = { perturbation = [{ time = 5.0, duration = 0.2, force = -50.0 }] }\n',
     "push_window: expected \\[earliest, latest\\]"),
    (EFFORT + '[[condition]]\nname = "p"\npush_window = 5.0\n'
     'set = { perturbation = [{ time = 5.0, duration = 0.2, force = -50.0 }] }\n',
     "push_window: expected \\[earliest, latest\\]"),
    (EFFORT + '[[condition]]\nname = "p"\npush_window = [5.0, 5.0]\n'
     'set = { perturbation = [{ time = 5.0, duration = 0.2, force = -50.0 }] }\n',
     "push_window: expected .*earliest < latest, got \\[5.0, 5.0\\]"),
    (EFFORT + '[[condition]]\nname = "p"\npush_window = [-1.0, 5.0]\n'
     'set = { perturbation = [{ time = 5.0, duration = 0.2, force = -50.0 }] }\n',
     "push_window: expected \\[earliest, latest\\]"),
    (EFFORT + '[[condition]]\nname = "p"\npush_window = [4.0, nan]\n'
     'set = { perturbation = [{ time = 5.0, duration = 0.2, force = -50.0 }] }\n',
     "push_window: expected \\[earliest, latest\\]"),
    (EFFORT + '[[condition]]\nname = "p"\npush_window = [4.0, 5.0]\n'
     'set = { perturbation = [{ duration = 0.2, force = -50.0 }] }\n',
     "push_window: needs a push with a time.*got perturbation = \\[\\{'duration'"),
    (EFFORT + '[[condition]]\nname = "p"\npush_window = [0.5, 2.0]\n'
     'set = { perturbation = [{ time = 5.0, duration = 0.2, force = -50.0 },'
     ' { time = 4.0, duration = 0.2, force = 50.0 }] }\n',
     "push_window: earliest 0.5 s would move a push 1 s before the first listed one to "
     "before 0 s"),
])
def test_bad_objective_files_are_one_line(tmp_path, text, match):
    p = tmp_path / "o.toml"
    p.write_text(text)
    with pytest.raises(ExogaitError, match=match) as e:
        load_objective(p)
    assert "\n" not in str(e.value)


def test_a_reseeded_condition_draws_new_noise_each_generation(tmp_path):
    """Seed plus generation, in either way of writing the noise; none without a generation
    (one evaluation); conditions without ``reseed`` keep theirs."""
    from exogait.optimize.objectives import condition_overrides

    p = tmp_path / "o.toml"
    p.write_text(EFFORT + '[[condition]]\nname = "table"\nreseed = true\n'
                 'set = { noise = { excitation_sd = 0.01, seed = 7 } }\n'
                 '[[condition]]\nname = "dotted"\nreseed = true\n'
                 'set = { "noise.excitation_cv" = 0.2 }\n'
                 '[[condition]]\nname = "frozen"\n'
                 'set = { noise = { excitation_sd = 0.01, seed = 7 } }\n')
    table, dotted, frozen = load_objective(p).conditions
    assert table.reseed and dotted.reseed and not frozen.reseed
    assert condition_overrides(table, 0.0, 5)["noise"] == {"excitation_sd": 0.01, "seed": 12}
    assert condition_overrides(table, 0.0)["noise"]["seed"] == 7
    assert condition_overrides(dotted, 0.0, 5)["noise.seed"] == 5
    assert "noise.seed" not in condition_overrides(dotted, 0.0)
    assert condition_overrides(frozen, 0.0, 5)["noise"]["seed"] == 7


PUSHED = (EFFORT + '[[condition]]\nname = "moving"\npush_window = [4.4, 5.6]\n'
          'set = { perturbation = [{ time = 5.0, duration = 0.2, force = -50.0 },'
          ' { time = 5.5, duration = 0.1, force = 20.0 }] }\n'
          '[[condition]]\nname = "fixed"\n'
          'set = { perturbation = [{ time = 5.0, duration = 0.2, force = -50.0 }] }\n')


def test_a_push_window_moves_the_pushes_together_each_generation(tmp_path):
    """Generation g's first push starts at earliest + frac(g (sqrt 5 - 1) / 2) (latest -
    earliest), the others keep their distance from it, and every other key is kept; without
    a generation, or without a window, the pushes stay as written (D72)."""
    from exogait.optimize.objectives import condition_overrides, push_start

    p = tmp_path / "o.toml"
    p.write_text(PUSHED)
    moving, fixed = load_objective(p).conditions
    assert moving.per_generation and moving.push_window == (4.4, 5.6)
    assert not fixed.per_generation
    frac = ((5.0 ** 0.5 - 1.0) / 2.0 * 3) % 1.0
    assert push_start((4.4, 5.6), 3) == pytest.approx(4.4 + 1.2 * frac, abs=1e-12)
    first, second = condition_overrides(moving, 0.0, 3)["perturbation"]
    assert first == {"time": pytest.approx(4.4 + 1.2 * frac, abs=1e-12), "duration": 0.2,
                     "force": -50.0}
    assert second["time"] - first["time"] == pytest.approx(0.5, abs=1e-12)
    assert (second["duration"], second["force"]) == (0.1, 20.0)
    assert condition_overrides(moving, 0.0)["perturbation"][0]["time"] == 5.0
    assert condition_overrides(fixed, 0.0, 3)["perturbation"][0]["time"] == 5.0


def test_a_push_window_that_outlasts_its_run_is_refused(tmp_path):
    """The latest window start plus the last push's offset and duration must fit in the
    condition's run (its own duration, else the run's): else some generations walk unpushed."""
    from exogait.optimize.objectives import check_push_windows

    p = tmp_path / "o.toml"
    p.write_text(PUSHED)  # window up to 5.6 s, a second push 0.5 s later lasting 0.1 s: 6.2 s
    obj = load_objective(p)
    check_push_windows(obj, 6.2)
    with pytest.raises(ExogaitError, match=r"o.toml: condition\[0\].push_window: \[4.4, 5.6\]: "
                       r"its pushes may end at 6.2 s, after the condition's 6-s run") as e:
        check_push_windows(obj, 6.0)
    assert "\n" not in str(e.value)
    p.write_text(PUSHED.replace('name = "moving"\n', 'name = "moving"\nduration = 10.0\n'))
    check_push_windows(load_objective(p), 6.0)  # its own duration decides


def test_push_instants_spread_over_the_window():
    """Any 20 consecutive generations start their pushes in at least 15 of the window's 20
    equal parts, so a search meets the whole window within a few tens of generations."""
    from exogait.optimize.objectives import push_start

    for g0 in (1, 57, 300):
        cells = [int((push_start((4.4, 5.6), g) - 4.4) / 1.2 * 20)
                 for g in range(g0, g0 + 20)]
        assert all(4.4 <= push_start((4.4, 5.6), g) < 5.6 for g in range(g0, g0 + 20))
        assert len(set(cells)) >= 15
