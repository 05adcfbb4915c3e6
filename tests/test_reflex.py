"""Tests of the reflex laws, eqs. (1)-(8), with hand-computed expected excitations."""

from __future__ import annotations

import math

import numpy as np
import pytest

import exogait
from exogait.control import reflex as rf
from exogait.control.phases import EARLY_STANCE, EARLY_SWING, LANDING, LATE_STANCE, LIFTOFF
from exogait.errors import ExogaitError

# Distinct values for every parameter, so that an index mix-up changes a result.
W = {
    "K_L_TA": 1.3,
    "l0_TA": 0.7,
    "K_F_TA": 0.4,
    "K_F_SOL": 1.2,
    "K_F_GAS": 1.1,
    "C1_FEM": 0.09,
    "K_F1_FEM": 0.8,
    "K_F2_FEM": 0.6,
    "C2_FEM": 0.07,
    "q_knee_threshold": 0.2,
    "C_HAM": 0.05,
    "K_q_HAM": 1.9,
    "K_dq_HAM": 0.3,
    "K_F_HAM": 0.65,
    "C_GLU": 0.04,
    "K_q_GLU": 1.7,
    "K_dq_GLU": 0.2,
    "K_F_GLU": 0.45,
    "C1_ILI": 0.06,
    "K_q1_ILI": 1.5,
    "K_dq1_ILI": 0.35,
    "C2_ILI": 0.25,
    "K_L1_ILI": 0.55,
    "l0_ILI": 0.6,
    "K_q2_ILI": 1.15,
    "K_dq2_ILI": 0.15,
    "K_L2_ILI": 2.0,
    "l0_HAM": 0.85,
    "q0_UB": -0.1,
}

# Hand-built sensors. Right knee flexed 0.5 rad and flexing (xi = 1); left knee flexed
# 0.05 rad (< threshold 0.2) and extending (xi = 0).
RIGHT = {
    "l_TA": 0.9,
    "l_HAM": 0.9,
    "l_ILI": 0.8,
    "F_SOL": 0.3,
    "F_GAS": 0.4,
    "F_FEM": 0.5,
    "F_GLU": 0.2,
    "F_HAM": 0.7,
    "q_knee": -0.5,
    "dq_knee": -1.0,
    "phi_leg": 0.1,
    "dphi_leg": 2.0,
    "d_COM": -0.1,
    "l_SOL": 0.95,
    "load": 0.8,
}
LEFT = {
    "l_TA": 0.8,
    "l_HAM": 0.9,
    "l_ILI": 0.9,
    "F_SOL": 0.1,
    "F_GAS": 0.2,
    "F_FEM": 0.3,
    "F_GLU": 0.6,
    "F_HAM": 0.25,
    "q_knee": -0.05,
    "dq_knee": 0.5,
    "phi_leg": -0.3,
    "dphi_leg": -1.0,
    "d_COM": 0.2,
    "l_SOL": 1.0,
    "load": 0.3,
}
# Trunk 0.02 rad forward of q0_UB (q_UB - q0_UB = -0.02), pitching backward at 0.1 rad/s.
TRUNK = {"q_UB": -0.12, "dq_UB": 0.1, "v_COM": 1.1}

_OFFSETS = {
    "l_TA": rf.S_L_TA,
    "l_HAM": rf.S_L_HAM,
    "l_ILI": rf.S_L_ILI,
    "F_SOL": rf.S_F_SOL,
    "F_GAS": rf.S_F_GAS,
    "F_FEM": rf.S_F_FEM,
    "F_GLU": rf.S_F_GLU,
    "F_HAM": rf.S_F_HAM,
    "q_knee": rf.S_Q_KNEE,
    "dq_knee": rf.S_DQ_KNEE,
    "phi_leg": rf.S_PHI_LEG,
    "dphi_leg": rf.S_DPHI_LEG,
    "d_COM": rf.S_D_COM,
    "l_SOL": rf.S_L_SOL,
    "load": rf.S_LOAD,
}

