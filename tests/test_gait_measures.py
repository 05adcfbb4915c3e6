"""Each gait measure of exogait.analysis.human on a synthetic walk whose answers are known.

Six identical 1-s cycles sampled every 5 ms; every curve is piecewise linear with its corners
on the 1 % grid, so each scalar is exactly the corner value that defines it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from exogait.analysis.human import (
    ANGLE_CURVES,
    KINETIC_CURVES,
    N_POINTS,
    RMS_TARGET_DEG,
    TARGETS,
    GaitMeasures,
    curve_verdicts,
    emg_timing,
    gait_measures,
    kinetic_errors,
    normative_angles,
    normative_emg_windows,
    normative_kinetics,
    target_value_text,
    verdict_word,
    verdicts,
)
from exogait.model.loader import MUSCLES

DT = 0.005
CYCLE_S = 1.0
N_CYCLES = 6
MASS = 70.0
BW = MASS * 9.81
SPEED = 1.25

#: (fraction of the cycle, value) corners of each curve
GRF_BW = [(0.0, 0.3), (0.02, 0.6), (0.04, 0.4), (0.12, 1.2), (0.30, 0.75), (0.48, 1.1),
          (0.595, 0.2), (0.60, 0.0), (1.0, 0.0)]
HIP = [(0.0, 30.0), (0.5, -15.0), (0.85, 38.0), (1.0, 30.0)]
KNEE = [(0.0, 5.0), (0.15, 18.0), (0.4, 4.0), (0.72, 62.0), (1.0, 5.0)]
ANKLE = [(0.0, 0.0), (0.1, -6.0), (0.45, 12.0), (0.62, -17.0), (0.8, 2.0), (1.0, 0.0)]
#: the toe above the ground, m: on it through stance, a peak after toe-off, the mid-swing low
#: (12 mm), a higher peak before heel strike; lower at both ends than at the low
TOE = [(0.0, 0.0), (0.60, 0.0), (0.66, 0.030), (0.75, 0.012), (0.92, 0.060), (1.0, 0.0)]


def _curve(corners, phase):
    x, y = zip(*corners, strict=True)
    return np.interp(phase, x, y)


def synthetic_walk() -> dict[str, np.ndarray]:
    n = int(round(N_CYCLES * CYCLE_S / DT)) + 1
    t = np.arange(n) * DT
    phase = (t / CYCLE_S) % 1.0
    grf = _curve(GRF_BW, phase) * BW
    tab = {"time_s": t, "com_x_m": SPEED * t,
           "upper_body_lean_deg": 4.0 + 3.0 * np.sin(2 * math.pi * phase),
           "r_heel_grf_normal_N": grf, "r_toe_grf_normal_N": np.zeros(n),
           "r_grf_y_N": grf, "r_grf_x_N": np.zeros(n),
           "r_hip_angle_deg": _curve(HIP, phase), "r_knee_angle_deg": _curve(KNEE, phase),
           "r_ankle_angle_deg": _curve(ANKLE, phase),
           "r_hip_torque_Nm": np.full(n, -0.8 * MASS),       # 0.8 N m/kg of extension
           "r_knee_torque_Nm": np.zeros(n),
           "r_ankle_torque_Nm": np.full(n, -40.0),
           "r_ankle_velocity_deg_s": np.full(n, -100.0),     # 40 * 100 deg/s of power
           "r_toe_clearance_m": _curve(TOE, phase)}
    for side in ("r", "l"):
        for m in MUSCLES:
            tab[f"{side}_{m}_metabolic_rate_W"] = np.full(n, 10.0)
            tab[f"{side}_{m}_activation"] = np.full(n, 0.1)
    # TA at its limit for 2 % of every cycle (70-72 %)
    tab["r_TA_activation"] = np.where((phase >= 0.70 - 1e-9) & (phase < 0.72 - 1e-9), 1.0, 0.1)
    return tab


@pytest.fixture(scope="module")
def measures():
    return gait_measures(synthetic_walk(), MASS, BW, settle_s=0.5, human_mass=MASS)


def test_cycles_timing_and_speed(measures):
    s = measures.scalars
    # heel strikes at 1..5 s (t = 0 has no rising edge, t = 6 s no full contact): 4 cycles
    assert measures.n_cycles == N_CYCLES - 2
    assert s["stride_time_s"] == pytest.approx(CYCLE_S)
    assert s["cadence_steps_per_min"] == pytest.approx(120.0)
    assert s["stance_percent"] == pytest.approx(60.0)
    assert s["stride_length_m"] == pytest.approx(SPEED * CYCLE_S)
    assert s["speed_m_s"] == pytest.approx(SPEED)


def test_a_foot_bounce_stays_in_its_stance():
    # the foot lifts for 10 ms 40 ms after the heel strike at 2 s: the same stance, not a
    # cycle of 50 ms (a gait of the twenty-first session did this)
    tab = synthetic_walk()
    k = int(round(2.04 / DT))
    for col in ("r_heel_grf_normal_N", "r_grf_y_N"):
        tab[col][k:k + 2] = 0.0
    s = gait_measures(tab, MASS, BW, settle_s=0.5, human_mass=MASS)
    assert s.n_cycles == N_CYCLES - 2
    assert s.scalars["cadence_steps_per_min"] == pytest.approx(120.0)
    assert s.scalars["stance_percent"] == pytest.approx(60.0)


def test_trunk_and_joint_angle_measures(measures):
    s = measures.scalars
    assert s["trunk_lean_mean_deg"] == pytest.approx(4.0, abs=1e-12)
    assert s["trunk_lean_range_deg"] == pytest.approx(6.0)
    assert s["hip_min_in_stance_deg"] == pytest.approx(-15.0)
    assert s["hip_max_in_swing_deg"] == pytest.approx(38.0)
    assert s["stance_knee_peak_deg"] == pytest.approx(18.0)
    assert s["ankle_plantarflexion_at_toe_off_deg"] == pytest.approx(17.0)


def test_minimum_toe_clearance_is_the_low_between_the_swing_peaks(measures):
    # not the swing's lowest point (0 at toe-off and at heel strike), the mid-swing low
    assert measures.scalars["min_toe_clearance_mm"] == pytest.approx(12.0)
    tab = synthetic_walk()
    del tab["r_toe_clearance_m"]  # a time series written before the column
    assert "min_toe_clearance_mm" not in gait_measures(tab, MASS, BW, settle_s=0.5).scalars


def test_ground_force_measures(measures):
    s = measures.scalars
    assert s["grf_first_peak_bw"] == pytest.approx(1.2)
    assert s["grf_second_peak_bw"] == pytest.approx(1.1)
    assert s["grf_trough_bw"] == pytest.approx(0.75)
    # the fall from 0.6 to 0.4 BW after the heel transient is the drop
    assert s["grf_min_before_first_peak_bw"] == pytest.approx(0.4)


def test_a_rise_from_zero_is_not_a_drop():
    tab = synthetic_walk()
    phase = (tab["time_s"] / CYCLE_S) % 1.0
    smooth = [(0.0, 0.05), (0.12, 1.2), (0.30, 0.75), (0.48, 1.1), (0.595, 0.2), (0.6, 0.0),
              (1.0, 0.0)]
    tab["r_heel_grf_normal_N"] = tab["r_grf_y_N"] = _curve(smooth, phase) * BW
    s = gait_measures(tab, MASS, BW, settle_s=0.5).scalars
    assert s["grf_min_before_first_peak_bw"] >= 0.5


def test_power_moment_saturation_and_cost(measures):
    s = measures.scalars
    assert s["ankle_push_off_power_W_per_kg"] == pytest.approx(40.0 * 100.0 * math.pi / 180
                                                               / MASS)
    assert s["peak_hip_extension_moment_Nm_per_kg"] == pytest.approx(0.8)
    assert s["peak_activation_TA"] == 1.0 and s["peak_activation_SOL"] == pytest.approx(0.1)
    assert s["saturated_percent_of_cycle"] == pytest.approx(2.0)
    watts = 2 * len(MUSCLES) * 10.0
    assert s["cot_J_per_kg_m"] == pytest.approx(watts / (MASS * SPEED), rel=1e-3)


def test_verdicts_against_the_targets(measures):
    v = verdicts(measures)
    assert set(TARGETS) <= set(v)
    assert v["cadence_steps_per_min"] == (pytest.approx(120.0), False)   # above 115
    assert v["hip_min_in_stance_deg"][1] and v["hip_max_in_swing_deg"][1]  # -15; 38 <= 40
    assert v["stance_knee_peak_deg"][1] and v["grf_first_peak_bw"][1]
    assert not v["grf_min_before_first_peak_bw"][1]  # the 0.4 BW drop
    assert not v["saturated_percent_of_cycle"][1]  # 2 % > 1 %


def test_gait_measures_average_each_activation_over_the_cycles(measures):
    c = measures.curves
    assert set(f"{m}_activation" for m in MUSCLES) <= set(c)
    assert np.allclose(c["SOL_activation"], 0.1)
    # TA at 1.0 from 70 to 72 % (the left edge sampled at 70 %, the right one open)
    assert c["TA_activation"][70] == pytest.approx(1.0) and c["TA_activation"][69] == 0.1


def _emg_measures(stance_percent, on_masks):
    """GaitMeasures with activation 0.6 where ``on_masks[m]`` is True, 0.1 elsewhere."""
    curves = {f"{m}_activation": np.where(on, 0.6, 0.1) for m, on in on_masks.items()}
    return GaitMeasures(1, curves=curves, scalars={"stance_percent": stance_percent})


PCT = np.linspace(0.0, 100.0, N_POINTS)


def _mask(windows):
    on = np.zeros(N_POINTS, dtype=bool)
    for lo, hi in windows:
        on |= (PCT >= lo) & (PCT <= hi)
    return on


def test_emg_timing_scores_the_overlap_with_the_adult_windows():
    ref, ref_stance = normative_emg_windows()
    assert set(ref) == set(MUSCLES)
    union = {m: _mask([w for windows in parts for w in windows]) for m, parts in ref.items()}
    masks = dict(union)
    masks["HAM"] = ~union["HAM"]  # on exactly when adults are off
    (lo, hi), = ref["SOL"][0]
    masks["SOL"] = (PCT >= lo) & (PCT <= (lo + hi) / 2)  # the first half of its window
    e = emg_timing(_emg_measures(ref_stance, masks))  # the source's stance: no scaling
    assert e["TA"]["adult_windows"] == ref["TA"][0] == e["TA"]["windows"]
    assert e["TA"]["covered"] == 1.0 and e["TA"]["inside"] == 1.0 and e["TA"]["agrees"]
    # FEM stands for three vasti: its adult on-time is their union, 0-20 and 87-100 %
    assert e["FEM"]["adult_windows"] == [(0.0, 20.0), (87.0, 100.0)] and e["FEM"]["agrees"]
    assert e["HAM"]["covered"] == 0.0 and e["HAM"]["inside"] == 0.0 and not e["HAM"]["agrees"]
    assert e["SOL"]["covered"] == pytest.approx(np.count_nonzero(masks["SOL"])
                                                / np.count_nonzero(union["SOL"]))
    assert 0.45 < e["SOL"]["covered"] < 0.55 and e["SOL"]["inside"] == 1.0


def test_emg_timing_moves_the_adult_windows_to_the_gaits_toe_off():
    # Perry's windows refer to 60 % stance: SOL 3-52 %, ILI 60-72 %, TA 0-9 and 54-100 %
    flat = {m: np.zeros(N_POINTS, dtype=bool) for m in MUSCLES}
    later = emg_timing(_emg_measures(65.0, flat))  # stance x 65/60, swing x 35/40
    assert later["SOL"]["adult_windows"] == [(4.0, 56.0)]  # 3.25-56.33 on the 1 % grid
    assert later["ILI"]["adult_windows"] == [(65.0, 75.0)]  # 65-75.5
    assert later["TA"]["adult_windows"] == [(0.0, 9.0), (59.0, 100.0)]  # 0-9.75, 58.5-100
    earlier = emg_timing(_emg_measures(55.0, flat))  # stance x 55/60, swing x 45/40
    assert earlier["SOL"]["adult_windows"] == [(3.0, 47.0)]  # 2.75-47.67
    assert earlier["ILI"]["adult_windows"] == [(55.0, 68.0)]  # 55-68.5
    assert later["ILI"]["windows"] == [] and not later["ILI"]["agrees"]  # a flat curve: never on


def test_a_muscle_that_is_always_on_does_not_agree():
    _, ref_stance = normative_emg_windows()
    always = np.ones(N_POINTS, dtype=bool)
    always[30] = False  # one dip, so that the curve has a range
    e = emg_timing(_emg_measures(ref_stance, {m: always for m in MUSCLES}))
    for m in MUSCLES:
        assert e[m]["covered"] > 0.95 and e[m]["quiet"] < 0.05 and not e[m]["agrees"], m


def test_kinetic_errors_against_the_adult_curves():
    ref = normative_kinetics()
    assert len(ref["gait_cycle_percent"]) == N_POINTS
    curves = {k: ref[f"{k}_mean"].copy() for k in KINETIC_CURVES}
    span = np.ptp(ref["ankle_power_W_per_kg_mean"])
    curves["ankle_power_W_per_kg"] += 0.3 * span  # an offset past the agreement share
    curves["grf_vertical_bw"] += 0.1 * np.ptp(ref["grf_vertical_bw_mean"])  # one inside it
    e = kinetic_errors(GaitMeasures(1, curves=curves))
    assert set(e) == set(KINETIC_CURVES)
    r, rms, ok = e["hip_extension_moment_Nm_per_kg"]
    assert r == pytest.approx(1.0) and rms == pytest.approx(0.0, abs=1e-12) and ok
    r, rms, ok = e["ankle_power_W_per_kg"]
    assert r == pytest.approx(1.0) and rms == pytest.approx(0.3 * span) and not ok
    assert e["grf_vertical_bw"][2]


def test_curve_verdicts_judge_the_angles_by_the_rms_target():
    ang = normative_angles()
    curves = {k: np.interp(np.linspace(0, 100, N_POINTS), ang["gait_cycle_percent"],
                           ang[f"{k}_mean"]) for k in ANGLE_CURVES}
    curves["knee_flexion_deg"] = curves["knee_flexion_deg"] + RMS_TARGET_DEG + 0.5
    kin = normative_kinetics()
    curves.update({k: kin[f"{k}_mean"] for k in KINETIC_CURVES})
    curves["ankle_power_W_per_kg"] = np.zeros(N_POINTS)  # flat: R undefined, RMS large
    v = curve_verdicts(GaitMeasures(1, curves=curves))
    assert set(v) == set(ANGLE_CURVES) | set(KINETIC_CURVES)
    assert v["hip_flexion_deg"][2] and v["hip_flexion_deg"][1] == pytest.approx(0, abs=1e-9)
    assert v["knee_flexion_deg"][1] == pytest.approx(RMS_TARGET_DEG + 0.5)
    assert not v["knee_flexion_deg"][2]
    assert math.isnan(v["ankle_power_W_per_kg"][0]) and not v["ankle_power_W_per_kg"][2]


def test_verdict_words_off_level_ground_are_in_parentheses():
    assert verdict_word(True, True) == "ok" and verdict_word(False, True) == "miss"
    assert verdict_word(False, False, "agrees", "differs") == "(differs)"


def test_a_value_just_outside_its_band_is_not_shown_on_its_edge():
    # 0.996 BW misses the >= 1 target; "1.00" would read as met
    assert target_value_text("grf_second_peak_bw", 0.996) == "0.996"
    assert target_value_text("grf_second_peak_bw", 1.0) == "1.00"
    assert target_value_text("grf_second_peak_bw", 0.987) == "0.99"
    assert target_value_text("stance_knee_peak_deg", 25.004) == "25.004"
    assert target_value_text("grf_trough_below_both_peaks", 0.7351) == "0.74"
    assert target_value_text("grf_second_peak_bw", 0.9996) == "0.9996"
    # inside the band, or not a number: two decimals
    assert target_value_text("grf_second_peak_bw", 1.004) == "1.00"
    assert target_value_text("grf_second_peak_bw", math.nan) == "nan"


def test_the_adult_kinetics_have_their_published_landmarks():
    # Bovi et al. 2011, adults at natural speed (SOURCES.md): plantarflexor moment and ankle
    # power peak in late stance; braking then propulsion
    # (the values SOURCES.md lists as checked against the spreadsheet)
    ref = normative_kinetics()
    for name, peak, at in (("ankle_plantarflexion_moment_Nm_per_kg", 1.315, 46),
                           ("ankle_power_W_per_kg", 3.269, 55), ("grf_vertical_bw", 1.142, 48),
                           ("grf_fore_aft_bw", 0.208, 54)):
        m = ref[f"{name}_mean"]
        assert np.argmax(m) == at and m.max() == pytest.approx(peak, abs=6e-4), name
    fa = ref["grf_fore_aft_bw_mean"]
    assert np.argmin(fa) == 10 and fa.min() == pytest.approx(-0.161, abs=6e-4)


def test_fibre_work_of_a_known_power_pattern():
    """One muscle shortens at 0.1 m/s under 100 N along its fibres for the first half of each
    cycle (+10 W) and is stretched at 0.05 m/s for the second (-5 W); the others carry no
    force."""
    from exogait.analysis.human import fibre_work

    n = int(round(N_CYCLES * CYCLE_S / DT)) + 1
    t = np.arange(n) * DT
    first_half = ((t / CYCLE_S) % 1.0) < 0.5
    table = {"time_s": t, "com_x_m": SPEED * t}
    for side in ("r", "l"):
        for m in MUSCLES:
            table[f"{side}_{m}_force_N"] = np.zeros(n)
            table[f"{side}_{m}_fiber_velocity_m_s"] = np.zeros(n)
            table[f"{side}_{m}_metabolic_rate_W"] = np.zeros(n)
            table[f"{side}_{m}_fiber_length_m"] = np.full(n, 0.05)
    # GAS pennated by 60 deg at this fibre length: 50 N of tendon force is 100 N
    # along the fibre
    l_opt = np.full(2 * len(MUSCLES), 0.05)
    alpha_opt = np.zeros(2 * len(MUSCLES))
    alpha_opt[MUSCLES.index("GAS")] = math.radians(60.0)
    table["r_GAS_force_N"][:] = 50.0
    table["r_GAS_fiber_velocity_m_s"][:] = np.where(first_half, -0.1, 0.05)
    table["r_GAS_metabolic_rate_W"][:] = 40.0
    out = fibre_work(table, MASS, l_opt, alpha_opt, after_s=1.0)
    keep = t > 1.0
    dist = SPEED * (t[keep][-1] - t[keep][0])
    pos = 10.0 * DT * np.count_nonzero(first_half & keep) / (MASS * dist)
    neg = -5.0 * DT * np.count_nonzero(~first_half & keep) / (MASS * dist)
    assert out["positive_J_per_kg_m"] == pytest.approx(pos, rel=1e-12)
    assert out["negative_J_per_kg_m"] == pytest.approx(neg, rel=1e-12)
    assert out["GAS_positive_J_per_kg_m"] == pytest.approx(pos, rel=1e-12)
    assert out["SOL_positive_J_per_kg_m"] == 0.0
    energy = 40.0 * DT * np.count_nonzero(keep) / (MASS * dist)
    assert out["efficiency"] == pytest.approx(pos / energy, rel=1e-12)
    with pytest.raises(ValueError, match="no samples"):
        fibre_work(table, MASS, l_opt, alpha_opt, after_s=100.0)


def test_joint_work_of_a_known_power_pattern():
    """Hip: +20 W in stance, -10 W in swing; knee: -7 W in stance; ankle: +10 W in stance;
    stance is where the foot carries more than 20 N (the first 60 % of each cycle)."""
    from exogait.analysis.human import joint_work

    n = int(round(N_CYCLES * CYCLE_S / DT)) + 1
    t = np.arange(n) * DT
    phase = (t / CYCLE_S) % 1.0
    stance = phase < 0.6
    # heel alone in early stance; late stance on 12 N heel + 12 N toe (each under the 20 N
    # threshold, the foot over it); 15 N on the toe in swing (under it)
    table = {"time_s": t, "com_x_m": SPEED * t,
             "r_heel_grf_normal_N": np.where(phase < 0.3, 400.0, np.where(stance, 12.0, 0.0)),
             "r_toe_grf_normal_N": np.where(phase < 0.3, 0.0, np.where(stance, 12.0, 15.0))}
    vel = math.degrees(1.0)  # 1 rad/s, in deg/s
    powers = {"hip": np.where(stance, 20.0, -10.0), "knee": np.where(stance, -7.0, 0.0),
              "ankle": np.where(stance, 10.0, 0.0)}
    for j, p in powers.items():
        # a moment against the velocity's sign where the power is negative
        table[f"r_{j}_velocity_deg_s"] = np.full(n, -vel)
        table[f"r_{j}_torque_Nm"] = -p
    out = joint_work(table, MASS, after_s=1.0)
    keep = t > 1.0
    per = DT / (MASS * SPEED * (t[keep][-1] - t[keep][0]))
    n_st = np.count_nonzero(stance & keep)
    n_sw = np.count_nonzero(~stance & keep)
    assert out["hip_positive_J_per_kg_m"] == pytest.approx(20.0 * n_st * per, rel=1e-12)
    assert out["hip_negative_J_per_kg_m"] == pytest.approx(-10.0 * n_sw * per, rel=1e-12)
    assert out["hip_stance_negative_J_per_kg_m"] == 0.0
    assert out["knee_stance_negative_J_per_kg_m"] == pytest.approx(-7.0 * n_st * per, rel=1e-12)
    assert out["knee_positive_J_per_kg_m"] == 0.0
    assert out["ankle_stance_positive_J_per_kg_m"] == pytest.approx(10.0 * n_st * per, rel=1e-12)
    assert out["hip_stance_positive_share"] == pytest.approx(2.0 / 3.0, rel=1e-12)
    assert out["ankle_stance_positive_share"] == pytest.approx(1.0 / 3.0, rel=1e-12)
    assert out["knee_stance_positive_share"] == 0.0
    with pytest.raises(ValueError, match="no samples"):
        joint_work(table, MASS, after_s=100.0)


def test_metabolic_breakdown_of_a_known_rate_pattern():
    """Right SOL: activation 3 W + maintenance 5 W + shortening 1 W + work 7 W (16 W) in the
    first 40 % of each cycle (its leg's early stance), nothing after; left ILI: 6 W of
    activation heat throughout, its leg in early swing for the first half of each cycle and
    in landing for the second. The parts add up to the recorded rate, as the model's do."""
    from exogait.analysis.human import METABOLIC_PARTS, metabolic_breakdown
    from exogait.control.phases import EARLY_STANCE, EARLY_SWING, LANDING, LATE_STANCE

    n = int(round(N_CYCLES * CYCLE_S / DT)) + 1
    t = np.arange(n) * DT
    phase = (t / CYCLE_S) % 1.0
    table = {"time_s": t, "com_x_m": SPEED * t,
             "r_phase": np.where(phase < 0.4, EARLY_STANCE, LATE_STANCE).astype(float),
             "l_phase": np.where(phase < 0.5, EARLY_SWING, LANDING).astype(float)}
    for side in ("r", "l"):
        for m in MUSCLES:
            table[f"{side}_{m}_metabolic_rate_W"] = np.zeros(n)
            for part in METABOLIC_PARTS:
                table[f"{side}_{m}_{part}_W"] = np.zeros(n)
    on = phase < 0.4
    for part, watts in zip(METABOLIC_PARTS, (3.0, 5.0, 1.0, 7.0), strict=True):
        table[f"r_SOL_{part}_W"][:] = np.where(on, watts, 0.0)
    table["r_SOL_metabolic_rate_W"][:] = np.where(on, 16.0, 0.0)
    table["l_ILI_activation_heat_W"][:] = 6.0
    table["l_ILI_metabolic_rate_W"][:] = 6.0
    out = metabolic_breakdown(table, MASS, after_s=1.0)
    keep = t > 1.0
    per = DT / (MASS * SPEED * (t[keep][-1] - t[keep][0]))
    sol = 16.0 * np.count_nonzero(on & keep) * per
    ili = 6.0 * np.count_nonzero(keep) * per
    assert out["SOL_J_per_kg_m"] == pytest.approx(sol, rel=1e-12)
    assert out["SOL_work_rate_J_per_kg_m"] == pytest.approx(sol * 7.0 / 16.0, rel=1e-12)
    assert out["SOL_EARLY_STANCE_J_per_kg_m"] == pytest.approx(sol, rel=1e-12)
    assert out["SOL_LATE_STANCE_J_per_kg_m"] == 0.0
    assert out["ILI_EARLY_SWING_J_per_kg_m"] == pytest.approx(
        6.0 * np.count_nonzero((phase < 0.5) & keep) * per, rel=1e-12)
    assert out["ILI_EARLY_SWING_J_per_kg_m"] + out["ILI_LANDING_J_per_kg_m"] == \
        pytest.approx(ili, rel=1e-12)
    assert out["GAS_J_per_kg_m"] == 0.0
    assert out["total_J_per_kg_m"] == pytest.approx(sol + ili, rel=1e-12)
    assert out["activation_heat_J_per_kg_m"] == pytest.approx(sol * 3.0 / 16.0 + ili,
                                                              rel=1e-12)
    assert out["SOL_maintenance_heat_J_per_kg_m"] == pytest.approx(sol * 5.0 / 16.0, rel=1e-12)
    assert out["SOL_shortening_heat_J_per_kg_m"] == pytest.approx(sol * 1.0 / 16.0, rel=1e-12)
    assert sum(out[f"{p}_J_per_kg_m"] for p in METABOLIC_PARTS) == \
        pytest.approx(out["total_J_per_kg_m"], rel=1e-12)
    # the phase totals over the muscles: SOL's early stance, ILI's swing halves
    assert out["EARLY_STANCE_J_per_kg_m"] == pytest.approx(sol, rel=1e-12)
    assert out["LANDING_J_per_kg_m"] == pytest.approx(out["ILI_LANDING_J_per_kg_m"], rel=1e-12)
    assert out["LATE_STANCE_J_per_kg_m"] == 0.0 and out["LIFTOFF_J_per_kg_m"] == 0.0
    with pytest.raises(ValueError, match="no samples"):
        metabolic_breakdown(table, MASS, after_s=100.0)


class _FakeResult:
    """What the tolerance functions read of a simulation: its summary."""

    def __init__(self, summary):
        self.summary = summary


def test_noise_tolerance_counts_the_seeds_that_walk(monkeypatch):
    """Each level and seed is simulated with that noise (sd or cv, and the seed) and counted
    as walking only when it neither fell nor stopped early."""
    import exogait
    import exogait.simulation
    from exogait.analysis.human import NOISE_LEVELS, noise_tolerance

    seen = []

    def fake_simulate(model, scen, params, duration, record):
        seen.append(scen.noise)
        sd, cv, seed = scen.noise
        # seed 1 falls at every level; seed 0 walks except at the signal-dependent 0.3
        fell = seed == 1 or cv == 0.3
        return _FakeResult({"fell": fell, "simulated_time_s": duration})

    monkeypatch.setattr(exogait.simulation, "simulate", fake_simulate)
    model = exogait.load_model()
    walks = noise_tolerance(model, "flat-1.0", np.zeros(3), 2.0, seeds=(0, 1))
    assert list(walks) == [f"{k.split('_')[1]} {v:g}" for k, v in NOISE_LEVELS]
    assert walks == {k: (0 if k == "cv 0.3" else 1) for k in walks}
    expect = [((v, 0.0) if k == "excitation_sd" else (0.0, v)) + (seed,)
              for k, v in NOISE_LEVELS for seed in (0, 1)]
    assert seen == expect


def test_push_timing_tolerance_lists_the_instants_it_falls_at(monkeypatch):
    """Each instant is simulated with one push of the robustness force and duration, forward
    and backward; a run that fell or stopped early lists its instant."""
    import exogait
    import exogait.simulation
    from exogait.analysis.human import PUSH_TIMES_S, ROBUSTNESS_PUSH, push_timing_tolerance

    seen = []

    def fake_simulate(model, scen, params, duration, record):
        (start, length, force), = scen.perturbations
        seen.append((start, length, force))
        # the backward push at 4.8 s falls; the forward one at 5.1 s stops early
        fell = force < 0 and start == 4.8
        t = duration - 1.0 if (force > 0 and start == 5.1) else duration
        return _FakeResult({"fell": fell, "simulated_time_s": t})

    monkeypatch.setattr(exogait.simulation, "simulate", fake_simulate)
    model = exogait.load_model()
    falls = push_timing_tolerance(model, "flat-1.0", np.zeros(3), 10.0, times=(4.8, 5.1))
    assert falls == {"forward": [5.1], "backward": [4.8]}
    f, d = ROBUSTNESS_PUSH["force"], ROBUSTNESS_PUSH["duration"]
    assert seen == [(4.8, d, f), (5.1, d, f), (4.8, d, -f), (5.1, d, -f)]
    # the default instants: 0.6 s either side of the robustness push, 0.1 s apart
    assert PUSH_TIMES_S[6] == ROBUSTNESS_PUSH["time"] and len(PUSH_TIMES_S) == 13
    assert np.allclose(np.diff(PUSH_TIMES_S), 0.1)
