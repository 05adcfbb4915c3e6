"""Reflex-law variants: the paper's laws and the Geyer & Herr (2010) / SCONE GH2010 form."""

from __future__ import annotations

import numpy as np
import pytest

import exogait
from exogait.control import reflex as rf
from exogait.control.phases import EARLY_STANCE, EARLY_SWING, LANDING, LATE_STANCE, LIFTOFF
from exogait.core.model import compile_model
from exogait.errors import ExogaitError


def one_row(**values):
    s = np.zeros(rf.N_SENSORS)
    for k, v in values.items():
        s[rf.SENSOR_NAMES.index(k)] = v
    return s[None, :].copy()


def excite(w, phases, hist, variant, ref=-0.105):
    out = np.zeros(rf.N_EXCITATIONS)
    rf.excitations(w, np.array(phases, dtype=np.int64), hist, 0, np.zeros(3, dtype=np.int64),
                   out, variant, ref)
    return out


W0 = rf.params_to_array(rf.INITIAL_PARAMS)
ILI_R = rf.ILI


def test_swing_ili_length_terms_clipped_on_their_own():
    # swing, HAM shorter than its offset: the paper's law lets -K_L2 (l_HAM - l0) excite ILI
    hist = one_row(**{"r.l_ILI": 0.5, "r.l_HAM": 0.5, "q_UB": -0.105})
    paper = excite(W0, [EARLY_SWING, EARLY_STANCE], hist, rf.VARIANT_PAPER)[ILI_R]
    gh = excite(W0, [EARLY_SWING, EARLY_STANCE], hist, rf.VARIANT_GH2010)[ILI_R]
    k_l2, l0_ham = rf.INITIAL_PARAMS["K_L2_ILI"], rf.INITIAL_PARAMS["l0_HAM"]
    assert paper == pytest.approx(min(1.0, -k_l2 * (0.5 - l0_ham) + 0.35 * (0.5 - 0.6)))
    assert gh == 0.0  # both length terms clipped to zero, trunk at its reference


def test_stance_trunk_reference_is_fixed_in_gh2010():
    w = W0.copy()
    w[rf.Param.Q0_UB] = -0.3  # an optimiser moved q0_UB: the paper's stance laws follow it
    hist = one_row(**{"q_UB": -0.105})
    paper = excite(w, [EARLY_STANCE, EARLY_SWING], hist, rf.VARIANT_PAPER)
    gh = excite(w, [EARLY_STANCE, EARLY_SWING], hist, rf.VARIANT_GH2010)
    # at the GH2010 reference the stance HAM/GLU get only their constant
    assert gh[rf.HAM] == pytest.approx(rf.INITIAL_PARAMS["C_HAM"])
    assert paper[rf.HAM] == max(0.0, rf.INITIAL_PARAMS["C_HAM"] - 1.91 * (-0.105 + 0.3)) == 0.0


def test_paper_variant_is_the_default_and_unchanged():
    hist = one_row(**{"r.l_ILI": 0.9, "r.l_HAM": 0.95, "q_UB": -0.2, "dq_UB": 0.1})
    out = np.zeros(rf.N_EXCITATIONS)
    rf.excitations(W0, np.array([EARLY_SWING, EARLY_STANCE]), hist, 0,
                   np.zeros(3, dtype=np.int64), out)
    assert np.array_equal(out, excite(W0, [EARLY_SWING, EARLY_STANCE], hist, 0))


def test_scenario_option(tmp_path):
    s = exogait.load_scenario("flat-1.0", **{"controller.variant": "gh2010"})
    assert s.reflex_variant == "gh2010" and s.stance_trunk_reference == -0.105
    with pytest.raises(ExogaitError, match="controller.variant"):
        exogait.load_scenario("flat-1.0", **{"controller.variant": "gh2011"})
    r = exogait.simulate(exogait.load_model(), s, duration=0.5)
    assert r.summary["stop_reason"] == "completed"


def test_fem_switch_option():
    # the vasti's switch (D65): "paper" by default and in every shipped scenario; "angle" is read
    # into the compiled model; anything else is a one-line error naming the key and the value
    model = exogait.load_model()
    for name in exogait.list_scenarios():
        assert exogait.load_scenario(name).fem_switch == "paper"
    codes = {"paper": rf.FEM_SWITCH_PAPER, "angle": rf.FEM_SWITCH_ANGLE,
             "angle_all": rf.FEM_SWITCH_ANGLE_ALL}
    assert rf.FEM_SWITCHES == codes and len(set(codes.values())) == 3
    for name, code in codes.items():
        s = exogait.load_scenario("flat-1.0", **{"controller.fem_switch": name})
        assert s.fem_switch == name and compile_model(model, s).fem_switch == code
    assert compile_model(model, exogait.load_scenario("flat-1.0")).fem_switch == rf.FEM_SWITCH_PAPER
    for bad, shown in (("velocity", "'velocity'"), ([1], r"\[1\]")):
        with pytest.raises(ExogaitError, match=r"flat-1\.0\.toml: controller\.fem_switch: "
                                               r"expected one of paper, angle, angle_all, got "
                                               + shown):
            exogait.load_scenario("flat-1.0", **{"controller.fem_switch": bad})
    # the switch reaches the kernel: the shipped flat-1.0 gait rests its stance knee straight,
    # where the two rules differ, so its excitations part within a second
    runs = [exogait.simulate(model, exogait.load_scenario("flat-1.0", **over), duration=1.0)
            for over in ({}, {"controller.fem_switch": "angle"})]
    fem = [r.timeseries["r_FEM_excitation"] for r in runs]
    assert not np.array_equal(fem[0], fem[1])