# Expected excitations (TA, SOL, GAS, FEM, HAM, GLU, ILI) per phase, by hand from the equations.
# Right leg, phase-independent terms:
_R_TA = 1.3 * (0.9 - 0.7) - 0.4 * 0.3  # (1): 0.26 - 0.12 = 0.14
_R_SOL = 1.2 * 0.3  # (2): 0.36
_R_GAS = 1.1 * 0.4  # (3): 0.44
# Trunk terms (shared by both legs): q_UB - q0_UB = -0.02, dq_UB = 0.1.
_HAM_ST = 0.05 - 1.9 * (-0.02) - 0.3 * 0.1  # (6) stance: 0.05 + 0.038 - 0.03 = 0.058
_GLU_ST = 0.04 - 1.7 * (-0.02) - 0.2 * 0.1  # (7) stance: 0.04 + 0.034 - 0.02 = 0.054
_ILI_ST = 0.06 + 1.5 * (-0.02) + 0.35 * 0.1  # (8) stance: 0.06 - 0.03 + 0.035 = 0.065
# (8) swing, right: 0.11 + 0.023 - 0.015 - 0.1 = 0.018
_R_ILI_SW = 0.55 * (0.8 - 0.6) - 1.15 * (-0.02) - 0.15 * 0.1 - 2.0 * (0.9 - 0.85)
EXPECTED_RIGHT = {
    EARLY_STANCE: (_R_TA, _R_SOL, _R_GAS, 0.09 + 1 * 0.8 * 0.5, _HAM_ST, _GLU_ST, _ILI_ST),
    LATE_STANCE: (_R_TA, _R_SOL, _R_GAS, 0.09 + 1 * 0.6 * 0.5, _HAM_ST, _GLU_ST, _ILI_ST),
    LIFTOFF: (_R_TA, _R_SOL, _R_GAS, 0.07, 0.0, 0.0, 0.25),
    EARLY_SWING: (_R_TA, 0.0, 0.0, 0.07, 0.0, 0.45 * 0.2, _R_ILI_SW),
    LANDING: (_R_TA, 0.0, 0.0, 0.07, 0.05 + 0.65 * 0.2, 0.45 * 0.2, _R_ILI_SW),
}
# Left leg:
_L_TA = 1.3 * (0.8 - 0.7) - 0.4 * 0.1  # (1): 0.13 - 0.04 = 0.09
_L_SOL = 1.2 * 0.1  # 0.12
_L_GAS = 1.1 * 0.2  # 0.22
# (8) swing, left: 0.165 + 0.023 - 0.015 - 0.1 = 0.073
_L_ILI_SW = 0.55 * (0.9 - 0.6) - 1.15 * (-0.02) - 0.15 * 0.1 - 2.0 * (0.9 - 0.85)
EXPECTED_LEFT = {
    EARLY_STANCE: (_L_TA, _L_SOL, _L_GAS, 0.09 + 0 * 0.8 * 0.3, _HAM_ST, _GLU_ST, _ILI_ST),
    LATE_STANCE: (_L_TA, _L_SOL, _L_GAS, 0.09 + 0 * 0.6 * 0.3, _HAM_ST, _GLU_ST, _ILI_ST),
    LIFTOFF: (_L_TA, _L_SOL, _L_GAS, 0.07, 0.0, 0.0, 0.25),
    EARLY_SWING: (_L_TA, 0.0, 0.0, 0.07, 0.0, 0.45 * 0.6, _L_ILI_SW),
    LANDING: (_L_TA, 0.0, 0.0, 0.07, 0.05 + 0.65 * 0.6, 0.45 * 0.6, _L_ILI_SW),
}

ALL_PHASES = (EARLY_STANCE, LATE_STANCE, LIFTOFF, EARLY_SWING, LANDING)
NO_DELAY = np.zeros(3, dtype=np.int64)


def sensors(
    right: dict | None = None, left: dict | None = None, trunk: dict | None = None
) -> np.ndarray:
    """Sensor vector from RIGHT/LEFT/TRUNK, with optional overrides."""
    s = np.full(rf.N_SENSORS, np.nan)
    for side, base, over in ((0, RIGHT, right), (1, LEFT, left)):
        d = {**base, **(over or {})}
        for k, v in d.items():
            s[rf.leg_sensor(side, _OFFSETS[k])] = v
    t = {**TRUNK, **(trunk or {})}
    s[rf.S_Q_UB] = t["q_UB"]
    s[rf.S_DQ_UB] = t["dq_UB"]
    s[rf.S_V_COM] = t["v_COM"]
    assert np.all(np.isfinite(s))
    return s


def run(s: np.ndarray, phases: tuple[int, int], w: dict | None = None,
        fem_switch: int | None = None) -> np.ndarray:
    """Excitations for one sensor vector, no delays (the paper's laws; ``fem_switch``: the
    vasti's switch, left out: the default)."""
    wa = rf.params_to_array({**W, **(w or {})})
    hist = s.reshape(1, -1).copy()
    out = np.full(14, -7.0)
    ph = np.array(phases, dtype=np.int64)
    if fem_switch is None:
        rf.excitations(wa, ph, hist, 0, NO_DELAY, out)
    else:
        rf.excitations(wa, ph, hist, 0, NO_DELAY, out, rf.VARIANT_PAPER, -0.105, fem_switch)
    return out