def test_gh2010_swing_ham_feeds_back_its_own_force():
    # early swing and landing: HAM = {K_F_HAM F_HAM}_+ (the paper: 0, then C_HAM + K_F F_GLU)
    hist = one_row(**{"r.F_HAM": 0.4, "r.F_GLU": 0.1, "r.l_ILI": 0.7, "r.l_HAM": 0.9,
                      "q_UB": -0.12, "dq_UB": 0.2})
    k_f, c = rf.INITIAL_PARAMS["K_F_HAM"], rf.INITIAL_PARAMS["C_HAM"]
    for phase, paper_ham in ((EARLY_SWING, 0.0), (LANDING, c + k_f * 0.1)):
        paper = excite(W0, [phase, EARLY_STANCE], hist, rf.VARIANT_PAPER)
        gh = excite(W0, [phase, EARLY_STANCE], hist, rf.VARIANT_GH2010)
        sw = excite(W0, [phase, EARLY_STANCE], hist, rf.VARIANT_GH2010_SWING)
        assert paper[rf.HAM] == pytest.approx(paper_ham) and gh[rf.HAM] == paper[rf.HAM]
        assert sw[rf.HAM] == pytest.approx(k_f * 0.4)
        # every other muscle, and the stance leg, as in gh2010
        others = [i for i in range(rf.N_EXCITATIONS) if i != rf.HAM]
        assert np.array_equal(sw[others], gh[others])
    # stance and liftoff HAM unchanged
    for phase in (EARLY_STANCE, LIFTOFF):
        assert np.array_equal(excite(W0, [phase, EARLY_SWING], hist, rf.VARIANT_GH2010_SWING),
                              excite(W0, [phase, EARLY_SWING], hist, rf.VARIANT_GH2010))


def test_gh2010_placement_swing_laws_drive_the_leg_to_its_target():
    # right leg swinging, left in stance with the centre of mass 0.1 m ahead of its ankle
    w = W0.copy()
    p = rf.Param
    w[[p.PHI0_SW, p.C_D_SW, p.C_V_SW]] = 0.3, 0.5, 0.1
    w[[p.K_P_ILI_SW, p.K_D_ILI_SW, p.K_P_GLU_SW, p.K_D_GLU_SW]] = 1.5, 0.2, 0.8, 0.3
    w[[p.K_P_HAM_SW, p.DPHI_HAM_SW]] = 2.0, 0.1
    target = 0.3 + 0.5 * 0.1 + 0.1 * 1.2  # 0.47 rad
    for phi, dphi in ((-0.2, 3.0), (0.45, 1.0), (0.6, -0.5)):
        hist = one_row(**{"r.phi_leg": phi, "r.dphi_leg": dphi, "l.d_COM": 0.1,
                          "r.d_COM": -0.4, "v_COM": 1.2, "r.F_HAM": 0.4, "r.F_GLU": 0.3,
                          "r.l_ILI": 0.9, "q_UB": -0.12})
        for phase in (EARLY_SWING, LANDING):
            out = excite(w, [phase, EARLY_STANCE], hist, rf.VARIANT_GH2010_PLACEMENT)
            err = phi - target
            assert out[rf.ILI] == pytest.approx(min(1.0, max(0.0, -1.5 * err - 0.2 * dphi)))
            assert out[rf.GLU] == pytest.approx(min(1.0, max(0.0, 0.8 * err + 0.3 * dphi)))
            assert out[rf.HAM] == pytest.approx(min(1.0, max(0.0, 2.0 * (err + 0.1))))
            # the stance leg and the swing leg's other muscles as in gh2010_swing
            sw = excite(w, [phase, EARLY_STANCE], hist, rf.VARIANT_GH2010_SWING)
            same = [i for i in range(rf.N_EXCITATIONS) if i not in (rf.ILI, rf.GLU, rf.HAM)]
            assert np.array_equal(out[same], sw[same])
    # behind the target ILI drives the leg forward; past it GLU and HAM brake it
    behind = excite(w, [EARLY_SWING, EARLY_STANCE],
                    one_row(**{"r.phi_leg": -0.2, "l.d_COM": 0.1, "v_COM": 1.2}),
                    rf.VARIANT_GH2010_PLACEMENT)
    past = excite(w, [EARLY_SWING, EARLY_STANCE],
                  one_row(**{"r.phi_leg": 0.7, "l.d_COM": 0.1, "v_COM": 1.2}),
                  rf.VARIANT_GH2010_PLACEMENT)
    assert behind[rf.ILI] > 0.9 and behind[rf.GLU] == 0.0 == behind[rf.HAM]
    assert past[rf.ILI] == 0.0 and past[rf.GLU] > 0.1 and past[rf.HAM] > 0.5
    # stance and liftoff: the gh2010_swing laws
    for phase in (EARLY_STANCE, LIFTOFF):
        hist = one_row(**{"r.phi_leg": 0.7, "l.d_COM": 0.1, "v_COM": 1.2, "q_UB": -0.2})
        right = slice(0, rf.N_MUSCLES_PER_LEG)
        assert np.array_equal(
            excite(w, [phase, EARLY_SWING], hist, rf.VARIANT_GH2010_PLACEMENT)[right],
            excite(w, [phase, EARLY_SWING], hist, rf.VARIANT_GH2010_SWING)[right])


def test_leg_sensors_against_the_skeleton():
    # the leg angle, its rate and the centre of mass offset, by hand from the body points
    from exogait.core.step import sense
    from exogait.simulation import Simulation

    scen = exogait.load_scenario("flat-1.0", **{"controller.variant": "gh2010_placement"})
    sim = Simulation(exogait.load_model(), scen)
    sim.step(40)
    m, d = sim.model, sim.data
    angles = []
    for _ in range(2):
        sense(m, d)  # the sensors of the current state (stage 1 of a step)
        W, s = d.work, d.sensors
        for side in range(2):
            hip = W.origin[m.thigh_segment[side]]
            ankle = W.origin[m.foot_segment[side]]
            b = side * rf.N_LEG_SENSORS
            phi = np.arctan2(ankle[0] - hip[0], hip[1] - ankle[1])
            assert s[b + rf.S_PHI_LEG] == pytest.approx(phi, abs=1e-12)
            assert s[b + rf.S_D_COM] == pytest.approx(d.com[0] - ankle[0], abs=1e-12)
            assert -0.8 < phi < 0.8
        assert s[rf.S_V_COM] == d.com[2]
        angles.append((s[rf.S_PHI_LEG], s[rf.S_DPHI_LEG], sim.time))
        sim.step(1)
    # the rate: the mean of the two against the angle's change over the control step
    (a0, r0, t0), (a1, r1, t1) = angles
    assert (a1 - a0) / (t1 - t0) == pytest.approx((r0 + r1) / 2, rel=0.05, abs=0.02)


def test_gh2010_plus_placement_adds_the_terms_to_gh2010():
    p = rf.Param
    w = W0.copy()
    w[[p.PHI0_SW, p.C_D_SW, p.C_V_SW]] = 0.3, 0.5, 0.1
    w[[p.K_P_ILI_SW, p.K_D_ILI_SW, p.K_P_GLU_SW, p.K_D_GLU_SW]] = 0.5, 0.05, 0.4, 0.1
    w[[p.K_P_HAM_SW, p.DPHI_HAM_SW]] = 0.8, 0.1
    hist = one_row(**{"r.phi_leg": 0.2, "r.dphi_leg": 1.5, "l.d_COM": 0.1, "v_COM": 1.2,
                      "r.F_GLU": 0.3, "r.F_HAM": 0.4, "r.l_ILI": 0.9, "r.l_HAM": 0.7,
                      "q_UB": -0.15, "dq_UB": 0.1})
    err = 0.2 - (0.3 + 0.5 * 0.1 + 0.1 * 1.2)  # -0.27 rad: behind the target
    f_glu = 0.3
    for phase in (EARLY_SWING, LANDING):
        gh = excite(w, [phase, EARLY_STANCE], hist, rf.VARIANT_GH2010)
        plus = excite(w, [phase, EARLY_STANCE], hist, rf.VARIANT_GH2010_PLUS_PLACEMENT)
        # ILI: gh2010's value (unclipped here) plus the placement drive
        assert 0.0 < gh[rf.ILI] < 1.0
        assert plus[rf.ILI] == pytest.approx(min(1.0, gh[rf.ILI] - 0.5 * err - 0.05 * 1.5))
        k_glu = rf.INITIAL_PARAMS["K_F_GLU"]
        assert plus[rf.GLU] == pytest.approx(max(0.0, k_glu * f_glu + 0.4 * err + 0.1 * 1.5))
        ham_gh = 0.0 if phase == EARLY_SWING else rf.INITIAL_PARAMS["C_HAM"] + \
            rf.INITIAL_PARAMS["K_F_HAM"] * f_glu
        assert gh[rf.HAM] == pytest.approx(ham_gh)
        assert plus[rf.HAM] == pytest.approx(max(0.0, ham_gh + 0.8 * (err + 0.1)))
        same = [i for i in range(rf.N_EXCITATIONS) if i not in (rf.ILI, rf.GLU, rf.HAM)]
        assert np.array_equal(plus[same], gh[same])
    # zero placement gains: gh2010 exactly, in every phase
    w0 = w.copy()
    w0[[p.K_P_ILI_SW, p.K_D_ILI_SW, p.K_P_GLU_SW, p.K_D_GLU_SW, p.K_P_HAM_SW]] = 0.0
    for phase in (EARLY_STANCE, LIFTOFF, EARLY_SWING, LANDING):
        assert np.array_equal(
            excite(w0, [phase, EARLY_SWING], hist, rf.VARIANT_GH2010_PLUS_PLACEMENT),
            excite(w0, [phase, EARLY_SWING], hist, rf.VARIANT_GH2010))
    assert rf.variant_param_names("gh2010_plus_placement") == rf.PARAM_NAMES[:38]