# ------------------------------------------------------------------------------------------
# Parameters and layout
# ------------------------------------------------------------------------------------------
def test_param_names_start_with_the_papers_29() -> None:
    paper = rf.PAPER_PARAM_NAMES
    assert len(paper) == 29 == rf.N_PAPER_PARAMS and rf.PARAM_NAMES[:29] == paper
    assert rf.N_PARAMS == len(rf.PARAM_NAMES) == (
        29 + len(rf.PLACEMENT_PARAMETERS) + len(rf.PUSHOFF_PARAMETERS)
        + len(rf.SOL_LENGTH_PARAMETERS) + len(rf.TRIGGER_PARAMETERS)
        + len(rf.VASTI_LATE_PARAMETERS) + len(rf.SPEED_LEAN_PARAMETERS)
        + len(rf.INITIAL_OFFSET_PARAMETERS))
    assert rf.N_PLACEMENT_PARAMS == 38
    # the posture's offsets: one per coordinate SCONE offsets (not the pelvis translations)
    assert len(rf.INITIAL_OFFSET_PARAMETERS) == 7
    assert len(set(rf.PARAM_NAMES)) == rf.N_PARAMS
    assert all(n.isascii() and n.isidentifier() for n in rf.PARAM_NAMES)
    # The paper's grouping after eq. (8): 18 gains, 3 reference lengths, 2 angles, 6 constants.
    gains = [n for n in paper if n.startswith("K_")]
    lengths = [n for n in paper if n.startswith("l0_")]
    consts = [n for n in paper if n.startswith("C")]
    angles = [n for n in paper if n.startswith("q")]
    assert (len(gains), len(lengths), len(angles), len(consts)) == (18, 3, 2, 6)
    assert set(rf.PARAM_UNITS) == set(rf.PARAM_NAMES)


def test_variant_param_names() -> None:
    for v in ("paper", "gh2010", "gh2010_swing"):
        assert rf.variant_param_names(v) == rf.PAPER_PARAM_NAMES
    placement = rf.variant_param_names("gh2010_placement")
    own = tuple(r[0] for r in rf.PLACEMENT_PARAMETERS)
    assert placement[-len(own):] == own
    # the swing laws it replaces read these; its stance and liftoff laws read the rest
    assert set(rf.PAPER_PARAM_NAMES) - set(placement) == {
        "K_F_HAM", "K_F_GLU", "K_L1_ILI", "l0_ILI", "K_q2_ILI", "K_dq2_ILI", "K_L2_ILI",
        "l0_HAM", "q0_UB"}
    with pytest.raises(ValueError):
        rf.variant_param_names("nope")


def test_index_constants_match_names() -> None:
    for i, name in enumerate(rf.PARAM_NAMES):
        assert rf.Param[name.upper()] == i, name
    assert len(rf.Param) == rf.N_PARAMS


def test_one_table_gives_names_units_initial_values_and_bounds() -> None:
    from exogait.optimize.space import bounds

    lo, hi = bounds()
    for i, (name, unit, init, low, high) in enumerate(rf.ALL_PARAMETERS):
        assert rf.PARAM_NAMES[i] == name and rf.PARAM_UNITS[name] == unit
        assert rf.INITIAL_PARAMS[name] == init and (lo[i], hi[i]) == (low, high)
        assert low <= init <= high, name


def test_initial_params_d17() -> None:
    assert tuple(rf.INITIAL_PARAMS) == rf.PARAM_NAMES
    assert rf.INITIAL_PARAMS["q0_UB"] == -0.105  # 0.105 rad forward lean, pelvis_tilt sign
    assert rf.INITIAL_PARAMS["q_knee_threshold"] == pytest.approx(10 * math.pi / 180)
    assert rf.INITIAL_PARAMS["K_L2_ILI"] == 4.0
    assert rf.INITIAL_PARAMS["C2_FEM"] == 0.0
    assert all(v >= 0 for k, v in rf.INITIAL_PARAMS.items() if k != "q0_UB")
    assert rf.PAPER_PARAM_NAMES == tuple(r[0] for r in rf.REFLEX_PARAMETERS)