def test_gh2010_pushoff_adds_constants_to_sol_and_gas_in_late_stance_and_liftoff():
    p = rf.Param
    w = W0.copy()
    w[[p.PHI0_SW, p.K_P_ILI_SW, p.K_P_HAM_SW]] = 0.3, 0.5, 0.8  # placement terms on too
    w[[p.C_LS_SOL, p.C_LS_GAS]] = 0.07, -0.02
    hist = one_row(**{"r.F_SOL": 0.3, "r.F_GAS": 0.5, "l.F_SOL": 0.3, "l.F_GAS": 0.01,
                      "r.phi_leg": 0.2, "l.phi_leg": 0.1, "v_COM": 1.2})
    k_sol, k_gas = rf.INITIAL_PARAMS["K_F_SOL"], rf.INITIAL_PARAMS["K_F_GAS"]
    for phase in (LATE_STANCE, LIFTOFF):
        plus = excite(w, [phase, phase], hist, rf.VARIANT_GH2010_PLUS_PLACEMENT)
        push = excite(w, [phase, phase], hist, rf.VARIANT_GH2010_PUSHOFF)
        assert push[rf.SOL] == pytest.approx(k_sol * 0.3 + 0.07)
        assert push[rf.GAS] == pytest.approx(k_gas * 0.5 - 0.02)
        left = rf.N_MUSCLES_PER_LEG
        assert push[left + rf.GAS] == 0.0  # the sum is clipped at zero: 1.1 * 0.01 - 0.02 < 0
        same = [i for i in range(rf.N_EXCITATIONS)
                if i % rf.N_MUSCLES_PER_LEG not in (rf.SOL, rf.GAS)]
        assert np.array_equal(push[same], plus[same])
        # TA reads the soleus' force, not its excitation: unchanged
        assert push[rf.TA] == plus[rf.TA]
    # early stance and swing: no drive; the variant is gh2010_plus_placement there
    for phase in (EARLY_STANCE, EARLY_SWING, LANDING):
        assert np.array_equal(excite(w, [phase, EARLY_STANCE], hist, rf.VARIANT_GH2010_PUSHOFF),
                              excite(w, [phase, EARLY_STANCE], hist,
                                     rf.VARIANT_GH2010_PLUS_PLACEMENT))
    # zero constants: gh2010_plus_placement exactly, in every phase
    w[[p.C_LS_SOL, p.C_LS_GAS]] = 0.0
    for phase in range(5):
        assert np.array_equal(excite(w, [phase, LIFTOFF], hist, rf.VARIANT_GH2010_PUSHOFF),
                              excite(w, [phase, LIFTOFF], hist, rf.VARIANT_GH2010_PLUS_PLACEMENT))
    assert rf.variant_param_names("gh2010_pushoff") == rf.PARAM_NAMES[:40]


def test_gh2010_sol_length_adds_a_clipped_soleus_stretch_reflex_in_stance_and_liftoff():
    p = rf.Param
    w = W0.copy()
    w[[p.PHI0_SW, p.K_P_ILI_SW, p.K_P_HAM_SW]] = 0.3, 0.5, 0.8  # placement terms on too
    w[[p.K_L_SOL, p.L0_SOL]] = 0.8, 0.9
    # right soleus stretched beyond its offset, left one shorter than it
    hist = one_row(**{"r.F_SOL": 0.3, "r.l_SOL": 1.05, "l.F_SOL": 0.2, "l.l_SOL": 0.7,
                      "r.phi_leg": 0.2, "l.phi_leg": 0.1, "v_COM": 1.2})
    k_sol = rf.INITIAL_PARAMS["K_F_SOL"]
    left = rf.N_MUSCLES_PER_LEG
    for phase in (EARLY_STANCE, LATE_STANCE, LIFTOFF):
        plus = excite(w, [phase, phase], hist, rf.VARIANT_GH2010_PLUS_PLACEMENT)
        sol = excite(w, [phase, phase], hist, rf.VARIANT_GH2010_SOL_LENGTH)
        assert sol[rf.SOL] == pytest.approx(k_sol * 0.3 + 0.8 * (1.05 - 0.9))
        assert sol[left + rf.SOL] == pytest.approx(k_sol * 0.2)  # clipped on its own
        others = [i for i in range(rf.N_EXCITATIONS) if i not in (rf.SOL, left + rf.SOL)]
        assert np.array_equal(sol[others], plus[others])
    # swing and landing: the soleus is off, as in gh2010_plus_placement
    for phase in (EARLY_SWING, LANDING):
        assert np.array_equal(excite(w, [phase, phase], hist, rf.VARIANT_GH2010_SOL_LENGTH),
                              excite(w, [phase, phase], hist,
                                     rf.VARIANT_GH2010_PLUS_PLACEMENT))
    # the length is read with the ankle delay: a newer row with another length is not seen
    two = np.vstack([hist, hist])
    two[1, rf.SENSOR_NAMES.index("r.l_SOL")] = 2.0
    out = np.zeros(rf.N_EXCITATIONS)
    rf.excitations(w, np.array([LATE_STANCE, LATE_STANCE], dtype=np.int64), two, 1,
                   np.array([1, 0, 0], dtype=np.int64), out, rf.VARIANT_GH2010_SOL_LENGTH, -0.105)
    assert out[rf.SOL] == pytest.approx(k_sol * 0.3 + 0.8 * (1.05 - 0.9))
    # zero gain: gh2010_plus_placement exactly, in every phase
    w[p.K_L_SOL] = 0.0
    for phase in range(5):
        assert np.array_equal(excite(w, [phase, LIFTOFF], hist, rf.VARIANT_GH2010_SOL_LENGTH),
                              excite(w, [phase, LIFTOFF], hist, rf.VARIANT_GH2010_PLUS_PLACEMENT))
    assert rf.variant_param_names("gh2010_sol_length") == (
        rf.PARAM_NAMES[:38] + tuple(r[0] for r in rf.SOL_LENGTH_PARAMETERS))