def test_params_to_array_order_and_errors() -> None:
    w = rf.params_to_array(W)
    assert w.dtype == np.float64 and w.shape == (rf.N_PARAMS,)
    assert w[rf.Param.K_L2_ILI] == 2.0 and w[rf.Param.Q0_UB] == -0.1
    # the placement variant's parameters, left out, take their initial values
    full = rf.array_to_params(w)
    assert {k: full[k] for k in W} == W
    assert all(full[r[0]] == r[2] for r in rf.PLACEMENT_PARAMETERS)
    assert all(full[r[0]] == r[2] for r in rf.PUSHOFF_PARAMETERS)
    assert all(full[r[0]] == r[2] for r in rf.SOL_LENGTH_PARAMETERS)
    assert all(full[r[0]] == r[2] for r in rf.TRIGGER_PARAMETERS)
    assert all(full[r[0]] == r[2] for r in rf.VASTI_LATE_PARAMETERS)
    assert np.array_equal(rf.complete_params(w[:29]), w)
    assert np.array_equal(rf.complete_params(w[:38]), w)  # a record before the push-off table
    assert np.array_equal(rf.complete_params(w[:40]), w)  # before the soleus stretch table
    assert np.array_equal(rf.complete_params(w[:42]), w)  # before the speed trigger's table
    assert np.array_equal(rf.complete_params(w[:46]), w)  # before the late vasti constant
    assert np.array_equal(rf.params_to_array({**W, "phi0_SW": 0.2})[rf.Param.PHI0_SW], 0.2)
    with pytest.raises(ValueError):
        rf.complete_params(w[:10])
    with pytest.raises(ExogaitError, match="unknown.*K_X"):
        rf.params_to_array({**W, "K_X": 1.0})
    d = dict(W)
    del d["l0_HAM"], d["C_GLU"]
    with pytest.raises(ExogaitError, match="missing.*C_GLU, l0_HAM"):
        rf.params_to_array(d)
    with pytest.raises(ExogaitError, match="C_GLU.*not a number"):
        rf.params_to_array({**W, "C_GLU": "abc"})
    with pytest.raises(ExogaitError, match="q0_UB.*not finite"):
        rf.params_to_array({**W, "q0_UB": float("nan")})


def test_sensor_layout() -> None:
    leg = [
        rf.S_L_TA,
        rf.S_L_HAM,
        rf.S_L_ILI,
        rf.S_F_SOL,
        rf.S_F_GAS,
        rf.S_F_FEM,
        rf.S_F_GLU,
        rf.S_F_HAM,
        rf.S_Q_KNEE,
        rf.S_DQ_KNEE,
        rf.S_PHI_LEG,
        rf.S_DPHI_LEG,
        rf.S_D_COM,
        rf.S_L_SOL,
        rf.S_LOAD,
    ]
    assert sorted(leg) == list(range(rf.N_LEG_SENSORS))
    idx = [rf.leg_sensor(s, o) for s in (0, 1) for o in leg] + [rf.S_Q_UB, rf.S_DQ_UB,
                                                                rf.S_V_COM]
    assert sorted(idx) == list(range(rf.N_SENSORS)) and rf.N_SENSORS == 33
    assert len(rf.SENSOR_NAMES) == rf.N_SENSORS
    assert rf.SENSOR_NAMES[rf.leg_sensor(1, rf.S_F_GLU)] == "l.F_GLU"
    assert rf.SENSOR_NAMES[rf.S_Q_UB] == "q_UB"
    with pytest.raises(ValueError):
        rf.leg_sensor(2, 0)


# ------------------------------------------------------------------------------------------
# Every branch of eqs. (1)-(8), both legs, every phase pair
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("p_right", ALL_PHASES)
@pytest.mark.parametrize("p_left", ALL_PHASES)
def test_all_phases_both_legs(p_right: int, p_left: int) -> None:
    out = run(sensors(), (p_right, p_left))
    assert out[:7] == pytest.approx(EXPECTED_RIGHT[p_right], abs=1e-12)
    assert out[7:] == pytest.approx(EXPECTED_LEFT[p_left], abs=1e-12)


def test_expected_table_is_all_positive_where_active() -> None:
    # Guards the hand-computed table: the active branches are not hidden by {.}_+.
    for table in (EXPECTED_RIGHT, EXPECTED_LEFT):
        assert table[EARLY_STANCE][6] > 0 and table[EARLY_SWING][6] > 0
        assert table[EARLY_STANCE][4] > 0 and table[EARLY_STANCE][5] > 0


def test_ta_clipped_at_zero() -> None:
    # (1): 1.3 (0.6 - 0.7) - 0.4 * 0.3 = -0.25 -> 0
    out = run(sensors(right={"l_TA": 0.6}), (EARLY_SWING, EARLY_SWING))
    assert out[rf.TA] == 0.0