def test_gh2010_load_balance_scales_the_stance_trunk_feedback_by_the_leg_load():
    p = rf.Param
    w = W0.copy()
    w[[p.PHI0_SW, p.K_P_ILI_SW, p.K_P_HAM_SW]] = 0.3, 0.5, 0.8  # placement terms on too
    ref = -0.105
    q_ub, dq_ub = -0.15, 0.2  # 0.045 rad forward of the stance reference, pitching back
    dev = q_ub - ref
    hist = one_row(**{"r.load": 0.4, "l.load": 1.2, "q_UB": q_ub, "dq_UB": dq_ub,
                      "r.phi_leg": 0.2, "l.phi_leg": -0.1, "v_COM": 1.2})
    c = rf.INITIAL_PARAMS
    left = rf.N_MUSCLES_PER_LEG
    for phase in (EARLY_STANCE, LATE_STANCE):
        plus = excite(w, [phase, phase], hist, rf.VARIANT_GH2010_PLUS_PLACEMENT, ref)
        bal = excite(w, [phase, phase], hist, rf.VARIANT_GH2010_LOAD_BALANCE, ref)
        for o, load in ((0, 0.4), (left, 1.2)):
            assert bal[o + rf.HAM] == pytest.approx(
                max(0.0, c["C_HAM"] - load * (c["K_q_HAM"] * dev + c["K_dq_HAM"] * dq_ub)))
            assert bal[o + rf.GLU] == pytest.approx(
                max(0.0, c["C_GLU"] - load * (c["K_q_GLU"] * dev + c["K_dq_GLU"] * dq_ub)))
            assert bal[o + rf.ILI] == pytest.approx(
                max(0.0, c["C1_ILI"] + load * (c["K_q1_ILI"] * dev + c["K_dq1_ILI"] * dq_ub)))
        assert bal[rf.HAM] != pytest.approx(plus[rf.HAM])  # the load changed something
        hip = [o + m for o in (0, left) for m in (rf.HAM, rf.GLU, rf.ILI)]
        others = [i for i in range(rf.N_EXCITATIONS) if i not in hip]
        assert np.array_equal(bal[others], plus[others])
    # an unloaded stance leg keeps only the constants; a leg at body weight is the unscaled law
    unloaded = one_row(**{"r.load": 0.0, "l.load": 1.0, "q_UB": q_ub, "dq_UB": dq_ub})
    bal = excite(w, [EARLY_STANCE, EARLY_STANCE], unloaded, rf.VARIANT_GH2010_LOAD_BALANCE, ref)
    plus = excite(w, [EARLY_STANCE, EARLY_STANCE], unloaded,
                  rf.VARIANT_GH2010_PLUS_PLACEMENT, ref)
    assert bal[rf.HAM] == c["C_HAM"] and bal[rf.GLU] == c["C_GLU"]
    assert bal[rf.ILI] == c["C1_ILI"]
    assert bal[left:] == pytest.approx(plus[left:], rel=1e-12, abs=1e-15)
    # liftoff and swing: gh2010_plus_placement exactly
    for phase in (LIFTOFF, EARLY_SWING, LANDING):
        assert np.array_equal(excite(w, [phase, phase], hist, rf.VARIANT_GH2010_LOAD_BALANCE),
                              excite(w, [phase, phase], hist, rf.VARIANT_GH2010_PLUS_PLACEMENT))
    # the load is read with the hip delay: a newer row with another load is not seen
    two = np.vstack([hist, hist])
    two[1, rf.SENSOR_NAMES.index("r.load")] = 3.0
    out = np.zeros(rf.N_EXCITATIONS)
    rf.excitations(w, np.array([LATE_STANCE, LATE_STANCE], dtype=np.int64), two, 1,
                   np.array([0, 0, 1], dtype=np.int64), out, rf.VARIANT_GH2010_LOAD_BALANCE, ref)
    assert out[rf.HAM] == pytest.approx(
        excite(w, [LATE_STANCE, LATE_STANCE], hist, rf.VARIANT_GH2010_LOAD_BALANCE, ref)[rf.HAM])
    assert rf.variant_param_names("gh2010_load_balance") == rf.PARAM_NAMES[:38]


def test_gh2010_load_balance_runs_through_the_compiled_step():
    # the scenario key, the model field and the sensor reach the kernel: from the same start,
    # the variant changes the stance hip muscles' excitations from the first step on and
    # leaves the ankle muscles' first excitations as they were
    model = exogait.load_model()
    base = exogait.load_scenario("flat-1.0", {"controller.variant": "gh2010_plus_placement"})
    bal = exogait.load_scenario("flat-1.0", {"controller.variant": "gh2010_load_balance"})
    assert (base.reflex_variant, bal.reflex_variant) == ("gh2010_plus_placement",
                                                         "gh2010_load_balance")
    a = exogait.simulate(model, base, duration=0.3).timeseries
    b = exogait.simulate(model, bal, duration=0.3).timeseries
    assert a["r_TA_excitation"][0] == b["r_TA_excitation"][0]
    hip = [f"{s}_{m}_excitation" for s in ("r", "l") for m in ("HAM", "GLU", "ILI")]
    assert any(a[c][0] != b[c][0] for c in hip)
    assert np.all(np.isfinite(b["com_vx_m_s"]))


def test_gh2010_speed_trigger_responds_only_outside_the_speed_dead_band():
    p = rf.Param
    w = W0.copy()
    w[[p.PHI0_SW, p.K_P_ILI_SW, p.K_P_HAM_SW]] = 0.3, 0.5, 0.8  # placement terms on too
    w[[p.K_EXT_TR, p.K_ILI_TR, p.V0_TR, p.DV_TR]] = 0.6, 0.9, 1.0, 0.1
    ref = -0.105
    left = rf.N_MUSCLES_PER_LEG

    def at(v):
        return one_row(**{"r.load": 0.8, "l.load": 0.5, "q_UB": -0.11, "dq_UB": 0.05,
                          "r.l_ILI": 0.8, "l.l_ILI": 0.75, "r.phi_leg": 0.2,
                          "l.phi_leg": -0.1, "v_COM": v})

    # inside the band (and on its edge) the variant is gh2010_load_balance exactly
    for v in (0.9, 0.95, 1.0, 1.05):
        for phase in range(5):
            assert np.array_equal(
                excite(w, [phase, EARLY_SWING], at(v), rf.VARIANT_GH2010_SPEED_TRIGGER, ref),
                excite(w, [phase, EARLY_SWING], at(v), rf.VARIANT_GH2010_LOAD_BALANCE, ref))
    # 0.3 m/s slow: e = -0.2; the stance extensors gain 0.6 * 0.2 inside their clip
    c = rf.INITIAL_PARAMS
    w_more = w.copy()
    w_more[p.C_HAM] += 0.6 * 0.2
    w_more[p.C_GLU] += 0.6 * 0.2
    for phase in (EARLY_STANCE, LATE_STANCE):
        trig = excite(w, [phase, phase], at(0.7), rf.VARIANT_GH2010_SPEED_TRIGGER, ref)
        bal = excite(w_more, [phase, phase], at(0.7), rf.VARIANT_GH2010_LOAD_BALANCE, ref)
        assert trig == pytest.approx(bal, rel=1e-12, abs=1e-15)
        assert trig[rf.HAM] > excite(w, [phase, phase], at(0.7),
                                     rf.VARIANT_GH2010_LOAD_BALANCE, ref)[rf.HAM]
    # 0.25 m/s fast: e = +0.15; the swing ILI gains 0.9 * 0.15 inside its clip
    for phase in (EARLY_SWING, LANDING):
        trig = excite(w, [phase, phase], at(1.25), rf.VARIANT_GH2010_SPEED_TRIGGER, ref)
        bal = excite(w, [phase, phase], at(1.25), rf.VARIANT_GH2010_LOAD_BALANCE, ref)
        assert trig[rf.ILI] == pytest.approx(bal[rf.ILI] + 0.9 * 0.15)
        others = [i for i in range(rf.N_EXCITATIONS) if i not in (rf.ILI, left + rf.ILI)]
        assert np.array_equal(trig[others], bal[others])
    # liftoff: no trigger term (C2_ILI, no extensors)
    assert np.array_equal(
        excite(w, [LIFTOFF, LIFTOFF], at(0.5), rf.VARIANT_GH2010_SPEED_TRIGGER, ref),
        excite(w, [LIFTOFF, LIFTOFF], at(0.5), rf.VARIANT_GH2010_LOAD_BALANCE, ref))
    assert c["K_EXT_TR"] == c["K_ILI_TR"] == 0.0  # the initial values: load_balance exactly
    w0 = W0.copy()
    for phase in range(5):
        assert np.array_equal(
            excite(w0, [phase, LATE_STANCE], at(0.4), rf.VARIANT_GH2010_SPEED_TRIGGER, ref),
            excite(w0, [phase, LATE_STANCE], at(0.4), rf.VARIANT_GH2010_LOAD_BALANCE, ref))
    # the speed is read with the hip delay: a newer row with another speed is not seen
    two = np.vstack([at(0.7), at(1.0)])
    out = np.zeros(rf.N_EXCITATIONS)
    rf.excitations(w, np.array([LATE_STANCE, LATE_STANCE], dtype=np.int64), two, 1,
                   np.array([0, 0, 1], dtype=np.int64), out, rf.VARIANT_GH2010_SPEED_TRIGGER,
                   ref)
    assert out == pytest.approx(
        excite(w, [LATE_STANCE, LATE_STANCE], at(0.7), rf.VARIANT_GH2010_SPEED_TRIGGER, ref))
    assert rf.variant_param_names("gh2010_speed_trigger") == (
        rf.PARAM_NAMES[:38] + tuple(r[0] for r in rf.TRIGGER_PARAMETERS))


def test_gh2010_speed_trigger_runs_through_the_compiled_step():
    # the scenario key reaches the kernel and the kernel reads the centre of mass' speed: a band
    # the speed never leaves (0-2 m/s) walks as gh2010_load_balance bit for bit; a narrow one
    # changes the hip muscles (the delayed speed reads 0 m/s in the first control step, as every
    # delayed sensor reads before its first sample)
    model = exogait.load_model()
    p = rf.Param
    runs = {}
    for name, dv in (("load", None), ("wide", 1.0), ("narrow", 0.05)):
        variant = "gh2010_load_balance" if dv is None else "gh2010_speed_trigger"
        scen = exogait.load_scenario("flat-1.0", {"controller.variant": variant})
        w, _ = exogait.load_params("flat-1.0", scen)
        w[[p.K_EXT_TR, p.K_ILI_TR, p.V0_TR]] = 0.5, 0.5, 1.0
        if dv is not None:
            w[p.DV_TR] = dv
        runs[name] = exogait.simulate(model, scen, w, duration=0.3).timeseries
    cols = [c for c in runs["load"] if c.endswith("_excitation")]
    assert all(np.array_equal(runs["load"][c], runs["wide"][c]) for c in cols)
    hip = [f"{s}_{m}_excitation" for s in ("r", "l") for m in ("HAM", "GLU", "ILI")]
    assert any(not np.array_equal(runs["load"][c], runs["narrow"][c]) for c in hip)