def test_clipped_at_one() -> None:
    # SOL: 1.2 * 2.0 = 2.4 -> 1; TA: 1.3 (2.0 - 0.7) - 0.4 * 0.3 = 1.57 -> 1
    out = run(sensors(right={"F_SOL": 2.0, "l_TA": 2.0}), (EARLY_STANCE, EARLY_STANCE))
    assert out[rf.SOL] == 1.0
    # TA with F_SOL = 2.0: 1.3 * 1.3 - 0.8 = 0.89 (not clipped)
    assert out[rf.TA] == pytest.approx(1.3 * (2.0 - 0.7) - 0.4 * 2.0)
    out = run(sensors(right={"l_TA": 2.0}), (EARLY_STANCE, EARLY_STANCE))
    assert out[rf.TA] == 1.0
    # FEM: 0.09 + 0.8 * 1.5 = 1.29 -> 1; GAS 1.1 * 1.5 = 1.65 -> 1
    out = run(sensors(right={"F_FEM": 1.5, "F_GAS": 1.5}), (EARLY_STANCE, EARLY_STANCE))
    assert out[rf.FEM] == 1.0 and out[rf.GAS] == 1.0
    # ILI liftoff: C2_ILI = 1.4 -> 1; C2_ILI = -0.3 -> 0 (no {.}_+ in (8) but clipped)
    assert run(sensors(), (LIFTOFF, LIFTOFF), {"C2_ILI": 1.4})[rf.ILI] == 1.0
    assert run(sensors(), (LIFTOFF, LIFTOFF), {"C2_ILI": -0.3})[rf.ILI] == 0.0
    # FEM swing: {C2_FEM}_+ with C2_FEM = -0.2 -> 0
    assert run(sensors(), (EARLY_SWING, LANDING), {"C2_FEM": -0.2})[rf.FEM] == 0.0
    # HAM landing: 0.05 + 0.65 * 3 = 2.0 -> 1 ; GLU swing 0.45 * 3 = 1.35 -> 1
    out = run(sensors(right={"F_GLU": 3.0}), (LANDING, LANDING))
    assert out[rf.HAM] == 1.0 and out[rf.GLU] == 1.0
    # Negative force (not physical, but {.}_+ must hold): SOL 1.2 * -0.1 -> 0
    assert run(sensors(right={"F_SOL": -0.1}), (LATE_STANCE, LATE_STANCE))[rf.SOL] == 0.0


def test_fem_xi_switch() -> None:
    # eq. (5) intent: xi = 0 iff flexion (-q_knee) < 0.2 rad AND extending (dq_knee > 0).
    def fem(q: float, dq: float, phase: int = EARLY_STANCE) -> float:
        return run(sensors(right={"q_knee": q, "dq_knee": dq}), (phase, phase))[rf.FEM]

    on_es = 0.09 + 0.8 * 0.5  # xi = 1, early stance: 0.49
    on_ls = 0.09 + 0.6 * 0.5  # xi = 1, late stance: 0.39
    off = 0.09  # xi = 0
    assert fem(-0.1, 1.0) == pytest.approx(off)  # nearly straight, extending
    assert fem(-0.1, 1.0, LATE_STANCE) == pytest.approx(off)
    assert fem(0.05, 1.0) == pytest.approx(off)  # hyperextended, still extending
    assert fem(-0.1, -1.0) == pytest.approx(on_es)  # nearly straight but flexing
    assert fem(-0.1, 0.0) == pytest.approx(on_es)  # not moving: dq <= 0 -> xi = 1
    assert fem(-0.3, 1.0) == pytest.approx(on_es)  # well flexed, extending
    assert fem(-0.3, 1.0, LATE_STANCE) == pytest.approx(on_ls)
    assert fem(-0.2, 1.0) == pytest.approx(on_es)  # exactly at the threshold: xi = 1
    # The threshold parameter is used: with 0.35 rad, 0.3 rad of flexion is "nearly straight".
    out = run(
        sensors(right={"q_knee": -0.3, "dq_knee": 1.0}),
        (EARLY_STANCE, EARLY_STANCE),
        {"q_knee_threshold": 0.35},
    )
    assert out[rf.FEM] == pytest.approx(off)
    # Swing phases ignore xi and force: C2_FEM
    assert fem(-0.1, 1.0, EARLY_SWING) == pytest.approx(0.07)