def test_gh2010_vasti_late_has_its_own_late_stance_constant():
    # the vasti's constant in late stance is C1_FEM + dC_LS_FEM; early stance, liftoff and swing
    # and every other muscle are gh2010_load_balance's, and a zero offset is that variant exactly
    p = rf.Param
    w = W0.copy()
    w[[p.PHI0_SW, p.K_P_ILI_SW, p.K_P_HAM_SW]] = 0.3, 0.5, 0.8  # placement terms on too
    ref = -0.105
    left = rf.N_MUSCLES_PER_LEG
    # knee flexed 0.3 rad, vasti force 0.4: the feedback is on (xi = 1)
    hist = one_row(**{"r.load": 0.8, "l.load": 0.5, "q_UB": -0.11, "dq_UB": 0.05,
                      "r.F_FEM": 0.4, "l.F_FEM": 0.4, "r.q_knee": -0.3, "l.q_knee": -0.3,
                      "r.l_ILI": 0.8, "l.l_ILI": 0.75})
    assert rf.INITIAL_PARAMS["dC_LS_FEM"] == 0.0
    for phase in range(5):
        assert np.array_equal(
            excite(W0, [phase, LATE_STANCE], hist, rf.VARIANT_GH2010_VASTI_LATE, ref),
            excite(W0, [phase, LATE_STANCE], hist, rf.VARIANT_GH2010_LOAD_BALANCE, ref))
    w[p.DC_LS_FEM] = -0.05
    late = excite(w, [LATE_STANCE, EARLY_STANCE], hist, rf.VARIANT_GH2010_VASTI_LATE, ref)
    bal = excite(w, [LATE_STANCE, EARLY_STANCE], hist, rf.VARIANT_GH2010_LOAD_BALANCE, ref)
    c1, k_f2 = w[p.C1_FEM], w[p.K_F2_FEM]
    assert late[rf.FEM] == pytest.approx(c1 - 0.05 + k_f2 * 0.4)
    assert bal[rf.FEM] == pytest.approx(c1 + k_f2 * 0.4)
    others = [i for i in range(rf.N_EXCITATIONS) if i != rf.FEM]
    assert np.array_equal(late[others], bal[others])  # the left leg, in early stance, as before
    for phase in (EARLY_STANCE, LIFTOFF, EARLY_SWING, LANDING):
        assert np.array_equal(
            excite(w, [phase, phase], hist, rf.VARIANT_GH2010_VASTI_LATE, ref),
            excite(w, [phase, phase], hist, rf.VARIANT_GH2010_LOAD_BALANCE, ref))
    # a negative constant larger than the feedback silences the vasti: {.}_+ clips the sum
    w[p.DC_LS_FEM] = -1.0
    off = excite(w, [LATE_STANCE, LATE_STANCE], hist, rf.VARIANT_GH2010_VASTI_LATE, ref)
    assert off[rf.FEM] == off[left + rf.FEM] == 0.0
    assert rf.variant_param_names("gh2010_vasti_late") == (
        rf.PARAM_NAMES[:38] + ("dC_LS_FEM",))


def test_gh2010_vasti_late_runs_through_the_compiled_step():
    # the scenario key reaches the kernel: a zero offset walks as gh2010_load_balance bit for
    # bit; a negative one leaves every excitation as it was until a leg first enters late
    # stance, and there lowers that leg's vasti excitation by exactly the offset
    model = exogait.load_model()
    runs = {}
    for name, variant, dc in (("load", "gh2010_load_balance", 0.0),
                              ("zero", "gh2010_vasti_late", 0.0),
                              ("less", "gh2010_vasti_late", -0.1)):
        scen = exogait.load_scenario("flat-1.0", {"controller.variant": variant})
        w, _ = exogait.load_params("flat-1.0", scen)
        w[rf.Param.DC_LS_FEM] = dc
        runs[name] = exogait.simulate(model, scen, w, duration=0.8).timeseries
    load, less = runs["load"], runs["less"]
    cols = [c for c in load if c.endswith("_excitation")]
    assert all(np.array_equal(load[c], runs["zero"][c]) for c in cols)
    late = {s: load[f"{s}_phase"] == LATE_STANCE for s in ("r", "l")}
    first = int(np.argmax(late["r"] | late["l"]))
    assert late["r"][first] or late["l"][first]
    assert all(np.array_equal(load[c][:first], less[c][:first]) for c in cols)
    for s in ("r", "l"):
        col = f"{s}_FEM_excitation"
        if late[s][first]:
            assert load[col][first] > 0.1  # so that the clip at 0 does not hide the offset
            assert less[col][first] == pytest.approx(load[col][first] - 0.1, abs=1e-12)
        else:
            assert less[col][first] == load[col][first]
    others = [c for c in cols if not c.endswith("_FEM_excitation")]
    assert all(less[c][first] == load[c][first] for c in others)


def test_gh2010_speed_lean_moves_the_stance_reference_with_the_speed():
    # the stance trunk laws read q_UB - (ref + K_V_UB (v - v0_UB)); everything else, swing
    # included, is gh2010_load_balance's, and a zero gain is that variant exactly
    p = rf.Param
    w = W0.copy()
    w[[p.PHI0_SW, p.K_P_ILI_SW, p.K_P_HAM_SW]] = 0.3, 0.5, 0.8  # placement terms on too
    ref = -0.105
    hist = one_row(**{"r.load": 0.8, "l.load": 0.5, "q_UB": -0.11, "dq_UB": 0.05,
                      "v_COM": 1.3, "r.l_ILI": 0.8, "l.l_ILI": 0.75, "r.F_GLU": 0.2,
                      "l.F_GLU": 0.2})
    assert rf.INITIAL_PARAMS["K_V_UB"] == 0.0
    phase_pairs = [[a, b] for a in range(5) for b in (EARLY_STANCE, LATE_STANCE, EARLY_SWING)]
    for ph in phase_pairs:
        assert np.array_equal(excite(w, ph, hist, rf.VARIANT_GH2010_SPEED_LEAN, ref),
                              excite(w, ph, hist, rf.VARIANT_GH2010_LOAD_BALANCE, ref))
    w[p.K_V_UB], w[p.V0_UB] = 0.2, 1.0
    moved = ref + 0.2 * (1.3 - 1.0)  # faster than v0_UB: a more upright reference
    for ph in phase_pairs:
        assert np.array_equal(excite(w, ph, hist, rf.VARIANT_GH2010_SPEED_LEAN, ref),
                              excite(w, ph, hist, rf.VARIANT_GH2010_LOAD_BALANCE, moved))
    # the check can fail: in stance the moved reference drives the hip extensors harder
    lean = excite(w, [EARLY_STANCE, LATE_STANCE], hist, rf.VARIANT_GH2010_SPEED_LEAN, ref)
    bal = excite(w, [EARLY_STANCE, LATE_STANCE], hist, rf.VARIANT_GH2010_LOAD_BALANCE, ref)
    assert lean[rf.HAM] > bal[rf.HAM] and lean[rf.GLU] > bal[rf.GLU]
    assert rf.variant_param_names("gh2010_speed_lean") == (
        rf.PARAM_NAMES[:38] + ("K_V_UB", "v0_UB"))


def test_gh2010_speed_lean_runs_through_the_compiled_step():
    # the scenario key reaches the kernel: a zero gain walks as gh2010_load_balance bit for bit,
    # a nonzero one changes the stance hip muscles' drive from the first control step
    model = exogait.load_model()
    runs = {}
    for name, variant, k in (("load", "gh2010_load_balance", 0.0),
                             ("zero", "gh2010_speed_lean", 0.0),
                             ("lean", "gh2010_speed_lean", 0.3)):
        scen = exogait.load_scenario("flat-1.0", {"controller.variant": variant})
        w, _ = exogait.load_params("flat-1.0", scen)
        w[rf.Param.K_V_UB] = k
        runs[name] = exogait.simulate(model, scen, w, duration=0.8).timeseries
    cols = [c for c in runs["load"] if c.endswith("_excitation")]
    assert all(np.array_equal(runs["load"][c], runs["zero"][c]) for c in cols)
    assert not np.array_equal(runs["load"]["r_HAM_excitation"], runs["lean"]["r_HAM_excitation"])


def test_gh2010_speed_lean_vasti_is_both_laws():
    # with a zero vasti offset it is gh2010_speed_lean, with a zero gain gh2010_vasti_late,
    # bit for bit; with both set, each muscle follows the law that moves it
    p = rf.Param
    ref = -0.105
    hist = one_row(**{"r.load": 0.8, "l.load": 0.5, "q_UB": -0.11, "dq_UB": 0.05,
                      "v_COM": 1.3, "r.F_FEM": 0.4, "l.F_FEM": 0.4, "r.q_knee": -0.3,
                      "l.q_knee": -0.3, "r.l_ILI": 0.8, "l.l_ILI": 0.75})
    both = rf.VARIANT_GH2010_SPEED_LEAN_VASTI
    phase_pairs = [[a, b] for a in range(5) for b in (EARLY_STANCE, LATE_STANCE, EARLY_SWING)]
    lean = W0.copy()
    lean[p.K_V_UB], lean[p.V0_UB] = -0.1, 1.0
    vasti = W0.copy()
    vasti[p.DC_LS_FEM] = -0.05
    for ph in phase_pairs:
        assert np.array_equal(excite(lean, ph, hist, both, ref),
                              excite(lean, ph, hist, rf.VARIANT_GH2010_SPEED_LEAN, ref))
        assert np.array_equal(excite(vasti, ph, hist, both, ref),
                              excite(vasti, ph, hist, rf.VARIANT_GH2010_VASTI_LATE, ref))
    w = lean.copy()
    w[p.DC_LS_FEM] = -0.05
    got = excite(w, [LATE_STANCE, EARLY_STANCE], hist, both, ref)
    a = excite(w, [LATE_STANCE, EARLY_STANCE], hist, rf.VARIANT_GH2010_SPEED_LEAN, ref)
    b = excite(w, [LATE_STANCE, EARLY_STANCE], hist, rf.VARIANT_GH2010_VASTI_LATE, ref)
    assert got[rf.FEM] == b[rf.FEM] != a[rf.FEM]  # the vasti: the late-stance constant
    assert got[rf.HAM] == a[rf.HAM] != b[rf.HAM]  # the hamstrings: the moved reference
    assert rf.variant_param_names("gh2010_speed_lean_vasti") == (
        rf.PARAM_NAMES[:38] + ("dC_LS_FEM", "K_V_UB", "v0_UB"))