def test_fem_angle_switch() -> None:
    # the angle switch (D65, after Song & Geyer 2015): xi = 0 whenever flexion (-q_knee) <
    # 0.2 rad, whatever the knee's velocity; at or above it xi = 1.
    def fem(q: float, dq: float, switch: int, phase: int = EARLY_STANCE) -> float:
        return run(sensors(right={"q_knee": q, "dq_knee": dq}), (phase, phase),
                   fem_switch=switch)[rf.FEM]

    on_es, on_ls, off = 0.09 + 0.8 * 0.5, 0.09 + 0.6 * 0.5, 0.09
    angle, paper = rf.FEM_SWITCH_ANGLE, rf.FEM_SWITCH_PAPER
    # where the two rules differ: nearly straight and not extending (resting on the limit,
    # or flexing): the paper keeps the feedback on, the angle rule switches it off
    for q, dq in ((-0.1, 0.0), (-0.1, -1.0), (0.05, 0.0), (0.05, -0.5)):
        assert fem(q, dq, paper) == pytest.approx(on_es)
        assert fem(q, dq, angle) == pytest.approx(off)
        assert fem(q, dq, angle, LATE_STANCE) == pytest.approx(off)
    # where they agree: nearly straight and extending (off); flexed, either way (on)
    assert fem(-0.1, 1.0, angle) == fem(-0.1, 1.0, paper) == pytest.approx(off)
    for dq in (-1.0, 0.0, 1.0):
        assert fem(-0.3, dq, angle) == fem(-0.3, dq, paper) == pytest.approx(on_es)
        assert fem(-0.3, dq, angle, LATE_STANCE) == pytest.approx(on_ls)
    assert fem(-0.2, -1.0, angle) == pytest.approx(on_es)  # exactly at the threshold: xi = 1
    # swing: C2_FEM, no switch
    assert fem(-0.1, 0.0, angle, EARLY_SWING) == pytest.approx(0.07)
    # "angle_all": where the angle rule switches the feedback off, the constant goes too
    for q, dq in ((-0.1, 0.0), (-0.1, -1.0), (-0.1, 1.0), (0.05, 0.0)):
        assert fem(q, dq, rf.FEM_SWITCH_ANGLE_ALL) == 0.0
        assert fem(q, dq, rf.FEM_SWITCH_ANGLE_ALL, LATE_STANCE) == 0.0
    for dq in (-1.0, 0.0, 1.0):
        assert fem(-0.3, dq, rf.FEM_SWITCH_ANGLE_ALL) == pytest.approx(on_es)
        assert fem(-0.3, dq, rf.FEM_SWITCH_ANGLE_ALL, LATE_STANCE) == pytest.approx(on_ls)
    assert fem(-0.2, 0.0, rf.FEM_SWITCH_ANGLE_ALL) == pytest.approx(on_es)  # at the threshold
    assert fem(-0.1, 0.0, rf.FEM_SWITCH_ANGLE_ALL, EARLY_SWING) == pytest.approx(0.07)
    # an unknown switch value is refused, not read as one of the others
    with pytest.raises(ValueError, match="fem_switch"):
        fem(-0.1, 0.0, 3)
    # the default is the paper's rule (bit for bit over whole runs: the golden hashes of
    # tests/test_golden.py, which run the default)
    s = sensors(right={"q_knee": -0.1, "dq_knee": 0.0})
    assert np.array_equal(run(s, (EARLY_STANCE, LATE_STANCE)),
                          run(s, (EARLY_STANCE, LATE_STANCE), fem_switch=paper))


def test_fem_negative_c1_clipped() -> None:
    # {C1 + xi K F}_+ with C1 = -0.5, xi = 0 (left leg): -0.5 -> 0; right: -0.5 + 0.4 -> 0
    out = run(sensors(), (EARLY_STANCE, EARLY_STANCE), {"C1_FEM": -0.5})
    assert out[rf.FEM] == 0.0 and out[7 + rf.FEM] == 0.0
    out = run(sensors(), (EARLY_STANCE, EARLY_STANCE), {"C1_FEM": -0.3})
    assert out[rf.FEM] == pytest.approx(-0.3 + 0.8 * 0.5)  # 0.1


def test_trunk_sign_conventions() -> None:
    # Forward pitch (q_UB below q0_UB = -0.1): HAM, GLU up; stance ILI down; swing ILI up.
    fwd = run(sensors(trunk={"q_UB": -0.2, "dq_UB": 0.0}), (LATE_STANCE, EARLY_SWING))
    back = run(sensors(trunk={"q_UB": 0.0, "dq_UB": 0.0}), (LATE_STANCE, EARLY_SWING))
    assert fwd[rf.HAM] == pytest.approx(0.05 + 1.9 * 0.1)  # 0.24
    assert back[rf.HAM] == 0.0  # 0.05 - 0.19 < 0
    assert fwd[rf.GLU] == pytest.approx(0.04 + 1.7 * 0.1)  # 0.21
    assert back[rf.GLU] == 0.0  # 0.04 - 0.17 < 0
    assert fwd[rf.ILI] == 0.0  # 0.06 - 0.15 < 0
    assert back[rf.ILI] == pytest.approx(0.06 + 1.5 * 0.1)  # 0.21
    # Left, early swing: 0.55 (0.9 - 0.6) -+ 1.15 * 0.1 - 2 (0.9 - 0.85)
    assert fwd[7 + rf.ILI] == pytest.approx(0.165 + 0.115 - 0.1)  # 0.18
    assert back[7 + rf.ILI] == 0.0  # 0.165 - 0.115 - 0.1 = -0.05 -> 0


def test_trunk_rate_terms() -> None:
    # At q_UB = q0_UB, only the rate terms act. Forward pitching rate dq_UB = -0.5 rad/s.
    out = run(sensors(trunk={"q_UB": -0.1, "dq_UB": -0.5}), (EARLY_STANCE, LANDING))
    assert out[rf.HAM] == pytest.approx(0.05 + 0.3 * 0.5)  # 0.2
    assert out[rf.GLU] == pytest.approx(0.04 + 0.2 * 0.5)  # 0.14
    assert out[rf.ILI] == pytest.approx(0.0)  # 0.06 - 0.35 * 0.5 < 0
    # Left, landing ILI: 0.165 + 0.15 * 0.5 - 0.1 = 0.14
    assert out[7 + rf.ILI] == pytest.approx(0.165 + 0.075 - 0.1)
    out = run(sensors(trunk={"q_UB": -0.1, "dq_UB": 0.5}), (EARLY_STANCE, LANDING))
    assert out[rf.ILI] == pytest.approx(0.06 + 0.35 * 0.5)  # 0.235
    assert out[7 + rf.ILI] == 0.0  # 0.165 - 0.075 - 0.1 = -0.01 -> 0


def test_ham_landing_uses_glu_force_and_swing_ili_ham_length() -> None:
    # HAM in landing follows the GLU force F~GLU (eq. 6): +0.2 in F~GLU adds 0.65 * 0.2.
    a = run(sensors(right={"F_GLU": 0.2}), (LANDING, LANDING))
    b = run(sensors(right={"F_GLU": 0.4}), (LANDING, LANDING))
    assert b[rf.HAM] - a[rf.HAM] == pytest.approx(0.65 * 0.2)
    # ILI swing: L- from HAM length: +0.05 in l~HAM lowers it by 2.0 * 0.05 = 0.1
    a = run(sensors(right={"l_HAM": 0.85}), (EARLY_SWING, LANDING))
    assert a[rf.ILI] == pytest.approx(0.11 + 0.023 - 0.015)  # 0.118


def test_out_written_in_place_and_bad_inputs() -> None:
    wa = rf.params_to_array(W)
    hist = sensors().reshape(1, -1).copy()
    out = np.zeros(14)
    ph = np.array([EARLY_STANCE, LANDING], dtype=np.int64)
    assert rf.excitations(wa, ph, hist, 0, NO_DELAY, out) is None
    assert out[0] == pytest.approx(_R_TA)
    with pytest.raises(ValueError):
        rf.excitations(wa, np.array([5, 0], dtype=np.int64), hist, 0, NO_DELAY, out)
    with pytest.raises(ValueError):
        rf.excitations(wa, ph, hist, 0, np.array([1, 0, 0], dtype=np.int64), out)
    with pytest.raises(ValueError):
        rf.excitations(wa, ph, hist, 1, NO_DELAY, out)


# ------------------------------------------------------------------------------------------
# Delays
# ------------------------------------------------------------------------------------------
def _history_with_change(changed: np.ndarray, k: int, n_hist: int, pushes: int = 13):
    """Ring buffer where ``changed`` was recorded k steps ago (and kept since); base before."""
    base = sensors()
    hist, head = rf.new_history(base, np.array([n_hist - 1, 0, 0]))
    assert hist.shape == (n_hist, rf.N_SENSORS) and head == 0
    for _ in range(pushes):  # wrap the ring a few times
        head = rf.push_sensors(hist, head, base)
    for _ in range(k + 1):  # the change is in the row k steps before the newest, and newer
        head = rf.push_sensors(hist, head, changed)
    return hist, head


def _exc(
    hist: np.ndarray,
    head: int,
    delays: tuple[int, int, int],
    phases: tuple[int, int] = (EARLY_STANCE, EARLY_STANCE),
) -> np.ndarray:
    out = np.empty(14)
    rf.excitations(
        rf.params_to_array(W),
        np.array(phases, dtype=np.int64),
        hist,
        head,
        np.array(delays, dtype=np.int64),
        out,
    )
    return out


def test_push_sensors_ring() -> None:
    hist = np.zeros((3, rf.N_SENSORS))
    s = np.arange(rf.N_SENSORS, dtype=np.float64)
    assert rf.push_sensors(hist, 0, s) == 1
    assert np.array_equal(hist[1], s)
    assert rf.push_sensors(hist, 2, s + 1) == 0
    assert np.array_equal(hist[0], s + 1)


def test_delay_steps_from_seconds() -> None:
    d = rf.delay_steps_from_seconds()
    assert d.dtype == np.int64 and list(d) == [4, 2, 1]  # 20, 10, 5 ms at 5 ms
    assert list(rf.delay_steps_from_seconds((0.0, 0.0, 0.0), 0.005)) == [0, 0, 0]
    assert list(rf.delay_steps_from_seconds((0.02, 0.01, 0.005), 0.0005)) == [40, 20, 10]
    with pytest.raises(ValueError):
        rf.delay_steps_from_seconds((0.02, 0.01), 0.005)
    with pytest.raises(ValueError):
        rf.delay_steps_from_seconds((-0.01, 0.0, 0.0), 0.005)


DELAYS = (4, 2, 1)  # ankle, knee, hip (Geyer-Herr at 5 ms)


@pytest.mark.parametrize("k", range(0, 6))
def test_ankle_delay(k: int) -> None:
    # F_SOL of the right leg changes 0.3 -> 0.6 k steps ago; SOL (1.2 F) and TA (-0.4 F) see it
    # iff k >= 4.
    s = sensors(right={"F_SOL": 0.6})
    hist, head = _history_with_change(s, k, n_hist=6)
    out = _exc(hist, head, DELAYS)
    seen = k >= DELAYS[0]
    assert out[rf.SOL] == pytest.approx(1.2 * (0.6 if seen else 0.3))
    assert out[rf.TA] == pytest.approx(1.3 * 0.2 - 0.4 * (0.6 if seen else 0.3))


@pytest.mark.parametrize("k", range(0, 4))
def test_knee_delay(k: int) -> None:
    # Right knee goes from flexed & flexing (xi = 1) to nearly straight & extending (xi = 0) with
    # a larger F_FEM, k steps ago. FEM early stance: 0.09 + 0.8 * 0.5 before, 0.09 after.
    s = sensors(right={"q_knee": -0.05, "dq_knee": 0.5, "F_FEM": 0.9})
    hist, head = _history_with_change(s, k, n_hist=6)
    out = _exc(hist, head, DELAYS)
    expected = 0.09 if k >= DELAYS[1] else 0.09 + 0.8 * 0.5
    assert out[rf.FEM] == pytest.approx(expected)
    # The knee angle alone, with the force unchanged, also follows the knee delay.
    s = sensors(right={"q_knee": -0.05, "dq_knee": 0.5})
    hist, head = _history_with_change(s, k, n_hist=6)
    out = _exc(hist, head, DELAYS)
    assert out[rf.FEM] == pytest.approx(0.09 if k >= DELAYS[1] else 0.09 + 0.8 * 0.5)


@pytest.mark.parametrize("k", range(0, 3))
def test_hip_delay(k: int) -> None:
    # Trunk to q_UB = q0_UB - 0.1 (dq 0) and left F_GLU to 0.8, k steps ago.
    s = sensors(trunk={"q_UB": -0.2, "dq_UB": 0.0}, left={"F_GLU": 0.8})
    hist, head = _history_with_change(s, k, n_hist=6)
    out = _exc(hist, head, DELAYS, (EARLY_STANCE, LANDING))
    if k >= DELAYS[2]:
        assert out[rf.HAM] == pytest.approx(0.05 + 1.9 * 0.1)
        assert out[7 + rf.HAM] == pytest.approx(0.05 + 0.65 * 0.8)
        assert out[7 + rf.GLU] == pytest.approx(0.45 * 0.8)
    else:
        assert out[rf.HAM] == pytest.approx(_HAM_ST)
        assert out[7 + rf.HAM] == pytest.approx(0.05 + 0.65 * 0.6)
        assert out[7 + rf.GLU] == pytest.approx(0.45 * 0.6)


def test_zero_delays_read_newest_only() -> None:
    s = sensors(right={"F_SOL": 0.6, "F_FEM": 0.9}, trunk={"q_UB": -0.2, "dq_UB": 0.0})
    hist, head = _history_with_change(s, 0, n_hist=5)
    out = _exc(hist, head, (0, 0, 0))
    assert out[rf.SOL] == pytest.approx(1.2 * 0.6)
    assert out[rf.FEM] == pytest.approx(0.09 + 0.8 * 0.9)
    assert out[rf.HAM] == pytest.approx(0.05 + 1.9 * 0.1)
    # With the delays, none of the three is seen yet.
    out = _exc(hist, head, DELAYS)
    assert out[rf.SOL] == pytest.approx(1.2 * 0.3)
    assert out[rf.FEM] == pytest.approx(0.09 + 0.8 * 0.5)
    assert out[rf.HAM] == pytest.approx(_HAM_ST)


def test_new_history_validates() -> None:
    with pytest.raises(ValueError):
        rf.new_history(np.zeros(3), (1, 1, 1))
    hist, head = rf.new_history(sensors(), (4, 2, 1))
    assert hist.shape == (5, rf.N_SENSORS) and np.all(hist == sensors())


def test_a_parameter_vector_of_another_length_is_a_one_line_error() -> None:
    from exogait.simulation import Simulation

    model, scen = exogait.load_model(), exogait.load_scenario("flat-1.0")
    for n in rf.COMPLETABLE_LENGTHS:  # 29, 38, 40, 42, 46, 47, 49 and 56 complete to all of w
        w = np.array([r[2] for r in rf.ALL_PARAMETERS[:n]])
        assert Simulation(model, scen, w).params.shape == (rf.N_PARAMS,)
    with pytest.raises(ExogaitError,
                       match=r"params: expected 29, 38, 40, 42, 46, 47, 49, 56 .* shape \(30,\)"):
        Simulation(model, scen, np.zeros(30))
